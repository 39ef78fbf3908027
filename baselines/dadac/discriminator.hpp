// DA-DAC's discriminator and reward, apart from the learner so that tests can reach them.
// Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "agents/sac/sac_core.hpp"

namespace sb::baselines::dadac {

// State-only discriminator (ROT's DMC setting: no actions, which also sidesteps the expert's
// missing camera actions) on the shared encoder's conv features of a frame stack, computed
// without gradient so that D never trains the encoder. Its own trunk (Linear, LayerNorm,
// tanh, as the actor's and critic's) and a ReLU MLP to one logit.
// ROT feeds D the critic trunk's output instead; here those features collapsed while the
// reward was still flat (per-dimension std across frames 0.009 after 500 updates, 0.12 at
// init) and D trained on them stayed at chance (BCE 0.692 after 400 steps), while the same D
// with its own trunk on the same conv features separated expert from agent frames (BCE 0.37).
struct DiscriminatorImpl : torch::nn::Module {
  DiscriminatorImpl(int encoded_dims, int feature_dims, const std::vector<int>& hidden);
  torch::Tensor forward(const torch::Tensor& encoded);  // [B, E] -> [B, 1] logits
  torch::nn::Sequential trunk{nullptr}, net{nullptr};
};
TORCH_MODULE(Discriminator);

// What D sees of frame stacks at replay positions: the core's encoder output, no grad.
torch::Tensor disc_inputs(agents::sac::SacCore& core, const agents::sac::Replay& replay, const torch::Tensor& pos, bool augment);

// DAC's ("airl") reward of a sampled batch, recomputed with the current D: column i is
// logit D(o_{t+i+1}) = log D - log(1 - D) of the observation the transition reached,
// without augmentation (a reward is a function of the state). [B, n].
torch::Tensor dac_rewards(agents::sac::SacCore& core, Discriminator& disc, const agents::sac::ReplayBatch& batch);

struct DiscLoss {
  torch::Tensor total, bce, gp, expert_logit, policy_logit;
};
// BCE with logits (expert 1, policy 0), mean over both halves, plus the WGAN-GP input-gradient
// penalty at random interpolates of expert and policy inputs (same batch size).
DiscLoss disc_loss(Discriminator& disc, const torch::Tensor& expert_inputs, const torch::Tensor& policy_inputs, double gp_lambda);

}  // namespace sb::baselines::dadac
