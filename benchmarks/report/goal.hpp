// Issue 18's goal (item 7), measured on a report's finished runs: goal.csv.
//
// One row per claim and start view, per env that has a sensor or vmail run (walker first):
//   sensor_return_ratio        SENSOR from Easy, Medium, Hard over V-MAIL from Expert   >= 0.85
//   vmail_return_ratio         V-MAIL from Medium, Hard over V-MAIL from Expert         <= 0.35
//   sensor_camera_error_ratio  SENSOR's final camera error over its start error,
//                              from Easy, Medium, Hard                                  <  0.10
//   vmail_vs_dreamer_v1        V-MAIL from Expert over Dreamer v1's published return at
//                              the same env steps (benchmarks/report/published_curves.csv) >= 0.70
//   sensor_over_vmail          SENSOR over V-MAIL from the same view, Easy, Medium, Hard >  1.0
//                              (not one of the targets: the paper's Table 1 contrast)
// A return ratio divides the means over seeds x final-eval episodes (the paper's statistic);
// a camera ratio is the mean over seeds of each seed's final/start error. The interval is a 95%
// stratified bootstrap (each group's seeds resampled apart, each with all its episodes; fixed
// generator seed), present only when every group in the ratio has 2+ seeds. `met` judges the
// point value, `ci_clears` whether the whole interval is on the target's side. A row whose runs
// are missing keeps its place with empty numbers and says what is missing. `late_value`: a return
// ratio over the last third of training (report.hpp's late_returns; no interval).
#pragma once

#include <filesystem>
#include <vector>

#include "benchmarks/report/report.hpp"

namespace sb::bench {

// Writes `out`/goal.csv when `runs` has a sensor or vmail run; returns the number of rows.
int write_goal_report(const std::vector<RunRecord>& runs, const std::filesystem::path& published_curves, const std::filesystem::path& out);

}  // namespace sb::bench
