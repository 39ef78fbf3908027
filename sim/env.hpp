// The environment the agents see (Gymnasium-like): a task on Bullet physics, filmed by a
// movable orbit camera (d, a, e) that tracks the torso, rendered to 64x64 RGB by OSMesa.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sim/image.hpp"
#include "sim/physics.hpp"
#include "sim/renderer.hpp"
#include "sim/tasks.hpp"
#include "sim/viewpoint.hpp"

namespace sb::sim {

inline constexpr int kMotorDims = 6;
inline constexpr int kSensorDims = 3;

enum class LookAt { kTorso, kCenterOfMass };

struct EnvConfig {
  std::string env = "walker";
  Viewpoint start_view = kExpertView;
  int action_repeat = 2;          // the paper's; rewards of the repeated control steps are summed
  bool fixed_camera = false;      // ignore sensor actions (methods without active sensing)
  // Camera change per unit sensor action, applied once per agent step: metres for d,
  // degrees for a and e.
  std::array<double, 3> sensor_scale{1.0, 1.0, 1.0};
  LookAt lookat = LookAt::kTorso;
  bool render = true;             // false: observations carry no image (state-based learners)
  int time_limit = 0;             // control steps per episode; 0 = the task's 1000
  RenderOptions render_options{};
};

struct Action {
  std::array<double, kMotorDims> motor{};
  std::array<double, kSensorDims> sensor{};
};

struct Observation {
  Image image;                    // empty when rendering is off
  std::vector<double> proprio;    // DMC's proprioceptive observation (walker 24, cheetah 17)
  Viewpoint camera;               // the camera's sensor state when the image was taken
};

struct Step {
  Observation obs;
  double reward = 0.0;            // summed over the action repeat
  bool terminated = false;        // only on physics divergence (DMC tasks never end early)
  bool truncated = false;         // time limit reached
  bool diverged = false;
};

class Env {
 public:
  explicit Env(EnvConfig config);
  ~Env();

  Observation reset(std::uint64_t seed);
  Step step(const Action& action);

  const EnvConfig& config() const { return config_; }
  const Task& task() const { return *task_; }
  const PlanarPhysics& physics() const { return *physics_; }
  PlanarPhysics& physics() { return *physics_; }
  const Viewpoint& camera() const { return camera_; }
  void set_camera(const Viewpoint& v) { camera_ = clip_to_ranges(v); }
  int control_steps() const { return control_steps_; }
  int time_limit() const;
  int max_agent_steps() const;
  int proprio_size() const { return task_->observation_size(); }

  // The current state rendered from the current camera (or any other viewpoint).
  Image render() { return render(camera_); }
  Image render(const Viewpoint& view);
  void render(const Viewpoint& view, Image& out);
  Scene scene() const;
  Eigen::Vector3d lookat() const;

 private:
  Observation observe();

  EnvConfig config_;
  std::unique_ptr<Task> task_;
  std::unique_ptr<PlanarPhysics> physics_;
  std::unique_ptr<Renderer> renderer_;
  Rng rng_;
  Viewpoint camera_;
  Eigen::Vector3d light_offset_;
  int control_steps_ = 0;
  bool done_ = true;
};

}  // namespace sb::sim
