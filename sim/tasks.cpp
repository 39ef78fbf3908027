#include "sim/tasks.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "sim/tolerance.hpp"

namespace sb::sim {

namespace {

// Leg joints uniform in their ranges, in model order (dm_control randomize_limited_and_rotational_joints).
void randomize_leg_joints(const RobotSpec& spec, Eigen::VectorXd& q, Rng& rng) {
  for (std::size_t i = 1; i < spec.links.size(); ++i) {
    const LinkSpec& l = spec.links[i];
    if (l.limited) q[2 + static_cast<int>(i)] = rng.uniform(l.lower, l.upper);
  }
}

}  // namespace

void WalkerWalk::initialize_episode(PlanarPhysics& physics, Rng& rng) const {
  const RobotSpec& spec = physics.spec();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(physics.dof());
  q[2] = rng.uniform(-std::numbers::pi, std::numbers::pi);  // rooty: unlimited hinge
  randomize_leg_joints(spec, q, rng);
  physics.reset(q, Eigen::VectorXd::Zero(physics.dof()));
  // MuJoCo resolves the ~2% of initial poses that dip into the floor softly; Bullet would eject
  // them at ~10 m/s, so lift the robot out instead (documented deviation).
  const double lowest = physics.lowest_point();
  if (lowest < 0.0) {
    q[1] -= lowest;
    physics.reset(q, Eigen::VectorXd::Zero(physics.dof()));
  }
}

std::vector<double> WalkerWalk::observation(const PlanarPhysics& physics) const {
  std::vector<double> obs;
  obs.reserve(24);
  for (int i = 0; i < static_cast<int>(physics.spec().links.size()); ++i) {
    const Eigen::Matrix3d r = physics.link_pose(i).linear();
    obs.push_back(r(0, 0));  // xx
    obs.push_back(r(0, 2));  // xz
  }
  const Eigen::VectorXd q = physics.q(), qd = physics.qd();
  obs.push_back(physics.spec().links[0].pivot.z() + q[1]);  // torso height
  obs.push_back(qd[1]);  // rootz
  obs.push_back(qd[0]);  // rootx
  for (int j = 2; j < physics.dof(); ++j) obs.push_back(qd[j]);
  return obs;
}

double WalkerWalk::reward_from(double torso_height, double torso_upright, double com_speed_x) {
  const double standing = tolerance(torso_height, {kStandHeight, kInf, kStandHeight / 2, Sigmoid::kGaussian, 0.1});
  const double upright = (1.0 + torso_upright) / 2.0;
  const double stand_reward = (3.0 * standing + upright) / 4.0;
  const double move_reward = tolerance(com_speed_x, {kMoveSpeed, kInf, kMoveSpeed / 2, Sigmoid::kLinear, 0.5});
  return stand_reward * (5.0 * move_reward + 1.0) / 6.0;
}

double WalkerWalk::reward(const PlanarPhysics& physics) const {
  const Eigen::Isometry3d torso = physics.link_pose(0);
  const double height = physics.spec().links[0].pivot.z() + physics.q()[1];
  return reward_from(height, torso.linear()(2, 2), physics.com_velocity().x());
}

void CheetahRun::initialize_episode(PlanarPhysics& physics, Rng& rng) const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(physics.dof());
  randomize_leg_joints(physics.spec(), q, rng);
  physics.reset(q, Eigen::VectorXd::Zero(physics.dof()));
  for (int i = 0; i < kSettleControlSteps; ++i) physics.step(nullptr);
  physics.reset_time();  // the settled state is the first observation, at t = 0
}

std::vector<double> CheetahRun::observation(const PlanarPhysics& physics) const {
  const Eigen::VectorXd q = physics.q(), qd = physics.qd();
  std::vector<double> obs;
  obs.reserve(17);
  for (int j = 1; j < physics.dof(); ++j) obs.push_back(q[j]);  // rootx dropped
  for (int j = 0; j < physics.dof(); ++j) obs.push_back(qd[j]);
  return obs;
}

double CheetahRun::reward_from(double com_speed_x) {
  return tolerance(com_speed_x, {kRunSpeed, kInf, kRunSpeed, Sigmoid::kLinear, 0.0});
}

double CheetahRun::reward(const PlanarPhysics& physics) const { return reward_from(physics.com_velocity().x()); }

const std::vector<std::string>& known_envs() {
  static const std::vector<std::string> envs = {"walker", "cheetah"};
  return envs;
}

std::unique_ptr<Task> make_task(std::string_view env) {
  if (env == "walker" || env == "walker-walk") return std::make_unique<WalkerWalk>();
  if (env == "cheetah" || env == "cheetah-run") return std::make_unique<CheetahRun>();
  throw std::invalid_argument("unknown env '" + std::string(env) + "' (known: walker, cheetah)");
}

}  // namespace sb::sim
