#include "agents/sac/pixel_nets.hpp"

#include <cmath>
#include <stdexcept>

namespace sb::agents::sac {

namespace F = torch::nn::functional;

torch::Tensor frames_to_input(const torch::Tensor& frames) {
  if (frames.scalar_type() != torch::kUInt8) throw std::invalid_argument("frames_to_input expects uint8 frames");
  torch::Tensor f = frames.dim() == 4 ? frames.unsqueeze(1) : frames;  // [B, k, H, W, 3]
  if (f.dim() != 5 || f.size(4) != 3) throw std::invalid_argument("frames_to_input expects [B, k, H, W, 3] or [B, H, W, 3]");
  const long B = f.size(0), k = f.size(1), h = f.size(2), w = f.size(3);
  // Channels last: convert in one contiguous pass into [B, H, W, k, 3] and view it as NCHW. oneDNN
  // convolves this layout directly; its backward pass is 3-5x faster than on NCHW-contiguous
  // input at these sizes (one core, batch 256).
  return f.permute({0, 2, 3, 1, 4}).contiguous().to(torch::kFloat).mul_(1.0 / 255.0).sub_(0.5).reshape({B, h, w, 3 * k}).permute({0, 3, 1, 2});
}

torch::Tensor random_shift(const torch::Tensor& x, int pad) {
  if (x.dim() != 4) throw std::invalid_argument("random_shift expects [B, C, H, W]");
  if (pad <= 0) return x;
  const long B = x.size(0), h = x.size(2), w = x.size(3);
  const torch::Tensor padded = F::pad(x, F::PadFuncOptions({pad, pad, pad, pad}).mode(torch::kReplicate));
  const torch::Tensor offsets = torch::randint(0, 2 * pad + 1, {B, 2}, torch::kInt64);
  const std::int64_t* o = offsets.data_ptr<std::int64_t>();
  torch::Tensor out = torch::empty_like(x);  // keeps a channels-last input channels last
  for (long b = 0; b < B; ++b) out[b].copy_(padded[b].narrow(1, o[2 * b], h).narrow(2, o[2 * b + 1], w));
  return out;
}

int pixel_encoder_out_dims(int image_size, int channels, int layers) {
  int size = image_size;
  for (int l = 0; l < layers; ++l) size = (size - 3) / (l == 0 ? 2 : 1) + 1;
  return size < 1 ? 0 : channels * size * size;
}

PixelEncoderImpl::PixelEncoderImpl(int in_channels, int image_size, int channels, int layers) {
  if (layers < 1 || channels < 1) throw std::invalid_argument("pixel encoder needs at least one layer and one channel");
  torch::nn::Sequential seq;
  out_dims = pixel_encoder_out_dims(image_size, channels, layers);
  if (out_dims == 0) throw std::invalid_argument("pixel encoder: too many layers for the image size");
  int in = in_channels;
  for (int l = 0; l < layers; ++l) {
    seq->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, channels, 3).stride(l == 0 ? 2 : 1)));
    seq->push_back(torch::nn::ReLU());
    in = channels;
  }
  convs = register_module("convs", seq);
}

torch::Tensor PixelEncoderImpl::forward(const torch::Tensor& x) {
  return convs->forward(x.contiguous(torch::MemoryFormat::ChannelsLast)).flatten(1);
}

void drq_init(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& m : module.modules(/*include_self=*/false)) {
    if (auto* linear = m->as<torch::nn::Linear>()) {
      torch::nn::init::orthogonal_(linear->weight);
      if (linear->bias.defined()) linear->bias.zero_();
    } else if (auto* conv = m->as<torch::nn::Conv2d>()) {
      torch::nn::init::orthogonal_(conv->weight, std::sqrt(2.0));
      if (conv->bias.defined()) conv->bias.zero_();
    }
  }
}

torch::nn::Sequential feature_trunk(int in, int out) {
  return torch::nn::Sequential(torch::nn::Linear(in, out), torch::nn::LayerNorm(torch::nn::LayerNormOptions({out})), torch::nn::Tanh());
}

}  // namespace sb::agents::sac
