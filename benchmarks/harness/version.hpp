// What a binary is: the commit it was built from (not the source tree's HEAD at run time, so
// a binary pinned to a commit for a campaign says so in every config.json) and its libraries.
#pragma once

#include <string>

namespace sb::bench {

// "abc1234", "abc1234-dirty" (built from a tree with changes) or "unknown" (no git).
std::string build_commit();
// `sensorbench --version`: the commit line, then the library versions.
std::string version_text();

}  // namespace sb::bench
