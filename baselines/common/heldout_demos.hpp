// Demos kept out of a discriminator's training (agent.heldout_demos of DA-DAC and TPIL), so
// that D's output on them tells a D that memorised its demos from one that rates unseen expert
// frames as expert. Torch types: include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <utility>

#include "agents/dataset.hpp"
#include "agents/sac/replay.hpp"

namespace sb::baselines::common {

// Moves the last `held` episodes of `demos` into the result. Throws std::invalid_argument
// naming agent.heldout_demos unless 0 < held < the number of episodes (D keeps at least one).
agents::Dataset split_heldout_demos(agents::Dataset& demos, int held);

// The probe's fixed positions (t >= 1) in the held-out and in the training demos, `count` each,
// from a generator of their own: the training stream stays what it is without the probe.
std::pair<torch::Tensor, torch::Tensor> heldout_probe_positions(const agents::sac::Replay& heldout, const agents::sac::Replay& train, int count);

}  // namespace sb::baselines::common
