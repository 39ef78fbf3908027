// A planar articulated robot described as MuJoCo describes it at qpos0 (all bodies
// world-aligned): links with mass, inertia, joint anchor and capsule geoms in world
// coordinates. Bullet and the renderer both consume this one description.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace sb::sim {

// A capsule between two segment end points (world coordinates at qpos0).
struct CapsuleGeom {
  Eigen::Vector3d from, to;
  double radius = 0.0;
};

// One body below the planar root. Its joint is a hinge about axis_sign * (+y).
struct LinkSpec {
  std::string name;
  int parent = -1;                 // index into RobotSpec::links; -1 = the root chain (torso)
  double mass = 0.0;
  Eigen::Vector3d inertia;         // diagonal about the COM, world-aligned at qpos0
  Eigen::Vector3d com;             // world, qpos0
  Eigen::Vector3d pivot;           // joint anchor, world, qpos0
  double axis_sign = 1.0;          // walker legs turn about -y, cheetah about +y
  bool limited = false;
  double lower = 0.0, upper = 0.0; // rad
  double gear = 0.0;               // N m per unit control (0: not actuated)
  double damping = 0.0;            // N m s / rad
  double stiffness = 0.0;          // N m / rad, spring toward q = 0
  double armature = 0.0;           // folded into the link's Iyy (sim.md 5.4)
  std::vector<CapsuleGeom> geoms;
};

enum class RootOrder { kZXPitch, kXZPitch };  // MuJoCo qpos order of the root joints

struct RobotSpec {
  std::string name;
  std::vector<LinkSpec> links;     // links[0] is the torso, hinged on the planar root
  RootOrder root_order = RootOrder::kXZPitch;
  double physics_dt = 0.001;       // Bullet sub-step
  int substeps = 10;               // Bullet sub-steps per control step
  double robot_friction = 1.0;     // combined with the ground by max(), as MuJoCo does
  double ground_friction = 1.0;
  bool self_collision = false;     // between non-adjacent links only (MuJoCo's parent filter)
  double floor_x_min = -2.0, floor_x_max = 498.0, floor_half_width = 0.8;  // rendered strip
  Eigen::Vector3d light_offset{0, 0, 2};  // spotlight position relative to the robot COM
};

int actuated_count(const RobotSpec& spec);

RobotSpec walker_spec();
RobotSpec cheetah_spec();

}  // namespace sb::sim
