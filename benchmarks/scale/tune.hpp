// Hyperparameter search for `sensorbench tune`: the search space (named parameters and their
// relaxation to a box), NLopt's derivative-free algorithms by name, and the trial cache. The
// search loop itself is in cmd_tune.cpp.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace sb::bench {

// One searched parameter. NLopt sees a box; `dims` coordinates of it belong to this parameter.
//  - eps0:      agent.eps0, searched as log10(eps0) in [log10 lo, log10 hi] (default [0.01, 2]).
//  - ensemble:  agent.ensemble = [N1, N2] from two coordinates x1 in [lo, hi] (default [1, 10])
//               and x2 in [0, 1]: N1 = round(x1), N2 = 1 + round(x2 (N1 - 1)), so every point of
//               the box is a valid 1 <= N2 <= N1 and every valid pair is reachable.
//  - agent.KEY: any numeric agent key, linear in [lo, hi] (":log" suffix: log10 scale); integer
//               keys are rounded.
struct TuneParam {
  enum class Kind { kEps0, kEnsemble, kKey };
  Kind kind = Kind::kKey;
  std::string name;  // "eps0", "ensemble" or the key path "agent.scale"
  double lo = 0, hi = 0;
  bool log_scale = false, integer = false;
  int dims() const { return kind == Kind::kEnsemble ? 2 : 1; }
};

// Parses "eps0,ensemble", "eps0=0.05:1", "ensemble=2:8", "agent.scale=0.1:2", "agent.lr=1e-4:1e-2:log"
// against the method's resolved config (each key must exist and be a number). Throws UsageError
// for unknown names, duplicates, empty lists and bad bounds.
std::vector<TuneParam> parse_tune_params(const std::string& list, const nlohmann::json& resolved);

struct TuneBox {
  std::vector<double> lower, upper, start;
};
// The box NLopt searches, starting at the config's current values where they lie inside it.
TuneBox tune_box(const std::vector<TuneParam>& params, const nlohmann::json& resolved);

// The relaxation of the ensemble sizes.
std::pair<int, int> ensemble_sizes(double x1, double x2);

// The --set lines for a point of the box, and its values ("eps0" -> 0.1, "N1" -> 5, ...): continuous
// values rounded to 4 significant digits, integers to whole numbers.
std::vector<std::string> tune_sets(const std::vector<TuneParam>& params, const std::vector<double>& x);
std::vector<std::pair<std::string, double>> tune_values(const std::vector<TuneParam>& params, const std::vector<double>& x);

// NLopt's derivative-free algorithms that `tune` accepts, by NLopt's names ("LN_SBPLX", ...).
const std::vector<std::string>& tune_algorithms();
// Throws UsageError naming the known algorithms.
void check_tune_algorithm(const std::string& name);

// The trial directory of a resolved config: trial-<16 hex digits of FNV-1a 64 over the config
// without run.threads>, so the same point (or a rerun of the same study) finds the same run.
std::string trial_name(const nlohmann::json& resolved);

// The objective of a finished run: the mean eval return over its last two evaluations after
// step 0 (the step-0 eval alone if there is no other). NaN when eval.csv has no rows.
double tune_objective(const std::filesystem::path& run_dir);

// Maximises `objective` over the box with NLopt's `algorithm` (at most `budget` evaluations,
// from box.start, initial steps a quarter of each range). Returns NLopt's stop reason
// ("MAXEVAL_REACHED", ...); an exception from the objective stops the search and is rethrown.
std::string nlopt_maximise(const std::string& algorithm, const TuneBox& box, int budget, unsigned long seed,
                           const std::function<double(const std::vector<double>&)>& objective, std::vector<double>& best_x, double& best_f);

}  // namespace sb::bench
