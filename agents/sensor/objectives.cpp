#include "agents/sensor/objectives.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>

namespace sb::agents::sensor {

double eps_schedule(double eps0, long env_steps, long total_env_steps) {
  const double progress = total_env_steps > 0 ? std::clamp(static_cast<double>(env_steps) / total_env_steps, 0.0, 1.0) : 0.0;
  return eps0 * (1.0 - 2.0 * progress);
}

torch::Tensor eps_reward(const torch::Tensor& head_probs, double eps, double min_reward) {
  const torch::Tensor mu = head_probs.mean(0);
  torch::Tensor r = mu;
  if (head_probs.size(0) > 1 && eps != 0.0) r = mu + eps * head_probs.std(0, /*unbiased=*/false);
  return r.clamp(min_reward, 1.0);
}

torch::Tensor k_step_returns(const torch::Tensor& rewards, const torch::Tensor& values, double gamma, int K, bool bootstrap) {
  const long H = rewards.size(0);
  if (values.size(0) != H + 1) throw std::invalid_argument("k_step_returns: values must have H + 1 rows");
  if (K < 1) throw std::invalid_argument("k_step_returns: K must be >= 1");
  // All H returns as two matrix products (one op each instead of H^2 / 2 small adds):
  // v = R r + B V with R[t, t+j] = gamma^j for j < k_t and B[t, t+k_t] = gamma^k_t.
  std::vector<float> r_coef(H * H, 0.0f), v_coef(H * (H + 1), 0.0f);
  for (long t = 0; t < H; ++t) {
    const long k = std::min<long>(K, H - t);
    double discount = 1.0;
    for (long j = 0; j < k; ++j, discount *= gamma) r_coef[t * H + t + j] = static_cast<float>(discount);
    if (bootstrap) v_coef[t * (H + 1) + t + k] = static_cast<float>(discount);
  }
  const auto opts = torch::TensorOptions().dtype(rewards.scalar_type());
  const torch::Tensor R = torch::from_blob(r_coef.data(), {H, H}, torch::kFloat).to(opts, false, /*copy=*/true);  // autograd keeps it
  torch::Tensor out = torch::mm(R, rewards.reshape({H, -1}));
  if (bootstrap) {
    const torch::Tensor B = torch::from_blob(v_coef.data(), {H, H + 1}, torch::kFloat).to(opts, false, /*copy=*/true);
    out = out + torch::mm(B, values.reshape({H + 1, -1}));
  }
  return out.reshape(rewards.sizes());
}

torch::Tensor lambda_returns(const torch::Tensor& rewards, const torch::Tensor& values, double gamma, double lambda) {
  const long H = rewards.size(0);
  if (values.size(0) != H + 1) throw std::invalid_argument("lambda_returns: values must have H + 1 rows");
  if (!(lambda >= 0 && lambda <= 1)) throw std::invalid_argument("lambda_returns: lambda must be in [0, 1]");
  // Linear in r and V, so the same two matrix products as k_step_returns, with the recursion
  // unrolled: R_t = sum_j (gamma lambda)^j [r_{t+j} + gamma (1 - lambda) V_{t+j+1}] + (gamma lambda)^(H-t) V_H.
  std::vector<float> r_coef(H * H, 0.0f), v_coef(H * (H + 1), 0.0f);
  for (long t = 0; t < H; ++t) {
    double w = 1.0;  // (gamma lambda)^j
    for (long j = 0; t + j < H; ++j, w *= gamma * lambda) {
      r_coef[t * H + t + j] = static_cast<float>(w);
      v_coef[t * (H + 1) + t + j + 1] += static_cast<float>(w * gamma * (1 - lambda));
    }
    v_coef[t * (H + 1) + H] += static_cast<float>(w);  // w = (gamma lambda)^(H-t) here
  }
  const auto opts = torch::TensorOptions().dtype(rewards.scalar_type());
  const torch::Tensor R = torch::from_blob(r_coef.data(), {H, H}, torch::kFloat).to(opts, false, /*copy=*/true);
  const torch::Tensor B = torch::from_blob(v_coef.data(), {H, H + 1}, torch::kFloat).to(opts, false, /*copy=*/true);
  return (torch::mm(R, rewards.reshape({H, -1})) + torch::mm(B, values.reshape({H + 1, -1}))).reshape(rewards.sizes());
}

torch::Tensor transformed_reward(const torch::Tensor& r, const std::string& kind, double min_reward) {
  if (kind == "log") return r.log();
  if (kind == "prob") return r;
  if (kind == "logit") {
    const torch::Tensor c = r.clamp(min_reward, 1.0 - min_reward);
    return c.log() - (1.0 - c).log();
  }
  throw std::invalid_argument("transformed_reward: unknown kind '" + kind + "'");
}

std::vector<long> select_heads(int n1, int n2, sim::Rng& rng) {
  if (n2 < 1 || n2 > n1) throw std::invalid_argument("select_heads: need 1 <= N2 <= N1");
  std::vector<long> idx(n1);
  std::iota(idx.begin(), idx.end(), 0);
  for (int i = 0; i < n2; ++i) {  // partial Fisher-Yates
    const int j = i + static_cast<int>(rng.uniform() * (n1 - i));
    std::swap(idx[i], idx[std::min(j, n1 - 1)]);
  }
  idx.resize(n2);
  std::sort(idx.begin(), idx.end());
  return idx;
}

}  // namespace sb::agents::sensor
