// Tasks in dm_control's sense: how an episode starts, what the agent observes
// (proprioception) and how it is rewarded. The physics knows nothing of either.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "sim/physics.hpp"
#include "sim/rng.hpp"

namespace sb::sim {

class Task {
 public:
  virtual ~Task() = default;
  virtual std::string name() const = 0;  // "walker-walk", "cheetah-run"
  virtual RobotSpec robot() const = 0;
  // Samples the initial state into `physics` (dm_control's initialize_episode).
  virtual void initialize_episode(PlanarPhysics& physics, Rng& rng) const = 0;
  virtual std::vector<double> observation(const PlanarPhysics& physics) const = 0;
  virtual double reward(const PlanarPhysics& physics) const = 0;
  virtual int observation_size() const = 0;
  int episode_control_steps() const { return 1000; }
};

// Walker-Walk: stand (torso height >= 1.2), stay upright, move forward at 1 m/s.
class WalkerWalk final : public Task {
 public:
  static constexpr double kStandHeight = 1.2;
  static constexpr double kMoveSpeed = 1.0;
  std::string name() const override { return "walker-walk"; }
  RobotSpec robot() const override { return walker_spec(); }
  void initialize_episode(PlanarPhysics& physics, Rng& rng) const override;
  std::vector<double> observation(const PlanarPhysics& physics) const override;  // 24
  double reward(const PlanarPhysics& physics) const override;
  int observation_size() const override { return 24; }
  // The reward from its three ingredients; used by reward() and by the tests.
  static double reward_from(double torso_height, double torso_upright, double com_speed_x);
};

// Cheetah-Run: run forward at 10 m/s.
class CheetahRun final : public Task {
 public:
  static constexpr double kRunSpeed = 10.0;
  static constexpr int kSettleControlSteps = 200;  // 2 s at zero action before the episode
  std::string name() const override { return "cheetah-run"; }
  RobotSpec robot() const override { return cheetah_spec(); }
  void initialize_episode(PlanarPhysics& physics, Rng& rng) const override;
  std::vector<double> observation(const PlanarPhysics& physics) const override;  // 17
  double reward(const PlanarPhysics& physics) const override;
  int observation_size() const override { return 17; }
  static double reward_from(double com_speed_x);
};

// "walker" or "cheetah" (also "walker-walk", "cheetah-run"); throws std::invalid_argument.
std::unique_ptr<Task> make_task(std::string_view env);
const std::vector<std::string>& known_envs();

}  // namespace sb::sim
