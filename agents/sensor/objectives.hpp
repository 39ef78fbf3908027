// The pieces of SENSOR's objective that are small enough to state exactly (and test by hand):
// the eps schedule, the eps-reward over an ensemble, the K-step return, select-and-drop.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "sim/rng.hpp"

namespace sb::agents::sensor {

// eps falls linearly from +eps0 at the start of training to -eps0 at its end.
double eps_schedule(double eps0, long env_steps, long total_env_steps);

// r = mu + eps * sigma over the heads' probabilities (dim 0 = heads), clamped to
// [min_reward, 1] so that log r stays finite when eps < 0 and mu is small.
torch::Tensor eps_reward(const torch::Tensor& head_probs, double eps, double min_reward = 1e-6);

// K-step returns for t = 0..H-1 from rewards [H, N] and values [H+1, N]:
//   v_t = sum_{tau=t}^{t+k-1} gamma^(tau-t) r_tau + gamma^k V_{t+k},  k = min(K, H - t);
// without bootstrap the V term is dropped (V-MAIL's lambda = 1 Monte-Carlo sum).
torch::Tensor k_step_returns(const torch::Tensor& rewards, const torch::Tensor& values, double gamma, int K, bool bootstrap);

// Dreamer's lambda-return for t = 0..H-1 from rewards [H, N] and values [H+1, N]:
//   R_t = r_t + gamma ((1 - lambda) V_{t+1} + lambda R_{t+1}),  R_H = V_H;
// lambda = 1 is the H-step return bootstrapped at V_H, lambda = 0 the one-step TD target.
torch::Tensor lambda_returns(const torch::Tensor& rewards, const torch::Tensor& values, double gamma, double lambda);

// The reward the returns sum, from the eps-reward r in (0, 1]: "log" = log r (SENSOR), "prob" =
// r (V-MAIL), "logit" = log r - log(1 - r) (zero at D = 0.5, so an indifferent D adds nothing
// to a return instead of log 0.5 per step); r is clamped to [min_reward, 1 - min_reward] there.
torch::Tensor transformed_reward(const torch::Tensor& r, const std::string& kind, double min_reward);

// N2 distinct head indices out of N1, uniformly, in increasing order.
std::vector<long> select_heads(int n1, int n2, sim::Rng& rng);

}  // namespace sb::agents::sensor
