#include "baselines/tpil/tpil_discriminator.hpp"

#include <cmath>

#include "baselines/common/gradient_penalty.hpp"

namespace sb::baselines::tpil {

namespace {

struct GradientReversal : torch::autograd::Function<GradientReversal> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, double lambda) {
    ctx->saved_data["lambda"] = lambda;
    return x.clone();  // a fresh tensor: returning the input itself would alias it
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::variable_list grad) {
    const double lambda = ctx->saved_data["lambda"].toDouble();
    return {-lambda * grad[0], torch::Tensor()};
  }
};

// A head: ReLU MLP to 2 logits.
torch::nn::Sequential head(int in, const std::vector<int>& hidden) {
  torch::nn::Sequential seq;
  int width = in;
  for (int h : hidden) {
    seq->push_back(torch::nn::Linear(width, h));
    seq->push_back(torch::nn::ReLU());
    width = h;
  }
  seq->push_back(torch::nn::Linear(width, 2));
  return seq;
}

void normal_init(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& m : module.modules(/*include_self=*/true))
    if (auto* linear = m->as<torch::nn::Linear>()) {
      linear->weight.normal_(0.0, 0.01);
      linear->bias.zero_();
    }
}

// The reference's "xavier x4" conv init: uniform(+-4 sqrt(6 / (fan_in + fan_out))) with
// fan_out divided by the 2x2 pool.
void conv_init(torch::nn::Conv2d& conv) {
  torch::NoGradGuard no_grad;
  const auto& w = conv->weight;  // [out, in, 3, 3]
  const double fan_in = static_cast<double>(w.size(1) * w.size(2) * w.size(3));
  const double fan_out = static_cast<double>(w.size(0) * w.size(2) * w.size(3)) / 4.0;
  const double bound = 4.0 * std::sqrt(6.0 / (fan_in + fan_out));
  w.uniform_(-bound, bound);
  conv->bias.zero_();
}

// Conv 3x3 with "SAME" padding, ReLU, 2x2 max-pool ("SAME": ceil for odd sizes).
torch::Tensor conv_block(torch::nn::Conv2d& conv, const torch::Tensor& x) {
  return torch::max_pool2d(torch::relu(conv->forward(x)), {2, 2}, {2, 2}, {0, 0}, {1, 1}, /*ceil_mode=*/true);
}

int pooled(int size) { return (size + 1) / 2; }

}  // namespace

torch::Tensor reverse_gradient(const torch::Tensor& x, double lambda) { return GradientReversal::apply(x, lambda); }

FramePairDiscriminatorImpl::FramePairDiscriminatorImpl(const DiscriminatorConfig& c, int image_size) : cfg(c) {
  if (cfg.filters < 1 || cfg.features < 1) throw std::invalid_argument("tpil discriminator: filters and features must be positive");
  conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, cfg.filters, 3).padding(1)));
  conv2 = register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(cfg.filters, cfg.filters, 3).padding(1)));
  const int side = pooled(pooled(image_size));
  feature = register_module("feature", torch::nn::Linear(cfg.filters * side * side, cfg.features));
  class_head = register_module("class_head", head(2 * cfg.features, cfg.hidden));
  domain_head = register_module("domain_head", head(cfg.features, cfg.hidden));
  // Linear layers: normal(0, 0.01) weights, zero biases (the reference's init_weights).
  conv_init(conv1);
  conv_init(conv2);
  normal_init(*feature);
  normal_init(*class_head);
  normal_init(*domain_head);
}

torch::Tensor FramePairDiscriminatorImpl::to_float(const torch::Tensor& frames) { return frames.permute({0, 3, 1, 2}).to(torch::kFloat32).div(255.0).sub(0.5); }

torch::Tensor FramePairDiscriminatorImpl::encode_float(const torch::Tensor& x) {
  const torch::Tensor h = conv_block(conv2, conv_block(conv1, x));
  return torch::relu(feature->forward(h.flatten(1)));
}

torch::Tensor FramePairDiscriminatorImpl::encode(const torch::Tensor& frames) { return encode_float(to_float(frames)); }

torch::Tensor FramePairDiscriminatorImpl::class_logits(const torch::Tensor& x_t, const torch::Tensor& x_tk) {
  // One trunk pass over both frames (shared weights).
  const long b = x_t.size(0);
  const torch::Tensor f = encode_float(torch::cat({x_t, x_tk}, 0));
  return class_head->forward(torch::cat({f.narrow(0, 0, b), f.narrow(0, b, b)}, 1));
}

torch::Tensor FramePairDiscriminatorImpl::class_logit_float(const torch::Tensor& x_t, const torch::Tensor& x_tk) {
  const torch::Tensor logits = class_logits(x_t, x_tk);
  return (logits.select(1, kExpert) - logits.select(1, kNovice)).unsqueeze(1);
}

DiscriminatorOutput FramePairDiscriminatorImpl::forward(const torch::Tensor& frames_t, const torch::Tensor& frames_tk, double reversal) {
  // One trunk pass over both frames (shared weights).
  const long b = frames_t.size(0);
  const torch::Tensor f = encode(torch::cat({frames_t, frames_tk}, 0));
  const torch::Tensor f_t = f.narrow(0, 0, b), f_tk = f.narrow(0, b, b);
  return {class_head->forward(torch::cat({f_t, f_tk}, 1)), domain_head->forward(reverse_gradient(f_t, reversal))};
}

torch::Tensor FramePairDiscriminatorImpl::expert_probability(const torch::Tensor& frames_t, const torch::Tensor& frames_tk) {
  torch::NoGradGuard no_grad;
  return torch::softmax(class_logits(to_float(frames_t), to_float(frames_tk)), 1).select(1, kExpert);
}

torch::Tensor FramePairDiscriminatorImpl::pair_reward(const torch::Tensor& frames_t, const torch::Tensor& frames_tk, const std::string& kind) {
  if (kind == "prob") return expert_probability(frames_t, frames_tk);
  torch::NoGradGuard no_grad;
  const torch::Tensor log_p = torch::log_softmax(class_logits(to_float(frames_t), to_float(frames_tk)), 1);
  if (kind == "logit") return log_p.select(1, kExpert) - log_p.select(1, kNovice);
  if (kind == "neg_log_novice") return -log_p.select(1, kNovice);
  throw std::invalid_argument("tpil: unknown reward kind '" + kind + "'");
}

torch::Tensor class_gradient_penalty(FramePairDiscriminator& disc, const torch::Tensor& expert_t, const torch::Tensor& expert_tk,
                                     const torch::Tensor& novice_t, const torch::Tensor& novice_tk, double lambda) {
  using Impl = FramePairDiscriminatorImpl;
  const long c = expert_t.size(-1);  // both frames of a pair side by side along channels, so one interpolate mixes the pair
  const torch::Tensor expert = torch::cat({Impl::to_float(expert_t), Impl::to_float(expert_tk)}, 1);
  const torch::Tensor novice = torch::cat({Impl::to_float(novice_t), Impl::to_float(novice_tk)}, 1);
  return common::gradient_penalty([&](const torch::Tensor& x) { return disc->class_logit_float(x.narrow(1, 0, c), x.narrow(1, c, c)); }, expert,
                                  novice, lambda);
}

DiscriminatorLoss discriminator_loss(FramePairDiscriminator& disc, const PairBatch& batch) {
  const DiscriminatorOutput out = disc->forward(batch.frames_t, batch.frames_tk);
  DiscriminatorLoss loss;
  loss.class_ce = torch::cross_entropy_loss(out.class_logits, batch.classes);
  loss.domain_ce = torch::cross_entropy_loss(out.domain_logits, batch.domains);
  loss.total = loss.class_ce + disc->cfg.domain_weight * loss.domain_ce;
  loss.class_logits = out.class_logits.detach();
  {
    torch::NoGradGuard no_grad;
    loss.class_accuracy = out.class_logits.argmax(1).eq(batch.classes).to(torch::kFloat64).mean().item<double>();
    loss.domain_accuracy = out.domain_logits.argmax(1).eq(batch.domains).to(torch::kFloat64).mean().item<double>();
  }
  return loss;
}

std::pair<torch::Tensor, torch::Tensor> frame_pairs(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset) {
  return {replay.frames(pos, 1).select(1, 0), replay.frames(replay.advance(pos, offset), 1).select(1, 0)};
}

std::pair<torch::Tensor, torch::Tensor> past_frame_pairs(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset) {
  const torch::Tensor stack = replay.frames(pos, offset + 1);  // oldest first: o_t-offset ... o_t
  return {stack.select(1, 0), stack.select(1, offset)};
}

std::pair<torch::Tensor, torch::Tensor> pairs_at(const agents::sac::Replay& replay, const torch::Tensor& pos, int offset, const std::string& frames) {
  if (frames == "future") return frame_pairs(replay, pos, offset);
  if (frames == "past") return past_frame_pairs(replay, pos, offset);
  throw std::invalid_argument("tpil: unknown pair frames '" + frames + "'");
}

torch::Tensor transition_rewards(FramePairDiscriminator& disc, const agents::sac::Replay& replay, const agents::sac::ReplayBatch& batch, int offset,
                                 const std::string& kind, const std::string& frames) {
  // All n columns in one pass: positions o_t+1 ... o_t+n (clipped duplicates past batch.steps
  // are scored too; the core masks them).
  const torch::Tensor next = batch.pos.narrow(1, 1, batch.n).t().contiguous().view({-1});  // column-major: [n * B]
  const auto [o, o_k] = pairs_at(replay, next, offset, frames);
  return disc->pair_reward(o, o_k, kind).view({batch.n, batch.size()}).t().contiguous();
}

}  // namespace sb::baselines::tpil
