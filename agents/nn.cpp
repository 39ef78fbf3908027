#include "agents/nn.hpp"

#include <fstream>

#include "agents/learner.hpp"

#include <ATen/CPUGeneratorImpl.h>

namespace sb::agents::nn {

namespace {
thread_local bool bf16_matmul = false;
// Products with fewer rows than this stay fp32 even in a bf16 scope: the casts around a small
// product cost more than the faster product saves (measured: the world model's 8-row filter steps).
constexpr long kBf16MinRows = 64;
bool use_bf16(const torch::Tensor& x) { return bf16_matmul && x.numel() / std::max<long>(1, x.size(-1)) >= kBf16MinRows; }
torch::Tensor bf16(const torch::Tensor& t) { return t.defined() ? t.to(torch::kBFloat16) : t; }
// One input row without autograd (acting): a matrix-vector product, ~4x faster than a 1-row
// matrix product on BLAS here.
bool single_row_inference(const torch::Tensor& x) { return x.dim() == 2 && x.size(0) == 1 && !torch::GradMode::is_enabled(); }
}  // namespace

Bf16MatmulScope::Bf16MatmulScope(bool on) : prev_(bf16_matmul) { bf16_matmul = on; }
Bf16MatmulScope::~Bf16MatmulScope() { bf16_matmul = prev_; }
bool Bf16MatmulScope::active() { return bf16_matmul; }

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (x.scalar_type() == torch::kBFloat16) return torch::nn::functional::linear(x, bf16(w), bf16(b));  // inside a bf16 chain
  if (use_bf16(x)) return torch::nn::functional::linear(bf16(x), bf16(w), bf16(b)).to(torch::kFloat);
  if (single_row_inference(x)) return (b.defined() ? torch::addmv(b, w, x[0]) : torch::mv(w, x[0])).unsqueeze(0);
  return torch::nn::functional::linear(x, w, b);
}

torch::Tensor baddbmm(const torch::Tensor& bias, const torch::Tensor& x, const torch::Tensor& w) {
  if (x.scalar_type() == torch::kBFloat16) return torch::baddbmm(bf16(bias), x, bf16(w));
  if (!use_bf16(x)) return torch::baddbmm(bias, x, w);
  return torch::baddbmm(bf16(bias), bf16(x), bf16(w));  // bf16 out: the caller's chain goes on in bf16
}

namespace {
struct ContiguousGradElu : torch::autograd::Function<ContiguousGradElu> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x) {
    ctx->save_for_backward({x});
    return torch::elu(x);
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::variable_list grad) {
    const torch::Tensor x = ctx->get_saved_variables()[0];
    // torch::elu's own derivative (is_result = false, from the input), so values are bit-identical;
    // with create_graph this is recorded and differentiated as LibTorch differentiates it.
    return {at::elu_backward(grad[0].contiguous(), 1.0, 1, 1, /*is_result=*/false, x)};
  }
};
}  // namespace

torch::Tensor elu(const torch::Tensor& x) {
  if (!x.requires_grad() || !torch::GradMode::is_enabled()) return torch::elu(x);
  return ContiguousGradElu::apply(x);
}

torch::Tensor mlp_forward(const torch::nn::Sequential& net, torch::Tensor x) {
  // In a bf16 scope the whole chain runs in bf16 (one cast in, one out), as autocast would.
  const bool chain = use_bf16(x);
  if (chain) x = x.to(torch::kBFloat16);
  for (const auto& m : net->children()) {
    if (const auto* l = m->as<torch::nn::Linear>()) x = linear(x, l->weight, l->bias);
    else if (m->as<torch::nn::ELU>()) x = nn::elu(x);
    else if (m->as<torch::nn::ReLU>()) x = torch::relu(x);
    else if (m->as<torch::nn::Tanh>()) x = torch::tanh(x);
    else throw std::logic_error("mlp_forward: unexpected module " + m->name());
  }
  return chain ? x.to(torch::kFloat) : x;
}

torch::nn::Sequential mlp(int in, const std::vector<int>& hidden, int out, Act act) {
  torch::nn::Sequential seq;
  int width = in;
  for (int h : hidden) {
    seq->push_back(torch::nn::Linear(width, h));
    switch (act) {
      case Act::kReLU: seq->push_back(torch::nn::ReLU()); break;
      case Act::kELU: seq->push_back(torch::nn::ELU()); break;
      case Act::kTanh: seq->push_back(torch::nn::Tanh()); break;
    }
    width = h;
  }
  seq->push_back(torch::nn::Linear(width, out));
  return seq;
}

torch::Tensor image_tensor(const sim::Image& img) {
  return torch::from_blob(const_cast<std::uint8_t*>(img.rgb.data()), {img.height, img.width, 3}, torch::kUInt8).clone();
}

void soft_update(torch::nn::Module& target, const torch::nn::Module& source, double tau) {
  torch::NoGradGuard no_grad;
  const auto src = source.parameters();
  auto dst = target.parameters();
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i].mul_(1.0 - tau).add_(src[i], tau);
}

void hard_update(torch::nn::Module& target, const torch::nn::Module& source) { soft_update(target, source, 1.0); }

void save_tensors(const std::filesystem::path& file, const std::map<std::string, torch::Tensor>& tensors) {
  torch::serialize::OutputArchive archive;
  for (const auto& [key, t] : tensors) archive.write(key, t);
  save_archive_atomic(archive, file);
}

void write_file_checked(const std::filesystem::path& file, const std::string& bytes) {
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw StorageError("cannot write '" + file.string() + "' (disk full or file too large?)");
    }
  }
  std::filesystem::rename(tmp, file);
}

void save_archive_atomic(torch::serialize::OutputArchive& archive, const std::filesystem::path& file) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_file_checked(file, bytes.str());
}

std::map<std::string, torch::Tensor> load_tensors(const std::filesystem::path& file, const std::vector<std::string>& keys,
                                                  const std::vector<std::string>& optional_keys) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  std::map<std::string, torch::Tensor> out;
  for (const auto& key : keys) {
    torch::Tensor t;
    archive.read(key, t);
    out[key] = t;
  }
  for (const auto& key : optional_keys) {
    torch::Tensor t;
    if (archive.try_read(key, t)) out[key] = t;
  }
  return out;
}

torch::Tensor rng_state_tensor(const sim::Rng& rng) {
  const auto s = rng.state();
  torch::Tensor t = torch::empty({4}, torch::kInt64);
  for (int i = 0; i < 4; ++i) t[i] = static_cast<std::int64_t>(s[i]);
  return t;
}

void restore_rng(sim::Rng& rng, const torch::Tensor& state) {
  std::array<std::uint64_t, 4> s{};
  for (int i = 0; i < 4; ++i) s[i] = static_cast<std::uint64_t>(state[i].item<std::int64_t>());
  rng.set_state(s);
}

torch::Tensor torch_rng_state() { return at::detail::getDefaultCPUGenerator().get_state(); }

void restore_torch_rng(const torch::Tensor& state) {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  gen.set_state(state);
}

}  // namespace sb::agents::nn
