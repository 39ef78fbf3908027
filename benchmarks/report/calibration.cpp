#include "benchmarks/report/calibration.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

namespace fs = std::filesystem;

namespace {

using Curve = std::map<long, double>;  // env step -> mean return

struct Reference {
  bool published;      // the published curve of `method`, or this suite's expert-view run of it
  std::string method;  // whose curve
  double target;       // NaN: a ratio without a target (the row's target and met stay empty)
};

// Which curves each trained method is held against, and how close it should come (a run whose
// directory names it otherwise, e.g. DisentanGAIL's image learner, gets its method's rows under
// the directory's name). DisentanGAIL gets a ratio against drq, the pixel SAC core, but no
// target: issue 16 sets none for it. V-MAIL has two: our dreamer (issue 16) and Dreamer v1's
// published curve (issue 18's goal: V-MAIL from the expert view >= 0.7x it).
const std::multimap<std::string, Reference>& references() {
  static const std::multimap<std::string, Reference> r = {
      {"dreamer", {true, "dreamer", 0.7}}, {"drq", {true, "drq", 0.7}},   {"vmail", {false, "dreamer", 0.7}},
      {"vmail", {true, "dreamer", 0.7}},   {"dadac", {false, "drq", 0.5}}, {"tpil", {false, "drq", 0.3}},
      {"disentangail", {false, "drq", NAN}}};
  return r;
}

}  // namespace

double interpolate_curve(const Curve& c, long step) {
  if (c.empty() || step < c.begin()->first || step > c.rbegin()->first) return NAN;
  const auto hi = c.lower_bound(step);
  if (hi->first == step) return hi->second;
  const auto lo = std::prev(hi);
  const double w = static_cast<double>(step - lo->first) / static_cast<double>(hi->first - lo->first);
  return lo->second + w * (hi->second - lo->second);
}

std::map<std::pair<std::string, std::string>, PublishedCurve> read_published_curves(const fs::path& file) {
  if (!fs::exists(file)) throw UsageError("no published curves at '" + file.string() + "'");
  std::map<std::pair<std::string, std::string>, PublishedCurve> out;
  const auto rows = read_csv(file);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    if (r.size() != 6) throw UsageError("'" + file.string() + "' line " + std::to_string(i + 1) + ": expected 6 columns");
    PublishedCurve& c = out[{r[0], r[1]}];
    c.points[std::stol(r[2])] = std::stod(r[3]);
    c.source = r[5];
    c.rows.push_back(r);
  }
  return out;
}

int write_calibration_report(const std::vector<RunRecord>& runs, const fs::path& published_curves, const fs::path& out) {
  // Ours: the expert-view runs, mean over seeds at each evaluation step they all share.
  std::map<std::pair<std::string, std::string>, std::map<long, std::pair<double, int>>> sums;
  std::map<std::pair<std::string, std::string>, int> seeds;
  std::map<std::string, std::string> trained;  // run name -> the method it trained
  for (const RunRecord& r : runs) {
    if (r.view != "d3a90e-45") continue;
    ++seeds[{r.env, r.method}];
    trained[r.method] = r.trained();
    for (const auto& e : r.evals) {
      auto& s = sums[{r.env, r.method}][e.env_step];
      s.first += e.return_mean, ++s.second;
    }
  }
  std::map<std::pair<std::string, std::string>, Curve> ours;
  for (const auto& [key, by_step] : sums)
    for (const auto& [step, s] : by_step)
      if (s.second == seeds[key]) ours[key][step] = s.first / s.second;

  std::map<std::pair<std::string, std::string>, Curve> published;
  const auto curves = read_published_curves(published_curves);
  for (const auto& [key, c] : curves) published[key] = c.points;

  std::string table = "env,method,env_step,ours_mean,published_mean,published_source,ratio,target_ratio,met\n";
  std::string points = "env,method,env_step,published_mean,seeds,source\n";
  int n = 0;
  std::set<std::pair<std::string, std::string>> points_written;  // a published curve's points once
  for (const char* env : {"walker", "cheetah"})
    for (auto mine = ours.begin(); mine != ours.end(); ++mine) {
      const std::string& method = mine->first.second;  // the run's name
      if (mine->first.first != env) continue;
      const auto [first, last_ref] = references().equal_range(trained.at(method));
      for (auto reference = first; reference != last_ref; ++reference) {
        const Reference& ref = reference->second;
        const auto& theirs_map = ref.published ? published : ours;
        const std::pair<std::string, std::string> curve{env, ref.method};
        const auto theirs = theirs_map.find(curve);
        if (theirs == theirs_map.end()) continue;
        const std::string source = ref.published ? curves.at(curve).source : "this suite: " + ref.method + " from the expert view";
        // The reference's steps inside our curve, and our last step.
        std::map<long, std::pair<double, double>> compared;
        for (const auto& [step, value] : theirs->second)
          if (!std::isnan(interpolate_curve(mine->second, step)) && step > 0) compared[step] = {interpolate_curve(mine->second, step), value};
        const long last = mine->second.rbegin()->first;
        if (!std::isnan(interpolate_curve(theirs->second, last))) compared[last] = {mine->second.at(last), interpolate_curve(theirs->second, last)};
        for (const auto& [step, pair] : compared) {
          const double ratio = pair.second != 0 ? pair.first / pair.second : NAN;
          const bool has_target = !std::isnan(ref.target);
          table += std::string(env) + "," + method + "," + std::to_string(step) + "," + f4(pair.first) + "," + f4(pair.second) + "," + source + "," +
                   f4(ratio) + "," + (has_target ? f4(ref.target) : "") + "," + (has_target ? (ratio >= ref.target ? "1" : "0") : "") + "\n";
          ++n;
        }
        if (ref.published && !compared.empty() && points_written.insert(curve).second)
          for (const auto& r : curves.at(curve).rows) points += r[0] + "," + r[1] + "," + r[2] + "," + r[3] + "," + r[4] + "," + r[5] + "\n";
      }
    }
  if (n == 0) return 0;
  write_file_atomic(out / "published.csv", table);
  write_file_atomic(out / "published-points.csv", points);
  return n;
}

}  // namespace sb::bench
