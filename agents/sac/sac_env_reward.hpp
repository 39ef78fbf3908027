// Soft Actor-Critic on the env's own reward, on the suite's one SAC core (sac_core.hpp):
//   sac-state  from proprioception: the expert learner (privileged, no images);
//   drq        from pixels, DrQ's random shift and frame stack: the true-reward control of the
//              pixel baselines (DA-DAC's core without the discriminator), fixed camera.
#pragma once

#include "agents/learner.hpp"

namespace sb::agents {

MethodInfo sac_state_method();
MethodInfo drq_method();

}  // namespace sb::agents
