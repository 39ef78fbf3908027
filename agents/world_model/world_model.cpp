#include "agents/world_model/world_model.hpp"

#include "agents/nn.hpp"

#include <ATen/autocast_mode.h>

#include <cmath>
#include <stdexcept>

namespace sb::agents::wm {

namespace F = torch::nn::functional;

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(WorldModelConfig, encoder, depth, embed, deter, stoch, hidden, free_nats, kl_scale, channels_last, bf16)

WorldModelConfig parse_world_model(const nlohmann::json& j) {
  WorldModelConfig c = j.get<WorldModelConfig>();
  if (c.encoder != "paper" && c.encoder != "vmail") throw std::invalid_argument("config key 'agent.world_model.encoder' must be paper or vmail");
  return c;
}

nlohmann::json to_json(const WorldModelConfig& c) { return c; }

torch::Tensor preprocess(const torch::Tensor& images) {
  const auto sizes = images.sizes();
  const long h = sizes[sizes.size() - 3], w = sizes[sizes.size() - 2];
  // Convert in the stored NHWC order (one contiguous pass), then view as NCHW: the result is a
  // channels-last tensor, which oneDNN convolves directly. Permuting first would make the
  // conversion a strided copy (about 10x slower at batch sizes here).
  return images.reshape({-1, h, w, 3}).to(torch::kFloat).mul_(1.0 / 255.0).sub_(0.5).permute({0, 3, 1, 2});
}

namespace {
// CPU autocast to bfloat16 for one scope: convs and linears run in bf16 on oneDNN's kernels,
// their fp32 parameters get fp32 gradients. The weight-cast cache is dropped on exit because
// the optimiser changes the weights before the next pass.
class Bf16Autocast {
 public:
  explicit Bf16Autocast(bool on) : on_(on) {
    if (!on_) return;
    prev_ = at::autocast::is_cpu_enabled();
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
  ~Bf16Autocast() {
    if (!on_) return;
    at::autocast::set_cpu_enabled(prev_);
    if (!prev_) at::autocast::clear_cache();
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;

 private:
  bool on_, prev_ = false;
};
}  // namespace

void glorot_init(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& p : module.named_parameters()) {
    if (p.key().find("bias") != std::string::npos) p.value().zero_();
    else if (p.value().dim() >= 2) torch::nn::init::xavier_uniform_(p.value());
  }
}

ConvEncoderImpl::ConvEncoderImpl(const WorldModelConfig& c) : channels_last(c.channels_last), bf16(c.bf16) {
  const int d = c.depth;
  std::vector<int> chans = c.encoder == "paper" ? std::vector<int>{d, 2 * d, 2 * d} : std::vector<int>{d, 2 * d, 4 * d, 8 * d};
  torch::nn::Sequential seq;
  int in = 3, size = 64;
  for (int ch : chans) {
    seq->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, ch, 4).stride(2)));
    seq->push_back(torch::nn::ReLU());
    in = ch;
    size = (size - 4) / 2 + 1;
  }
  convs = register_module("convs", seq);
  const int flat = in * size * size;
  if (c.encoder == "paper") {
    proj = register_module("proj", torch::nn::Linear(flat, c.embed));  // 2304 -> 1024 at depth 32
    out_dims = c.embed;
  } else {
    out_dims = flat;  // 1024 at depth 32
  }
}

torch::Tensor ConvEncoderImpl::forward(torch::Tensor x) {
  if (channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
  Bf16Autocast autocast(bf16);
  x = convs->forward(x).flatten(1);
  if (!proj.is_empty()) x = bf16 ? proj->forward(x) : nn::linear(x, proj->weight, proj->bias);  // autocast needs the module path
  return x.to(torch::kFloat);
}

ConvDecoderImpl::ConvDecoderImpl(const WorldModelConfig& c, int feat_dims)
    : width(32 * c.depth), channels_last(c.channels_last), bf16(c.bf16) {
  const int d = c.depth;
  fc = register_module("fc", torch::nn::Linear(feat_dims, width));
  torch::nn::Sequential seq;
  seq->push_back(torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(width, 4 * d, 5).stride(2)));
  seq->push_back(torch::nn::ReLU());
  seq->push_back(torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(4 * d, 2 * d, 5).stride(2)));
  seq->push_back(torch::nn::ReLU());
  seq->push_back(torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(2 * d, d, 6).stride(2)));
  seq->push_back(torch::nn::ReLU());
  seq->push_back(torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(d, 3, 6).stride(2)));
  deconvs = register_module("deconvs", seq);
}

namespace {
// F::pixel_shuffle as a reshape, a permute and one copy: the same values, 1.1-2x faster forward and
// backward on LibTorch 1.13's CPU kernels at the decoder's shapes (measured fp32 and bf16).
// (Channels-last inputs keep LibTorch's kernel, which keeps their memory format.)
torch::Tensor interleave_phases(const torch::Tensor& x, long s) {
  if (x.suggest_memory_format() == torch::MemoryFormat::ChannelsLast) return F::pixel_shuffle(x, s);
  const long n = x.size(0), c = x.size(1) / (s * s), h = x.size(2), w = x.size(3);
  return x.reshape({n, c, s, s, h, w}).permute({0, 1, 4, 2, 5, 3}).reshape({n, c, h * s, w * s});
}
}  // namespace

torch::Tensor conv_transpose2d_as_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias, int s) {
  // Phase (py, px) of the output, y[s q + p] = sum_j x[q - j] W[s j + p], is a plain correlation
  // with the taps W[s (m - 1 - t) + p] over an input padded by m - 1; all s^2 phases form one
  // conv with s^2 C_out channels, interleaved back by pixel_shuffle and cropped to (H-1) s + k.
  const long c_in = weight.size(0), c_out = weight.size(1), k = weight.size(2), m = (k + s - 1) / s;
  const torch::Tensor w = F::pad(weight, F::PadFuncOptions({0, s * m - k, 0, s * m - k}))
                              .reshape({c_in, c_out, m, s, m, s})    // [ci, co, jy, py, jx, px]
                              .permute({1, 3, 5, 0, 2, 4})           // [co, py, px, ci, jy, jx]
                              .flip({4, 5})
                              .reshape({c_out * s * s, c_in, m, m});
  const long h = x.size(2), wd = x.size(3);
  auto options = F::Conv2dFuncOptions().padding(m - 1);
  if (bias.defined()) options.bias(bias.repeat_interleave(s * s));  // channel co * s^2 + phase gets bias[co]
  return interleave_phases(F::conv2d(x, w, options), s).narrow(2, 0, (h - 1) * s + k).narrow(3, 0, (wd - 1) * s + k);
}

torch::Tensor ConvDecoderImpl::forward(torch::Tensor feat) {
  Bf16Autocast autocast(bf16);
  torch::Tensor x = fc->forward(feat);
  // LibTorch 1.13 runs ConvTranspose2d on its slow im2col path; the same layer as a regular
  // convolution goes through oneDNN. The modules stay ConvTranspose2d (their parameters and
  // checkpoints are unchanged); only the arithmetic is rerouted.
  for (std::size_t i = 0; i < deconvs->size(); ++i) {
    auto* deconv = deconvs->ptr(i)->as<torch::nn::ConvTranspose2d>();
    if (!deconv) {
      x = deconvs->ptr(i)->as<torch::nn::ReLU>()->forward(x);
    } else if (i == 0) {
      // On a 1x1 input a transposed convolution is a matrix product: [N, C] x [C, C_out k k].
      const torch::Tensor& w = deconv->weight;  // [C, C_out, k, k]
      const long n = x.size(0), c_out = w.size(1), k = w.size(2);
      x = torch::addmm(deconv->bias.repeat_interleave(k * k), x.reshape({n, width}), w.reshape({width, c_out * k * k})).reshape({n, c_out, k, k});
      if (channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
    } else {
      x = conv_transpose2d_as_conv(x, deconv->weight, deconv->bias, 2);
    }
  }
  return x.to(torch::kFloat).contiguous();
}

RssmImpl::RssmImpl(int stoch_, int deter_, int hidden_, int action_dims, int embed_dims) : stoch(stoch_), deter(deter_), hidden(hidden_) {
  img_in = register_module("img_in", torch::nn::Linear(stoch + action_dims, hidden));
  cell = register_module("cell", torch::nn::GRUCell(hidden, deter));
  img_out = register_module("img_out", torch::nn::Linear(deter, hidden));
  img_dist = register_module("img_dist", torch::nn::Linear(hidden, 2 * stoch));
  obs_out = register_module("obs_out", torch::nn::Linear(deter + embed_dims, hidden));
  obs_dist = register_module("obs_dist", torch::nn::Linear(hidden, 2 * stoch));
}

State RssmImpl::initial(long batch) const {
  const auto z = [&](int n) { return torch::zeros({batch, n}); };
  return {z(stoch), z(stoch), z(stoch), z(deter)};
}

namespace {
State gaussian_state(const torch::Tensor& stats, const torch::Tensor& deter, bool sample) {
  auto parts = stats.chunk(2, -1);
  const torch::Tensor mean = parts[0], std = F::softplus(parts[1]) + 0.1;
  return {mean, std, sample ? mean + std * torch::randn_like(std) : mean, deter};
}

// GRUCell's update (PyTorch's gate order r, z, n) with its two products through nn::linear.
torch::Tensor gru_cell(torch::nn::GRUCell cell, const torch::Tensor& x, const torch::Tensor& h) {
  // GRUCell's own kernel, except where nn::linear does better: bf16 products, or one row
  // without autograd (acting), where its products become matrix-vector ones.
  const bool one_row = x.size(0) == 1 && !torch::GradMode::is_enabled();
  if (!nn::Bf16MatmulScope::active() && !one_row) return cell->forward(x, h);
  const auto gi = nn::linear(x, cell->weight_ih, cell->bias_ih).chunk(3, 1), gh = nn::linear(h, cell->weight_hh, cell->bias_hh).chunk(3, 1);
  const torch::Tensor r = torch::sigmoid(gi[0] + gh[0]), z = torch::sigmoid(gi[1] + gh[1]);
  const torch::Tensor n = torch::tanh(gi[2] + r * gh[2]);
  return n + z * (h - n);
}
torch::Tensor dense(const torch::nn::Linear& l, const torch::Tensor& x) { return nn::linear(x, l->weight, l->bias); }
}  // namespace

torch::Tensor RssmImpl::deter_step(const State& prev, const torch::Tensor& action) {
  return gru_cell(cell, nn::elu(dense(img_in, torch::cat({prev.stoch, action}, -1))), prev.deter);
}

State RssmImpl::posterior(const torch::Tensor& deter, const torch::Tensor& embed, bool sample) {
  return gaussian_state(dense(obs_dist, nn::elu(dense(obs_out, torch::cat({deter, embed}, -1)))), deter, sample);
}

State RssmImpl::img_step(const State& prev, const torch::Tensor& action, bool sample) {
  const torch::Tensor d = deter_step(prev, action);
  return gaussian_state(dense(img_dist, nn::elu(dense(img_out, d))), d, sample);
}

std::pair<State, State> RssmImpl::obs_step(const State& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample) {
  const State prior = img_step(prev, action, sample);
  return {posterior(prior.deter, embed, sample), prior};
}

State RssmImpl::posterior_step(const State& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample) {
  return posterior(deter_step(prev, action), embed, sample);
}

std::pair<State, State> RssmImpl::observe_sequence(const torch::Tensor& embed, const torch::Tensor& action) {
  const long B = embed.size(0), T = embed.size(1), A = action.size(-1);
  // img_in(cat(stoch, a)) = W_s stoch + (W_a a + b) and obs_out(cat(deter, e)) = W_d deter + (W_e e + b):
  // the bracketed halves depend on the data alone, so they are computed for every step at once.
  const torch::Tensor w_in = img_in->weight, w_obs = obs_out->weight;
  const torch::Tensor w_stoch = w_in.narrow(1, 0, stoch), w_deter = w_obs.narrow(1, 0, deter);
  const torch::Tensor a_in = nn::linear(action, w_in.narrow(1, stoch, A), img_in->bias);            // [B, T, hidden]
  const torch::Tensor e_in = nn::linear(embed, w_obs.narrow(1, deter, embed.size(-1)), obs_out->bias);  // [B, T, hidden]
  State state = initial(B);
  std::vector<State> posts, priors;
  posts.reserve(T), priors.reserve(T);
  for (long t = 0; t < T; ++t) {
    torch::Tensor x = nn::elu(a_in.select(1, t) + nn::linear(state.stoch, w_stoch, {}));
    const torch::Tensor d = gru_cell(cell, x, state.deter);
    x = nn::elu(dense(img_out, d));
    priors.push_back(gaussian_state(dense(img_dist, x), d, true));
    x = nn::elu(e_in.select(1, t) + nn::linear(d, w_deter, {}));
    state = gaussian_state(dense(obs_dist, x), d, true);
    posts.push_back(state);
  }
  auto stack = [](const std::vector<State>& seq) {
    std::vector<torch::Tensor> m, s, z, d;
    for (const auto& st : seq) m.push_back(st.mean), s.push_back(st.std), z.push_back(st.stoch), d.push_back(st.deter);
    return State{torch::stack(m, 1), torch::stack(s, 1), torch::stack(z, 1), torch::stack(d, 1)};
  };
  return {stack(posts), stack(priors)};
}

torch::Tensor gaussian_kl(const State& post, const State& prior) {
  const torch::Tensor var_ratio = (post.std / prior.std).pow(2);
  const torch::Tensor t1 = ((post.mean - prior.mean) / prior.std).pow(2);
  return (0.5 * (var_ratio + t1 - 1 - var_ratio.log())).sum(-1);
}

torch::Tensor LatentState::feat() const {
  std::vector<torch::Tensor> f;
  for (const auto& p : parts) f.push_back(p.feat());
  return f.size() == 1 ? f[0] : torch::cat(f, -1);
}

LatentState LatentState::detach() const {
  LatentState out;
  for (const auto& p : parts) out.parts.push_back(p.detach());
  return out;
}

WorldModelImpl::WorldModelImpl(const WorldModelConfig& c) : cfg(c) {
  encoder = register_module("encoder", ConvEncoder(c));
  const int n = c.decoupled ? 2 : 1;
  for (int i = 0; i < n; ++i) {
    const int adims = !c.decoupled ? c.action_dims : (i == 0 ? c.motor_dims : c.action_dims - c.motor_dims);
    rssms.push_back(register_module("rssm" + std::to_string(i), Rssm(c.stoch, c.deter, c.hidden, adims, encoder->out_dims)));
  }
  decoder = register_module("decoder", ConvDecoder(c, feat_dims()));
  glorot_init(*this);
}

int WorldModelImpl::feat_dims() const { return static_cast<int>(rssms.size()) * (cfg.stoch + cfg.deter); }

std::vector<std::pair<int, int>> WorldModelImpl::part_ranges() const {
  std::vector<std::pair<int, int>> r;
  const int f = cfg.stoch + cfg.deter;
  for (std::size_t i = 0; i < rssms.size(); ++i) r.emplace_back(static_cast<int>(i) * f, f);
  return r;
}

LatentState WorldModelImpl::initial(long batch) const {
  LatentState s;
  for (const auto& r : rssms) s.parts.push_back(r->initial(batch));
  return s;
}

namespace {
// The action slice that drives RSSM part i.
torch::Tensor action_part(const WorldModelConfig& c, std::size_t parts, std::size_t i, const torch::Tensor& action) {
  if (parts == 1) return action;
  return i == 0 ? action.narrow(-1, 0, c.motor_dims) : action.narrow(-1, c.motor_dims, c.action_dims - c.motor_dims);
}
}  // namespace

LatentState WorldModelImpl::img_step(const LatentState& prev, const torch::Tensor& action) {
  LatentState next;
  for (std::size_t i = 0; i < rssms.size(); ++i) next.parts.push_back(rssms[i]->img_step(prev.parts[i], action_part(cfg, rssms.size(), i, action)));
  return next;
}

LatentState WorldModelImpl::obs_step(const LatentState& prev, const torch::Tensor& action, const torch::Tensor& embed, LatentState* prior,
                                     bool sample) {
  LatentState post;
  if (prior) prior->parts.clear();
  for (std::size_t i = 0; i < rssms.size(); ++i) {
    auto [po, pr] = rssms[i]->obs_step(prev.parts[i], action_part(cfg, rssms.size(), i, action), embed, sample);
    post.parts.push_back(po);
    if (prior) prior->parts.push_back(pr);
  }
  return post;
}

LatentState WorldModelImpl::posterior_step(const LatentState& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample) {
  LatentState post;
  for (std::size_t i = 0; i < rssms.size(); ++i)
    post.parts.push_back(rssms[i]->posterior_step(prev.parts[i], action_part(cfg, rssms.size(), i, action), embed, sample));
  return post;
}

WorldModelImpl::Observed WorldModelImpl::observe(const torch::Tensor& embed, const torch::Tensor& action) {
  // The parts (one RSSM, or the decoupled motor and sensor RSSMs) share only the embedding and
  // the actions, so each filters its whole sequence on its own.
  Observed out;
  std::vector<torch::Tensor> feats;
  for (std::size_t i = 0; i < rssms.size(); ++i) {
    auto [post, prior] = rssms[i]->observe_sequence(embed, action_part(cfg, rssms.size(), i, action));
    out.post.push_back(post);
    out.prior.push_back(prior);
    feats.push_back(post.feat());
    out.flat_post.parts.push_back({post.mean.flatten(0, 1), post.std.flatten(0, 1), post.stoch.flatten(0, 1), post.deter.flatten(0, 1)});
  }
  out.post_feat = feats.size() == 1 ? feats[0] : torch::cat(feats, -1);
  return out;
}

WorldModelImpl::Loss WorldModelImpl::loss(const torch::Tensor& images, const torch::Tensor& action) {
  const long B = images.size(0), T = images.size(1);
  const torch::Tensor x = preprocess(images);                    // [B*T, 3, 64, 64], one pass
  const torch::Tensor embed = encoder->forward(x).reshape({B, T, -1});
  Loss l;
  l.observed = observe(embed, action);
  const torch::Tensor recon = decoder->forward(l.observed.post_feat.flatten(0, 1));
  // Normal(mean, 1) log-likelihood summed over pixels, averaged over batch and time.
  const torch::Tensor log_lik = (-0.5 * (recon - x).pow(2) - 0.5 * std::log(2 * M_PI)).sum({1, 2, 3}).mean();
  torch::Tensor kl = torch::zeros({});
  for (std::size_t i = 0; i < rssms.size(); ++i) kl = kl + gaussian_kl(l.observed.post[i], l.observed.prior[i]).mean();
  l.recon = -log_lik;
  l.kl = kl;
  // Free nats clamp the batch-and-time mean KL (V-MAIL / Dreamer v1).
  l.total = cfg.kl_scale * torch::clamp_min(kl, cfg.free_nats) + l.recon;
  return l;
}

double dense_flops_per_row(const torch::nn::Module& module) {
  double f = 0;
  for (const auto& p : module.parameters())
    if (p.dim() == 2) f += 2.0 * p.numel();
  return f;
}

double WorldModelImpl::encoder_flops(long n) const {
  double f = 0;
  long size = 64;
  for (const auto& m : encoder->convs->children())
    if (const auto* conv = m->as<torch::nn::Conv2d>()) {
      const auto& w = conv->weight;  // [out, in, k, k]
      size = (size - w.size(2)) / 2 + 1;
      f += 2.0 * w.numel() * size * size;
    }
  if (!encoder->proj.is_empty()) f += 2.0 * encoder->proj->weight.numel();
  return f * n;
}

double WorldModelImpl::decoder_flops(long n) const {
  double f = 2.0 * decoder->fc->weight.numel();
  long size = 1;
  for (const auto& m : decoder->deconvs->children())
    if (const auto* deconv = m->as<torch::nn::ConvTranspose2d>()) {
      const auto& w = deconv->weight;  // [in, out, k, k]: every input pixel scatters in x out x k x k products
      f += 2.0 * w.numel() * size * size;
      size = (size - 1) * 2 + w.size(2);
    }
  return f * n;
}

double WorldModelImpl::img_step_flops(long n) const {
  double f = 0;
  for (const auto& r : rssms)
    f += 2.0 * (r->img_in->weight.numel() + r->cell->weight_ih.numel() + r->cell->weight_hh.numel() + r->img_out->weight.numel() +
                r->img_dist->weight.numel());
  return f * n;
}

double WorldModelImpl::obs_step_flops(long n) const {
  double f = 0;
  for (const auto& r : rssms) f += 2.0 * (r->obs_out->weight.numel() + r->obs_dist->weight.numel());
  return f * n + img_step_flops(n);
}

}  // namespace sb::agents::wm
