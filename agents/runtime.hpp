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

}  // namespace sb::agents
