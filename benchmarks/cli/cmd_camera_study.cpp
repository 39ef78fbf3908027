// `sensorbench camera-study`: issue 15's protocol for choosing SENSOR's camera defaults. Each
// variant (a label and --set lines) is trained from each train view (default: the four hard
// views) for --steps env steps by the matrix scheduler (resumable, --jobs cells at once), then
// every trained policy is evaluated, unchanged, from every test view with the camera recorded
// at each step. One table says whether the camera found the expert view: camera-study.csv.
//   RUNS/NAME/<env>/<method>/<variant>/<train view>/seed<k>        training runs (matrix cells)
//   RUNS/NAME/camera-study/<env>/<variant>/<train view>/seed<k>/<sensor eval>/<test view>/  evaluations
//   OUT/camera-study.csv, OUT/trajectories-<variant>-<train view>.png
#include <algorithm>
#include <cstdio>
#include <map>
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

struct CameraStudyOptions {
  std::string env = "cheetah", method = "sensor", preset = "small", name = "camera-study", runs = "runs", out;
  std::vector<std::string> variants, sets, train_views = {"hard"}, test_views = {"hard"}, sensor_evals = {"mode"};
  long steps = 50000;
  int seeds = 1, episodes = 3, jobs = 1, threads = 0;
  bool plan = false, eval_only = false, quiet = false;
};

std::vector<std::string> expanded_views(const std::vector<std::string>& items) {
  std::vector<std::string> views;
  for (const auto& part : split_lists(items))
    for (const auto& v : expand_view_set(part))
      if (std::find(views.begin(), views.end(), v) == views.end()) views.push_back(v);
  if (views.empty()) throw UsageError("the view list is empty");
  return views;
}

void run_study_cells(const CameraStudyOptions& o, const MatrixSpec& spec) {
  std::vector<std::string> args = {"matrix"};
  for (const auto& a : matrix_args(spec)) args.push_back(a);
  args.insert(args.end(), {"--jobs", std::to_string(o.jobs)});
  if (o.quiet) args.push_back("--quiet");
  if (o.threads > 0) args.insert(args.end(), {"--threads", std::to_string(o.threads)});
  CLI::App matrix_app;
  add_matrix_command(matrix_app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses a vector from its back
  matrix_app.parse(reversed);
}

void run_camera_study(const CameraStudyOptions& o) {
  if (o.variants.empty()) throw UsageError("camera-study needs at least one --variant LABEL|key=value|... (a bare LABEL runs the defaults)");
  const std::vector<std::string> sensor_evals = split_lists(o.sensor_evals);
  for (const auto& e : sensor_evals)
    if (e != "mode" && e != "sample") throw UsageError("--sensor-eval must list mode and/or sample, got '" + e + "'");
  MatrixSpec spec;
  spec.preset = o.preset;
  spec.name = o.name;
  spec.runs = o.runs;
  spec.envs = {checked_env(o.env)};
  spec.methods = {o.method};
  spec.views = expanded_views(o.train_views);
  spec.seeds = o.seeds;
  spec.sets = o.sets;
  spec.sets.push_back("run.env_steps=" + std::to_string(o.steps));
  spec.variants = o.variants;
  spec = complete_spec(spec);
  const std::vector<std::string> tests = expanded_views(o.test_views);
  const std::vector<Cell> cells = expand_cells(spec);
  if (o.plan) {
    std::printf("cell\tvariant\ttrain_view\tseed\tstate\tdir\n");
    for (const auto& c : cells)
      std::printf("%d\t%s\t%s\t%d\t%s\t%s\n", c.index, cell_variant(spec, c).label.c_str(), c.view.c_str(), c.seed, to_string(cell_state(spec, c)),
                  c.dir.c_str());
    return;
  }
  if (!o.eval_only) run_study_cells(o, spec);

  // Every cell must be finished before anything is evaluated: a table of half-trained rows
  // would look like a result.
  std::vector<std::string> unfinished;
  for (const auto& c : cells)
    if (cell_state(spec, c) != CellState::kDone || !fs::exists(c.dir / "policy.pt")) unfinished.push_back(c.dir.string());
  if (!unfinished.empty())
    throw UsageError(std::to_string(unfinished.size()) + " of " + std::to_string(cells.size()) + " study runs are not finished (first: " + unfinished.front() +
                     "); rerun the same camera-study command without --eval-only to train them");

  const agents::MethodInfo& method = find_method(o.method);
  agents::set_compute_threads(1);
  const fs::path eval_root = fs::path(o.runs) / o.name / "camera-study" / spec.envs[0];
  const fs::path out = o.out.empty() ? fs::path(o.runs) / o.name : fs::path(o.out);
  fs::create_directories(out);
  std::string csv =
      "env,variant,train_view,test_view,seed,sensor_eval,env_steps,episodes,view_error_start,view_error_final,error_ratio,return_mean,return_std,"
      "final_d,final_a,final_e\n";
  std::map<std::pair<std::string, std::string>, std::vector<CameraTrack>> tracks;  // (variant dir, train view) -> tracks
  for (const auto& c : cells) {
    const Variant v = cell_variant(spec, c);
    const json status = read_json_file(c.dir / "status.json");
    for (const auto& mode : sensor_evals) {
      json config = read_json_file(c.dir / "config.json").at("resolved");
      // A fixed-camera method (a control: its error ratio is 1) has no sensor policy to sample.
      if (config.at("agent").contains("sensor_eval")) config["agent"]["sensor_eval"] = mode;
      else if (mode != "mode") throw UsageError("method '" + o.method + "' has no sensor policy to sample (--sensor-eval sample)");
      auto learner = make_learner(config, {});
      load_learner_state(*learner, c.dir / "policy.pt");
      for (const auto& test : tests) {
        config["view"] = test;
        const EvalResult r = evaluate(*learner, make_env_config(config, method.needs), o.episodes, config.at("seed").get<std::uint64_t>());
        const fs::path dir = eval_root / v.dir / c.view / ("seed" + std::to_string(c.seed)) / mode / test;
        fs::create_directories(dir.parent_path());
        write_view_evaluation(dir, c.dir, c.dir / "policy.pt", c.view, test, r);
        const double start = r.mean_view_error(false), final = r.mean_view_error(true);
        const sim::Viewpoint cam = r.mean_final_camera();
        csv += spec.envs[0] + "," + v.label + "," + c.view + "," + test + "," + std::to_string(c.seed) + "," + mode + "," +
               std::to_string(status.value("env_steps", 0L)) + "," + std::to_string(r.returns.size()) + "," + fmt(start) + "," + fmt(final) + "," +
               (start > 0 ? fmt(final / start) : std::string("nan")) + "," + fmt(r.mean()) + "," + fmt(r.stddev()) + "," + fmt(cam.d) + "," +
               fmt(cam.a) + "," + fmt(cam.e) + "\n";
        if (mode == sensor_evals.front())
          for (const auto& path : r.cameras) tracks[{v.dir, c.view}].push_back({test, path});
        if (!o.quiet) std::printf("  %-16s trained from %-11s seed%d %-6s from %-11s return %7.1f  view error %.3f -> %.3f  camera (%.2f, %.2f, %.2f)\n", v.label.c_str(),
                    c.view.c_str(), c.seed, mode.c_str(), test.c_str(), r.mean(), start, final, cam.d, cam.a, cam.e);
        std::fflush(stdout);
      }
    }
  }
  write_file_atomic(out / "camera-study.csv", csv);
  for (const auto& [key, t] : tracks)
    write_image(out / ("trajectories-" + key.first + "-" + key.second + ".png"),
                camera_tracks_figure(o.method + " on " + spec.envs[0] + ", " + key.first + ", trained from " + key.second + ": camera from each test view", t));
  std::printf("wrote %s and %zu trajectory figure(s) in %s\n", (out / "camera-study.csv").c_str(), tracks.size(), out.c_str());
}

// The last row's value of `column` in a CSV (empty when absent).
std::string last_value(const fs::path& file, const std::string& column) {
  if (!fs::exists(file)) return "";
  const auto rows = read_csv(file);
  if (rows.size() < 2) return "";
  const auto it = std::find(rows[0].begin(), rows[0].end(), column);
  if (it == rows[0].end()) return "";
  const std::size_t i = static_cast<std::size_t>(it - rows[0].begin());
  return i < rows.back().size() ? rows.back()[i] : "";
}

// screen.csv: one row per run directory under --runs (each a `train --out` of a screen), its
// last evaluation (and its wall_s: on one thread, the run's core-seconds), and what its resolved config changes from the baseline run's (key=value,
// space-separated), so that the table says what each variant was without anyone typing it.
// (No commit column: runs made before 1e1a087 recorded the source tree's HEAD at their start,
// not their binary's; results/README.md names the binaries.)
// The run an entry of --runs names: the entry itself, or the first run directory below it (a
// lane's <setting>/<view>/seed0 layout); empty when there is none.
fs::path run_of(const fs::path& entry) {
  if (fs::exists(entry / "config.json")) return entry;
  if (!fs::is_directory(entry)) return {};
  std::vector<fs::path> found;
  for (const auto& e : fs::recursive_directory_iterator(entry))
    if (e.is_directory() && fs::exists(e.path() / "config.json")) found.push_back(e.path());
  std::sort(found.begin(), found.end());
  return found.empty() ? fs::path() : found.front();
}

void write_screen_table(const fs::path& runs, const std::string& baseline, const fs::path& out) {
  const fs::path base_dir = run_of(runs / baseline);
  if (base_dir.empty()) throw UsageError("no baseline run '" + (runs / baseline).string() + "' (a directory with config.json, or one below it)");
  const json base = read_json_file(base_dir / "config.json").at("resolved");
  std::vector<std::pair<std::string, fs::path>> dirs;  // (name under --runs, run directory)
  for (const auto& e : fs::directory_iterator(runs)) {
    const fs::path run = e.is_directory() ? run_of(e.path()) : fs::path();
    if (!run.empty() && fs::exists(run / "eval.csv")) dirs.emplace_back(e.path().filename().string(), run);
  }
  std::sort(dirs.begin(), dirs.end());
  std::string csv = "run,changes,state,env_steps,return_mean,return_std,final_d,final_a,final_e,view_error_start,view_error_final,error_ratio,d_expert,d_imagined,wall_s\n";
  for (const auto& [name, d] : dirs) {
    const json cfg = read_json_file(d / "config.json").at("resolved");
    std::string changes;
    // A key added to the code after the baseline ran is absent from its config; at the value the
    // baseline ran with (older_run_defaults) it is no change.
    const json defaults = older_run_defaults(find_method(cfg.at("method").get<std::string>()));  // the harness's keys too
    for (const json& op : json::diff(base, cfg)) {
      const std::string path = op.value("path", std::string());
      if (path == "/run/env_steps" || path == "/run/threads") continue;
      if (op.value("op", std::string()) == "add" && defaults.contains(json::json_pointer(path)) && defaults.at(json::json_pointer(path)) == op["value"])
        continue;
      std::string key = path.substr(1);
      std::replace(key.begin(), key.end(), '/', '.');
      changes += (changes.empty() ? "" : " ") + key + "=" + (op.contains("value") ? op["value"].dump() : std::string("(removed)"));
    }
    std::replace(changes.begin(), changes.end(), ',', ';');  // CSV-safe: lists print as [a;b;c]
    const json status = fs::exists(d / "status.json") ? read_json_file(d / "status.json") : json::object();
    const fs::path eval = d / "eval.csv";
    const std::string start = last_value(eval, "view_error_start"), final = last_value(eval, "view_error_final");
    const std::string ratio = !start.empty() && !final.empty() && std::stod(start) > 0 ? fmt(std::stod(final) / std::stod(start)) : "";
    csv += name + "," + (changes.empty() ? "(baseline)" : changes) + "," + status.value("state", std::string("unknown")) + "," + last_value(eval, "env_step") + "," + last_value(eval, "return_mean") + "," +
           last_value(eval, "return_std") + "," + last_value(eval, "camera_d") + "," + last_value(eval, "camera_a") + "," + last_value(eval, "camera_e") +
           "," + start + "," + final + "," + ratio + "," + last_value(d / "train.csv", "d_expert") + "," + last_value(d / "train.csv", "d_imagined") + "," + last_value(eval, "wall_s") + "\n";
  }
  write_file_atomic(out, csv);
  std::printf("wrote %s (%zu runs)\n", out.c_str(), dirs.size());
}

}  // namespace

void add_screen_table_command(CLI::App& app) {
  auto runs = std::make_shared<std::string>(), baseline = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("screen-table",
                                     "Tabulate a screen of train runs (the directories under --runs): each run's last evaluation and the config "
                                     "keys in which it differs from the --baseline run, as one CSV");
  cmd->add_option("--runs", *runs, "the directory holding the screen's run directories")->required();
  cmd->add_option("--baseline", *baseline, "the run (a directory name under --runs) the others are compared with")->required();
  cmd->add_option("--out", *out, "the CSV to write")->required();
  cmd->callback([=] { write_screen_table(*runs, *baseline, *out); });
}

void add_camera_study_command(CLI::App& app) {
  auto o = std::make_shared<CameraStudyOptions>();
  CLI::App* cmd = app.add_subcommand("camera-study",
                                     "Train each --variant from each train view for --steps env steps (matrix cells, resumable), evaluate every "
                                     "policy from every test view, and write camera-study.csv (variant, train view, test view, view error at "
                                     "start and end, their ratio, return) and the camera trajectory figures");
  cmd->add_option("--variant", o->variants, "LABEL|key=value|... (repeatable; a bare LABEL = the defaults)");
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--method", o->method, "the method (an active-camera one, or a fixed-camera control)")->capture_default_str();
  cmd->add_option("--preset", o->preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--steps", o->steps, "env steps per training run")->capture_default_str()->check(CLI::Range(1L, 100000000L));
  cmd->add_option("--train-views", o->train_views, "view sets or specs to train from, comma-separated")->capture_default_str();
  cmd->add_option("--test-views", o->test_views, "view sets or specs to evaluate from, comma-separated")->capture_default_str();
  cmd->add_option("--sensor-eval", o->sensor_evals, "the camera part of the evaluation policy: mode, sample, or mode,sample")->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "seeds 0..N-1 per variant and train view")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--episodes", o->episodes, "evaluation episodes per test view")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--set", o->sets, "config override for every run (before the variant's own)");
  cmd->add_option("--jobs", o->jobs, "training runs at once")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--threads", o->threads, "compute threads per run (default: cores / jobs)")->check(CLI::Range(1, 64));
  cmd->add_option("--runs", o->runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--name", o->name, "study name: runs go to RUNS/NAME/...")->capture_default_str();
  cmd->add_option("--out", o->out, "where camera-study.csv and the figures go (default: RUNS/NAME)");
  cmd->add_flag("--plan", o->plan, "print the training runs and their states, run nothing");
  cmd->add_flag("--eval-only", o->eval_only, "train nothing; evaluate the finished runs");
  cmd->add_flag("--quiet", o->quiet, "no progress output (failures still go to stderr)");
  cmd->callback([o] { run_camera_study(*o); });
}

}  // namespace sb::bench
