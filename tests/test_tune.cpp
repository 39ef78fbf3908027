// Issue 6's robustness, ablation and tune commands, with the network-free `trivial` method on
// the smoke preset: the tuner's search space (relaxation and rounding of the ensemble sizes,
// the log scale of eps0) and its validation, trial caching across invocations, matrix variants
// (the ablation's machinery) and their report, and robustness evaluations and their report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/report/report_extra.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/scale/tune.hpp"
#include "sim/viewpoint.hpp"
#include "tests/test_util.hpp"

using namespace sb::bench;
using sb::test::fresh_dir;
using sb::test::slurp;
using sb::test::run_binary;
namespace fs = std::filesystem;
using json = nlohmann::json;

using sb::test::error_of;
using sb::test::run_captured;

namespace {



std::vector<fs::path> trial_dirs(const fs::path& study) {
  std::vector<fs::path> out;
  if (fs::is_directory(study))
    for (const auto& e : fs::directory_iterator(study))
      if (e.is_directory() && e.path().filename().string().rfind("trial-", 0) == 0) out.push_back(e.path());
  return out;
}

json sensor_config() { return resolve_config(find_method("sensor"), "cheetah", "d5a60e-20", 0, "smoke", {}); }

}  // namespace

TEST(TuneSpace, EnsembleRelaxationGivesEveryValidPairAndNothingElse) {
  EXPECT_EQ(ensemble_sizes(5, 0.5), std::make_pair(5, 3));  // the paper's DE-(5,3)
  EXPECT_EQ(ensemble_sizes(1, 0.9), std::make_pair(1, 1));
  EXPECT_EQ(ensemble_sizes(10, 1), std::make_pair(10, 10));
  EXPECT_EQ(ensemble_sizes(4.4, 0), std::make_pair(4, 1));
  EXPECT_EQ(ensemble_sizes(9.6, 0.5), std::make_pair(10, 6));  // 1 + round(4.5), half away from zero
  std::set<std::pair<int, int>> seen;
  for (int i = 0; i <= 900; ++i)
    for (int j = 0; j <= 100; ++j) {
      const auto [n1, n2] = ensemble_sizes(1 + i / 100.0, j / 100.0);
      ASSERT_GE(n1, 1);
      ASSERT_LE(n1, 10);
      ASSERT_GE(n2, 1);
      ASSERT_LE(n2, n1);
      seen.insert({n1, n2});
    }
  EXPECT_EQ(seen.size(), 55u);  // all 1 <= N2 <= N1 <= 10
}

TEST(TuneSpace, Eps0IsSearchedInLog10AndPointsBecomeSetLines) {
  const json cfg = sensor_config();
  const auto params = parse_tune_params("eps0,ensemble", cfg);
  ASSERT_EQ(params.size(), 2u);
  const TuneBox box = tune_box(params, cfg);
  ASSERT_EQ(box.lower.size(), 3u);
  EXPECT_DOUBLE_EQ(box.lower[0], std::log10(0.01));
  EXPECT_DOUBLE_EQ(box.upper[0], std::log10(2.0));
  EXPECT_EQ(box.lower[1], 1.0);
  EXPECT_EQ(box.upper[1], 10.0);
  EXPECT_EQ(box.lower[2], 0.0);
  EXPECT_EQ(box.upper[2], 1.0);
  // The search starts at the method's defaults: eps0 0.1, DE-(5,3).
  EXPECT_DOUBLE_EQ(box.start[0], -1.0);
  EXPECT_DOUBLE_EQ(box.start[1], 5.0);
  EXPECT_DOUBLE_EQ(box.start[2], 0.5);
  EXPECT_EQ(tune_sets(params, box.start), (std::vector<std::string>{"agent.eps0=0.1", "agent.ensemble=[5,3]"}));
  EXPECT_EQ(tune_sets(params, {std::log10(2.0), 10, 0}), (std::vector<std::string>{"agent.eps0=2", "agent.ensemble=[10,1]"}));
  const auto values = tune_values(params, {std::log10(0.3), 6.2, 1});
  ASSERT_EQ(values.size(), 3u);
  EXPECT_EQ(values[0].first, "eps0");
  EXPECT_DOUBLE_EQ(values[0].second, 0.3);
  EXPECT_EQ(values[1], std::make_pair(std::string("N1"), 6.0));
  EXPECT_EQ(values[2], std::make_pair(std::string("N2"), 6.0));
  // Set lines of the box resolve (known keys, right types).
  for (const auto& s : tune_sets(params, {0.0, 7.4, 0.34})) EXPECT_EQ(error_of([&] { resolve_config(find_method("sensor"), "cheetah", "d5a60e-20", 0, "smoke", {s}); }), "");
  // Custom bounds and generic keys.
  const auto custom = parse_tune_params("eps0=0.05:1,ensemble=2:8,agent.disc_lr=1e-5:1e-3:log", cfg);
  const TuneBox b2 = tune_box(custom, cfg);
  EXPECT_DOUBLE_EQ(b2.lower[0], std::log10(0.05));
  EXPECT_EQ(b2.lower[1], 2.0);
  EXPECT_EQ(b2.upper[1], 8.0);
  EXPECT_DOUBLE_EQ(b2.lower[3], -5.0);
  EXPECT_DOUBLE_EQ(b2.start[3], std::log10(8e-5));  // the default disc_lr lies inside
  EXPECT_EQ(tune_sets(custom, {0, 2, 0, -4})[2], "agent.disc_lr=" + fmt(1e-4));
}

TEST(TuneSpace, BadParamsBoundsAndAlgorithmsAreRejected) {
  const json cfg = sensor_config();
  auto err = [&](const std::string& list) { return error_of([&] { parse_tune_params(list, cfg); }); };
  EXPECT_NE(err("eps1").find("unknown tuning parameter 'eps1'"), std::string::npos);
  EXPECT_NE(err("eps0,eps0").find("twice"), std::string::npos);
  EXPECT_NE(err("eps0,").find("empty entry"), std::string::npos);
  EXPECT_NE(err("eps0=2:0.5").find("lower bound must be below"), std::string::npos);
  EXPECT_NE(err("eps0=0:1").find("log-scale range must be positive"), std::string::npos);
  EXPECT_NE(err("eps0=a:1").find("bad bound 'a'"), std::string::npos);
  EXPECT_NE(err("eps0=0.1").find("bad bounds"), std::string::npos);
  EXPECT_NE(err("ensemble=0:5").find("N1 takes whole numbers"), std::string::npos);
  EXPECT_NE(err("ensemble=1.5:5").find("N1 takes whole numbers"), std::string::npos);
  EXPECT_NE(err("agent.horizon").find("needs bounds"), std::string::npos);
  EXPECT_NE(err("agent.nosuch=1:2").find("does not have"), std::string::npos);
  EXPECT_NE(err("agent.reward=1:2").find("is not a number"), std::string::npos);
  const json trivial = resolve_config(find_method("trivial"), "cheetah", "d5a60e-20", 0, "smoke", {});
  EXPECT_NE(error_of([&] { parse_tune_params("eps0", trivial); }).find("method 'trivial' does not have"), std::string::npos);
  EXPECT_EQ(error_of([] { check_tune_algorithm("GN_DIRECT_L"); }), "");
  EXPECT_NE(error_of([] { check_tune_algorithm("LD_LBFGS"); }).find("known: LN_SBPLX"), std::string::npos);
  // Through the binary: one-line errors, exit 2.
  for (const auto& args : std::vector<std::vector<std::string>>{{"tune", "--preset", "smoke", "--budget", "0"},
                                                                {"tune", "--preset", "smoke", "--algo", "SBPLX"},
                                                                {"tune", "--preset", "smoke", "--params", "eps0=5:1"},
                                                                {"tune", "--preset", "smoke", "--env", "hopper"}})
    EXPECT_EQ(run_binary(args), 2) << args.back();
}

TEST(TuneCommand, SecondInvocationReusesEveryTrial) {
  const fs::path runs = fresh_dir("tune");
  const std::vector<std::string> args = {"tune",  "--method", "trivial", "--env",    "cheetah",  "--view",   "d5a60e-20", "--params",
                                         "agent.scale=0.1:2", "--budget", "3", "--algo", "LN_SBPLX", "--preset", "smoke", "--runs", runs.string()};
  ASSERT_EQ(run_binary(args), 0);
  const fs::path study = runs / "tune" / "trivial-cheetah-d5a60e-20";
  const auto first = read_csv(study / "tune.csv");
  ASSERT_EQ(first.size(), 4u);  // header + 3 trials
  EXPECT_EQ(first[0], (std::vector<std::string>{"trial", "x_agent.scale", "agent.scale", "objective", "best_objective", "cached", "run_dir"}));
  const auto trials = trial_dirs(study);
  ASSERT_GE(trials.size(), 1u);
  std::set<std::string> distinct;
  for (std::size_t i = 1; i < first.size(); ++i) {
    distinct.insert(first[i][6]);
    // The objective is the mean of the last two evals after step 0 of that run's eval.csv.
    EXPECT_DOUBLE_EQ(std::stod(first[i][3]), tune_objective(first[i][6]));
    EXPECT_TRUE(fs::exists(fs::path(first[i][6]) / "policy.pt"));
  }
  EXPECT_EQ(distinct.size(), trials.size());
  // Each trial is a normal run: its config holds the searched value.
  const json cfg = read_json_file(fs::path(first[2][6]) / "config.json")["resolved"];
  EXPECT_DOUBLE_EQ(cfg["agent"]["scale"].get<double>(), std::stod(first[2][2]));
  EXPECT_EQ(trial_name(cfg), fs::path(first[2][6]).filename().string());
  EXPECT_TRUE(fs::exists(study / "tune.png"));

  std::map<fs::path, fs::file_time_type> stamps;
  for (const auto& t : trials) stamps[t] = fs::last_write_time(t / "eval.csv");
  ASSERT_EQ(run_binary(args), 0);
  const auto second = read_csv(study / "tune.csv");
  ASSERT_EQ(second.size(), 4u);
  for (std::size_t i = 1; i < second.size(); ++i) {
    EXPECT_EQ(second[i][5], "1") << "trial " << i << " trained again";
    EXPECT_EQ(second[i][3], first[i][3]);
  }
  EXPECT_EQ(trial_dirs(study).size(), trials.size());
  for (const auto& t : trials) EXPECT_EQ(fs::last_write_time(t / "eval.csv"), stamps[t]);
  fs::remove_all(runs);
}

TEST(MatrixVariants, PlainMatrixKeepsItsLayoutAndVariantsAddALevel) {
  MatrixSpec s;
  s.preset = "smoke", s.name = "v", s.runs = "/tmp/unused", s.envs = {"cheetah"}, s.methods = {"trivial"}, s.views = {"d5a60e-20"}, s.seeds = 2;
  const MatrixSpec plain = complete_spec(s);
  const auto plain_cells = expand_cells(plain);
  ASSERT_EQ(plain_cells.size(), 2u);
  EXPECT_EQ(plain_cells[1].dir, fs::path("/tmp/unused/v/cheetah/trivial/d5a60e-20/seed1"));
  EXPECT_EQ(plain_cells[1].variant, -1);
  for (const auto& a : matrix_args(plain)) EXPECT_NE(a, "--variant");

  s.variants = {"base", "w/o R&SA|agent.scale=0.5|run.eval_episodes=2"};
  const MatrixSpec v = complete_spec(s);
  const auto cells = expand_cells(v);
  ASSERT_EQ(cells.size(), 4u);
  EXPECT_EQ(cells[0].dir, fs::path("/tmp/unused/v/cheetah/trivial/base/d5a60e-20/seed0"));
  EXPECT_EQ(cells[3].dir, fs::path("/tmp/unused/v/cheetah/trivial/wo-R-SA/d5a60e-20/seed1"));
  EXPECT_EQ(cell_variant(v, cells[3]).label, "w/o R&SA");
  EXPECT_DOUBLE_EQ(cell_config(v, cells[3], 0)["agent"]["scale"].get<double>(), 0.5);
  EXPECT_EQ(cell_config(v, cells[3], 0)["run"]["eval_episodes"], 2);
  EXPECT_DOUBLE_EQ(cell_config(v, cells[0], 0)["agent"]["scale"].get<double>(), 1.0);
  const auto args = matrix_args(v);
  EXPECT_EQ(std::count(args.begin(), args.end(), "--variant"), 2);

  EXPECT_EQ(variant_dir_name("DE-(10,5)"), "DE-10-5");
  EXPECT_EQ(variant_dir_name("eps0=0.01"), "eps0-0.01");
  s.variants = {"a|agent.nosuch=1"};
  EXPECT_NE(error_of([&] { complete_spec(s); }).find("agent.nosuch"), std::string::npos);
  s.variants = {"a b", "a-b"};
  EXPECT_NE(error_of([&] { complete_spec(s); }).find("share the directory name"), std::string::npos);
  s.variants = {"|agent.scale=1"};
  EXPECT_NE(error_of([&] { complete_spec(s); }).find("bad variant"), std::string::npos);
}

TEST(Ablation, PlanListsThePaperVariantsAsMatrixCells) {
  const fs::path runs = fresh_dir("ablation-plan");
  std::string out;
  ASSERT_EQ(run_captured({"ablation", "--env", "walker", "--view", "d5a60e-20", "--preset", "smoke", "--runs", runs.string(), "--plan"}, &out), 0);
  for (const char* label : {"\tSENSOR\t", "\tw/o SA\t", "\tw/o R\t", "\tw/o R&SA\t", "\tw/o DE\t", "\tDE-(5,1)\t", "\tDE-(5,5)\t", "\tDE-(10,5)\t",
                            "\teps0=0.01\t", "\teps0=1\t", "\teps0=2\t", "\tpaper-literal\t"})
    EXPECT_NE(out.find(label), std::string::npos) << label;
  EXPECT_NE(out.find("agent.separate_actors=false agent.eps0=0\t"), std::string::npos);
  // paper-literal: the paper's form of the keys where SENSOR's defaults depart from it (issue 15).
  EXPECT_NE(out.find("\tagent.reward=log agent.bootstrap=true agent.return_kind=kstep agent.target_critic_every=0 agent.prefill_sensor=uniform "
                     "agent.camera_head=0\t"),
            std::string::npos);
  EXPECT_NE(out.find((runs / "ablation/walker/sensor/DE-10-5/d5a60e-20/seed0").string()), std::string::npos);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 13);  // header + 11 paper variants + paper-literal, x 1 seed
  EXPECT_FALSE(fs::exists(runs));                           // --plan runs nothing
  // Cheetah's default start view is the paper's d1a120e-30; a subset by directory name.
  ASSERT_EQ(run_captured({"ablation", "--env", "cheetah", "--preset", "smoke", "--seeds", "2", "--variants", "SENSOR,DE-5-1", "--runs", runs.string(), "--plan"}, &out), 0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 5);
  EXPECT_NE(out.find("cheetah/sensor/DE-5-1/d1a120e-30/seed1"), std::string::npos);
  EXPECT_EQ(run_binary({"ablation", "--preset", "smoke", "--variants", "wo-XX", "--plan"}), 2);
}

TEST(MatrixVariants, VariantCellsRunThroughTheMatrixAndTabulateByteIdentically) {
  const fs::path runs = fresh_dir("variants");
  const std::vector<std::string> args = {"matrix", "--preset", "smoke", "--name", "abl", "--runs", runs.string(), "--envs", "walker,cheetah", "--methods",
                                         "trivial", "--views", "d5a60e-20", "--variant", "narrow|agent.scale=0.2", "--variant", "base", "--jobs", "2"};
  ASSERT_EQ(run_binary(args), 0);
  const fs::path cell = runs / "abl/cheetah/trivial/narrow/d5a60e-20/seed0";
  EXPECT_EQ(read_json_file(cell / "status.json")["state"], "finished");
  EXPECT_DOUBLE_EQ(read_json_file(cell / "config.json")["resolved"]["agent"]["scale"].get<double>(), 0.2);
  EXPECT_EQ(read_json_file(cell / "variant.json")["label"], "narrow");

  const fs::path out = runs / "report";
  write_ablation_report(runs / "abl", out);
  const auto rows = read_csv(out / "ablation.csv");
  ASSERT_EQ(rows.size(), 5u);  // header + 2 envs x 2 variants
  EXPECT_EQ(rows[0], (std::vector<std::string>{"env", "method", "view", "variant", "seeds", "env_steps", "return_mean", "return_std", "normalized_mean",
                                               "view_error_start", "view_error_final"}));
  // walker first; variants in their --variant order, not alphabetical.
  EXPECT_EQ(rows[1][0], "walker");
  EXPECT_EQ(rows[1][3], "narrow");
  EXPECT_EQ(rows[2][3], "base");
  EXPECT_EQ(rows[3][0], "cheetah");
  EXPECT_EQ(rows[3][4], "1");
  EXPECT_EQ(rows[3][5], "400");
  // The return is the run's last eval row (one seed, so nothing to pool).
  const auto eval = read_csv(cell / "eval.csv");
  EXPECT_NEAR(std::stod(rows[3][6]), std::stod(eval.back()[2]), 5e-5);
  const std::string bytes = slurp(out / "ablation.csv");
  write_ablation_report(runs / "abl", out);
  EXPECT_EQ(slurp(out / "ablation.csv"), bytes);
  // A rerun finds every cell finished and trains nothing.
  const std::string eval_bytes = slurp(cell / "eval.csv");
  const auto stamp = fs::last_write_time(cell / "eval.csv");
  ASSERT_EQ(run_binary(args), 0);
  EXPECT_EQ(slurp(cell / "eval.csv"), eval_bytes);
  EXPECT_EQ(fs::last_write_time(cell / "eval.csv"), stamp);
  // An empty tree still gets the header.
  write_ablation_report(runs / "nothing", runs / "empty");
  EXPECT_EQ(read_csv(runs / "empty/ablation.csv").size(), 1u);
  fs::remove_all(runs);
}

TEST(Robustness, EvaluatesAFinishedCellFromEveryTestViewAndTabulates) {
  const fs::path runs = fresh_dir("robust");
  ASSERT_EQ(run_binary({"matrix", "--preset", "smoke", "--name", "rb", "--runs", runs.string(), "--envs", "cheetah", "--methods", "trivial", "--views",
                        "d1a120e-30", "--seeds", "1"}),
            0);
  const std::vector<std::string> base = {"robustness", "--train-view", "d1a120e-30", "--env", "cheetah", "--method", "trivial", "--name", "rb",
                                         "--runs", runs.string(), "--episodes", "2"};
  auto with = [&](std::vector<std::string> extra) {
    auto a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_EQ(run_binary(with({"--test-views", "hard,expert"})), 0);
  const fs::path root = runs / "rb/robustness/cheetah/trivial/d1a120e-30";
  for (const char* v : {"d5a60e-20", "d1a120e-30", "d6a50e-60", "d2a120e-60", "d3a90e-45"}) {
    const auto ep = read_csv(root / "seed0" / v / "episodes.csv");
    ASSERT_EQ(ep.size(), 3u) << v;  // header + 2 episodes
    const auto cam = read_csv(root / "seed0" / v / "camera.csv");
    EXPECT_EQ(cam.size(), 1u + 2u * 51u) << v;  // smoke: 100 control steps, action repeat 2, start included
    // Each episode starts at its test view (and the trivial learner's camera stays there).
    const sb::sim::Viewpoint want = sb::sim::parse_viewpoint(v);
    for (const auto* row : {&cam[1], &cam.back()}) {
      EXPECT_DOUBLE_EQ(std::stod((*row)[2]), want.d) << v;
      EXPECT_DOUBLE_EQ(std::stod((*row)[3]), want.a) << v;
      EXPECT_DOUBLE_EQ(std::stod((*row)[4]), want.e) << v;
    }
  }
  EXPECT_TRUE(fs::exists(root / "trajectories.png"));

  const fs::path out = runs / "report";
  write_robustness_report(runs / "rb", out);
  const auto rows = read_csv(out / "robustness.csv");
  ASSERT_EQ(rows.size(), 1u + 5u * 2u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"env", "method", "train_view", "test_view", "seed", "episode", "final_d", "final_a", "final_e",
                                               "view_error_start", "view_error_final", "return"}));
  EXPECT_EQ(rows[1][3], "d1a120e-30");  // sorted by test view
  EXPECT_EQ(rows[1][6], "1.0000");      // the trivial learner never moves the camera
  EXPECT_EQ(rows[2][5], "1");
  EXPECT_TRUE(fs::exists(out / "robustness-cheetah-trivial-d1a120e-30.png"));
  const std::string bytes = slurp(out / "robustness.csv");
  write_robustness_report(runs / "rb", out);
  EXPECT_EQ(slurp(out / "robustness.csv"), bytes);

  // Missing and unfinished runs are one-line errors with exit 2.
  EXPECT_EQ(run_binary(with({"--test-views", "hard", "--seeds", "2"})), 2);
  const fs::path seed1 = runs / "rb/cheetah/trivial/d1a120e-30/seed1";
  fs::create_directories(seed1);
  fs::copy_file(runs / "rb/cheetah/trivial/d1a120e-30/seed0/config.json", seed1 / "config.json");
  write_json_file(seed1 / "status.json", {{"state", "running"}, {"env_steps", 200}, {"total_env_steps", 400}});
  EXPECT_EQ(run_binary(with({"--test-views", "hard"})), 2);
  EXPECT_EQ(run_binary(with({"--test-views", "hard", "--allow-unfinished"})), 2);  // seed1 has no checkpoint either
  EXPECT_EQ(run_binary(with({"--test-views", "d11a60e-20", "--seeds", "1"})), 2);
  EXPECT_EQ(run_binary({"robustness", "--train-view", "d2a120e-60", "--env", "cheetah", "--method", "trivial", "--name", "rb", "--runs", runs.string()}), 2);
  fs::remove_all(runs);
}

TEST(CameraStudy, TrainsEachVariantFromEachViewThenTabulatesEveryTestView) {
  const fs::path runs = fresh_dir("camstudy"), out = runs / "out";
  const std::vector<std::string> args = {"camera-study", "--preset", "smoke", "--method", "trivial", "--steps", "300", "--variant", "plain",
                                         "--variant", "big|agent.scale=2", "--train-views", "d5a60e-20,d1a120e-30", "--test-views", "hard",
                                         "--episodes", "2", "--runs", runs.string(), "--name", "cs", "--out", out.string()};
  ASSERT_EQ(run_binary(args), 0);
  const auto rows = read_csv(out / "camera-study.csv");
  ASSERT_EQ(rows.size(), 1u + 2u * 2u * 4u);  // variants x train views x test views
  EXPECT_EQ(rows[0], (std::vector<std::string>{"env", "variant", "train_view", "test_view", "seed", "sensor_eval", "env_steps", "episodes",
                                               "view_error_start", "view_error_final", "error_ratio", "return_mean", "return_std", "final_d",
                                               "final_a", "final_e"}));
  std::set<std::string> variants, tests;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    variants.insert(rows[r][1]);
    tests.insert(rows[r][3]);
    EXPECT_EQ(rows[r][6], "300");
    EXPECT_EQ(rows[r][7], "2");
    EXPECT_DOUBLE_EQ(std::stod(rows[r][10]), 1.0);  // the trivial learner's camera stays at its start view
  }
  EXPECT_EQ(variants, (std::set<std::string>{"plain", "big"}));
  EXPECT_EQ(tests.size(), 4u);
  EXPECT_TRUE(fs::exists(out / "trajectories-big-d1a120e-30.png"));
  EXPECT_TRUE(fs::exists(runs / "cs/cheetah/trivial/big/d5a60e-20/seed0/policy.pt"));
  // Rerunning trains nothing (the cells are done) and writes the same table.
  const std::string bytes = slurp(out / "camera-study.csv");
  ASSERT_EQ(run_binary(args), 0);
  EXPECT_EQ(slurp(out / "camera-study.csv"), bytes);
  // Bad input: no variant, a bad eval mode, sampling a method without a sensor policy, unfinished runs.
  EXPECT_EQ(run_binary({"camera-study", "--preset", "smoke", "--method", "trivial", "--runs", runs.string()}), 2);
  auto with = [&](std::vector<std::string> extra) {
    auto a = args;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  EXPECT_EQ(run_binary(with({"--sensor-eval", "median"})), 2);
  EXPECT_EQ(run_binary(with({"--sensor-eval", "sample"})), 2);
  EXPECT_EQ(run_binary(with({"--eval-only", "--seeds", "2"})), 2);
  fs::remove_all(runs);
}

// --version names the commit the binary was built from, the one every run's config.json records.
TEST(Version, PrintsTheBuildCommitAndLibraries) {
  std::string out;
  ASSERT_EQ(run_captured({"--version"}, &out), 0);
  EXPECT_EQ(out.rfind("sensorbench ", 0), 0u) << out;
  for (const char* lib : {"LibTorch", "Bullet", "OpenCV", "HDF5", "NLopt", "Eigen", "OSMesa"}) EXPECT_NE(out.find(lib), std::string::npos) << lib;
  const std::string commit = out.substr(12, out.find('\n') - 12);
  EXPECT_FALSE(commit.empty());
  EXPECT_EQ(commit, sb::bench::git_commit());  // the harness library of this test binary is built from the same tree
}

// screen-table: one row per run under --runs (or below each entry), with the keys it changes from the baseline's config.
TEST(CameraStudy, ScreenTableNamesEachRunsChangesFromTheBaseline) {
  const fs::path runs = fresh_dir("screen"), out = runs / "screen.csv";
  const std::vector<std::string> base = {"train", "--method", "trivial", "--env", "cheetah", "--preset", "smoke", "--quiet", "--steps", "200"};
  auto with = [&](std::vector<std::string> extra) {
    auto a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_EQ(run_binary(with({"--out", (runs / "plain").string()})), 0);
  ASSERT_EQ(run_binary(with({"--out", (runs / "wide").string(), "--set", "agent.scale=2", "--set", "sim.sensor_scale=[0.1,1,1]"})), 0);
  ASSERT_EQ(run_binary({"screen-table", "--runs", runs.string(), "--baseline", "plain", "--out", out.string()}), 0);
  const auto rows = read_csv(out);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1][0], "plain");
  EXPECT_EQ(rows[1][1], "(baseline)");
  EXPECT_EQ(rows[2][0], "wide");
  EXPECT_EQ(rows[2][1], "agent.scale=2 sim.sensor_scale.0=0.1");
  EXPECT_EQ(rows[2][3], "200");
  EXPECT_EQ(rows[0].back(), "wall_s");
  EXPECT_GT(std::stod(rows[2].back()), 0.0);
  EXPECT_EQ(run_binary({"screen-table", "--runs", runs.string(), "--baseline", "nope", "--out", out.string()}), 2);
  // A lane's layout, <setting>/<view>/seed0: the row is named by the setting.
  const fs::path nested = fresh_dir("screen-nested");
  ASSERT_EQ(run_binary(with({"--out", (nested / "plain" / "d3a90e-45" / "seed0").string()})), 0);
  ASSERT_EQ(run_binary(with({"--out", (nested / "wide" / "d3a90e-45" / "seed0").string(), "--set", "agent.scale=2"})), 0);
  ASSERT_EQ(run_binary({"screen-table", "--runs", nested.string(), "--baseline", "plain", "--out", out.string()}), 0);
  const auto nested_rows = read_csv(out);
  ASSERT_EQ(nested_rows.size(), 3u);
  EXPECT_EQ(nested_rows[2][0], "wide");
  EXPECT_EQ(nested_rows[2][1], "agent.scale=2");
  fs::remove_all(nested);
  fs::remove_all(runs);
}

// --quiet: tune prints no per-trial lines (its result still), matrix prints nothing on success.
TEST(Quiet, TuneAndMatrixPrintNoProgress) {
  const fs::path runs = fresh_dir("quiet");
  std::string out;
  ASSERT_EQ(run_captured({"tune", "--method", "trivial", "--env", "cheetah", "--view", "d5a60e-20", "--params", "agent.scale=0.1:2", "--budget", "2",
                          "--preset", "smoke", "--runs", runs.string(), "--quiet"}, &out), 0);
  EXPECT_EQ(out.find("trial 1/2"), std::string::npos) << out;
  EXPECT_NE(out.find("best:"), std::string::npos) << out;
  ASSERT_EQ(run_captured({"matrix", "--preset", "smoke", "--name", "q", "--runs", runs.string(), "--envs", "cheetah", "--methods", "trivial", "--views",
                          "d1a120e-30", "--seeds", "1", "--quiet"}, &out), 0);
  EXPECT_EQ(out, "");
  EXPECT_TRUE(fs::exists(runs / "q/cheetah/trivial/d1a120e-30/seed0/policy.pt"));
  fs::remove_all(runs);
}
