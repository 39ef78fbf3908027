// Small helpers shared by the subcommands: validated env and viewpoint options.
#pragma once

#include <string>
#include <vector>

#include "sim/env.hpp"
#include "sim/viewpoint.hpp"

namespace sb::bench {

// Splits at `sep`, keeping empty parts ("a::b" is {"a", "", "b"}) so malformed strings stay visible.
std::vector<std::string> split(const std::string& s, char sep);
// Option values that may be comma-separated and repeated ("walker,cheetah" or --envs twice),
// flattened, empty parts dropped.
std::vector<std::string> split_lists(const std::vector<std::string>& items);

std::string checked_env(const std::string& env);            // throws UsageError for unknown envs
sim::Viewpoint checked_view(const std::string& spec);
// A camera pose for people to read: "(d 2.06, a 149.93, e -9.93)" (2 decimals; specs and paths use
// sim::format_viewpoint, which round-trips exactly).
std::string viewpoint_text(const sim::Viewpoint& v);       // throws UsageError for bad specs
// A random policy's action: uniform in [-1, 1] for each motor dimension, no camera motion.
sim::Action random_motor_action(sim::Rng& rng);

}  // namespace sb::bench
