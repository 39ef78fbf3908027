// The SENSOR family's agent class, shared by its three source files (not for use outside them):
//   sensor_agent.cpp        life cycle: construction, acting, recording, checkpoints, replay;
//   sensor_losses.cpp       one training iteration: world model, imagination, discriminators,
//                           critic and actors, agent.pessimism's prior ensemble;
//   sensor_diagnostics.cpp  what is measured, not trained: FLOPs, the camera-gradient probe,
//                           the test hooks on synthetic episodes.
// Per training iteration, in Algorithm 1's order:
//   1. world model: reconstruction + beta KL on sequences from B_E u B_pi;
//   2. imagination: H steps of the current policies in the updated model from the (detached)
//      posterior states of that batch;
//   3. discriminators: select N2 of N1 heads, GAIL loss on imagined (s, a) vs expert
//      posterior (s, a) (a = concat(a^z, a^c), the expert's a^c = 0), plus V-MAIL's
//      parameter-gradient penalty;
//   4. critic and actors: eps-reward from all N1 heads, K-step returns of log r bootstrapped
//      with V; the critic regresses them, the actors and G_z, G_c maximise them.
// Gradients go only where they belong: each loss is differentiated with respect to its own
// parameter group (torch::autograd::grad), imagination starts and D inputs are detached.
#pragma once

#include <torch/torch.h>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "agents/episode_store.hpp"
#include "agents/learner.hpp"
#include "agents/sensor/discriminator.hpp"
#include "agents/sensor/policy.hpp"
#include "agents/sensor/sensor_config.hpp"
#include "agents/world_model/world_model.hpp"
#include "sim/viewpoint.hpp"

namespace sb::agents::sensor {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Episodes as tensors: images uint8 [T+1, S, S, 3], actions float [T+1, 9] (action t led to
// image t; row 0 is zero), rewards float [T+1] (the env's reward on arriving at image t),
// camera float [T+1, 3] (the pose image t was taken from, camera_tensor's scaling).
struct SeqEpisode {
  torch::Tensor images, actions, rewards, camera;
};

// A camera pose as float [3]: d, a and e each mapped linearly from its sensor range to [-1, 1].
inline torch::Tensor camera_tensor(const sim::Viewpoint& v) {
  const sim::SensorRanges& r = sim::kSensorRanges;
  auto unit = [](double x, double lo, double hi) { return static_cast<float>(2 * (x - lo) / (hi - lo) - 1); };
  return torch::tensor({unit(v.d, r.d_min, r.d_max), unit(v.a, r.a_min, r.a_max), unit(v.e, r.e_min, r.e_max)});
}

inline torch::Tensor action_tensor(const sim::Action& a) {
  torch::Tensor t = torch::empty({9});
  float* p = t.data_ptr<float>();
  for (int i = 0; i < 6; ++i) p[i] = static_cast<float>(a.motor[i]);
  for (int i = 0; i < 3; ++i) p[6 + i] = static_cast<float>(a.sensor[i]);
  return t;
}

// A recorded episode (agents/dataset.hpp) as tensors: images uint8 [T, S, S, 3], actions
// [T, 9]; throws std::invalid_argument for images of another size or a missing action.
std::pair<torch::Tensor, torch::Tensor> episode_tensors(const Episode& ep, int image_size);

inline double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class SensorAgent final : public Learner {
 public:
  explicit SensorAgent(const LearnerContext& ctx);

  // Learner (sensor_agent.cpp; update_flops in sensor_diagnostics.cpp).
  void begin_episode(const sim::Observation& first, bool eval) override;
  sim::Action act(const sim::Observation& obs, bool deterministic) override;
  void observe(const sim::Observation&, const sim::Action& action, const sim::Step& step) override;
  Scalars train(int updates, const TrainProgress& progress) override;
  void save(const fs::path& dir) const override;
  void load(const fs::path& dir) override;
  Scalars update_flops() const override;
  std::vector<double> discriminator_scores(const Episode& episode) override;  // sensor_diagnostics.cpp
  std::vector<double> imagined_discriminator_scores(const Episode& episode, const std::vector<std::array<double, 3>>& camera_moves, int stride) override;
  std::vector<sim::Image> imagined_end_frames(const Episode& episode, const std::vector<std::array<double, 3>>& camera_moves, int stride) override;
  void export_policy(const fs::path& file) const override;
  void import_policy(const fs::path& file) override;

  // Test hooks (sensor_diagnostics.cpp).
  std::map<std::string, std::map<std::string, bool>> gradient_reach();
  std::vector<Scalars> iterations_on_synthetic(int iterations);
  double target_critic_gap_after(int iterations);
  void add_synthetic_episodes(int episodes, int length);
  // The same with pixel values that tell the pools apart: expert 150-255, agent 0-100.
  void add_distinct_synthetic_episodes(int episodes, int length);

 private:
  // The imagination of the two diagnostics above (sensor_diagnostics.cpp): the prior states
  // camera_moves.size() steps after the posterior at every stride-th step, and those steps.
  struct CameraImagination {
    wm::LatentState end;
    std::vector<long> starts;
    torch::Tensor actions;  // the episode's, [T, 9]
  };
  CameraImagination imagine_camera_moves(const Episode& ep, const std::vector<std::array<double, 3>>& camera_moves, int stride);

  // Replay and demonstrations (sensor_agent.cpp).
  struct Batch {
    torch::Tensor images, actions, rewards, camera;
    std::vector<long> first_pool_rows;  // batch rows drawn from pools[0]
  };
  static void set_lr(torch::optim::AdamW& opt, double lr);
  static StoredEpisode to_stored(const SeqEpisode& e);
  SeqEpisode from_stored(const StoredEpisode& s) const;
  void load_expert(const fs::path& file);
  Batch sample(const std::vector<const std::vector<SeqEpisode>*>& pools);

  // One iteration and its losses (sensor_losses.cpp).
  bool env_reward() const { return cfg_.reward_source == "env"; }
  std::vector<torch::Tensor> model_parameters() const;  // the world model's, and the reward head's (agent.reward_source = env)
  torch::Tensor reward_head_loss(const Batch& batch, const wm::WorldModelImpl::Loss& wl);
  // agent.camera_head: the pose regression on the agent rows' posterior GRU states (undefined when the batch drew none).
  torch::Tensor camera_head_loss(const Batch& batch, const wm::WorldModelImpl::Loss& wl);
  struct Imagined {
    torch::Tensor feat, act;        // [H+1, N, F], [H, N, 9]
    torch::Tensor first_action;     // act[0] as the model consumed it (for gradient probes)
  };
  struct DiscLoss {
    torch::Tensor total, bce, gp, expert_logits, policy_logits;
    double gp_grad_norm = 0;  // mean over heads of ||d mean(logit) / d params|| at the mixes
  };
  struct ActorCriticLoss {
    torch::Tensor actor, critic, reward, head_probs;
    torch::Tensor return_reward, values;  // the transformed reward the return sums ([H, N]) and V ([H+1, N])
    torch::Tensor spread;                 // agent.pessimism: the prior ensemble's spread per imagined step ([H, N])
  };
  Scalars iteration(const TrainProgress& progress);
  double clip_and_step(torch::optim::Optimizer& opt, const std::vector<torch::Tensor>& params);
  static void set_grads(const torch::Tensor& loss, const std::vector<torch::Tensor>& params, bool retain);
  Imagined imagine(const wm::LatentState& start);
  // D inputs: (s_t, a^z_t) pairs.
  int disc_action_dims() const { return cfg_.disc_action == "all" ? 9 : 6; }
  // What D reads of a latent feature [..., stoch + deter] (agent.disc_input), and its width.
  torch::Tensor disc_state(const torch::Tensor& feat) const {
    return cfg_.disc_input == "deter" ? feat.narrow(-1, model_->cfg.stoch, model_->cfg.deter) : feat;
  }
  int disc_state_dims() const { return cfg_.disc_input == "deter" ? model_->cfg.deter : model_->feat_dims(); }
  torch::Tensor policy_pairs(const Imagined& im) const;
  torch::Tensor posterior_pairs(const torch::Tensor& post_feat, const torch::Tensor& actions) const;
  torch::Tensor expert_pairs();
  torch::Tensor replay_pairs(const Batch& batch, const wm::WorldModelImpl::Loss& wl) const;
  std::vector<torch::Tensor> disc_params(const std::vector<long>& heads) const;
  void discriminator_step(const Batch& batch, const wm::WorldModelImpl::Loss& wl, const Imagined& im, Scalars& out);
  DiscLoss discriminator_loss(const torch::Tensor& policy_in, const torch::Tensor& expert_in, const std::vector<long>& heads);
  ActorCriticLoss actor_critic_loss(const Imagined& im, double eps);
  long first_bootstrap_row(long H) const { return cfg_.return_kind == "lambda" ? 1 : std::min<long>(cfg_.return_k, H); }
  // agent.pessimism's ensemble: its targets (the posterior means of every part, concatenated),
  // its inputs (feature, full action), and the spread of its heads' predictions.
  int posterior_mean_dims() const { return model_->cfg.stoch * (cfg_.decoupled ? 2 : 1); }
  torch::Tensor prior_spread(const torch::Tensor& feat, const torch::Tensor& act);
  std::vector<long> all_prior_heads() const;
  Scalars train_prior_ensemble(const Batch& batch, const wm::WorldModelImpl::Loss& wl);

  // Diagnostics (sensor_diagnostics.cpp).
  Scalars camera_gradient_probe(const TrainProgress& progress);

  SensorConfig cfg_;
  EnvSpec env_;
  sim::Rng rng_;
  long total_env_steps_;
  EpisodeStore store_;
  wm::WorldModel model_{nullptr};
  Policy policy_{nullptr};
  torch::nn::Sequential critic_{nullptr};
  torch::nn::Sequential target_critic_{nullptr};  // agent.target_critic_every > 0 only
  Ensemble prior_ensemble_{nullptr};              // agent.pessimism > 0 only
  std::unique_ptr<torch::optim::AdamW> prior_opt_;
  Ensemble disc_{nullptr};                        // agent.reward_source = discriminator only
  torch::nn::Sequential reward_head_{nullptr};    // agent.reward_source = env only
  torch::nn::Sequential camera_head_{nullptr};    // agent.camera_head > 0 only
  std::unique_ptr<torch::optim::AdamW> model_opt_, actor_opt_, critic_opt_;
  std::vector<std::unique_ptr<torch::optim::AdamW>> disc_opts_;
  std::vector<SeqEpisode> agent_, expert_;
  std::vector<torch::Tensor> pending_images_, pending_actions_;
  std::vector<float> pending_rewards_;
  std::vector<torch::Tensor> pending_cameras_;
  wm::LatentState state_;
  torch::Tensor prev_action_;
  torch::Tensor noise_scale_;  // [1, 9]: exploration noise per action dimension
  bool any_noise_ = false;
  std::array<double, 3> sweep_action_{};  // agent.prefill_sensor = sweep: this episode's camera action per axis
  std::array<int, 3> sweep_steps_left_{};  // and for how many more agent steps it is held
  long env_steps_seen_ = 0, iterations_ = 0;
};

}  // namespace sb::agents::sensor
