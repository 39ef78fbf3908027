// The shared substrate of the model-based family: a conv encoder, an RSSM (Dreamer v1 /
// V-MAIL: deterministic GRU state, Gaussian stochastic state) and a conv decoder, trained on
// image sequences with reconstruction + beta * KL (free nats). Torch types: include from .cpp.
#pragma once

#include <torch/torch.h>

#include <nlohmann/json.hpp>

namespace sb::agents::wm {

struct WorldModelConfig {
  std::string encoder = "paper";  // "paper": 3 convs depth*(1,2,2) + linear; "vmail": 4 convs depth*(1,2,4,8)
  int depth = 32;                 // channel multiplier (the paper's 32-64-64 at 32)
  int embed = 1024;               // embedding size (the "paper" encoder's linear output)
  int deter = 200, stoch = 30, hidden = 200;
  int action_dims = 9;            // concat(a^z, a^c)
  bool decoupled = false;         // SENSOR-decoupled: one RSSM for motor, one for sensor
  int motor_dims = 6;             // the first action_dims split, used when decoupled
  double free_nats = 3.0, kl_scale = 1.0;
  bool channels_last = false;     // memory format of the conv stacks
  bool bf16 = false;              // conv stacks under bfloat16 autocast (RSSM and losses stay fp32)
};

WorldModelConfig parse_world_model(const nlohmann::json& j);
nlohmann::json to_json(const WorldModelConfig& c);

// Images [..., 64, 64, 3] uint8 -> float [N, 3, 64, 64] in [-0.5, 0.5].
torch::Tensor preprocess(const torch::Tensor& images_uint8);

struct ConvEncoderImpl : torch::nn::Module {
  explicit ConvEncoderImpl(const WorldModelConfig& c);
  torch::Tensor forward(torch::Tensor x);  // [N, 3, 64, 64] -> [N, embed]
  int out_dims = 0;
  torch::nn::Sequential convs{nullptr};
  torch::nn::Linear proj{nullptr};
  bool channels_last = false, bf16 = false;
};
TORCH_MODULE(ConvEncoder);

// ConvTranspose2d (weight [C_in, C_out, k, k], stride s, no padding) computed as one regular
// convolution plus pixel_shuffle: the same result, on oneDNN's convolution kernels.
torch::Tensor conv_transpose2d_as_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias, int stride);

struct ConvDecoderImpl : torch::nn::Module {
  ConvDecoderImpl(const WorldModelConfig& c, int feat_dims);
  torch::Tensor forward(torch::Tensor feat);  // [N, feat] -> mean image [N, 3, 64, 64]
  torch::nn::Linear fc{nullptr};
  torch::nn::Sequential deconvs{nullptr};
  int width = 0;
  bool channels_last = false, bf16 = false;
};
TORCH_MODULE(ConvDecoder);

// A latent state: stochastic sample plus its Gaussian, and the deterministic GRU state.
struct State {
  torch::Tensor mean, std, stoch, deter;
  torch::Tensor feat() const { return torch::cat({stoch, deter}, -1); }
  State detach() const { return {mean.detach(), std.detach(), stoch.detach(), deter.detach()}; }
};

struct RssmImpl : torch::nn::Module {
  RssmImpl(int stoch, int deter, int hidden, int action_dims, int embed_dims);
  State initial(long batch) const;
  // `sample` false takes the Gaussians' means (deterministic filtering for evaluation).
  State img_step(const State& prev, const torch::Tensor& action, bool sample = true);  // prior
  std::pair<State, State> obs_step(const State& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample = true);  // (post, prior)
  // The GRU's next deterministic state from (prev, action), and the posterior at that state
  // given an embedding: the two halves the steps below are made of.
  torch::Tensor deter_step(const State& prev, const torch::Tensor& action);
  State posterior(const torch::Tensor& deter, const torch::Tensor& embed, bool sample);
  // The posterior of obs_step alone, for acting: the prior's output head is skipped (only its
  // GRU state feeds the posterior), so no prior sample is drawn.
  State posterior_step(const State& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample);
  // obs_step over a whole sequence, embed [B, T, E], action [B, T, A], from zeros: the same
  // maths, with the action's and the embedding's input layers applied to all T steps in one
  // product each (fewer, larger ops). Returns (post, prior) with tensors [B, T, ...].
  std::pair<State, State> observe_sequence(const torch::Tensor& embed, const torch::Tensor& action);
  int stoch, deter, hidden;
  torch::nn::Linear img_in{nullptr}, img_out{nullptr}, img_dist{nullptr}, obs_out{nullptr}, obs_dist{nullptr};
  torch::nn::GRUCell cell{nullptr};
};
TORCH_MODULE(Rssm);

// KL(post || prior) of diagonal Gaussians, summed over the last dimension.
torch::Tensor gaussian_kl(const State& post, const State& prior);

// One or two RSSMs behind one interface; the feature is concat over the RSSMs.
struct LatentState {
  std::vector<State> parts;
  torch::Tensor feat() const;
  LatentState detach() const;
};

struct WorldModelImpl : torch::nn::Module {
  explicit WorldModelImpl(const WorldModelConfig& c);
  int feat_dims() const;
  // Feature slices for each part (decoupled: [motor part, sensor part]; coupled: one).
  std::vector<std::pair<int, int>> part_ranges() const;
  LatentState initial(long batch) const;
  LatentState img_step(const LatentState& prev, const torch::Tensor& action);
  LatentState obs_step(const LatentState& prev, const torch::Tensor& action, const torch::Tensor& embed, LatentState* prior = nullptr,
                       bool sample = true);
  // The posterior alone (RssmImpl::posterior_step per part): the acting filter.
  LatentState posterior_step(const LatentState& prev, const torch::Tensor& action, const torch::Tensor& embed, bool sample);

  struct Observed {
    torch::Tensor post_feat;           // [B, T, F]
    std::vector<State> post, prior;    // per part, tensors [B, T, ...]
    LatentState flat_post;             // posterior states flattened to [B*T, ...]
  };
  // Filters a batch of sequences: embed [B, T, E], action [B, T, A] (action[t] produced obs t).
  Observed observe(const torch::Tensor& embed, const torch::Tensor& action);
  // Reconstruction + KL loss of one batch; images uint8 [B, T, 64, 64, 3].
  struct Loss {
    torch::Tensor total, recon, kl;
    Observed observed;
  };
  Loss loss(const torch::Tensor& images, const torch::Tensor& action);

  // Analytic forward FLOPs (2 per multiply-add) of n images or n latent rows.
  double encoder_flops(long n) const;
  double decoder_flops(long n) const;
  double img_step_flops(long n) const;  // prior step, all parts
  double obs_step_flops(long n) const;  // prior + posterior step, all parts

  WorldModelConfig cfg;
  ConvEncoder encoder{nullptr};
  ConvDecoder decoder{nullptr};
  std::vector<Rssm> rssms;
};
TORCH_MODULE(WorldModel);

// FLOPs per input row of a module made of Linear layers (2 per multiply-add of every weight matrix).
double dense_flops_per_row(const torch::nn::Module& module);

// Keras-style init (glorot uniform weights, zero biases), as Dreamer and V-MAIL use.
void glorot_init(torch::nn::Module& module);

}  // namespace sb::agents::wm
