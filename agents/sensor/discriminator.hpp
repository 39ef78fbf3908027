// The discriminator ensemble D-(N1, N2): N1 MLP heads on (latent feature, motor action),
// evaluated as one batched module (stacked weights, one bmm per layer). Each head has its own
// optimiser, so a dropped head is not moved at all by an update it sits out. The same module
// with wider outputs is the prior ensemble of agent.pessimism.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace sb::agents::sensor {

struct EnsembleImpl : torch::nn::Module {
  EnsembleImpl(int heads, int in, int hidden, int layers, int out = 1);
  // Outputs of the given heads for inputs [M, in] -> [heads.size(), M, out].
  torch::Tensor outputs(const torch::Tensor& x, const std::vector<long>& heads);
  // Logits of the given heads for inputs [M, in] -> [heads.size(), M] (out = 1).
  torch::Tensor logits(const torch::Tensor& x, const std::vector<long>& heads);
  torch::Tensor logits_all(const torch::Tensor& x);
  // Parameters of one head (for its optimiser and its gradient norm).
  std::vector<torch::Tensor> head_parameters(long head) const;
  int n_heads, n_layers;
  std::vector<std::vector<torch::Tensor>> weights, biases;  // [head][layer]
};
TORCH_MODULE(Ensemble);

// V-MAIL's penalty: for random convex mixes of policy and expert inputs, the L2 norm of the
// gradient of mean(logit) with respect to each selected head's *parameters*, pushed toward 1:
// sum over heads of (||grad||_2 - 1)^2. Built with create_graph so it can be minimised.
// `mix_all`: every policy input is mixed with an expert input drawn with replacement (V-MAIL);
// otherwise min(#policy, #expert) of each, without replacement.
// The penalty's inputs: alpha p + (1 - alpha) e per pair, alpha ~ U(0, 1) per row.
torch::Tensor gradient_penalty_mixes(const torch::Tensor& policy_in, const torch::Tensor& expert_in, bool mix_all);
struct GradientPenalty {
  torch::Tensor penalty;
  double grad_norm = 0;  // mean over the heads of ||grad||_2
};
GradientPenalty parameter_gradient_penalty(Ensemble& d, const torch::Tensor& policy_in, const torch::Tensor& expert_in,
                                           const std::vector<long>& heads, bool mix_all = true);

}  // namespace sb::agents::sensor
