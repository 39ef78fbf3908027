// `sensorbench robustness`: the paper's robustness test. A policy trained from one start view
// (a finished matrix cell) is evaluated, unchanged, from several start views; the camera's
// path in (d, a, e) shows whether it learned to move to the expert view or only memorised one
// path. Results go next to the matrix: RUNS/NAME/robustness/<env>/<method>/<train view>/seed<k>/<test view>/.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "agents/runtime.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/report/report_extra.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct RobustnessOptions {
  std::string train_view, env = "cheetah", method = "sensor", name = "main", runs = "runs";
  std::vector<std::string> test_views = {"hard"};
  int seeds = 0, episodes = 3;
  bool allow_unfinished = false;
};

// A trained run and what to load from it.
struct TrainedRun {
  int seed = 0;
  fs::path dir, source;
  json config;
};

fs::path newest_checkpoint(const fs::path& run) {
  fs::path best;
  long best_step = -1;
  if (fs::is_directory(run / "checkpoints"))
    for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
      const std::string name = e.path().filename().string();
      if (name.rfind("step", 0) != 0 || !fs::exists(e.path() / "harness.json")) continue;
      const long step = std::stol(name.substr(4));
      if (step > best_step) best_step = step, best = e.path();
    }
  return best;
}

TrainedRun find_trained_run(const RobustnessOptions& o, const fs::path& dir, int seed, const std::string& train_view) {
  const std::string how = "sensorbench matrix --name " + o.name + " --runs " + o.runs + " --envs " + o.env + " --methods " + o.method + " --views " + train_view;
  if (!fs::exists(dir / "config.json")) throw UsageError("no trained run at '" + dir.string() + "' (train it with: " + how + ")");
  TrainedRun r{seed, dir, {}, read_json_file(dir / "config.json").at("resolved")};
  const json status = fs::exists(dir / "status.json") ? read_json_file(dir / "status.json") : json::object();
  const std::string state = status.value("state", "unknown");
  if (state == "finished" && fs::exists(dir / "policy.pt")) {
    r.source = dir / "policy.pt";
    return r;
  }
  if (!o.allow_unfinished)
    throw UsageError("run '" + dir.string() + "' is unfinished (" + state + ", " + std::to_string(status.value("env_steps", 0L)) + " of " +
                     std::to_string(status.value("total_env_steps", 0L)) + " env steps); finish it with: " + how + ", or pass --allow-unfinished");
  r.source = newest_checkpoint(dir);
  if (r.source.empty()) throw UsageError("run '" + dir.string() + "' has neither policy.pt nor a checkpoint");
  return r;
}

void run_robustness(const RobustnessOptions& o) {
  if (o.train_view.empty()) throw UsageError("--train-view is required (the start view the policy was trained from)");
  const std::string env = checked_env(o.env);
  const agents::MethodInfo& method = find_method(o.method);
  const std::string train_view = sim::format_viewpoint(checked_view(o.train_view));
  std::vector<std::string> tests;
  for (const auto& item : o.test_views) {
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = item.find(',', start);
      const std::string part = item.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (!part.empty())
        for (const auto& v : expand_view_set(part))
          if (std::find(tests.begin(), tests.end(), v) == tests.end()) tests.push_back(v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  if (tests.empty()) throw UsageError("--test-views lists no views");

  const fs::path cells = fs::path(o.runs) / o.name / env / o.method / train_view;
  std::vector<int> seeds;
  if (o.seeds > 0) {
    for (int k = 0; k < o.seeds; ++k) seeds.push_back(k);
  } else {
    for (const auto& e : fs::is_directory(cells) ? fs::directory_iterator(cells) : fs::directory_iterator()) {
      const std::string n = e.path().filename().string();
      if (e.is_directory() && n.rfind("seed", 0) == 0 && n.size() > 4 && std::all_of(n.begin() + 4, n.end(), ::isdigit)) seeds.push_back(std::stoi(n.substr(4)));
    }
    std::sort(seeds.begin(), seeds.end());
    if (seeds.empty())
      throw UsageError("no trained runs in '" + cells.string() + "' (train them with: sensorbench matrix --name " + o.name + " --runs " + o.runs +
                       " --envs " + env + " --methods " + o.method + " --views " + train_view + ")");
  }
  // Every run is checked before anything is evaluated.
  std::vector<TrainedRun> runs;
  for (int k : seeds) runs.push_back(find_trained_run(o, cells / ("seed" + std::to_string(k)), k, train_view));

  agents::set_compute_threads(1);
  const fs::path out_root = fs::path(o.runs) / o.name / "robustness" / env / o.method / train_view;
  std::printf("robustness of %s on %s trained from %s: %zu run(s) x %zu test view(s) x %d episode(s)\n", o.method.c_str(), env.c_str(), train_view.c_str(),
              runs.size(), tests.size(), o.episodes);
  for (const auto& run : runs) {
    auto learner = make_learner(run.config, {});  // acting needs no datasets
    load_learner_state(*learner, run.source);
    for (const auto& test : tests) {
      json config = run.config;
      config["view"] = test;
      const EvalResult r = evaluate(*learner, make_env_config(config, method.needs), o.episodes, config.at("seed").get<std::uint64_t>());
      const fs::path out = out_root / ("seed" + std::to_string(run.seed)) / test;
      fs::create_directories(out.parent_path());
      write_view_evaluation(out, run.dir, run.source, run.config.at("view").get<std::string>(), test, r);
      const sim::Viewpoint cam = r.mean_final_camera();
      std::printf("  seed%d from %-11s return %8.1f +- %6.1f  final camera (d, a, e) = (%5.2f, %6.2f, %6.2f)  view error %.3f -> %.3f\n", run.seed,
                  test.c_str(), r.mean(), r.stddev(), cam.d, cam.a, cam.e, r.mean_view_error(false), r.mean_view_error(true));
      std::fflush(stdout);
    }
  }
  const std::string title = o.method + " on " + env + ", trained from " + train_view + ": camera from each test view";
  write_image(out_root / "trajectories.png", camera_tracks_figure(title, read_robustness_tracks(out_root)));
  std::printf("wrote %s/seed*/<test view>/{episodes,camera}.csv and %s\n", out_root.c_str(), (out_root / "trajectories.png").c_str());
}

}  // namespace

void add_robustness_command(CLI::App& app) {
  auto o = std::make_shared<RobustnessOptions>();
  CLI::App* cmd = app.add_subcommand("robustness",
                                     "Evaluate the policies trained from --train-view (finished cells RUNS/NAME/<env>/<method>/<view>/seed<k> "
                                     "of a matrix) from each test view, deterministic actions, the camera recorded every step; writes "
                                     "RUNS/NAME/robustness/<env>/<method>/<train view>/seed<k>/<test view>/{episodes,camera}.csv and "
                                     "trajectories.png (the camera paths in d-a, a-e and d-e)");
  cmd->add_option("--train-view", o->train_view, "the start view the policies were trained from");
  cmd->add_option("--test-views", o->test_views, "view sets (paper, hard, consistency) or specs, comma-separated")->capture_default_str();
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--method", o->method, "trained method")->capture_default_str();
  cmd->add_option("--name", o->name, "matrix name")->capture_default_str();
  cmd->add_option("--runs", o->runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "seeds 0..N-1 (default: every seed<k> directory found)")->check(CLI::Range(1, 1000));
  cmd->add_option("--episodes", o->episodes, "episodes per test view")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_flag("--allow-unfinished", o->allow_unfinished, "evaluate unfinished runs from their newest checkpoint");
  cmd->callback([o] { run_robustness(*o); });
}

}  // namespace sb::bench
