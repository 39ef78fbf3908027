#include "agents/runtime.hpp"

#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <mutex>

#include <BulletCollision/btBulletCollisionCommon.h>

namespace sb::agents {

void set_compute_threads(int threads) {
  torch::set_num_threads(std::max(1, threads));
}

int compute_threads() { return torch::get_num_threads(); }

bool release_free_memory() {
  // Looked up at run time: agents/ does not link jemalloc, only the binary does.
  using Mallctl = int (*)(const char*, void*, std::size_t*, void*, std::size_t);
  static const auto mallctl = reinterpret_cast<Mallctl>(::dlsym(RTLD_DEFAULT, "mallctl"));
  if (!mallctl) return false;
  return mallctl("arena.4096.purge", nullptr, nullptr, nullptr, 0) == 0;  // 4096 = MALLCTL_ARENAS_ALL
}

void seed_torch(std::uint64_t seed) { torch::manual_seed(seed); }

ScopedTorchSeed::ScopedTorchSeed(std::uint64_t seed) {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  saved_ = std::make_shared<at::Tensor>(gen.get_state());
  gen.set_current_seed(seed);
}

ScopedTorchSeed::~ScopedTorchSeed() {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(*std::static_pointer_cast<at::Tensor>(saved_));
}

// The vector width of ATen's elementwise kernels, as ATEN_CPU_CAPABILITY asks for it (main()
// opts into avx512 where the CPU has it; unset, LibTorch 1.13 picks avx2): results differ from
// an avx2 run in the last bits, so a run records which it used. (LibTorch does not export its
// own get_cpu_capability.)
std::string aten_cpu_kernels() {
  const char* v = std::getenv("ATEN_CPU_CAPABILITY");
  return v && *v ? v : "default";
}

nlohmann::json library_versions() {
  return {{"torch", TORCH_VERSION},
          {"aten_cpu_kernels", aten_cpu_kernels()},
          {"mkldnn_enabled", at::globalContext().userEnabledMkldnn()},
          {"threads", torch::get_num_threads()},
          {"bullet", BT_BULLET_VERSION}};
}

double gemm_peak_gflops(bool bf16, int n, int reps) {
  torch::NoGradGuard no_grad;
  const auto dtype = bf16 ? torch::kBFloat16 : torch::kFloat;
  const torch::Tensor a = torch::randn({n, n}).to(dtype), b = torch::randn({n, n}).to(dtype);
  torch::Tensor c = torch::mm(a, b);  // warm-up: kernel selection, page faults
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    c = torch::mm(a, b);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 2.0 * n * n * n / best / 1e9;
}

namespace prof = torch::autograd::profiler;

namespace {
bool profile_by_shapes = false;
std::string shapes_text(const std::vector<std::vector<int64_t>>& shapes) {
  std::string s;
  for (const auto& shape : shapes) {
    s += " [";
    for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? "x" : "") + std::to_string(shape[i]);
    s += "]";
  }
  return s;
}
}  // namespace

void start_op_profile(bool by_shapes) {
  profile_by_shapes = by_shapes;
  prof::enableProfilerLegacy(torch::profiler::impl::ProfilerConfig(torch::profiler::impl::ProfilerState::CPU, by_shapes));
}

nlohmann::json stop_op_profile(int top) {
  const prof::thread_event_lists lists = prof::disableProfilerLegacy();
  struct Agg {
    long calls = 0;
    double self_us = 0, total_us = 0, max_self_us = 0;
  };
  std::map<std::string, Agg> agg;
  for (const auto& events : lists) {
    struct Open {
      const prof::LegacyEvent* push;
      double child_us;
    };
    std::vector<Open> stack;
    for (const auto& e : events) {
      if (e.kind() == prof::EventKind::PushRange) {
        stack.push_back({&e, 0.0});
      } else if (e.kind() == prof::EventKind::PopRange && !stack.empty()) {
        const Open open = stack.back();
        stack.pop_back();
        const double us = open.push->cpuElapsedUs(e);
        Agg& a = agg[profile_by_shapes ? open.push->name() + shapes_text(open.push->shapes()) : std::string(open.push->name())];
        ++a.calls;
        a.total_us += us;
        a.self_us += us - open.child_us;
        a.max_self_us = std::max(a.max_self_us, us - open.child_us);
        if (!stack.empty()) stack.back().child_us += us;
      }
    }
  }
  std::vector<std::pair<std::string, Agg>> rows(agg.begin(), agg.end());
  std::sort(rows.begin(), rows.end(), [](const auto& x, const auto& y) { return x.second.self_us > y.second.self_us; });
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < std::min<int>(top, static_cast<int>(rows.size())); ++i)
    out.push_back({{"op", rows[i].first}, {"calls", rows[i].second.calls}, {"self_ms", rows[i].second.self_us / 1e3},
                   {"total_ms", rows[i].second.total_us / 1e3}, {"max_self_ms", rows[i].second.max_self_us / 1e3}});
  return out;
}

}  // namespace sb::agents
