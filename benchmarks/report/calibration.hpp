// Issue 16's calibration table: each learner from the expert view held against a reference
// curve at equal env steps, so that a low number can be told apart from a broken learner.
//
// published.csv: env, method, env_step, ours_mean, published_mean, published_source, ratio,
// target_ratio, met. References: dreamer against the official Dreamer v1 curve and drq against
// DrQ-v2's (benchmarks/report/published_curves.csv, written by scripts/extract-published-curves.py
// from the papers' score files), and the imitation learners against this suite's own controls:
// vmail against dreamer (target 0.7), dadac against drq (0.5), tpil against drq (0.3); the
// controls' targets are 0.7. Rows at the reference's steps that lie inside our curve (ours
// interpolated linearly between evaluations) and at our last evaluation (the reference
// interpolated), for every (env, method) with a finished expert-view run and a reference.
// ours_mean is the mean over seeds of each evaluation's mean return. Four decimals; fixed order
// (walker before cheetah, then method, then env step), so regenerating gives identical bytes.
// published-points.csv: the reference points the table used, with their sources.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "benchmarks/report/report.hpp"

namespace sb::bench {

// One curve of published_curves.csv (env, method, env_step, published_mean, seeds, source): env
// step -> mean return, its source, and its rows as read.
struct PublishedCurve {
  std::map<long, double> points;
  std::string source;
  std::vector<std::vector<std::string>> rows;
};
// Keyed by (env, method); a usage error for a missing file or a malformed line.
std::map<std::pair<std::string, std::string>, PublishedCurve> read_published_curves(const std::filesystem::path& file);

// Linear interpolation inside the curve's steps; NaN outside.
double interpolate_curve(const std::map<long, double>& curve, long step);

// Writes both files into `out` when at least one row exists; returns the number of rows.
int write_calibration_report(const std::vector<RunRecord>& runs, const std::filesystem::path& published_curves, const std::filesystem::path& out);

}  // namespace sb::bench
