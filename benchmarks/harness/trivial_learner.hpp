// `trivial`: a learner with no network, for testing the harness. It acts with a fixed-seed
// random policy nudged by a running mean of rewards, so its state changes with training and
// must be checkpointed like a real learner's.
#pragma once

#include "agents/learner.hpp"

namespace sb::bench {

agents::MethodInfo trivial_method();

}  // namespace sb::bench
