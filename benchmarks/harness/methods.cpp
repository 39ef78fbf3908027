#include "benchmarks/harness/methods.hpp"

#include "agents/sac/sac_env_reward.hpp"
#include "agents/sensor/sensor_agent.hpp"
#include "baselines/bc/bc.hpp"
#include "baselines/dadac/dadac.hpp"
#include "baselines/disentangail/disentangail.hpp"
#include "baselines/tpil/tpil.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/trivial_learner.hpp"

namespace sb::bench {

// One line per method. A new method lives in its own folder and adds its line here.
const std::vector<agents::MethodInfo>& methods() {
  static const std::vector<agents::MethodInfo> all = {
      agents::sensor_method(),
      agents::vmail_method(),
      agents::vmail_as_method(),
      agents::sensor_decoupled_method(),
      baselines::bc_method(),
      baselines::dadac_as_method(),
      baselines::dadac_method(),
      baselines::tpil_method(),
      baselines::disentangail_method(),
      agents::sac_state_method(),
      trivial_method(),
      // The true-reward controls (issue 16), appended: a method's plot colour follows its place here.
      agents::dreamer_method(),
      agents::drq_method(),
  };
  return all;
}

const agents::MethodInfo& find_method(const std::string& name) {
  std::string known;
  for (const auto& m : methods()) {
    if (m.name == name) return m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw UsageError("unknown method '" + name + "' (known: " + known + ")");
}

}  // namespace sb::bench
