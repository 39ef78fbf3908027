#include "benchmarks/cli_common.hpp"

#include <stdexcept>

#include "benchmarks/cli_error.hpp"

namespace sb::bench {

std::string checked_env(const std::string& env) {
  try {
    sim::make_task(env);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return env;
}

sim::Viewpoint checked_view(const std::string& spec) {
  try {
    return sim::parse_viewpoint(spec);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

sim::Action random_motor_action(sim::Rng& rng) {
  sim::Action a;
  for (double& m : a.motor) m = rng.uniform(-1.0, 1.0);
  return a;
}

}  // namespace sb::bench
