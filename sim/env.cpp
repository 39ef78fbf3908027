#include "sim/env.hpp"

#include <algorithm>
#include <stdexcept>

namespace sb::sim {

Env::Env(EnvConfig config) : config_(std::move(config)), task_(make_task(config_.env)) {
  if (config_.action_repeat < 1) throw std::invalid_argument("action_repeat must be >= 1");
  config_.start_view = clip_to_ranges(config_.start_view);
  physics_ = std::make_unique<PlanarPhysics>(task_->robot());
  if (config_.render) renderer_ = std::make_unique<Renderer>(config_.render_options);
  // The spotlight sits 2 m above the torso at qpos0 and keeps that offset from the COM (trackcom).
  const RobotSpec& spec = physics_->spec();
  light_offset_ = spec.links[0].pivot + Eigen::Vector3d(0, 0, 2) - physics_->com_position();
  camera_ = config_.start_view;
}

Env::~Env() = default;

int Env::time_limit() const { return config_.time_limit > 0 ? config_.time_limit : task_->episode_control_steps(); }

int Env::max_agent_steps() const { return (time_limit() + config_.action_repeat - 1) / config_.action_repeat; }

Observation Env::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  task_->initialize_episode(*physics_, rng_);
  camera_ = config_.start_view;
  control_steps_ = 0;
  done_ = false;
  return observe();
}

Step Env::step(const Action& action) {
  if (done_) throw std::logic_error("Env::step called on a finished episode; call reset first");
  if (!config_.fixed_camera) {
    Viewpoint v = camera_;
    v.d += config_.sensor_scale[0] * std::clamp(action.sensor[0], -1.0, 1.0);
    v.a += config_.sensor_scale[1] * std::clamp(action.sensor[1], -1.0, 1.0);
    v.e += config_.sensor_scale[2] * std::clamp(action.sensor[2], -1.0, 1.0);
    camera_ = clip_to_ranges(v);
  }
  Step out;
  const int limit = time_limit();
  for (int r = 0; r < config_.action_repeat && control_steps_ < limit; ++r) {
    physics_->step(action.motor.data());
    ++control_steps_;
    if (!physics_->healthy()) {
      out.diverged = out.terminated = true;
      break;
    }
    out.reward += task_->reward(*physics_);
  }
  out.truncated = !out.terminated && control_steps_ >= limit;
  done_ = out.terminated || out.truncated;
  out.obs = observe();
  return out;
}

Eigen::Vector3d Env::lookat() const {
  if (config_.lookat == LookAt::kCenterOfMass) return physics_->com_position();
  // The torso body origin (MuJoCo xpos['torso']): the revolute root's pivot.
  const Eigen::VectorXd q = physics_->q();
  const Eigen::Vector3d pivot = physics_->spec().links[0].pivot;
  return {pivot.x() + q[0], 0.0, pivot.z() + q[1]};
}

Scene Env::scene() const {
  Scene s;
  s.capsules = physics_->world_geoms();
  const RobotSpec& spec = physics_->spec();
  s.floor_x_min = spec.floor_x_min;
  s.floor_x_max = spec.floor_x_max;
  s.floor_half_width = spec.floor_half_width;
  s.spotlight = physics_->com_position() + light_offset_;
  return s;
}

void Env::render(const Viewpoint& view, Image& out) {
  if (!renderer_) throw std::logic_error("Env::render: rendering is off in this env's config");
  renderer_->render(scene(), camera_frame(view, lookat()), out);
}

Image Env::render(const Viewpoint& view) {
  Image img;
  render(view, img);
  return img;
}

Observation Env::observe() {
  Observation obs;
  obs.proprio = task_->observation(*physics_);
  obs.camera = camera_;
  if (renderer_) render(camera_, obs.image);
  return obs;
}

}  // namespace sb::sim
