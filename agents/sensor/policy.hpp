// The SENSOR family's policy side: Dreamer's tanh-Normal action head, and G_z, G_c, pi^z, pi^c
// (separate actors) or one actor over the latent feature. Include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <cmath>
#include <utility>
#include <vector>

#include "agents/nn.hpp"
#include "agents/sensor/sensor_config.hpp"

namespace sb::agents::sensor {

// Dreamer's tanh-Normal action head: mean b tanh(m/b), std softplus(s + c) + 1e-4, where the
// offset c gives each dimension its initial std and b bounds its mean (Dreamer: 5 and 5).
struct ActionHeadImpl : torch::nn::Module {
  torch::nn::Sequential net{nullptr};
  int dims;
  torch::Tensor std_offset, mean_bound;  // [dims]; derived from the config, so not part of the checkpoint
  torch::Tensor last_std;                // [dims]: mean pre-tanh std of the last stochastic call (for logs)
  ActionHeadImpl(int in, int units, int layers, int dims_) : dims(dims_) {
    net = register_module("net", nn::mlp(in, std::vector<int>(layers, units), 2 * dims, nn::Act::kELU));
    std_offset = torch::full({dims}, std::log(std::exp(5.0) - 1.0));
    mean_bound = torch::full({dims}, 5.0);
  }
  void bound_mean(int first, int count, double bound) { mean_bound.narrow(0, first, count).fill_(bound); }
  // Dimensions [first, first + count) start as a zero-mean action with pre-tanh std `init_std`:
  // their output rows are zeroed, so the initial policy leaves them still up to its noise.
  void start_still(int first, int count, double init_std) {
    torch::NoGradGuard no_grad;
    auto* last = net->ptr(net->size() - 1)->as<torch::nn::Linear>();
    for (int half : {0, dims}) {
      last->weight.narrow(0, half + first, count).zero_();
      last->bias.narrow(0, half + first, count).zero_();
    }
    std_offset.narrow(0, first, count).fill_(std::log(std::expm1(init_std - 1e-4)));
  }
  // Reparameterised sample (stochastic) or the mode tanh(mean) (deterministic).
  torch::Tensor forward(const torch::Tensor& x, bool deterministic) {
    auto out = nn::mlp_forward(net, x).chunk(2, -1);
    const torch::Tensor mean = mean_bound * torch::tanh(out[0] / mean_bound);
    if (deterministic) return torch::tanh(mean);
    const torch::Tensor std = torch::softplus(out[1] + std_offset) + 1e-4;
    if (torch::GradMode::is_enabled()) last_std = std.detach().mean(0);  // training passes only, not acting
    return torch::tanh(mean + std * torch::randn_like(std));
  }
};
TORCH_MODULE(ActionHead);

// The policy side: G_z, G_c, pi^z, pi^c (separate actors) or one actor over the feature.
struct PolicyImpl : torch::nn::Module {
  bool separate, active, decoupled;
  int feat = 0, motor = 6, sensor = 3;
  std::pair<int, int> z_range, c_range;  // feature slices read by G_z and G_c
  torch::nn::Sequential g_z{nullptr}, g_c{nullptr};
  ActionHead pi_z{nullptr}, pi_c{nullptr}, pi{nullptr};
  PolicyImpl(const SensorConfig& c, int feat_dims, std::vector<std::pair<int, int>> parts)
      : separate(c.separate_actors), active(c.active_sensing), decoupled(c.decoupled), feat(feat_dims) {
    z_range = decoupled ? parts[0] : std::pair<int, int>{0, feat};
    c_range = decoupled ? parts[1] : std::pair<int, int>{0, feat};
    if (separate) {
      g_z = register_module("g_z", torch::nn::Sequential(torch::nn::Linear(z_range.second, c.state_units), torch::nn::ELU()));
      pi_z = register_module("pi_z", ActionHead(c.state_units, c.actor_units, c.actor_layers, motor));
      if (active) {
        g_c = register_module("g_c", torch::nn::Sequential(torch::nn::Linear(c_range.second, c.state_units), torch::nn::ELU()));
        pi_c = register_module("pi_c", ActionHead(c.state_units, c.actor_units, c.actor_layers, sensor));
      }
    } else {
      pi = register_module("pi", ActionHead(feat, c.actor_units, c.actor_layers, active ? motor + sensor : motor));
    }
  }
  void start_camera_still(double init_std) {
    if (!active) return;
    if (separate) pi_c->start_still(0, sensor, init_std);
    else pi->start_still(motor, sensor, init_std);
  }
  void bound_camera_mean(double bound) {
    if (!active) return;
    if (separate) pi_c->bound_mean(0, sensor, bound);
    else pi->bound_mean(motor, sensor, bound);
  }
  // Mean pre-tanh std of the motor and the camera dimensions in the last stochastic pass.
  std::pair<double, double> last_std() const {
    if (separate) return {pi_z->last_std.mean().item<double>(), active ? pi_c->last_std.mean().item<double>() : 0.0};
    return {pi->last_std.narrow(0, 0, motor).mean().item<double>(), active ? pi->last_std.narrow(0, motor, sensor).mean().item<double>() : 0.0};
  }
  // Full 9-d action (sensor part zero without active sensing). `sample_camera` draws the camera
  // part even when `deterministic` (agent.sensor_eval = sample).
  torch::Tensor forward(const torch::Tensor& f, bool deterministic, bool sample_camera = false) {
    torch::Tensor a_z, a_c;
    const bool camera_mode = deterministic && !sample_camera;
    if (separate) {
      a_z = pi_z->forward(nn::mlp_forward(g_z, f.narrow(-1, z_range.first, z_range.second)), deterministic);
      a_c = active ? pi_c->forward(nn::mlp_forward(g_c, f.narrow(-1, c_range.first, c_range.second)), camera_mode) : torch::Tensor();
    } else if (active && deterministic != camera_mode) {  // one head, two modes: the motor part's mode, the camera part's draw
      a_z = pi->forward(f, true).narrow(-1, 0, motor);
      a_c = pi->forward(f, false).narrow(-1, motor, sensor);
    } else {
      const torch::Tensor a = pi->forward(f, deterministic);
      a_z = a.narrow(-1, 0, motor);
      if (active) a_c = a.narrow(-1, motor, sensor);
    }
    if (!active) a_c = torch::zeros({f.size(0), sensor});
    return torch::cat({a_z, a_c}, -1);
  }
};
TORCH_MODULE(Policy);

}  // namespace sb::agents::sensor
