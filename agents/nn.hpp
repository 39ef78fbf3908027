// Small LibTorch building blocks shared by the agents. Include only from .cpp files: the
// torch headers cost ~17 s per translation unit (deps.md P7).
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <sstream>
#include <map>
#include <string>
#include <vector>

#include "sim/image.hpp"
#include "sim/rng.hpp"

namespace sb::agents::nn {

enum class Act { kReLU, kELU, kTanh };

// Linear layers with `act` between them (none after the last).
torch::nn::Sequential mlp(int in, const std::vector<int>& hidden, int out, Act act);

// Mixed precision for dense layers: inside a Bf16MatmulScope(true) on this thread, linear(),
// baddbmm(), mlp_forward() and the modules built on them compute products of >= 64 rows in
// bfloat16 (fp32 accumulation; parameters, the optimiser, recurrent states and losses stay fp32;
// an MLP's hidden activations are bf16 inside the chain, as under autocast). Scopes nest; the
// default is fp32. Outside autograd, a one-row linear() is a matrix-vector product (acting).
class Bf16MatmulScope {
 public:
  explicit Bf16MatmulScope(bool on);
  ~Bf16MatmulScope();
  Bf16MatmulScope(const Bf16MatmulScope&) = delete;
  Bf16MatmulScope& operator=(const Bf16MatmulScope&) = delete;
  static bool active();

 private:
  bool prev_;
};

// x W^T + b (W [out, in]), in the precision of the current scope; an undefined b is no bias.
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);
// bias + x W (batched, W [n, in, out]), the same way, but a bf16 product returns bf16 (a layer
// of a chain that the caller converts back at its end).
torch::Tensor baddbmm(const torch::Tensor& bias, const torch::Tensor& x, const torch::Tensor& w);
// Runs an mlp() Sequential (Linear and activation modules) with its Linear layers through linear().
torch::Tensor mlp_forward(const torch::nn::Sequential& net, torch::Tensor x);

// ELU with the same values and gradients (first and second order) as torch::elu, but its backward
// makes the incoming gradient contiguous first. In the double backward of a gradient penalty the
// gradients reaching ELU arrive transposed, and LibTorch's elu_backward on a strided operand runs
// 8-30x slower than on a contiguous one (bench-train --profile-shapes: D's [3x3000x200]
// elu_backward calls took 58 ms of a 460 ms small iteration).
torch::Tensor elu(const torch::Tensor& x);

// A rendered image as a uint8 tensor [H, W, 3] (a copy: the image may go away).
torch::Tensor image_tensor(const sim::Image& image);

// Polyak averaging: target <- (1 - tau) target + tau source.
void soft_update(torch::nn::Module& target, const torch::nn::Module& source, double tau);
void hard_update(torch::nn::Module& target, const torch::nn::Module& source);

// Named tensors in one file (checkpoint side data: counters, RNG states, replay arrays).
void save_tensors(const std::filesystem::path& file, const std::map<std::string, torch::Tensor>& tensors);
std::map<std::string, torch::Tensor> load_tensors(const std::filesystem::path& file, const std::vector<std::string>& keys,
                                                  const std::vector<std::string>& optional_keys = {});

torch::Tensor rng_state_tensor(const sim::Rng& rng);
void restore_rng(sim::Rng& rng, const torch::Tensor& state);
// LibTorch's global CPU generator (dropout, sampling) as a tensor, and back.
torch::Tensor torch_rng_state();
void restore_torch_rng(const torch::Tensor& state);

// Writes `bytes` to `file` through a temporary sibling, then renames it into place; a write
// that fails part-way (a full disk, a file-size limit) removes the temporary file and throws
// agents::StorageError naming `file`.
void write_file_checked(const std::filesystem::path& file, const std::string& bytes);

// Writes a module or optimiser through a temporary file, then renames it into place. The
// archive is built in memory first: LibTorch's file writer aborts the process (it throws from a
// destructor) when the disk fills, an in-memory one cannot fail that way.
template <typename T>
void save_atomic(const T& object, const std::filesystem::path& file) {
  std::ostringstream bytes;
  torch::save(object, bytes);
  write_file_checked(file, bytes.str());
}
// The same for an archive.
void save_archive_atomic(torch::serialize::OutputArchive& archive, const std::filesystem::path& file);

}  // namespace sb::agents::nn
