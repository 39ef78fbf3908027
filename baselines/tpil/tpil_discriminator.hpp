// TPIL's domain-confusion discriminator over frame pairs (Stadie et al. 2017,
// DomainConfusionVelocityDiscriminator; algorithms.md 7.2). Includes torch: include only from
// .cpp files.
//
//   f(o) = trunk(o): conv3x3(5) ReLU maxpool2, conv3x3(5) ReLU maxpool2, FC 128 ReLU
//   class head  : concat(f(o_t), f(o_t+k)) -> 128 ReLU -> 128 ReLU -> 2   (expert | novice)
//   domain head : reverse_gradient(f(o_t), lambda) -> 128 ReLU -> 128 ReLU -> 2   (expert | agent)
//   loss = CE(class) + w * CE(domain)
//
// The reversal makes the trunk *ascend* the domain loss (it receives -lambda * w times the
// domain gradient) while the domain head descends it (w times): features become domain-blind.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "agents/sac/replay.hpp"

namespace sb::baselines::tpil {

// Index 0 of both heads is the "expert" label (class: expert success, domain: expert view).
inline constexpr long kExpert = 0;
inline constexpr long kNovice = 1;  // class: agent's data or expert-view failures
inline constexpr long kAgentDomain = 1;

// Identity forward, gradient times -lambda backward (a torch::autograd::Function).
torch::Tensor reverse_gradient(const torch::Tensor& x, double lambda);

struct DiscriminatorConfig {
  int filters = 5;                  // channels of both 3x3 convs
  int features = 128;               // per-frame feature size
  std::vector<int> hidden{128, 128};  // both heads
  double reversal = 0.2;            // gradient-reversal scale lambda
  double domain_weight = 0.2;       // w: weight of the domain CE in the loss
};

struct DiscriminatorOutput {
  torch::Tensor class_logits;   // [B, 2]
  torch::Tensor domain_logits;  // [B, 2]
};

struct FramePairDiscriminatorImpl : torch::nn::Module {
  FramePairDiscriminatorImpl(const DiscriminatorConfig& cfg, int image_size);

  // uint8 frames [B, H, W, 3] -> per-frame features [B, features].
  torch::Tensor encode(const torch::Tensor& frames);
  // The same from float frames [B, 3, H, W] in [-0.5, 0.5] (what encode converts to), with a graph.
  torch::Tensor encode_float(const torch::Tensor& x);
  // uint8 frames -> the float input encode_float takes.
  static torch::Tensor to_float(const torch::Tensor& frames);
  // The class head's logits [B, 2] of float pairs, with a graph.
  torch::Tensor class_logits(const torch::Tensor& x_t, const torch::Tensor& x_tk);
  // log P(expert) - log P(novice) of float pairs, [B, 1], with a graph (the gradient penalty's f).
  torch::Tensor class_logit_float(const torch::Tensor& x_t, const torch::Tensor& x_tk);
  // Both heads on a batch of pairs (o_t, o_t+k), the domain head behind a reversal of scale
  // `reversal` (training uses cfg.reversal; tests compare scales).
  DiscriminatorOutput forward(const torch::Tensor& frames_t, const torch::Tensor& frames_tk, double reversal);
  DiscriminatorOutput forward(const torch::Tensor& frames_t, const torch::Tensor& frames_tk) { return forward(frames_t, frames_tk, cfg.reversal); }
  // TPIL's reward: softmax P(class = expert | o_t, o_t+k), [B], without a graph.
  torch::Tensor expert_probability(const torch::Tensor& frames_t, const torch::Tensor& frames_tk);
  // The reward `kind` makes of a pair, [B], without a graph: "prob" = P(expert) (the
  // reference's, for TRPO with standardised advantages), "logit" = log P(expert) - log
  // P(novice) (DAC's form: unbounded, so a confident D still ranks the agent's pairs),
  // "neg_log_novice" = -log P(novice) = -log(1 - P(expert)) (GAIL's).
  torch::Tensor pair_reward(const torch::Tensor& frames_t, const torch::Tensor& frames_tk, const std::string& kind);

  DiscriminatorConfig cfg;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::Linear feature{nullptr};
  torch::nn::Sequential class_head{nullptr}, domain_head{nullptr};
};
TORCH_MODULE(FramePairDiscriminator);

// A labelled batch of frame pairs.
struct PairBatch {
  torch::Tensor frames_t, frames_tk;  // uint8 [B, H, W, 3]
  torch::Tensor classes, domains;     // int64 [B]
};

struct DiscriminatorLoss {
  torch::Tensor total, class_ce, domain_ce;
  torch::Tensor class_logits;  // detached, for logging
  double class_accuracy = 0.0, domain_accuracy = 0.0;
};

DiscriminatorLoss discriminator_loss(FramePairDiscriminator& disc, const PairBatch& batch);

// WGAN-GP (lambda (||grad||_2 - 1)^2 at interpolates, as DAC) of the class logit with respect to
// both frames of a pair, between expert pairs and novice pairs (equal counts, uint8 frames).
torch::Tensor class_gradient_penalty(FramePairDiscriminator& disc, const torch::Tensor& expert_t, const torch::Tensor& expert_tk,
                                     const torch::Tensor& novice_t, const torch::Tensor& novice_tk, double lambda);

// Frame pairs (o_t, o_t+offset) at replay positions, the second index clipped at the episode's
// last observation: uint8 [B, H, W, 3] each.
std::pair<torch::Tensor, torch::Tensor> frame_pairs(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset);
// Frame pairs (o_t-offset, o_t) at replay positions, the first repeating the episode's first
// frame before t = 0 (the replay's max_stack must be >= offset + 1).
std::pair<torch::Tensor, torch::Tensor> past_frame_pairs(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset);
// The pairs a position stands for: "future" = frame_pairs (the reference), "past" = past_frame_pairs.
std::pair<torch::Tensor, torch::Tensor> pairs_at(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset, const std::string& frames);

// TPIL's rewards for a sampled n-step batch, [B, n]: column i is the reward of the transition
// o_t+i -> o_t+i+1, pair_reward(kind) of the pair at o_t+i+1 (pairs_at: with "future" the pair
// (o_t+i+1, o_t+i+1+offset), the reference's on-policy form, whose score depends on the actions
// the replay stored after this one; with "past" (o_t+i+1-offset, o_t+i+1), which ends at the
// frame the action led to), from the discriminator as it is now.
torch::Tensor transition_rewards(FramePairDiscriminator& disc, const agents::sac::Replay& replay, const agents::sac::ReplayBatch& batch, int offset,
                                 const std::string& kind = "prob", const std::string& frames = "future");

}  // namespace sb::baselines::tpil
