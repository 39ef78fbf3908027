#include "baselines/common/heldout_demos.hpp"

#include <stdexcept>
#include <string>

namespace sb::baselines::common {

agents::Dataset split_heldout_demos(agents::Dataset& demos, int held) {
  const int episodes = static_cast<int>(demos.episodes.size());
  if (held <= 0 || held >= episodes)
    throw std::invalid_argument("config key 'agent.heldout_demos' must leave D at least one of the " + std::to_string(episodes) +
                                " demo episodes");
  agents::Dataset heldout = demos;
  heldout.episodes.erase(heldout.episodes.begin(), heldout.episodes.end() - held);
  demos.episodes.resize(episodes - held);
  return heldout;
}

std::pair<torch::Tensor, torch::Tensor> heldout_probe_positions(const agents::sac::Replay& heldout, const agents::sac::Replay& train, int count) {
  sim::Rng probe_rng(0x5eed);
  torch::Tensor h = heldout.sample_positions(count, probe_rng, 1);
  return {h, train.sample_positions(count, probe_rng, 1)};
}

}  // namespace sb::baselines::common
