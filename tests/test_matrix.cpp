// The benchmark matrix and its report, with the network-free `trivial` method on the smoke
// preset: expansion, skipping finished cells, the per-cell claim, failures, and reports that
// regenerate byte-identically and leave out running cells.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <numeric>
#include <sstream>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/file_lock.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/report/calibration.hpp"
#include "benchmarks/report/goal.hpp"
#include "benchmarks/report/report.hpp"
#include "benchmarks/report/statistics.hpp"
#include "tests/test_util.hpp"

using namespace sb::bench;
using sb::test::fresh_dir;
using sb::test::slurp;
using sb::test::run_binary;
namespace fs = std::filesystem;

namespace {


MatrixSpec trivial_spec(const fs::path& runs) {
  MatrixSpec s;
  s.preset = "smoke";
  s.name = "t";
  s.runs = runs;
  s.envs = {"walker", "cheetah"};
  s.methods = {"trivial"};
  s.views = {"d5a60e-20", "expert"};
  s.seeds = 2;
  return complete_spec(s);
}

// One cell per env: d5a60e-20, seed 0.
MatrixSpec two_cell_spec(const fs::path& runs) {
  MatrixSpec s = trivial_spec(runs);
  s.seeds = 1;
  s.views = {"d5a60e-20"};
  return complete_spec(s);
}

std::vector<std::string> matrix_cmd(const MatrixSpec& s, std::vector<std::string> extra) {
  std::vector<std::string> a = {"matrix"};
  for (const auto& x : matrix_args(s)) a.push_back(x);
  for (const auto& x : extra) a.push_back(x);
  return a;
}

}  // namespace

TEST(Matrix, ViewSetsAndCellOrder) {
  EXPECT_EQ(expand_view_set("hard"), (std::vector<std::string>{"d5a60e-20", "d1a120e-30", "d6a50e-60", "d2a120e-60"}));
  EXPECT_EQ(expand_view_set("consistency"), (std::vector<std::string>{"d3a90e-45", "d3a80e-30", "d4a80e-30", "d5a60e-20"}));
  EXPECT_EQ(expand_view_set("paper").size(), 7u);
  EXPECT_THROW(expand_view_set("d11a60e-20"), UsageError);
  EXPECT_THROW(expand_view_set("hardest"), UsageError);

  const MatrixSpec s = trivial_spec("/tmp/unused");
  const auto cells = expand_cells(s);
  ASSERT_EQ(cells.size(), 8u);  // 2 envs x 1 method x 2 views x 2 seeds
  EXPECT_EQ(cells[0].dir, fs::path("/tmp/unused/t/walker/trivial/d5a60e-20/seed0"));
  EXPECT_EQ(cells[3].view, "d3a90e-45");
  EXPECT_EQ(cells[3].seed, 1);
  EXPECT_EQ(cells[4].env, "cheetah");

  MatrixSpec bad = s;
  bad.methods = {"nope"};
  EXPECT_THROW(complete_spec(bad), UsageError);
  // The smoke preset's defaults: the paper's seven methods, both envs, one view, one seed.
  MatrixSpec smoke;
  smoke.preset = "smoke";
  smoke.methods = {"trivial"};
  const MatrixSpec done = complete_spec(smoke);
  EXPECT_EQ(done.name, "smoke");
  EXPECT_EQ(done.views, (std::vector<std::string>{"d5a60e-20"}));
  EXPECT_EQ(done.seeds, 1);
  EXPECT_EQ(done.envs.size(), 2u);
}

TEST(Matrix, RunsSkipsFinishedCellsAndReportsAreByteIdentical) {
  const fs::path runs = fresh_dir("matrix");
  const MatrixSpec s = trivial_spec(runs);
  ASSERT_EQ(run_binary(matrix_cmd(s, {"--jobs", "2"})), 0);
  for (const auto& c : expand_cells(s)) EXPECT_EQ(cell_state(s, c), CellState::kDone) << c.dir;
  const auto mtime = fs::last_write_time(expand_cells(s)[0].dir / "eval.csv");
  ASSERT_EQ(run_binary(matrix_cmd(s, {"--jobs", "2"})), 0);  // nothing left to run
  EXPECT_EQ(fs::last_write_time(expand_cells(s)[0].dir / "eval.csv"), mtime);
  const auto mtime3 = fs::last_write_time(expand_cells(s)[3].dir / "eval.csv");
  EXPECT_EQ(run_binary(matrix_cmd(s, {"--cell", "3"})), 0);  // a done cell returns at once, untouched
  EXPECT_EQ(fs::last_write_time(expand_cells(s)[3].dir / "eval.csv"), mtime3);
  EXPECT_EQ(run_binary(matrix_cmd(s, {"--cell", "8"})), 2);  // out of range

  ReportRequest r{runs, "t", runs / "report1", true};  // figures too: a network-free, image-free method has no strip
  EXPECT_EQ(write_report(r), 8);
  ReportRequest r2{runs, "t", runs / "report2", false};
  write_report(r2);
  for (const char* f : {"final.csv", "seeds.csv", "curves.csv", "consistency.csv"}) EXPECT_EQ(slurp(runs / "report1" / f), slurp(runs / "report2" / f)) << f;
  const auto final_rows = read_csv(runs / "report1" / "final.csv");
  ASSERT_EQ(final_rows.size(), 5u);  // header + 2 envs x 2 views, seeds pooled
  // seeds.csv: one row per cell, its own last evaluation, in final.csv's order.
  const auto seed_rows = read_csv(runs / "report1" / "seeds.csv");
  ASSERT_EQ(seed_rows.size(), 9u);  // header + 8 cells
  const auto cells = expand_cells(s);
  for (std::size_t i = 1; i < seed_rows.size(); ++i) {
    const auto& row = seed_rows[i];
    const auto cell = std::find_if(cells.begin(), cells.end(), [&](const auto& c) {
      return c.env == row[0] && c.view == row[2] && std::to_string(c.seed) == row[3];
    });
    ASSERT_NE(cell, cells.end()) << i;
    const auto evals = read_csv(cell->dir / "eval.csv");
    EXPECT_EQ(row[4], evals.back()[0]) << i;                                      // env_step
    EXPECT_NEAR(std::stod(row[5]), std::stod(evals.back()[2]), 1e-4) << i;        // return_mean
    EXPECT_EQ(row[0], final_rows[1 + (i - 1) / 2][0]) << i;                       // env, in final.csv's order
    EXPECT_EQ(row[2], final_rows[1 + (i - 1) / 2][2]) << i;                       // view
  }
  const std::vector<std::string> lead = {"env", "method", "view", "seeds", "env_steps", "return_mean", "return_std", "normalized_mean",
                                         "view_error_start", "view_error_final"};
  EXPECT_EQ(std::vector<std::string>(final_rows[0].begin(), final_rows[0].begin() + 10), lead);
  EXPECT_EQ(final_rows[1][0], "walker");
  EXPECT_EQ(final_rows[1][3], "2");
  EXPECT_EQ(final_rows[1][4], "400");
  // Two seeds with per-episode returns: final.csv and curves.csv carry an IQM interval, and the
  // learning-curve figure's label says it draws that interval.
  auto column = [](const std::vector<std::vector<std::string>>& rows, const std::string& name) {
    return static_cast<std::size_t>(std::find(rows[0].begin(), rows[0].end(), name) - rows[0].begin());
  };
  EXPECT_FALSE(final_rows[1].at(column(final_rows, "iqm_ci_low")).empty());
  EXPECT_EQ(final_rows[1].at(column(final_rows, "interval")), "95% stratified bootstrap over 2 seeds");
  // The camera's error over the whole final-eval episodes (camera.csv): this method's camera
  // never moves, so it is the start view's.
  for (std::size_t i = 1; i < final_rows.size(); ++i)
    EXPECT_EQ(final_rows[i].at(column(final_rows, "view_error_median")), final_rows[i].at(column(final_rows, "view_error_start"))) << i;
  const auto curve_rows = read_csv(runs / "report1" / "curves.csv");
  EXPECT_FALSE(curve_rows.back().at(column(curve_rows, "iqm_ci_high")).empty());
  // The last third of training (env steps 266-400 of 400): its mean is the mean of curves.csv's
  // points there (both seeds at every point, equal episodes), and it counts both seeds' evaluations.
  for (std::size_t i = 1; i < final_rows.size(); ++i) {
    const auto& f = final_rows[i];
    EXPECT_EQ(f.at(column(final_rows, "late_from_step")), "266");
    double sum = 0;
    int points = 0;
    for (std::size_t j = 1; j < curve_rows.size(); ++j) {
      const auto& c = curve_rows[j];
      if (c[0] == f[0] && c[1] == f[1] && c[2] == f[2] && std::stol(c[3]) >= 266) sum += std::stod(c.at(column(curve_rows, "return_mean"))), ++points;
    }
    ASSERT_GT(points, 0) << i;
    EXPECT_EQ(f.at(column(final_rows, "late_evals")), std::to_string(2 * points)) << i;
    EXPECT_NEAR(std::stod(f.at(column(final_rows, "late_return_mean"))), sum / points, 1e-3) << i;
  }
  // summary.md: the same rows as markdown, rounded; identical across reruns.
  const std::string md = slurp(runs / "report1" / "summary.md");
  EXPECT_EQ(md, slurp(runs / "report2" / "summary.md"));
  EXPECT_NE(md.find("| walker | trivial |"), std::string::npos) << md;
  EXPECT_NE(md.find("## Table 1 layout"), std::string::npos) << md;
  EXPECT_NE(md.find("does not name its task"), std::string::npos) << md;  // the paper's numbers are not per env
  std::size_t table_rows = 0;
  for (std::size_t p = md.find("| trivial |"); p != std::string::npos; p = md.find("| trivial |", p + 1)) ++table_rows;
  EXPECT_EQ(table_rows, 4u);
  fs::remove_all(runs);
}

TEST(Matrix, ClaimedCellIsRefusedAndRunningCellsStayOutOfTheReport) {
  const fs::path runs = fresh_dir("claim");
  const MatrixSpec s = two_cell_spec(runs);
  const auto cells = expand_cells(s);
  ASSERT_EQ(run_binary(matrix_cmd(s, {"--cell", "0"})), 0);
  fs::create_directories(cells[1].dir.parent_path());
  {
    const FileLock held(cells[1].dir.string() + ".claim", false);  // another "process" runs cell 1
    ASSERT_TRUE(held.held());
    EXPECT_EQ(run_binary(matrix_cmd(s, {"--cell", "1"})), 3);
    fs::create_directories(cells[1].dir);
    EXPECT_EQ(cell_state(s, cells[1]), CellState::kRunning);
  }
  EXPECT_EQ(cell_state(s, cells[1]), CellState::kTodo);
  ReportRequest r{runs, "t", runs / "report", false};
  EXPECT_EQ(write_report(r), 1);  // only the finished cell
  fs::remove_all(runs);
}

TEST(Matrix, FailedCellIsReportedAndDoesNotStopTheOthers) {
  const fs::path runs = fresh_dir("fail");
  const MatrixSpec s = two_cell_spec(runs);
  const auto cells = expand_cells(s);
  // A corrupt checkpoint makes cell 0 fail on resume; cell 1 must still run.
  fs::create_directories(cells[0].dir / "checkpoints" / "step200");
  std::ofstream(cells[0].dir / "config.json") << "{ not json";
  EXPECT_EQ(run_binary(matrix_cmd(s, {"--jobs", "1"})), 1);
  EXPECT_EQ(cell_state(s, cells[0]), CellState::kFailed);
  EXPECT_EQ(cell_state(s, cells[1]), CellState::kDone);
  fs::remove_all(runs);
}

// published.csv: dreamer against the published curve (ours interpolated at its steps inside our
// range, the published one at our last step), vmail against our own dreamer and against the
// published dreamer curve, disentangail against drq without a target; other views and learners
// without a reference run are left out; a published curve's points are listed once.
TEST(Report, CalibrationTableHoldsEachLearnerAgainstItsReference) {
  const fs::path dir = fresh_dir("calibration");
  fs::create_directories(dir);
  std::ofstream(dir / "published.in") << "env,method,env_step,published_mean,seeds,source\n"
                                      << "cheetah,dreamer,5000,10,5,paper A\ncheetah,dreamer,105000,100,5,paper A\ncheetah,drq,100000,200,10,paper B\n";
  auto run = [](const std::string& method, const std::string& view, std::vector<std::pair<long, double>> curve) {
    RunRecord r{.env = "cheetah", .method = method, .view = view};
    for (auto [step, ret] : curve) r.evals.push_back({step, ret, 0.0, 5, 0, 0, 3, 90, -45});
    return r;
  };
  const std::vector<RunRecord> runs = {run("dreamer", "d3a90e-45", {{0, 0}, {50000, 40}, {100000, 80}}),
                                       run("dreamer", "d5a60e-20", {{0, 0}, {100000, 1}}),
                                       run("vmail", "d3a90e-45", {{0, 0}, {50000, 20}, {100000, 40}}),
                                       run("tpil", "d3a90e-45", {{0, 0}, {100000, 70}}),
                                       run("drq", "d3a90e-45", {{0, 0}, {100000, 100}}),
                                       run("disentangail", "d3a90e-45", {{0, 0}, {100000, 30}})};
  ASSERT_EQ(write_calibration_report(runs, dir / "published.in", dir), 9);
  EXPECT_EQ(slurp(dir / "published.csv"),
            "env,method,env_step,ours_mean,published_mean,published_source,ratio,target_ratio,met\n"
            "cheetah,disentangail,100000,30.0000,100.0000,this suite: drq from the expert view,0.3000,,\n"
            "cheetah,dreamer,5000,4.0000,10.0000,paper A,0.4000,0.7000,0\n"
            "cheetah,dreamer,100000,80.0000,95.5000,paper A,0.8377,0.7000,1\n"
            "cheetah,drq,100000,100.0000,200.0000,paper B,0.5000,0.7000,0\n"
            "cheetah,tpil,100000,70.0000,100.0000,this suite: drq from the expert view,0.7000,0.3000,1\n"
            "cheetah,vmail,50000,20.0000,40.0000,this suite: dreamer from the expert view,0.5000,0.7000,0\n"
            "cheetah,vmail,100000,40.0000,80.0000,this suite: dreamer from the expert view,0.5000,0.7000,0\n"
            "cheetah,vmail,5000,2.0000,10.0000,paper A,0.2000,0.7000,0\n"
            "cheetah,vmail,100000,40.0000,95.5000,paper A,0.4188,0.7000,0\n");
  EXPECT_EQ(slurp(dir / "published-points.csv"),
            "env,method,env_step,published_mean,seeds,source\ncheetah,dreamer,5000,10,5,paper A\ncheetah,dreamer,105000,100,5,paper A\n"
            "cheetah,drq,100000,200,10,paper B\n");
  EXPECT_EQ(write_calibration_report({runs[1]}, dir / "published.in", dir / "none"), 0);  // nothing to compare: no files
  EXPECT_FALSE(fs::exists(dir / "none"));
  fs::remove_all(dir);
}

// A run whose directory names it otherwise than its method (DisentanGAIL's image learner under
// disentangail-pixels) is held against its method's reference, under its directory's name.
TEST(Report, CalibrationRowOfARenamedRunFollowsItsTrainedMethod) {
  const fs::path dir = fresh_dir("calibration-renamed");
  fs::create_directories(dir);
  std::ofstream(dir / "published.in") << "env,method,env_step,published_mean,seeds,source\n";
  auto run = [](const std::string& name, const std::string& trained, double ret) {
    RunRecord r{.env = "cheetah", .method = name, .view = "d3a90e-45", .trained_method = trained};
    for (auto [step, v] : std::vector<std::pair<long, double>>{{0, 0}, {100000, ret}}) r.evals.push_back({step, v, 0.0, 5, 0, 0, 3, 90, -45});
    return r;
  };
  ASSERT_EQ(write_calibration_report({run("drq", "", 100), run("disentangail-pixels", "disentangail", 20), run("pixels-of-nothing", "bc", 5)},
                                     dir / "published.in", dir),
            1);
  EXPECT_EQ(slurp(dir / "published.csv"),
            "env,method,env_step,ours_mean,published_mean,published_source,ratio,target_ratio,met\n"
            "cheetah,disentangail-pixels,100000,20.0000,100.0000,this suite: drq from the expert view,0.2000,,\n");
  fs::remove_all(dir);
}

// goal.csv: each claim of issue 18's goal as a ratio with its bootstrap interval (with 2+ seeds
// in every group), judged on the point value and on the whole interval; one seed gives no
// interval, missing runs keep their row and are named; V-MAIL from the expert view is held
// against the published dreamer curve interpolated at its steps; SENSOR against V-MAIL from the
// same view must exceed 1 (">", its interval judged on its low end).
TEST(Report, GoalTableJudgesEachClaimWithItsInterval) {
  const fs::path dir = fresh_dir("goal");
  fs::create_directories(dir);
  std::ofstream(dir / "published.in") << "env,method,env_step,published_mean,seeds,source\ncheetah,dreamer,0,0,5,paper A\ncheetah,dreamer,200000,300,5,paper A\n";
  // Each run: an early evaluation (999, outside the last third: late_value leaves it out) and
  // the final one (the episodes' mean); `mid` adds one at 70k, inside the last third.
  auto run = [](const std::string& method, const std::string& view, std::vector<double> episodes, double err_start = 0, double err_final = 0,
                double mid = -1) {
    RunRecord r{.env = "cheetah", .method = method, .view = view};
    const int n = static_cast<int>(episodes.size());
    r.evals.push_back({10000, 999.0, 0.0, n, err_start, err_start, 3, 90, -45});
    if (mid >= 0) r.evals.push_back({70000, mid, 0.0, n, err_start, err_final, 3, 90, -45});
    r.evals.push_back({100000, std::accumulate(episodes.begin(), episodes.end(), 0.0) / n, 0.0, n, err_start, err_final, 3, 90, -45});
    r.final_episodes = episodes;
    return r;
  };
  const std::vector<RunRecord> runs = {run("vmail", "d3a90e-45", {100, 100}),       run("vmail", "d3a90e-45", {200, 200}),
                                       run("sensor", "d3a80e-30", {150, 150}, 0.25, 0.01, 90), run("sensor", "d3a80e-30", {150, 150}, 0.25, 0.05),
                                       run("sensor", "d4a80e-30", {60}, 0.3, 0.015),  run("vmail", "d4a80e-30", {30}),
                                       run("vmail", "d4a80e-30", {30}),               run("vmail", "d3a80e-30", {100, 100}),
                                       run("vmail", "d3a80e-30", {50, 50}),           run("bc", "d5a60e-20", {1})};
  ASSERT_EQ(write_goal_report(runs, dir / "published.in", dir), 12);
  EXPECT_EQ(slurp(dir / "goal.csv"),
            "env,claim,subject,reference,comparison,target,seeds,reference_seeds,env_steps,value,ci_low,ci_high,met,ci_clears,note,late_value\n"
            "cheetah,sensor_return_ratio,sensor d3a80e-30 (Easy),vmail d3a90e-45 (Expert),>=,0.8500,2,2,100000,1.0000,0.7500,1.5000,1,0,"
            "95% stratified bootstrap over the seeds,0.8667\n"
            "cheetah,sensor_return_ratio,sensor d4a80e-30 (Medium),vmail d3a90e-45 (Expert),>=,0.8500,1,2,100000,0.4000,,,0,,no interval: 1 seed in a group,0.4000\n"
            "cheetah,sensor_return_ratio,sensor d5a60e-20 (Hard),vmail d3a90e-45 (Expert),>=,0.8500,0,2,,,,,,,missing: sensor d5a60e-20 (Hard),\n"
            "cheetah,vmail_return_ratio,vmail d4a80e-30 (Medium),vmail d3a90e-45 (Expert),<=,0.3500,2,2,100000,0.2000,0.1500,0.3000,1,1,"
            "95% stratified bootstrap over the seeds,0.2000\n"
            "cheetah,vmail_return_ratio,vmail d5a60e-20 (Hard),vmail d3a90e-45 (Expert),<=,0.3500,0,2,,,,,,,missing: vmail d5a60e-20 (Hard),\n"
            "cheetah,sensor_camera_error_ratio,sensor d3a80e-30 (Easy),its start error,<,0.1000,2,2,100000,0.1200,0.0400,0.2000,0,0,"
            "95% stratified bootstrap over the seeds,\n"
            "cheetah,sensor_camera_error_ratio,sensor d4a80e-30 (Medium),its start error,<,0.1000,1,1,100000,0.0500,,,1,,no interval: 1 seed,\n"
            "cheetah,sensor_camera_error_ratio,sensor d5a60e-20 (Hard),its start error,<,0.1000,0,0,,,,,,,missing: sensor d5a60e-20 (Hard),\n"
            "cheetah,vmail_vs_dreamer_v1,vmail d3a90e-45 (Expert),Dreamer v1: paper A,>=,0.7000,2,0,100000,1.0000,0.6667,1.3333,1,0,"
            "95% stratified bootstrap over the seeds; published mean 150.0000 interpolated at 100000,\n"
            // SENSOR from Easy (150 every resample) over V-MAIL from Easy (its seeds' means 100 and
            // 50: a resample's mean is 100, 75 or 50, each draw about 1/4, 1/2, 1/4): 2.0 [1.5, 3.0];
            // over the last third (90, 150, 150) / (100, 50).
            "cheetah,sensor_over_vmail,sensor d3a80e-30 (Easy),vmail d3a80e-30 (Easy),>,1.0000,2,2,100000,2.0000,1.5000,3.0000,1,1,"
            "95% stratified bootstrap over the seeds,1.7333\n"
            "cheetah,sensor_over_vmail,sensor d4a80e-30 (Medium),vmail d4a80e-30 (Medium),>,1.0000,1,2,100000,2.0000,,,1,,no interval: 1 seed in a group,2.0000\n"
            "cheetah,sensor_over_vmail,sensor d5a60e-20 (Hard),vmail d5a60e-20 (Hard),>,1.0000,0,0,,,,,,,"
            "missing: sensor d5a60e-20 (Hard) and vmail d5a60e-20 (Hard),\n");
  EXPECT_EQ(write_goal_report({runs.back()}, dir / "published.in", dir / "none"), 0);  // no sensor or vmail run: no file
  EXPECT_FALSE(fs::exists(dir / "none"));
  fs::remove_all(dir);
}

// The IQM is scipy's trim_mean(x, 0.25); its interval resamples seeds, is reproducible, and a
// single seed has none.
TEST(Report, InterquartileMeanAndItsStratifiedBootstrapInterval) {
  EXPECT_DOUBLE_EQ(interquartile_mean({100, 1, 2, 3, 4, 5, 6, 7}), 4.5);  // 8 values: drop 2 at each end
  EXPECT_DOUBLE_EQ(interquartile_mean({1, 2, 3}), 2.0);                  // below 4 values: the mean
  const IqmInterval one = iqm_interval({{1, 2, 3, 4}});
  EXPECT_DOUBLE_EQ(one.iqm, 2.5);
  EXPECT_FALSE(one.has_interval);
  EXPECT_EQ(one.note, "none: 1 seed");
  const IqmInterval two = iqm_interval({{0, 0, 0, 0}, {10, 10, 10, 10}, {}});
  EXPECT_DOUBLE_EQ(two.iqm, 5.0);
  ASSERT_TRUE(two.has_interval);
  EXPECT_EQ(two.note, "95% stratified bootstrap over 2 seeds");
  EXPECT_DOUBLE_EQ(two.low, 0.0);    // both draws the low seed: a quarter of the resamples
  EXPECT_DOUBLE_EQ(two.high, 10.0);
  const IqmInterval again = iqm_interval({{0, 0, 0, 0}, {10, 10, 10, 10}});
  EXPECT_EQ(again.low, two.low);
  EXPECT_EQ(again.high, two.high);
  EXPECT_EQ(iqm_interval({{}, {}}).note, "no per-episode returns (eval_episodes.csv)");
}
