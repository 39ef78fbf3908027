// Bullet (double precision) simulation of one planar robot: a fixed world base, prismatic x,
// prismatic z and a revolute pitch root (sim.md 5.1), then one revolute joint per leg link.
// Generalised coordinates are kept in Bullet chain order: [x, z, pitch, leg joints...].
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "sim/robot_model.hpp"

namespace sb::sim {

class PlanarPhysics {
 public:
  explicit PlanarPhysics(RobotSpec spec);
  ~PlanarPhysics();
  PlanarPhysics(const PlanarPhysics&) = delete;
  PlanarPhysics& operator=(const PlanarPhysics&) = delete;

  const RobotSpec& spec() const { return spec_; }
  int dof() const { return 3 + static_cast<int>(spec_.links.size()) - 1; }
  int num_actuators() const { return static_cast<int>(actuated_.size()); }

  // Rebuilds the Bullet world from scratch (no stale contacts or warm starts: the reliable way
  // to make same seed = same trajectory, sim.md 5.9) and sets the state.
  void reset(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);

  // One control step: `substeps` Bullet steps with the clipped control held constant, joint
  // damping and springs re-applied before every step (Bullet simulates neither).
  void step(const double* ctrl);
  void step(const Eigen::VectorXd& ctrl) { step(ctrl.data()); }

  Eigen::VectorXd q() const;
  Eigen::VectorXd qd() const;
  double time() const { return time_; }
  void reset_time() { time_ = 0.0; }

  // World pose of link i (index into spec().links); its origin is the link's COM.
  Eigen::Isometry3d link_pose(int link) const;
  // World end points of every geom, in spec order (links, then each link's geoms).
  std::vector<CapsuleGeom> world_geoms() const;
  // Lowest point of any geom surface (z); negative means the robot is in the floor.
  double lowest_point() const;
  Eigen::Vector3d com_position() const;
  Eigen::Vector3d com_velocity() const;
  double total_mass() const;
  // False once a coordinate is non-finite or a speed is absurd (|qd| > 1e3).
  bool healthy() const;

 private:
  struct World;
  void apply_joint_torques(const double* ctrl);
  int bullet_link(int link) const { return link + 2; }  // 0: x slide, 1: z slide

  RobotSpec spec_;
  std::vector<int> actuated_;  // spec link indices with a gear, in action order
  std::unique_ptr<World> world_;
  double time_ = 0.0;
};

}  // namespace sb::sim
