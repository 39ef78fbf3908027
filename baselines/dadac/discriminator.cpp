#include "baselines/dadac/discriminator.hpp"

#include "agents/nn.hpp"
#include "agents/sac/pixel_nets.hpp"
#include "baselines/common/gradient_penalty.hpp"

namespace sb::baselines::dadac {

DiscriminatorImpl::DiscriminatorImpl(int encoded_dims, int feature_dims, const std::vector<int>& hidden) {
  trunk = register_module("trunk", agents::sac::feature_trunk(encoded_dims, feature_dims));
  net = register_module("net", agents::nn::mlp(feature_dims, hidden, 1, agents::nn::Act::kReLU));
  agents::sac::drq_init(*this);  // orthogonal, as DAC and DrQ-v2 initialise theirs
}

torch::Tensor DiscriminatorImpl::forward(const torch::Tensor& encoded) { return net->forward(trunk->forward(encoded)); }

torch::Tensor disc_inputs(agents::sac::SacCore& core, const agents::sac::Replay& replay, const torch::Tensor& pos, bool augment) {
  torch::NoGradGuard no_grad;
  return core.encode(core.inputs(replay, pos, augment));
}

torch::Tensor dac_rewards(agents::sac::SacCore& core, Discriminator& disc, const agents::sac::ReplayBatch& batch) {
  // All n reached observations in one pass: positions o_{t+1}, ..., o_{t+n} (row-major [B, n]).
  const torch::Tensor reached = batch.pos.narrow(1, 1, batch.n).reshape({-1});
  torch::NoGradGuard no_grad;
  return disc->forward(disc_inputs(core, core.replay(), reached, false)).reshape({batch.size(), batch.n});
}

DiscLoss disc_loss(Discriminator& disc, const torch::Tensor& expert_inputs, const torch::Tensor& policy_inputs, double gp_lambda) {
  DiscLoss out;
  out.expert_logit = disc->forward(expert_inputs);
  out.policy_logit = disc->forward(policy_inputs);
  const torch::Tensor logits = torch::cat({out.expert_logit, out.policy_logit});
  const torch::Tensor labels = torch::cat({torch::ones_like(out.expert_logit), torch::zeros_like(out.policy_logit)});
  out.bce = torch::binary_cross_entropy_with_logits(logits, labels);
  out.gp = common::gradient_penalty([&](const torch::Tensor& x) { return disc->forward(x); }, expert_inputs, policy_inputs, gp_lambda);
  out.total = out.bce + out.gp;
  return out;
}

}  // namespace sb::baselines::dadac
