// DA-DAC's discriminator and reward, apart from the learner so that tests can reach them.
// Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "baselines/common/sac_core.hpp"

namespace sb::baselines::dadac {

// State-only discriminator (ROT's DMC setting: no actions, which also sidesteps the expert's
// missing camera actions) on the critic trunk's features of an encoded frame stack, computed
// without gradient so that D never trains the encoder. ReLU MLP, one logit.
struct DiscriminatorImpl : torch::nn::Module {
  DiscriminatorImpl(int feature_dims, const std::vector<int>& hidden);
  torch::Tensor forward(const torch::Tensor& features);  // [B, F] -> [B, 1] logits
  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(Discriminator);

// What D sees of frame stacks at replay positions: critic features of the encoded stacks, no grad.
torch::Tensor disc_features(common::SacCore& core, const common::Replay& replay, const torch::Tensor& pos, bool augment);

// DAC's ("airl") reward of a sampled batch, recomputed with the current D: column i is
// logit D(o_{t+i+1}) = log D - log(1 - D) of the observation the transition reached,
// without augmentation (a reward is a function of the state). [B, n].
torch::Tensor dac_rewards(common::SacCore& core, Discriminator& disc, const common::ReplayBatch& batch);

struct DiscLoss {
  torch::Tensor total, bce, gp, expert_logit, policy_logit;
};
// BCE with logits (expert 1, policy 0), mean over both halves, plus the WGAN-GP input-gradient
// penalty at random interpolates of expert and policy features (same batch size).
DiscLoss disc_loss(Discriminator& disc, const torch::Tensor& expert_features, const torch::Tensor& policy_features, double gp_lambda);

}  // namespace sb::baselines::dadac
