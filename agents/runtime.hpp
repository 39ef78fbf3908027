// Process-wide numerical runtime settings, kept out of the harness so that only agents/
// includes LibTorch.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace sb::agents {

// Intra-op threads for LibTorch and (through the shared libgomp) OpenBLAS.
void set_compute_threads(int threads);
int compute_threads();
// Seeds LibTorch's global CPU generator.
void seed_torch(std::uint64_t seed);
// {"torch": "1.13.0", "blas": ..., "mkldnn": true, ...} for config.json.
nlohmann::json library_versions();

// Achieved GFLOP/s of an n x n x n matrix product on the current threads, in fp32 or bf16
// (`bf16`): the best of `reps` timed products after one warm-up. The roof a phase's own
// GFLOP/s is read against.
double gemm_peak_gflops(bool bf16, int n = 1024, int reps = 5);

// LibTorch's op-level profiler around a region: start, run, stop. The stop returns the `top`
// ops by self time (time inside the op less the ops it called), one JSON object each:
// {"op", "calls", "self_ms", "total_ms"}, summed over the region.
void start_op_profile();
nlohmann::json stop_op_profile(int top);

}  // namespace sb::agents
