// SENSOR (Huang et al., ICML 2024) and its model-based relatives as one agent with switches:
//   sensor            active sensing, separate motor/sensor actors, D-(5,3), eps0 = 0.1
//   vmail             fixed camera, one actor, one discriminator, plain D reward (V-MAIL)
//   vmail-as          V-MAIL with camera actions from its single actor
//   sensor-decoupled  SENSOR with two RSSMs (motor, sensor) and a joint decoder
//   dreamer           Dreamer v1 on the env's reward (a reward head instead of discriminators):
//                     the family's true-reward control, fixed camera
#pragma once

#include <map>
#include <string>
#include <vector>

#include "agents/learner.hpp"

namespace sb::agents {

MethodInfo sensor_method();
MethodInfo vmail_method();
MethodInfo vmail_as_method();
MethodInfo sensor_decoupled_method();
MethodInfo dreamer_method();

// Test support: for an agent built from `ctx` and fed synthetic episodes, which parameter
// groups (encoder, rssm, decoder, policy, critic, discriminator) get a non-zero gradient
// from each loss (world_model, discriminator, actor, critic) of one iteration.
std::map<std::string, std::map<std::string, bool>> sensor_gradient_reach(const LearnerContext& ctx);
// Test support: the train.csv scalars of each of `iterations` updates on synthetic episodes.
std::vector<Scalars> sensor_iterations(const LearnerContext& ctx, int iterations);
// Test support: max |critic - target critic| over the weights after `iterations` updates on
// synthetic episodes (-1 when agent.target_critic_every = 0).
double sensor_target_critic_gap(const LearnerContext& ctx, int iterations);
// Test support: discriminator_scores of one bright (expert-like) and one dark (agent-like)
// episode of `length` steps, after `iterations` updates on bright expert and dark agent
// episodes; and imagined_discriminator_scores of the bright one with no camera move and every
// start (drawn with the same seed as a second expert_like, `real_again`) and with three d moves
// from every other start.
struct ScoreSeparation {
  std::vector<double> expert_like, agent_like, real_again, imagined_still, imagined_moved;
};
ScoreSeparation sensor_score_separation(const LearnerContext& ctx, int iterations, int length);

}  // namespace sb::agents
