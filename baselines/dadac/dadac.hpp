// DA-DAC-AS and DA-DAC: data-augmented Discriminator-Actor-Critic from pixels (Kostrikov et al.
// 2019, in the DrQ-v2 pixel form of ROT's dac.py), on the shared SAC core. `dadac-as` also
// outputs the 3 camera actions; `dadac` keeps the camera at the start view.
#pragma once

#include "agents/learner.hpp"

namespace sb::baselines {

agents::MethodInfo dadac_as_method();
agents::MethodInfo dadac_method();

}  // namespace sb::baselines
