// DisentanGAIL (Cetin & Celiktutan, ICLR 2021): observational imitation across domains with
// a discriminator whose latent carries no information about the domain, enforced by two
// mutual-information constraints (expert demonstrations vs agent, and random-policy prior
// data of both views). The learner is SAC from the shared off-policy core, on the true
// proprioceptive state (agent.learner = "state", the authors' design: privileged) or on
// frame stacks ("pixels"). Fixed camera.
#pragma once

#include "agents/learner.hpp"

namespace sb::baselines {

agents::MethodInfo disentangail_method();

}  // namespace sb::baselines
