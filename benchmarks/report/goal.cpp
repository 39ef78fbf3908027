#include "benchmarks/report/goal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/stats.hpp"
#include "benchmarks/report/calibration.hpp"
#include "benchmarks/report/statistics.hpp"
#include "sim/viewpoint.hpp"

namespace sb::bench {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Seeds = std::vector<std::vector<double>>;  // one entry per seed: its values

// Every seed's values in one list.
std::vector<double> flatten(const Seeds& seeds) {
  std::vector<double> all;
  for (const auto& s : seeds) all.insert(all.end(), s.begin(), s.end());
  return all;
}

// The runs of one (env, method, start view).
struct Group {
  std::string method, view, label;
  std::vector<const RunRecord*> runs;
  long steps() const {
    long s = std::numeric_limits<long>::max();
    for (const RunRecord* r : runs) s = std::min(s, r->evals.back().env_step);
    return s;
  }
  // Each seed's final-eval episode returns (its eval mean where a run predates eval_episodes.csv).
  Seeds returns() const {
    Seeds out;
    for (const RunRecord* r : runs) out.push_back(r->final_episodes.empty() ? std::vector<double>{r->evals.back().return_mean} : r->final_episodes);
    return out;
  }
  // Every evaluation of the last third of training, all seeds.
  std::vector<double> late_returns() const {
    std::vector<double> out;
    for (const RunRecord* r : runs) {
      const auto v = sb::bench::late_returns(*r);
      out.insert(out.end(), v.begin(), v.end());
    }
    return out;
  }
  // Each seed's final camera error over its start error.
  Seeds camera_ratios() const {
    Seeds out;
    for (const RunRecord* r : runs) out.push_back({r->evals.back().view_error_final / r->evals.back().view_error_start});
    return out;
  }
  std::string name() const { return method + " " + view + " (" + label + ")"; }
};

Group group_of(const std::vector<RunRecord>& runs, const std::string& env, const std::string& method, const char* label) {
  Group g{method, sim::format_viewpoint(sim::parse_viewpoint(label)), label, {}};
  g.label[0] = static_cast<char>(std::toupper(g.label[0]));
  for (const RunRecord& r : runs)
    if (r.env == env && r.method == method && r.view == g.view && !r.evals.empty()) g.runs.push_back(&r);
  return g;
}

struct Row {
  std::string claim, subject, reference, comparison;
  double target = kNaN;
  int seeds = 0, reference_seeds = 0;
  long env_steps = 0;
  double value = kNaN;
  double late_value = kNaN;  // the same ratio over the last third of training (return ratios only)
  Interval ci{};
  bool has_interval = false;
  std::string note{};
};

// A CSV field: commas become semicolons.
std::string field(std::string s) {
  std::replace(s.begin(), s.end(), ',', ';');
  return s;
}

bool holds(double x, const std::string& comparison, double target) {
  if (std::isnan(x)) return false;
  if (comparison == ">=") return x >= target;
  if (comparison == ">") return x > target;
  if (comparison == "<=") return x <= target;
  return x < target;
}

// The bootstrap interval of `stat` over `groups` when every group has 2+ seeds; the note says why not.
void add_interval(Row& row, const std::vector<Seeds>& groups, const GroupStatistic& stat) {
  int fewest = std::numeric_limits<int>::max();
  for (const auto& g : groups) fewest = std::min(fewest, static_cast<int>(g.size()));
  if (fewest < 2) {
    row.note = "no interval: 1 seed" + std::string(groups.size() > 1 ? " in a group" : "");
    return;
  }
  row.ci = stratified_bootstrap(groups, stat);
  row.has_interval = true;
  row.note = "95% stratified bootstrap over the seeds";
}

// subject's mean return over reference's.
Row return_ratio(const std::string& claim, const Group& subject, const Group& reference, const std::string& comparison, double target) {
  Row row{.claim = claim, .subject = subject.name(), .reference = reference.name(), .comparison = comparison, .target = target};
  row.seeds = static_cast<int>(subject.runs.size()), row.reference_seeds = static_cast<int>(reference.runs.size());
  if (subject.runs.empty() || reference.runs.empty()) {
    row.note = "missing: " + std::string(subject.runs.empty() ? subject.name() : "") +
               (subject.runs.empty() && reference.runs.empty() ? " and " : "") + (reference.runs.empty() ? reference.name() : "");
    return row;
  }
  row.env_steps = std::min(subject.steps(), reference.steps());
  const GroupStatistic ratio = [](const std::vector<std::vector<double>>& pooled) { return mean(pooled[0]) / mean(pooled[1]); };
  std::vector<Seeds> groups = {subject.returns(), reference.returns()};
  row.value = ratio({flatten(groups[0]), flatten(groups[1])});
  add_interval(row, groups, ratio);
  row.late_value = mean(subject.late_returns()) / mean(reference.late_returns());
  if (subject.steps() != reference.steps())
    row.note += "; env steps differ: " + std::to_string(subject.steps()) + " against " + std::to_string(reference.steps());
  return row;
}

Row camera_ratio(const Group& subject) {
  Row row{.claim = "sensor_camera_error_ratio", .subject = subject.name(), .reference = "its start error", .comparison = "<", .target = 0.10};
  row.seeds = row.reference_seeds = static_cast<int>(subject.runs.size());
  if (subject.runs.empty()) {
    row.note = "missing: " + subject.name();
    return row;
  }
  row.env_steps = subject.steps();
  const GroupStatistic stat = [](const std::vector<std::vector<double>>& pooled) { return mean(pooled[0]); };
  const Seeds ratios = subject.camera_ratios();  // one value per seed
  row.value = stat({flatten(ratios)});
  add_interval(row, {ratios}, stat);
  return row;
}

Row versus_published(const Group& subject, const std::map<std::pair<std::string, std::string>, PublishedCurve>& curves, const std::string& env) {
  Row row{.claim = "vmail_vs_dreamer_v1", .subject = subject.name(), .reference = "Dreamer v1 (published)", .comparison = ">=", .target = 0.70};
  row.seeds = static_cast<int>(subject.runs.size());
  const auto curve = curves.find({env, "dreamer"});
  if (curve == curves.end()) {
    row.note = "no published dreamer curve for " + env;
    return row;
  }
  row.reference = "Dreamer v1: " + curve->second.source;
  if (subject.runs.empty()) {
    row.note = "missing: " + subject.name();
    return row;
  }
  row.env_steps = subject.steps();
  const double published = interpolate_curve(curve->second.points, row.env_steps);
  if (std::isnan(published)) {
    row.note = "the published curve does not reach " + std::to_string(row.env_steps) + " env steps";
    return row;
  }
  const GroupStatistic ratio = [published](const std::vector<std::vector<double>>& pooled) { return mean(pooled[0]) / published; };
  const Seeds returns = subject.returns();
  row.value = ratio({flatten(returns)});
  add_interval(row, {returns}, ratio);
  row.note += "; published mean " + f4(published) + " interpolated at " + std::to_string(row.env_steps);
  return row;
}

}  // namespace

int write_goal_report(const std::vector<RunRecord>& runs, const fs::path& published_curves, const fs::path& out) {
  std::set<std::string> envs;
  for (const RunRecord& r : runs)
    if (r.method == "sensor" || r.method == "vmail") envs.insert(r.env);
  if (envs.empty()) return 0;
  const auto curves = read_published_curves(published_curves);
  std::string csv = "env,claim,subject,reference,comparison,target,seeds,reference_seeds,env_steps,value,ci_low,ci_high,met,ci_clears,note,late_value\n";
  int n = 0;
  for (const std::string env : {"walker", "cheetah"}) {
    if (!envs.count(env)) continue;
    const Group vmail_expert = group_of(runs, env, "vmail", "expert");
    std::vector<Row> rows;
    for (const char* label : {"easy", "medium", "hard"})
      rows.push_back(return_ratio("sensor_return_ratio", group_of(runs, env, "sensor", label), vmail_expert, ">=", 0.85));
    for (const char* label : {"medium", "hard"})
      rows.push_back(return_ratio("vmail_return_ratio", group_of(runs, env, "vmail", label), vmail_expert, "<=", 0.35));
    for (const char* label : {"easy", "medium", "hard"}) rows.push_back(camera_ratio(group_of(runs, env, "sensor", label)));
    rows.push_back(versus_published(vmail_expert, curves, env));
    // Not a target of the issue's, but the paper's contrast in Table 1, so that README's claim
    // "SENSOR beats V-MAIL from a shifted view" has an interval too.
    for (const char* label : {"easy", "medium", "hard"})
      rows.push_back(return_ratio("sensor_over_vmail", group_of(runs, env, "sensor", label), group_of(runs, env, "vmail", label), ">", 1.0));
    for (const Row& r : rows) {
      const bool measured = !std::isnan(r.value);
      const bool clears = r.has_interval && (r.comparison[0] == '>' ? holds(r.ci.low, r.comparison, r.target) : holds(r.ci.high, r.comparison, r.target));
      csv += env + "," + r.claim + "," + field(r.subject) + "," + field(r.reference) + "," + r.comparison + "," + f4(r.target) + "," + std::to_string(r.seeds) + "," +
             std::to_string(r.reference_seeds) + "," + (measured ? std::to_string(r.env_steps) : "") + "," + f4(r.value) + "," +
             (r.has_interval ? f4(r.ci.low) : "") + "," + (r.has_interval ? f4(r.ci.high) : "") + "," +
             (measured ? (holds(r.value, r.comparison, r.target) ? "1" : "0") : "") + "," + (r.has_interval ? (clears ? "1" : "0") : "") + "," + field(r.note) +
             "," + (std::isnan(r.late_value) ? "" : f4(r.late_value)) + "\n";
      ++n;
    }
  }
  write_file_atomic(out / "goal.csv", csv);
  return n;
}

}  // namespace sb::bench
