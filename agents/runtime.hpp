// Process-wide numerical runtime settings, kept out of the harness so that only agents/
// includes LibTorch.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <nlohmann/json.hpp>

namespace sb::agents {

// Intra-op threads for LibTorch and (through the shared libgomp) OpenBLAS.
void set_compute_threads(int threads);
int compute_threads();

// LibTorch's thread count set for a scope and put back at its end, so that a helper that runs
// single-threaded (recording demos, rendering) does not leave its caller on one thread.
class ScopedComputeThreads {
 public:
  explicit ScopedComputeThreads(int threads) : prev_(compute_threads()) { set_compute_threads(threads); }
  ~ScopedComputeThreads() { set_compute_threads(prev_); }
  ScopedComputeThreads(const ScopedComputeThreads&) = delete;
  ScopedComputeThreads& operator=(const ScopedComputeThreads&) = delete;

 private:
  int prev_;
};
// Returns the allocator's unused dirty pages to the system, when the process runs on jemalloc
// (the sensorbench binary links it with page decay off, for speed: deps.md P2b): without a purge
// now and then, the fragments a growing replay leaves between the updates' short-lived tensors
// are never given back, and a 100k-step run's resident set grew to the machine's 23 GB by 70k
// env steps. Returns false when there is no jemalloc (a no-op then).
bool release_free_memory();
// Seeds LibTorch's global CPU generator.
void seed_torch(std::uint64_t seed);
// LibTorch's global CPU generator seeded for a scope and put back at its end, so that what runs
// inside (an evaluation episode whose policy samples) draws the same numbers whatever ran
// before it in the process, and the caller's stream (training's) goes on as if it had not run.
class ScopedTorchSeed {
 public:
  explicit ScopedTorchSeed(std::uint64_t seed);
  ~ScopedTorchSeed();
  ScopedTorchSeed(const ScopedTorchSeed&) = delete;
  ScopedTorchSeed& operator=(const ScopedTorchSeed&) = delete;

 private:
  std::shared_ptr<void> saved_;  // the generator's state (a tensor; LibTorch stays out of this header)
};
// {"torch": "1.13.0", "blas": ..., "mkldnn": true, ...} for config.json.
nlohmann::json library_versions();
// ATEN_CPU_CAPABILITY as this process runs with it ("default" when unset: AVX2 in LibTorch 1.13).
std::string aten_cpu_kernels();

// Achieved GFLOP/s of an n x n x n matrix product on the current threads, in fp32 or bf16
// (`bf16`): the best of `reps` timed products after one warm-up. The roof a phase's own
// GFLOP/s is read against.
double gemm_peak_gflops(bool bf16, int n = 1024, int reps = 5);

// LibTorch's op-level profiler around a region: start, run, stop. The stop returns the `top`
// ops by self time (time inside the op less the ops it called), one JSON object each:
// {"op", "calls", "self_ms", "total_ms", "max_self_ms"}, summed over the region. max_self_ms is
// the longest single call's self time: it tells one stall from a steady cost (the profiler
// allocates its event list in blocks of 65,536, and the call that opens a block carries that
// stall). With `by_shapes` an op is told apart by its input shapes too (the op name then ends in
// them), to find which call of a common op (a cast, a product) costs.
void start_op_profile(bool by_shapes = false);
nlohmann::json stop_op_profile(int top);

}  // namespace sb::agents
