// The suite's one Soft Actor-Critic, for the state expert (sac-state) and the adversarial-
// imitation baselines (DA-DAC, TPIL, DisentanGAIL): twin critics, Polyak
// target critics, tanh-Gaussian actor, learned temperature with target entropy -|A|) with
// n-step TD targets that never cross an episode end, on either
//   input "pixels": a stack of the last k frames through DrQ's conv encoder, shared by actor
//                   and critic; critic gradients train it, the actor reads detached features;
//                   random shift (pad 4) on obs and next obs independently at every update;
//   input "state":  the proprioceptive vector (no encoder).
// The reward comes from the method when a batch is sampled (never stored, so never stale):
// the core calls the method's RewardFn on every batch and sums gamma^i r_{t+i} itself.
// Conventions: log-std squashed into [-5, 2], target soft update after every critic step, the
// actor loss's stray critic grads zeroed before the critic's next step.
// Torch types: include from .cpp files only.
//
// Typical use inside a method's Learner:
//   SacCore core(SacConfig::from_json(ctx.config.at("sac")), {.action_dims = 9, ...}, ctx.seed);
//   begin_episode/act/observe: forward to core.begin_episode/act/observe;
//   train: for each update { ReplayBatch b = core.sample(); ...train D...; core.update(b, reward_fn); }
//   save/load: core.save(dir) / core.load(dir) plus the method's own files.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agents/learner.hpp"
#include "agents/sac/pixel_nets.hpp"
#include "agents/sac/replay.hpp"
#include "sim/rng.hpp"

namespace sb::agents::sac {

struct SacConfig {
  std::string input = "pixels";      // "pixels" | "state"
  int frame_stack = 3;               // pixels: frames per observation
  int conv_channels = 32, conv_layers = 4;
  int feature_dims = 50;             // pixels: actor and critic trunks (Linear, LayerNorm, tanh)
  std::vector<int> hidden{1024, 1024};
  // critic_lr also trains the encoder. The temperature takes DrQ's 1e-3: at 1e-4 alpha moves
  // about 1e-4 in log per update and stays near its initial 0.1 for a whole small run.
  double actor_lr = 1e-4, critic_lr = 1e-4, alpha_lr = 1e-3;
  double gamma = 0.99, tau = 0.01, initial_alpha = 0.1;
  int n_step = 3, batch_size = 256, shift_pad = 4;
  long replay_capacity = 150000;     // observations
  long random_steps = 2000;          // agent steps of uniform random actions
  long update_after = 6000;          // agent steps collected before updates (train returns nothing before)

  // Strict: every key must be known (the harness has already checked types against defaults).
  static SacConfig from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
};

// What the core is built for.
struct CoreSpec {
  int action_dims = 6;     // 6 motor, or 9 = motor then the 3 camera actions
  int proprio_dims = 0;
  int image_size = 64;     // frames stored in the replay; 0: none (state input without images)
  int max_stack = 4;       // longest frame stack the method will read from the replay
};

// Rewards of a sampled batch: [B, n] float, column i the reward of o_{t+i} -> o_{t+i+1}.
// Columns at or past batch.steps are ignored (their positions are clipped duplicates).
using RewardFn = std::function<torch::Tensor(const ReplayBatch&)>;

// The n-step TD target: sum_{i<m} gamma^i r_i + gamma^m not_terminal next_value, with
// rewards [B, n] (columns i >= m ignored) and next_value [B, 1] the soft value at o_{t+m}.
torch::Tensor n_step_target(const torch::Tensor& rewards, const ReplayBatch& batch, const torch::Tensor& next_value, double gamma);

class SacCore {
 public:
  SacCore(const SacConfig& cfg, const CoreSpec& spec, std::uint64_t seed);
  ~SacCore();

  // Acting (the Learner calls). begin_episode with eval=false also starts a replay episode
  // at the first observe(); eval episodes are never recorded.
  void begin_episode(const sim::Observation& first, bool eval);
  sim::Action act(const sim::Observation& obs, bool deterministic);  // uniform random during random_steps (not when deterministic)
  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step);
  long agent_steps() const { return agent_steps_; }
  bool ready() const;  // enough data to update (update_after reached, a batch's worth of transitions)

  // Learning.
  ReplayBatch sample();                                    // cfg.batch_size transitions, cfg.n_step steps
  Scalars update(const ReplayBatch& batch, const RewardFn& reward);  // one critic, actor, temperature step
  Scalars update(const RewardFn& reward) { return update(sample(), reward); }

  // Network inputs at replay positions: pixels float [B, 3k, H, W] (random-shifted if
  // `augment`), state float [B, P].
  torch::Tensor inputs(const torch::Tensor& pos, bool augment) const;
  torch::Tensor inputs(const Replay& replay, const torch::Tensor& pos, bool augment) const;  // from another replay (expert data)
  torch::Tensor encode(const torch::Tensor& inputs);             // conv features (pixels) or the inputs themselves (state)
  torch::Tensor critic_features(const torch::Tensor& encoded);   // the critic trunk's output (pixels; state: identity)
  int critic_feature_dims() const;
  int encoded_dims() const;  // size of encode()'s output

  Replay& replay() { return replay_; }
  const Replay& replay() const { return replay_; }
  sim::Rng& rng() { return rng_; }  // the method's sampling may share it (saved with the core)
  const SacConfig& config() const { return cfg_; }
  const CoreSpec& spec() const { return spec_; }

  // Everything (weights, optimisers, temperature, counters, replay, this RNG and LibTorch's)
  // into files named "sac_*" inside dir, each written through a temporary name.
  void save(const std::filesystem::path& dir) const;
  void load(const std::filesystem::path& dir);
  void export_policy(const std::filesystem::path& file) const;  // encoder + actor
  void import_policy(const std::filesystem::path& file);        // and act from the first step

 private:
  torch::Tensor observation_tensor(const sim::Observation& obs);  // the acting input, [1, ...]

  struct Nets;                         // encoder, actor, critics, optimisers (sac_core.cpp)
  SacConfig cfg_;
  CoreSpec spec_;
  std::unique_ptr<Nets> nets_;
  Replay replay_;
  sim::Rng rng_;
  double target_entropy_;              // -|A|
  std::vector<torch::Tensor> stack_;   // acting frame stack, oldest first
  bool fresh_ = false;                 // the stack already holds the episode's first frame
  bool pending_start_ = false;         // the next observe() starts a replay episode
  long agent_steps_ = 0, updates_ = 0;
};

}  // namespace sb::agents::sac
