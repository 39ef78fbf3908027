// `sensorbench tune`: NLopt searches a method's hyperparameters by training short runs. Every
// trial is an ordinary run directory named by the hash of its resolved config, so a point seen
// before (in this search or an earlier one) reuses the finished run instead of training again.
#include <cmath>
#include <cstdio>
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/file_lock.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/report/plot.hpp"
#include "benchmarks/report/report_extra.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/scale/tune.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct TuneOptions {
  std::string method = "sensor", env = "cheetah", view = "d5a60e-20", params = "eps0,ensemble", algo = "LN_SBPLX", preset = "small";
  std::string runs = "runs";
  std::vector<std::string> sets;
  int budget = 20, threads = 1;
  long steps = 0;
  std::uint64_t seed = 0;
  bool verbose = false, quiet = false;
};

struct Trial {
  std::vector<double> x;
  std::vector<std::pair<std::string, double>> values;
  double objective = NAN;
  bool cached = false;
  fs::path dir;
};

bool finished(const fs::path& dir, long env_steps) {
  if (!fs::exists(dir / "status.json")) return false;
  const json s = read_json_file(dir / "status.json");
  return s.value("state", "") == "finished" && s.value("total_env_steps", -1L) == env_steps;
}

std::vector<std::string> x_columns(const std::vector<TuneParam>& params) {
  std::vector<std::string> cols;
  for (const auto& p : params) {
    if (p.kind == TuneParam::Kind::kEnsemble) cols.insert(cols.end(), {"x_N1", "x_N2_fraction"});
    else cols.push_back((p.log_scale ? "log10_" : "x_") + p.name);
  }
  return cols;
}

void write_study(const fs::path& dir, const std::string& title, const std::vector<TuneParam>& params, const std::vector<Trial>& trials) {
  std::string csv = "trial";
  for (const auto& c : x_columns(params)) csv += "," + c;
  for (const auto& p : params) csv += p.kind == TuneParam::Kind::kEnsemble ? ",N1,N2" : "," + p.name;
  csv += ",objective,best_objective,cached,run_dir\n";
  double best = -INFINITY;
  Series objective{"objective", {}, {}, {}, false, {}, {}, {}}, best_so_far{"best so far", {}, {}, {}, true, {}, {}, {}};
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    if (t.objective > best) best = t.objective;
    csv += std::to_string(i + 1);
    for (double x : t.x) csv.append(",").append(fmt(x));  // append: GCC 12 warns falsely on "," + string
    for (const auto& [name, v] : t.values) csv.append(",").append(fmt(v));
    csv += "," + fmt(t.objective) + "," + fmt(best) + "," + (t.cached ? "1" : "0") + "," + t.dir.string() + "\n";
    objective.x.push_back(static_cast<double>(i + 1)), objective.y.push_back(t.objective);
    best_so_far.x.push_back(static_cast<double>(i + 1)), best_so_far.y.push_back(best);
  }
  write_file_atomic(dir / "tune.csv", csv);
  Plot plot{title, "trial", "objective (mean eval return, last two evals)", {objective, best_so_far}};
  write_image(dir / "tune.png", plot.render(720, 420));
}

void run_tune(const TuneOptions& o) {
  const std::string env = checked_env(o.env);
  const std::string view = sim::format_viewpoint(checked_view(o.view));
  const agents::MethodInfo& method = find_method(o.method);
  check_tune_algorithm(o.algo);
  if (o.budget < 1) throw UsageError("--budget must be at least 1 (trials), got " + std::to_string(o.budget));
  if (o.steps < 0) throw UsageError("--steps must be positive");
  if (o.threads < 1) throw UsageError("--threads must be at least 1");

  std::vector<std::string> base_sets = o.sets;
  if (o.steps > 0) base_sets.push_back("run.env_steps=" + std::to_string(o.steps));
  const json base = resolve_config(method, env, view, o.seed, o.preset, base_sets);
  const std::vector<TuneParam> params = parse_tune_params(o.params, base);
  const TuneBox box = tune_box(params, base);
  const long env_steps = base["run"]["env_steps"];

  const fs::path study = fs::path(o.runs) / "tune" / (o.method + "-" + env + "-" + view);
  fs::create_directories(study);
  const FileLock lock((study / "tune.lock").string(), false);
  if (!lock.held()) throw UsageError("another tune is running in '" + study.string() + "'");
  if (!o.quiet) std::printf("tune %s on %s from %s: %s over %s, budget %d, %ld env steps per trial, seed %llu; trials in %s\n", o.method.c_str(), env.c_str(),
              view.c_str(), o.algo.c_str(), o.params.c_str(), o.budget, env_steps, static_cast<unsigned long long>(o.seed), study.c_str());
  std::fflush(stdout);

  std::vector<Trial> trials;
  const std::string title = "tune " + o.method + " " + env + " " + view + " (" + o.algo + ")";
  auto objective = [&](const std::vector<double>& x) {
    Trial t;
    t.x = x;
    t.values = tune_values(params, x);
    std::vector<std::string> sets = base_sets;
    for (const auto& s : tune_sets(params, x)) sets.push_back(s);
    sets.push_back("run.threads=" + std::to_string(o.threads));
    const json config = resolve_config(method, env, view, o.seed, o.preset, sets);
    t.dir = study / trial_name(config);
    t.cached = finished(t.dir, env_steps);
    if (!t.cached) {
      try {
        train_or_resume(config, t.dir, !o.verbose);
      } catch (const UsageError&) {
        throw;
      } catch (const std::exception& e) {
        std::string why = e.what();
        why = why.substr(0, why.find('\n'));
        write_json_file(t.dir / "status.json", {{"state", "failed"}, {"error", why}});
        throw std::runtime_error("trial " + std::to_string(trials.size() + 1) + " (" + t.dir.string() + ") failed: " + why);
      }
    }
    t.objective = tune_objective(t.dir);
    if (std::isnan(t.objective)) throw std::runtime_error("trial " + t.dir.string() + " has no evaluations");
    trials.push_back(t);
    write_study(study, title, params, trials);
    std::string what;
    for (const auto& [name, v] : t.values) what += (what.empty() ? "" : " ") + name + "=" + fmt(v);
    double best = -INFINITY;
    for (const auto& tr : trials) best = std::max(best, tr.objective);
    if (!o.quiet) std::printf("trial %zu/%d: %s -> %.2f%s (best %.2f)  %s\n", trials.size(), o.budget, what.c_str(), t.objective, t.cached ? " (cached)" : "", best,
                t.dir.filename().c_str());
    std::fflush(stdout);
    return t.objective;
  };

  std::vector<double> best_x;
  double best_f = NAN;
  const std::string reason = nlopt_maximise(o.algo, box, o.budget, static_cast<unsigned long>(o.seed), objective, best_x, best_f);
  if (trials.empty()) throw std::runtime_error("NLopt stopped before the first trial (" + reason + ")");
  std::size_t best = 0;
  for (std::size_t i = 1; i < trials.size(); ++i)
    if (trials[i].objective > trials[best].objective) best = i;
  int fresh = 0;
  for (const auto& t : trials) fresh += !t.cached;
  std::string sets;
  for (const auto& s : tune_sets(params, trials[best].x)) sets += " --set " + s;
  std::printf("stopped: %s after %zu trials (%d trained, %zu cached)\nbest: trial %zu, objective %.2f:%s\n  run dir %s\nwrote %s and %s\n", reason.c_str(),
              trials.size(), fresh, trials.size() - fresh, best + 1, trials[best].objective, sets.c_str(), trials[best].dir.c_str(),
              (study / "tune.csv").c_str(), (study / "tune.png").c_str());
}

}  // namespace

void add_tune_command(CLI::App& app) {
  auto o = std::make_shared<TuneOptions>();
  CLI::App* cmd = app.add_subcommand(
      "tune",
      "Search hyperparameters with NLopt, maximising the mean eval return over the last two evaluations (after step 0) of short "
      "training runs. --params: eps0 (agent.eps0 on a log10 scale, default [0.01, 2]); ensemble (agent.ensemble [N1, N2] relaxed "
      "to x1 in [1, 10] and x2 in [0, 1]: N1 = round(x1), N2 = 1 + round(x2 (N1 - 1))); agent.KEY=LO:HI[:log] for any numeric key "
      "(integers rounded). Each trial is a run directory RUNS/tune/<method>-<env>-<view>/trial-<config hash>; a point already "
      "trained reuses its finished run. Writes tune.csv and tune.png there");
  cmd->add_option("--method", o->method, "method to tune")->capture_default_str();
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--view", o->view, "start view of every trial")->capture_default_str();
  cmd->add_option("--params", o->params, "comma-separated: eps0[=LO:HI], ensemble[=N1LO:N1HI], agent.KEY=LO:HI[:log]")->capture_default_str();
  cmd->add_option("--budget", o->budget, "objective evaluations (a cached point counts but trains nothing)")->capture_default_str();
  cmd->add_option("--algo", o->algo, "NLopt algorithm: LN_SBPLX, LN_BOBYQA, LN_COBYLA, LN_NELDERMEAD, LN_NEWUOA_BOUND, LN_PRAXIS, GN_DIRECT, "
                  "GN_DIRECT_L, GN_DIRECT_L_RAND, GN_CRS2_LM, GN_ISRES, GN_ESCH")->capture_default_str();
  cmd->add_option("--preset", o->preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--steps", o->steps, "env steps per trial (default: the preset's)");
  cmd->add_option("--set", o->sets, "config override for every trial");
  cmd->add_option("--runs", o->runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of every trial (and of NLopt's stochastic algorithms)")->capture_default_str();
  cmd->add_option("--threads", o->threads, "compute threads per trial")->capture_default_str();
  cmd->add_flag("--verbose", o->verbose, "show each trial's training progress");
  cmd->add_flag("--quiet", o->quiet, "no per-trial lines (the result is still printed)");
  cmd->callback([o] { run_tune(*o); });
}

}  // namespace sb::bench
