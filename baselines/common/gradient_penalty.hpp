// The WGAN-GP input-gradient penalty the adversarial-imitation baselines' discriminators use.
// Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <functional>

namespace sb::baselines::common {

// Input gradient of a discriminator: d f(x) / d x for f: [B, ...] -> [B, 1] (one logit per row,
// each depending only on its own row), with create_graph so that a penalty on it trains f.
torch::Tensor input_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& x);

// lambda * mean_b (||d f / d x_b||_2 - 1)^2 at the given points x.
torch::Tensor gradient_penalty_at(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& x, double lambda = 10.0);

// WGAN-GP (Gulrajani et al. 2017; DAC uses it with lambda 10): the penalty at random
// interpolates u * a + (1 - u) * b, u ~ U(0, 1) per row. a, b: same shape [B, ...], detached.
torch::Tensor gradient_penalty(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& a, const torch::Tensor& b,
                               double lambda = 10.0);

}  // namespace sb::baselines::common
