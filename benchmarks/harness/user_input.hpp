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
// One camera parameter ("d", "a" or "e") moved away from the expert's (3, 90, -45) to each of
// `values` (empty: d 1 2 3 4 6 8, a 30 60 90 120 150, e -10 -25 -45 -60 -80), the rest kept
// (`mi`, `view-probe`). Throws UsageError for another parameter or a value outside the ranges.
struct ViewSweep {
  std::vector<double> values;
  std::vector<sim::Viewpoint> views;  // views[k] moves the parameter to values[k]
  std::string axis_label;             // e.g. "camera distance d (expert 3)"
};
ViewSweep view_sweep(const std::string& vary, const std::vector<double>& values);

// A random policy's action: uniform in [-1, 1] for each motor dimension, no camera motion.
sim::Action random_motor_action(sim::Rng& rng);

}  // namespace sb::bench
