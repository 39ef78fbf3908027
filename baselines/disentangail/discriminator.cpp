#include "baselines/disentangail/discriminator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "agents/nn.hpp"
#include "agents/world_model/world_model.hpp"

namespace sb::baselines::disentangail {

namespace fs = std::filesystem;
using json = nlohmann::json;

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(DiscriminatorConfig, pre_filters, pre_std_scale, hidden, mi_hidden, stack, lr, mi_lr, dual_lr, expert_batch,
                                   agent_batch, negative_priors, mi_coef, max_mi, min_mi, max_mi_coef, min_mi_coef, prior_mi_coef, max_prior_mi,
                                   min_prior_mi_coef, ema_decay, stab, reward)

DiscriminatorConfig parse_discriminator(const json& j) {
  DiscriminatorConfig c = j.get<DiscriminatorConfig>();
  if (c.pre_filters.empty()) throw std::invalid_argument("agent.discriminator.pre_filters must not be empty");
  if (c.stack < 1) throw std::invalid_argument("agent.discriminator.stack must be at least 1");
  if (c.expert_batch < 2 || c.agent_batch < 2) throw std::invalid_argument("agent.discriminator batch sizes must be at least 2");
  if (c.reward != "mixed" && c.reward != "positive" && c.reward != "negative")
    throw std::invalid_argument("agent.discriminator.reward must be mixed, positive or negative (got '" + c.reward + "')");
  if (c.mi_coef < 0 || c.prior_mi_coef < 0) throw std::invalid_argument("agent.discriminator MI coefficients must be >= 0");
  if (c.mi_coef > 0 && !(c.max_mi > c.min_mi && c.max_mi_coef > c.min_mi_coef))
    throw std::invalid_argument("agent.discriminator: the adaptive MI rule needs max_mi > min_mi and max_mi_coef > min_mi_coef");
  return c;
}

json to_json(const DiscriminatorConfig& c) { return json(c); }

// ---- spectral normalisation ----

SpectralLinearImpl::SpectralLinearImpl(int in, int out) {
  weight = register_parameter("weight", torch::empty({out, in}));
  bias = register_parameter("bias", torch::zeros({out}));
  torch::nn::init::xavier_uniform_(weight);
  u = register_buffer("u", torch::nn::functional::normalize(torch::randn({out}), torch::nn::functional::NormalizeFuncOptions().dim(0)));
}

torch::Tensor SpectralLinearImpl::normalised_weight(bool power_iterate) {
  namespace F = torch::nn::functional;
  const auto unit = F::NormalizeFuncOptions().dim(0).eps(1e-12);
  torch::Tensor v;
  {
    torch::NoGradGuard no_grad;
    v = F::normalize(torch::mv(weight.t(), u), unit);
    if (power_iterate) {
      u.copy_(F::normalize(torch::mv(weight, v), unit));
      v = F::normalize(torch::mv(weight.t(), u), unit);
    }
  }
  const torch::Tensor sigma = torch::dot(u, torch::mv(weight, v));
  return weight / sigma;
}

torch::Tensor SpectralLinearImpl::forward(const torch::Tensor& x, bool power_iterate) {
  return torch::nn::functional::linear(x, normalised_weight(power_iterate), bias);
}

// ---- networks ----

PreprocessorImpl::PreprocessorImpl(const std::vector<int>& filters, int image_size, double scale) : std_scale(scale) {
  torch::nn::Sequential seq;
  int in = 3, size = image_size;
  for (std::size_t k = 0; k < filters.size(); ++k) {
    // The reference's conv -> tanh -> maxpool, computed as conv -> maxpool -> tanh: tanh is
    // increasing, so both give the same values and gradients, and this evaluates 4x fewer
    // tanh (which was a third of the training time at 64x64).
    seq->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, filters[k], 3).padding(1)));
    seq->push_back(torch::nn::MaxPool2d(torch::nn::MaxPool2dOptions(2).ceil_mode(true)));  // Keras 'same' pooling
    if (k + 1 < filters.size()) seq->push_back(torch::nn::Tanh());
    in = filters[k];
    size = (size + 1) / 2;
  }
  const int flat = in * size * size;
  if (flat % 2 != 0) throw std::invalid_argument("agent.discriminator.pre_filters give an odd latent size (" + std::to_string(flat) + ")");
  frame_dims = flat / 2;
  convs = register_module("convs", seq);
  agents::wm::glorot_init(*this);
}

std::pair<torch::Tensor, torch::Tensor> PreprocessorImpl::distribution(const torch::Tensor& frames) {
  // The reference scales pixels to (x + 0.5) / 256. Converted in NHWC order, viewed as NCHW.
  const long h = frames.size(-3), w = frames.size(-2);
  const torch::Tensor x = frames.reshape({-1, h, w, 3}).to(torch::kFloat).add_(0.5).mul_(1.0 / 256.0).permute({0, 3, 1, 2});
  const auto halves = convs->forward(x).flatten(1).chunk(2, 1);
  return {halves[0], torch::exp(torch::tanh(halves[1])) * std_scale};
}

InvariantDiscriminatorImpl::InvariantDiscriminatorImpl(int in, const std::vector<int>& hidden) {
  int width = in;
  for (std::size_t k = 0; k <= hidden.size(); ++k) {
    const int out = k < hidden.size() ? hidden[k] : 1;
    layers.push_back(register_module("sn" + std::to_string(k), SpectralLinear(width, out)));
    width = out;
  }
}

torch::Tensor InvariantDiscriminatorImpl::forward(const torch::Tensor& latents, bool power_iterate) {
  torch::Tensor x = latents;
  for (std::size_t k = 0; k < layers.size(); ++k) {
    x = layers[k]->forward(x, power_iterate);
    if (k + 1 < layers.size()) x = torch::relu(x);
  }
  return x.squeeze(-1);
}

// ---- the discriminator side ----

namespace {
std::vector<torch::Tensor> concat(std::vector<torch::Tensor> a, const std::vector<torch::Tensor>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

DisentanglingDiscriminator::DisentanglingDiscriminator(const DiscriminatorConfig& cfg, int image_size)
    : pre(cfg.pre_filters, image_size, cfg.pre_std_scale),
      disc(cfg.stack * pre->frame_dims, cfg.hidden),
      stat1(pre->frame_dims, cfg.mi_hidden),
      stat2(pre->frame_dims, cfg.mi_hidden),
      cfg_(cfg),
      log_prior_coef_(torch::full({1}, std::log(cfg.prior_mi_coef > 0.0 ? cfg.prior_mi_coef : 1.0)).set_requires_grad(true)),
      ema_(torch::ones({4})),  // the reference starts its moving averages at 1
      mi_coef_(cfg.mi_coef),
      d_opt_(concat(pre->parameters(), disc->parameters()), torch::optim::AdamOptions(cfg.lr)),
      stat1_opt_(stat1->parameters(), torch::optim::AdamOptions(cfg.mi_lr)),
      stat2_opt_(stat2->parameters(), torch::optim::AdamOptions(cfg.mi_lr)),
      dual_opt_(std::vector<torch::Tensor>{log_prior_coef_}, torch::optim::AdamOptions(cfg.dual_lr)) {}

torch::Tensor DisentanglingDiscriminator::sample_frames(const torch::Tensor& stacks) {
  auto [mean, std] = pre->distribution(stacks);
  return mean + std * torch::randn_like(std);
}

torch::Tensor DisentanglingDiscriminator::combined_mi(const torch::Tensor& agent_frames, const torch::Tensor& expert_frames) {
  // The reference's "min double MI" takes the smaller of the two MINE losses, i.e. the larger
  // of the two DV lower bounds (the tighter one); floored at 0 as there.
  const MiSamples s = mi_samples(agent_frames, expert_frames);
  return torch::clamp_min(torch::max(dv_bound_bits(stat1, s), dv_bound_bits(stat2, s)), 0.0);
}

double DisentanglingDiscriminator::train_statistics(StatisticsNet& t, torch::optim::Adam& opt, torch::Tensor& ema, const torch::Tensor& agent_stacks,
                                                    const torch::Tensor& expert_stacks) {
  torch::Tensor za, ze;
  {
    torch::NoGradGuard no_grad;  // the statistics step trains T only
    za = sample_frames(agent_stacks);
    ze = sample_frames(expert_stacks);
  }
  auto [loss, estimate] = mine_loss(t, mi_samples(za, ze), ema, cfg_.ema_decay);
  opt.zero_grad();
  loss.backward();
  opt.step();
  return estimate.item<double>();
}

std::map<std::string, double> DisentanglingDiscriminator::update(const StackBatches& b, const StackSampler& sample) {
  const bool priors = cfg_.negative_priors || cfg_.prior_mi_coef > 0.0;
  const long na = b.agent.size(0), ne = b.expert.size(0);
  const torch::Tensor za = sample_frames(b.agent), ze = sample_frames(b.expert);
  torch::Tensor zpa, zpe;
  if (priors) zpa = sample_frames(b.prior_agent), zpe = sample_frames(b.prior_expert);
  const long width = cfg_.stack * pre->frame_dims;

  // BCE: expert stacks are 1, agent stacks (and both prior sets) 0. One discriminator pass
  // over all of them: one power iteration per update.
  std::vector<torch::Tensor> negatives{za.reshape({na, width})};
  if (cfg_.negative_priors) negatives.push_back(zpa.reshape({-1, width})), negatives.push_back(zpe.reshape({-1, width}));
  const torch::Tensor neg = torch::cat(negatives);
  const torch::Tensor logits = disc->forward(torch::cat({neg, ze.reshape({ne, width})}), true);
  const torch::Tensor labels = torch::cat({torch::zeros({neg.size(0)}), torch::ones({ne})});
  const torch::Tensor bce = torch::binary_cross_entropy_with_logits(logits, labels);

  torch::Tensor loss = bce;
  std::map<std::string, double> out;
  if (cfg_.mi_coef > 0.0) {
    const torch::Tensor mi = combined_mi(za, ze);
    loss = loss + mi_coef_ * mi;
    out["d_mi_penalty"] = mi.item<double>();
  }
  if (cfg_.prior_mi_coef > 0.0) {
    const torch::Tensor mi = combined_mi(zpa, zpe);
    loss = loss + log_prior_coef_.exp().detach() * mi;
    out["d_prior_mi_penalty"] = mi.item<double>();
  }
  d_opt_.zero_grad();
  loss.backward();  // also reaches the statistics networks: their grads are zeroed before their own steps
  d_opt_.step();
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor p = torch::sigmoid(logits.detach());
    out["d_bce"] = bce.item<double>();
    out["d_expert_prob"] = p.narrow(0, neg.size(0), ne).mean().item<double>();
    out["d_agent_prob"] = p.narrow(0, 0, na).mean().item<double>();
  }

  if (uses_mi()) {
    // Each statistics network: one step on fresh expert-vs-agent stacks, one on fresh priors.
    torch::Tensor ema_demo1 = ema_.narrow(0, 0, 1), ema_prior1 = ema_.narrow(0, 1, 1);
    torch::Tensor ema_demo2 = ema_.narrow(0, 2, 1), ema_prior2 = ema_.narrow(0, 3, 1);
    const double mi1 = train_statistics(stat1, stat1_opt_, ema_demo1, sample(Source::kAgent, cfg_.agent_batch), sample(Source::kExpert, cfg_.expert_batch));
    const double mi2 = train_statistics(stat2, stat2_opt_, ema_demo2, sample(Source::kAgent, cfg_.agent_batch), sample(Source::kExpert, cfg_.expert_batch));
    out["mi"] = std::clamp(std::max(mi1, mi2), 0.0, 1.0);
    if (cfg_.prior_mi_coef > 0.0) {
      const double p1 = train_statistics(stat1, stat1_opt_, ema_prior1, sample(Source::kPriorAgent, cfg_.agent_batch), sample(Source::kPriorExpert, cfg_.expert_batch));
      const double p2 = train_statistics(stat2, stat2_opt_, ema_prior2, sample(Source::kPriorAgent, cfg_.agent_batch), sample(Source::kPriorExpert, cfg_.expert_batch));
      const double prior_mi = std::clamp(std::max(p1, p2), 0.0, 1.0);
      out["prior_mi"] = prior_mi;
      // Dual step on the log-coefficient: it grows while the prior MI exceeds its bound.
      const torch::Tensor dual_loss = (log_prior_coef_ * (cfg_.max_prior_mi - prior_mi)).sum();
      dual_opt_.zero_grad();
      dual_loss.backward();
      dual_opt_.step();
      torch::NoGradGuard no_grad;
      log_prior_coef_.clamp_min_(std::log(cfg_.min_prior_mi_coef));
    }
  }
  out["mi_coef"] = mi_coef_;
  out["prior_mi_coef"] = prior_mi_coef();
  ++version_;
  return out;
}

void DisentanglingDiscriminator::adapt_mi_coef(double mean_mi) {
  if (cfg_.mi_coef <= 0.0) return;  // the expert constraint is off (the reference crashed here: _adaptive_kl)
  if (mean_mi > cfg_.max_mi) mi_coef_ *= 1.5;
  else if (mean_mi < cfg_.min_mi) mi_coef_ /= 1.5;
  mi_coef_ = std::clamp(mi_coef_, cfg_.min_mi_coef, cfg_.max_mi_coef);
}

torch::Tensor DisentanglingDiscriminator::mean_latents(const torch::Tensor& stacks) {
  torch::NoGradGuard no_grad;
  return pre->distribution(stacks).first.reshape({stacks.size(0), -1});
}

torch::Tensor DisentanglingDiscriminator::reward_from_latents(const torch::Tensor& latents) {
  torch::NoGradGuard no_grad;
  const torch::Tensor d = torch::sigmoid(disc->forward(latents, false));
  if (cfg_.reward == "positive") return -torch::log(1.0 - d + cfg_.stab);
  if (cfg_.reward == "negative") return torch::log(d + cfg_.stab);
  return torch::log(d + cfg_.stab) - torch::log(1.0 - d + cfg_.stab);
}

torch::Tensor DisentanglingDiscriminator::probability(const torch::Tensor& stacks) {
  torch::NoGradGuard no_grad;
  return torch::sigmoid(disc->forward(mean_latents(stacks), false));
}

void DisentanglingDiscriminator::save(const fs::path& dir) const {
  agents::nn::save_atomic(pre, dir / "dg_pre.pt");
  agents::nn::save_atomic(disc, dir / "dg_disc.pt");  // includes the spectral-norm u vectors (buffers)
  agents::nn::save_atomic(stat1, dir / "dg_stat1.pt");
  agents::nn::save_atomic(stat2, dir / "dg_stat2.pt");
  agents::nn::save_atomic(d_opt_, dir / "dg_disc_opt.pt");
  agents::nn::save_atomic(stat1_opt_, dir / "dg_stat1_opt.pt");
  agents::nn::save_atomic(stat2_opt_, dir / "dg_stat2_opt.pt");
  agents::nn::save_atomic(dual_opt_, dir / "dg_dual_opt.pt");
  agents::nn::save_tensors(dir / "dg_state.pt", {{"log_prior_coef", log_prior_coef_.detach()},
                                                 {"ema", ema_},
                                                 {"mi_coef", torch::tensor({mi_coef_}, torch::kDouble)},
                                                 {"version", torch::tensor({version_}, torch::kInt64)}});
}

void DisentanglingDiscriminator::load(const fs::path& dir) {
  torch::load(pre, (dir / "dg_pre.pt").string());
  torch::load(disc, (dir / "dg_disc.pt").string());
  torch::load(stat1, (dir / "dg_stat1.pt").string());
  torch::load(stat2, (dir / "dg_stat2.pt").string());
  torch::load(d_opt_, (dir / "dg_disc_opt.pt").string());
  torch::load(stat1_opt_, (dir / "dg_stat1_opt.pt").string());
  torch::load(stat2_opt_, (dir / "dg_stat2_opt.pt").string());
  torch::load(dual_opt_, (dir / "dg_dual_opt.pt").string());
  auto t = agents::nn::load_tensors(dir / "dg_state.pt", {"log_prior_coef", "ema", "mi_coef", "version"});
  torch::NoGradGuard no_grad;
  log_prior_coef_.copy_(t["log_prior_coef"]);
  ema_.copy_(t["ema"]);
  mi_coef_ = t["mi_coef"].item<double>();
  version_ = t["version"].item<long>();
}

}  // namespace sb::baselines::disentangail
