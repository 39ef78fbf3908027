// MINE (Belghazi et al. 2018): neural estimates of mutual information by the Donsker-Varadhan
// bound. DisentanGAIL uses it between a per-frame latent and its domain label (statistics
// networks on [latent || label]); `sensorbench mi` uses it between paired observations, the
// same physics state seen from two cameras (SENSOR paper Sec. 3.2). Torch types: include from
// .cpp files only.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <utility>
#include <vector>

namespace sb::baselines::disentangail {

// A statistics network T: one score per row of its input.
using StatisticsFn = std::function<torch::Tensor(const torch::Tensor&)>;

// MINE statistics network T(z, y) on [per-frame latent || domain label].
struct StatisticsNetImpl : torch::nn::Module {
  StatisticsNetImpl(int frame_dims, const std::vector<int>& hidden);
  torch::Tensor forward(const torch::Tensor& x) { return net->forward(x).squeeze(-1); }
  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(StatisticsNet);

// Joint and marginal samples: T is scored on draws from the joint distribution and from the
// product of its marginals.
struct MiSamples {
  torch::Tensor joint, marginal;
};
// Latents and their domain: the joint pairs each latent with its own label (agent 0, expert 1),
// the marginal with a random permutation of the labels. The two sets may have different sizes.
// Rows [Na + Ne, d + 1].
MiSamples mi_samples(const torch::Tensor& agent_latents, const torch::Tensor& expert_latents);
// Paired observations a[i] <-> b[i] ([N, C, H, W] each): the joint concatenates each a[i] with
// its own b[i] along the channels, the marginal with b[perm[i]]. Rows [N, 2C, H, W].
MiSamples paired_mi_samples(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& perm);

// Donsker-Varadhan lower bound in bits: (E_joint T - log E_marginal e^T) / ln 2.
torch::Tensor dv_bound_bits(const StatisticsFn& t, const MiSamples& s);
torch::Tensor dv_bound_bits(StatisticsNet& t, const MiSamples& s);
// MINE's bias-corrected training loss: the log of the marginal term is replaced by
// E[e^T] / ema, ema an exponential moving average of E[e^T] (updated here, in place, without
// gradient). Returns {loss to minimise, the DV estimate in bits}.
std::pair<torch::Tensor, torch::Tensor> mine_loss(const StatisticsFn& t, const MiSamples& s, torch::Tensor& ema, double decay);
std::pair<torch::Tensor, torch::Tensor> mine_loss(StatisticsNet& t, const MiSamples& s, torch::Tensor& ema, double decay);

// The MI between paired observations, estimated by MINE with a small conv statistics network on
// the channel-concatenated pair, trained on 80% of the pairs and scored on the other 20%.
struct PairedMiOptions {
  // 4,000 steps (also `sensorbench mi`'s default): at 1,000 the cheetah estimate of identical
  // images fell below that of a shifted view (results/mi/steps1000/), which an MI cannot do; at
  // 4,000 it is cheetah's largest again (on walker two neighbours tie with it: results/README).
  int steps = 4000, batch = 64;
  double lr = 1e-4, ema_decay = 0.99;
  int eval_permutations = 8;  // marginal draws averaged in the held-out score
  std::uint64_t seed = 0;
};
struct PairedMiEstimate {
  double bits = 0.0;            // held-out DV bound, mean over the permutations
  double bits_std = 0.0;        // its spread over the permutations
  double train_bits = 0.0;      // the training estimate, mean over the last 10% of steps
  long pairs = 0;
};
// a, b: uint8 images [N, H, W, 3], row i of both showing the same state.
PairedMiEstimate estimate_paired_mi(const torch::Tensor& a, const torch::Tensor& b, const PairedMiOptions& opt);

}  // namespace sb::baselines::disentangail
