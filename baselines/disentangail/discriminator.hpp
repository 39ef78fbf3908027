// DisentanGAIL's discriminator side (Cetin & Celiktutan, ICLR 2021; algorithms.md 8.2-8.3):
// a Gaussian preprocessor applied to each frame of a 4-frame stack, a spectrally normalised
// invariant discriminator on the concatenated per-frame latents, and two MINE statistics
// networks that estimate the mutual information between a per-frame latent and its domain
// (agent view = 0, expert view = 1). The preprocessor is trained to fool the statistics
// networks on expert-vs-agent frames (adaptive coefficient) and on the random-policy prior
// data of both views (dual coefficient). Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "baselines/disentangail/mine.hpp"

namespace sb::baselines::disentangail {

struct DiscriminatorConfig {
  std::vector<int> pre_filters{16, 16, 1};  // conv3x3 'same' + maxpool 2 each; tanh on all but the last
  double pre_std_scale = 0.5;               // std = exp(tanh(.)) * scale
  std::vector<int> hidden{32, 32};          // spectrally normalised ReLU layers, then 1 logit
  std::vector<int> mi_hidden{32, 32};       // statistics networks: tanh layers, then 1
  int stack = 4;                            // frames per discriminator input, newest first
  double lr = 1e-3, mi_lr = 1e-3, dual_lr = 1e-3;
  int expert_batch = 128, agent_batch = 128;  // prior batches: expert-view prior uses expert_batch, agent-view prior agent_batch
  bool negative_priors = true;              // both prior sets are extra negatives in the BCE
  // Expert-demonstration constraint, adaptive coefficient (0 disables the term).
  double mi_coef = 0.5, max_mi = 0.99, min_mi = 0.495, max_mi_coef = 5.0, min_mi_coef = 1e-4;
  // Prior-data constraint, dual log-coefficient (0 disables the term).
  double prior_mi_coef = 1.0, max_prior_mi = 0.001, min_prior_mi_coef = 1e-3;
  double ema_decay = 0.99;                  // MINE's moving average of E[e^T] (bias-corrected gradient)
  double stab = 1e-7;                       // inside the reward's logs
  std::string reward = "mixed";             // mixed: log D - log(1-D); positive: -log(1-D); negative: log D
};

DiscriminatorConfig parse_discriminator(const nlohmann::json& j);
nlohmann::json to_json(const DiscriminatorConfig& c);

// Dense layer with spectral normalisation (Miyato et al. 2018): the forward pass uses
// W / sigma(W), sigma estimated as u^T W v with u, v from power iteration (gradients flow
// through W in sigma, not through u and v). `u` is a buffer, so it is saved with the weights.
struct SpectralLinearImpl : torch::nn::Module {
  SpectralLinearImpl(int in, int out);
  // One power iteration on u when `power_iterate` (training passes); none otherwise.
  torch::Tensor normalised_weight(bool power_iterate);
  torch::Tensor forward(const torch::Tensor& x, bool power_iterate);
  torch::Tensor weight, bias, u;
};
TORCH_MODULE(SpectralLinear);

// Per-frame Gaussian encoder. Frames uint8 [N, H, W, 3] -> mean and std [N, frame_dims].
struct PreprocessorImpl : torch::nn::Module {
  PreprocessorImpl(const std::vector<int>& filters, int image_size, double std_scale);
  std::pair<torch::Tensor, torch::Tensor> distribution(const torch::Tensor& frames_uint8);
  torch::nn::Sequential convs{nullptr};
  int frame_dims = 0;
  double std_scale;
};
TORCH_MODULE(Preprocessor);

// Spectrally normalised MLP on a stack's concatenated latents -> one logit per stack.
struct InvariantDiscriminatorImpl : torch::nn::Module {
  InvariantDiscriminatorImpl(int in, const std::vector<int>& hidden);
  torch::Tensor forward(const torch::Tensor& latents, bool power_iterate);
  std::vector<SpectralLinear> layers;
};
TORCH_MODULE(InvariantDiscriminator);

// uint8 frame stacks [B, S, H, W, 3] for one discriminator update.
struct StackBatches {
  torch::Tensor agent, expert, prior_agent, prior_expert;
};
// Draws a fresh batch of frame stacks from one source.
enum class Source { kAgent, kExpert, kPriorAgent, kPriorExpert };
using StackSampler = std::function<torch::Tensor(Source, int batch)>;

// The whole discriminator side: networks, optimisers, coefficients and MINE moving averages.
class DisentanglingDiscriminator {
 public:
  DisentanglingDiscriminator(const DiscriminatorConfig& cfg, int image_size);

  // One discriminator + preprocessor step on `b`, then one step of each statistics network
  // on fresh batches (expert-vs-agent, then prior) and one dual step of the prior coefficient.
  // Returns losses and MI estimates of this update.
  std::map<std::string, double> update(const StackBatches& b, const StackSampler& sample);
  // The adaptive expert-constraint rule, once per training round, on the mean clipped MI
  // estimate of the round's updates: x1.5 above max_mi, /1.5 below min_mi, clipped.
  void adapt_mi_coef(double mean_mi);

  // Per-stack encoder-mean latents [B, S * frame_dims] (no sampling: d_rew_noise = false).
  torch::Tensor mean_latents(const torch::Tensor& stacks_uint8);
  // Per-stack reward from the current networks (no gradient, no power iteration).
  torch::Tensor reward_from_latents(const torch::Tensor& latents);
  torch::Tensor reward(const torch::Tensor& stacks_uint8) { return reward_from_latents(mean_latents(stacks_uint8)); }
  // Probability that each stack is expert (for logging and tests).
  torch::Tensor probability(const torch::Tensor& stacks_uint8);

  // Bumped by every update: latents cached under an older version are stale.
  long version() const { return version_; }
  double mi_coef() const { return mi_coef_; }
  double prior_mi_coef() const { return cfg_.prior_mi_coef > 0.0 ? log_prior_coef_.exp().item<double>() : 0.0; }
  bool uses_mi() const { return cfg_.mi_coef > 0.0 || cfg_.prior_mi_coef > 0.0; }
  const DiscriminatorConfig& config() const { return cfg_; }

  void save(const std::filesystem::path& dir) const;
  void load(const std::filesystem::path& dir);

  Preprocessor pre;
  InvariantDiscriminator disc;
  StatisticsNet stat1, stat2;

 private:
  // Per-frame latents [B * S, d] of stacks [B, S, H, W, 3], sampled (reparameterised).
  torch::Tensor sample_frames(const torch::Tensor& stacks_uint8);
  // Combined MI estimate for the D loss: the larger (tighter) of the two DV bounds, >= 0.
  torch::Tensor combined_mi(const torch::Tensor& agent_frames, const torch::Tensor& expert_frames);
  // One MINE step of `t` on fresh encodings; returns its DV estimate in bits.
  double train_statistics(StatisticsNet& t, torch::optim::Adam& opt, torch::Tensor& ema, const torch::Tensor& agent_stacks,
                          const torch::Tensor& expert_stacks);

  DiscriminatorConfig cfg_;
  torch::Tensor log_prior_coef_;  // the prior constraint's dual variable
  // MINE moving averages: [estimator 1 demos, estimator 1 priors, estimator 2 demos, estimator 2 priors].
  torch::Tensor ema_;
  double mi_coef_;                // the expert constraint's adaptive coefficient
  long version_ = 0;
  torch::optim::Adam d_opt_, stat1_opt_, stat2_opt_, dual_opt_;
};

}  // namespace sb::baselines::disentangail
