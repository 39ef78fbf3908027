// Behaviour cloning: the paper's BC baseline. SENSOR's conv encoder followed by three linear
// layers with tanh, regressing the expert's motor action from the expert-view image.
#pragma once

#include "agents/learner.hpp"

namespace sb::baselines {

agents::MethodInfo bc_method();

}  // namespace sb::baselines
