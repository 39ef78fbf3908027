// TPIL: third-person imitation learning (Stadie, Abbeel, Sutskever 2017) with a domain-confusion
// discriminator over frame pairs; see tpil.cpp.
#pragma once

#include "agents/learner.hpp"

namespace sb::baselines {

agents::MethodInfo tpil_method();

}  // namespace sb::baselines
