// The pixel side of the SAC core (and of the discriminators built on its features): DrQ's
// conv encoder, its weight init and trunk, random shift, the frame-stack input conversion.
// Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

namespace sb::agents::sac {

// Frame stacks uint8 [B, k, H, W, 3] -> float [B, 3k, H, W] in [-0.5, 0.5] (channels of the
// oldest frame first), in channels-last memory order (reshape it, do not view it). Also takes
// single frames [B, H, W, 3] (k = 1).
torch::Tensor frames_to_input(const torch::Tensor& frames_uint8);

// DrQ random shift: replicate-pad each image by `pad` pixels, then crop back to H x W at an
// offset drawn uniformly in [0, 2 pad] per image (LibTorch's global generator). Integer
// shifts, so every output pixel is a pixel of the input. x: [B, C, H, W] float.
torch::Tensor random_shift(const torch::Tensor& x, int pad);

// Output size of the encoder below (no module built, no random numbers drawn).
int pixel_encoder_out_dims(int image_size, int channels, int layers);

// DrQ / DrQ-v2 conv encoder: `layers` 3x3 convs of `channels` each, strides 2, 1, 1, ..., ReLU,
// flattened. 64x64 input, 4 layers of 32: 32 x 25 x 25 = 20000 features.
struct PixelEncoderImpl : torch::nn::Module {
  PixelEncoderImpl(int in_channels, int image_size, int channels = 32, int layers = 4);
  torch::Tensor forward(const torch::Tensor& x);  // float [B, C, H, W] -> [B, out_dims]
  torch::nn::Sequential convs{nullptr};
  int out_dims = 0;
};
TORCH_MODULE(PixelEncoder);

// DrQ-v2's weight init (utils.weight_init): orthogonal weights for linear layers, orthogonal
// with ReLU gain sqrt(2) for convolutions, zero biases. LibTorch's default (Kaiming-uniform
// with a = sqrt(5)) shrinks the signal through each ReLU conv: on 64x64 frames its conv
// features barely vary between images, which leaves a discriminator on them nothing to see.
void drq_init(torch::nn::Module& module);

// Linear -> LayerNorm -> tanh (DrQ-v2's trunk on top of the conv features).
torch::nn::Sequential feature_trunk(int in, int out);

}  // namespace sb::agents::sac
