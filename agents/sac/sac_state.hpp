// Soft Actor-Critic on proprioceptive states: the expert learner (Haarnoja et al. 2018, with
// learned entropy temperature), in the CleanRL layout: one readable file.
#pragma once

#include "agents/learner.hpp"

namespace sb::agents {

MethodInfo sac_state_method();

}  // namespace sb::agents
