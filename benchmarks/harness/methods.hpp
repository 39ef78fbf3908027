// The method registry: every learner the harness can run, by name.
#pragma once

#include <string>
#include <vector>

#include "agents/learner.hpp"

namespace sb::bench {

const std::vector<agents::MethodInfo>& methods();
// Throws UsageError naming the known methods.
const agents::MethodInfo& find_method(const std::string& name);

}  // namespace sb::bench
