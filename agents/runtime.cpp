#include "agents/runtime.hpp"

#include <torch/torch.h>

#include <BulletCollision/btBulletCollisionCommon.h>

namespace sb::agents {

void set_compute_threads(int threads) {
  torch::set_num_threads(std::max(1, threads));
}

int compute_threads() { return torch::get_num_threads(); }

void seed_torch(std::uint64_t seed) { torch::manual_seed(seed); }

nlohmann::json library_versions() {
  return {{"torch", TORCH_VERSION},
          {"mkldnn_enabled", at::globalContext().userEnabledMkldnn()},
          {"threads", torch::get_num_threads()},
          {"bullet", BT_BULLET_VERSION}};
}

}  // namespace sb::agents
