#include "baselines/disentangail/mine.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "agents/nn.hpp"
#include "agents/world_model/world_model.hpp"

namespace sb::baselines::disentangail {

namespace {

constexpr double kLn2 = 0.69314718055994530942;

// uint8 [N, H, W, 3] -> float [N, 3, H, W] in [-0.5, 0.5].
torch::Tensor to_planes(const torch::Tensor& images) { return images.permute({0, 3, 1, 2}).to(torch::kFloat32).div(255.0).sub(0.5); }

// T on a channel-concatenated pair: three stride-2 convs (64 -> 31 -> 14 -> 6), then an MLP.
struct PairStatisticsImpl : torch::nn::Module {
  explicit PairStatisticsImpl(int size) {
    namespace nn = torch::nn;
    convs = register_module("convs", nn::Sequential(nn::Conv2d(nn::Conv2dOptions(6, 16, 4).stride(2)), nn::ELU(),
                                                    nn::Conv2d(nn::Conv2dOptions(16, 32, 4).stride(2)), nn::ELU(),
                                                    nn::Conv2d(nn::Conv2dOptions(32, 32, 4).stride(2)), nn::ELU()));
    const long flat = convs->forward(torch::zeros({1, 6, size, size})).numel();
    head = register_module("head", agents::nn::mlp(static_cast<int>(flat), {128}, 1, agents::nn::Act::kELU));
  }
  torch::Tensor forward(const torch::Tensor& x) { return head->forward(convs->forward(x).flatten(1)).squeeze(-1); }
  torch::nn::Sequential convs{nullptr}, head{nullptr};
};
TORCH_MODULE(PairStatistics);

}  // namespace

StatisticsNetImpl::StatisticsNetImpl(int frame_dims, const std::vector<int>& hidden) {
  net = register_module("net", agents::nn::mlp(frame_dims + 1, hidden, 1, agents::nn::Act::kTanh));
  agents::wm::glorot_init(*this);
}

MiSamples mi_samples(const torch::Tensor& agent, const torch::Tensor& expert) {
  const long na = agent.size(0), ne = expert.size(0);
  const torch::Tensor labels = torch::cat({torch::zeros({na, 1}), torch::ones({ne, 1})});
  const torch::Tensor shuffled = labels.index_select(0, torch::randperm(na + ne, torch::kLong));
  const torch::Tensor z = torch::cat({agent, expert});
  return {torch::cat({z, labels}, 1), torch::cat({z, shuffled}, 1)};
}

MiSamples paired_mi_samples(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& perm) {
  return {torch::cat({a, b}, 1), torch::cat({a, b.index_select(0, perm)}, 1)};
}

torch::Tensor dv_bound_bits(const StatisticsFn& t, const MiSamples& s) {
  const torch::Tensor tm = t(s.marginal);
  const torch::Tensor log_mean_exp = torch::logsumexp(tm, 0) - std::log(static_cast<double>(tm.size(0)));
  return (t(s.joint).mean() - log_mean_exp) / kLn2;
}

torch::Tensor dv_bound_bits(StatisticsNet& t, const MiSamples& s) {
  return dv_bound_bits([&](const torch::Tensor& x) { return t->forward(x); }, s);
}

std::pair<torch::Tensor, torch::Tensor> mine_loss(const StatisticsFn& t, const MiSamples& s, torch::Tensor& ema, double decay) {
  const torch::Tensor tj = t(s.joint).mean();
  const torch::Tensor mean_exp = torch::exp(t(s.marginal)).mean();
  {
    torch::NoGradGuard no_grad;
    ema.mul_(decay).add_(mean_exp.detach() * (1.0 - decay));
  }
  const torch::Tensor loss = -(tj - mean_exp / ema.detach().squeeze()) / kLn2;
  const torch::Tensor estimate = ((tj - torch::log(mean_exp)) / kLn2).detach();
  return {loss, estimate};
}

std::pair<torch::Tensor, torch::Tensor> mine_loss(StatisticsNet& t, const MiSamples& s, torch::Tensor& ema, double decay) {
  return mine_loss([&](const torch::Tensor& x) { return t->forward(x); }, s, ema, decay);
}

PairedMiEstimate estimate_paired_mi(const torch::Tensor& a, const torch::Tensor& b, const PairedMiOptions& opt) {
  if (a.dim() != 4 || a.sizes() != b.sizes() || a.size(3) != 3 || a.size(1) != a.size(2))
    throw std::invalid_argument("estimate_paired_mi: a and b must both be [N, S, S, 3] images");
  const long n = a.size(0), held = std::max<long>(2, n / 5), train = n - held;
  if (train < 2) throw std::invalid_argument("estimate_paired_mi: at least 4 pairs are needed");
  torch::manual_seed(opt.seed);
  const torch::Tensor order = torch::randperm(n, torch::kLong);
  const torch::Tensor tr = order.slice(0, 0, train), te = order.slice(0, train);
  PairStatistics t(static_cast<int>(a.size(1)));
  torch::optim::Adam adam(t->parameters(), torch::optim::AdamOptions(opt.lr));
  const StatisticsFn score = [&](const torch::Tensor& x) { return t->forward(x); };
  torch::Tensor ema = torch::ones({1});
  const long batch = std::min<long>(opt.batch, train);
  const int tail = std::max(1, opt.steps / 10);
  double tail_sum = 0.0;
  for (int step = 0; step < opt.steps; ++step) {
    const torch::Tensor idx = tr.index_select(0, torch::randint(train, {batch}, torch::kLong));
    const torch::Tensor xa = to_planes(a.index_select(0, idx)), xb = to_planes(b.index_select(0, idx));
    auto [loss, estimate] = mine_loss(score, paired_mi_samples(xa, xb, torch::randperm(batch, torch::kLong)), ema, opt.ema_decay);
    adam.zero_grad();
    loss.backward();
    adam.step();
    if (step >= opt.steps - tail) tail_sum += estimate.item<double>();
  }
  torch::NoGradGuard no_grad;
  t->eval();
  const torch::Tensor xa = to_planes(a.index_select(0, te)), xb = to_planes(b.index_select(0, te));
  std::vector<double> bits;
  for (int k = 0; k < opt.eval_permutations; ++k)
    bits.push_back(dv_bound_bits(score, paired_mi_samples(xa, xb, torch::randperm(held, torch::kLong))).item<double>());
  PairedMiEstimate out;
  for (double v : bits) out.bits += v / bits.size();
  for (double v : bits) out.bits_std += (v - out.bits) * (v - out.bits) / bits.size();
  out.bits_std = std::sqrt(out.bits_std);
  out.train_bits = opt.steps > 0 ? tail_sum / tail : 0.0;
  out.pairs = n;
  return out;
}

}  // namespace sb::baselines::disentangail
