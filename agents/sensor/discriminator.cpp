#include "agents/sensor/discriminator.hpp"

#include "agents/nn.hpp"

namespace sb::agents::sensor {

EnsembleImpl::EnsembleImpl(int heads, int in, int hidden, int layers, int out_dims) : n_heads(heads), n_layers(layers + 1) {
  weights.resize(heads);
  biases.resize(heads);
  for (int h = 0; h < heads; ++h) {
    int width = in;
    for (int l = 0; l <= layers; ++l) {
      const int out = l == layers ? out_dims : hidden;
      torch::Tensor w = torch::empty({width, out});
      torch::nn::init::xavier_uniform_(w);
      // Names built by append: "w" + std::string trips GCC 12's false -Wstringop-overflow.
      const std::string suffix = std::to_string(h).append("_").append(std::to_string(l));
      weights[h].push_back(register_parameter(std::string("w").append(suffix), w));
      biases[h].push_back(register_parameter(std::string("b").append(suffix), torch::zeros({1, out})));
      width = out;
    }
  }
}

torch::Tensor EnsembleImpl::outputs(const torch::Tensor& x, const std::vector<long>& heads) {
  const long n = static_cast<long>(heads.size());
  torch::Tensor h = x.unsqueeze(0).expand({n, x.size(0), x.size(1)});
  for (int l = 0; l < n_layers; ++l) {
    std::vector<torch::Tensor> ws, bs;
    for (long k : heads) ws.push_back(weights[k][l]), bs.push_back(biases[k][l]);
    h = nn::baddbmm(torch::stack(bs), h, torch::stack(ws));  // in a bf16 scope: bf16 from the first layer on
    if (l + 1 < n_layers) h = nn::elu(h);
  }
  return h.to(torch::kFloat);
}

torch::Tensor EnsembleImpl::logits(const torch::Tensor& x, const std::vector<long>& heads) { return outputs(x, heads).squeeze(-1); }

torch::Tensor EnsembleImpl::logits_all(const torch::Tensor& x) {
  std::vector<long> all(n_heads);
  for (int i = 0; i < n_heads; ++i) all[i] = i;
  return logits(x, all);
}

std::vector<torch::Tensor> EnsembleImpl::head_parameters(long head) const {
  std::vector<torch::Tensor> p = weights[head];
  p.insert(p.end(), biases[head].begin(), biases[head].end());
  return p;
}

torch::Tensor gradient_penalty_mixes(const torch::Tensor& policy_in, const torch::Tensor& expert_in, bool mix_all) {
  torch::Tensor pi, ex;
  if (mix_all) {
    pi = policy_in;
    ex = expert_in.index_select(0, torch::randint(expert_in.size(0), {policy_in.size(0)}, torch::kLong));
  } else {
    const long m = std::min(policy_in.size(0), expert_in.size(0));
    pi = policy_in.index_select(0, torch::randperm(policy_in.size(0), torch::kLong).narrow(0, 0, m));
    ex = expert_in.index_select(0, torch::randperm(expert_in.size(0), torch::kLong).narrow(0, 0, m));
  }
  const torch::Tensor alpha = torch::rand({pi.size(0), 1});
  return alpha * pi + (1 - alpha) * ex;
}

GradientPenalty parameter_gradient_penalty(Ensemble& d, const torch::Tensor& policy_in, const torch::Tensor& expert_in,
                                           const std::vector<long>& heads, bool mix_all) {
  const torch::Tensor out = d->logits(gradient_penalty_mixes(policy_in, expert_in, mix_all), heads);  // [heads, m]
  std::vector<torch::Tensor> params;
  for (long h : heads)
    for (auto& p : d->head_parameters(h)) params.push_back(p);
  // One backward pass for all heads: head k's logits depend only on head k's parameters.
  const auto grads = torch::autograd::grad({out.mean(1).sum()}, params, {}, /*retain_graph=*/true, /*create_graph=*/true);
  const std::size_t per_head = params.size() / heads.size();
  GradientPenalty gp;
  gp.penalty = torch::zeros({});
  for (std::size_t k = 0; k < heads.size(); ++k) {
    torch::Tensor sq = torch::zeros({});
    for (std::size_t i = 0; i < per_head; ++i) sq = sq + grads[k * per_head + i].pow(2).sum();
    const torch::Tensor norm = sq.sqrt();
    gp.penalty = gp.penalty + (norm - 1).pow(2);
    gp.grad_norm += norm.item<double>() / heads.size();
  }
  return gp;
}

}  // namespace sb::agents::sensor
