// `sensorbench mi`: the SENSOR paper's Sec. 3.2 analysis. The same states (from the expert's
// and from random-policy trajectories) are rendered from the expert's view and from agent views
// that move one camera parameter away from it; MINE (DisentanGAIL's estimator, on a conv
// statistics network over the paired images) estimates the mutual information of each pair of
// observation streams. Beside it, DisentanGAIL is trained for a short run from each agent view,
// so that MI can be read against what a domain-alignment method achieves from there.
// Writes OUT/mi-<env>-<vary>.csv and OUT/mi-<env>-<vary>.png (MI against the varied parameter),
// plus OUT/mi-return-<env>-<vary>.png when runs were trained; the runs go to
// RUNS/mi/<env>/disentangail/<view>/seed<k> (resumable, finished ones reused).
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "agents/runtime.hpp"
#include "baselines/disentangail/mine.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/report/plot.hpp"
#include "benchmarks/report/report.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct MiOptions {
  std::string env = "cheetah", vary = "d", preset = "small", runs = "runs", out;
  std::vector<double> values;
  int episodes = 10, stride = 5, mine_steps = baselines::disentangail::PairedMiOptions{}.steps, batch = 64, threads = 1;
  long train_steps = 10000;
  std::uint64_t seed = 0;
  bool quiet = false;
};

// uint8 [N, S, S, 3] of one view's frames.
torch::Tensor stack_frames(const std::vector<sim::Image>& frames) {
  const int s = frames.at(0).width;
  torch::Tensor t = torch::empty({static_cast<long>(frames.size()), s, s, 3}, torch::kUInt8);
  for (std::size_t i = 0; i < frames.size(); ++i) std::memcpy(t[static_cast<long>(i)].data_ptr(), frames[i].rgb.data(), frames[i].rgb.size());
  return t;
}

// DisentanGAIL's return after a short run from `view`, training it when not yet finished.
std::pair<double, long> short_run_return(const MiOptions& o, const std::string& view) {
  const agents::MethodInfo& method = find_method("disentangail");
  const json config = resolve_config(method, o.env, view, o.seed, o.preset,
                                     {"run.env_steps=" + std::to_string(o.train_steps), "run.threads=" + std::to_string(o.threads)});
  const fs::path dir = fs::path(o.runs) / "mi" / o.env / "disentangail" / view / ("seed" + std::to_string(o.seed));
  const bool finished = fs::exists(dir / "status.json") && read_json_file(dir / "status.json").value("state", "") == "finished";
  if (!finished) train_or_resume(config, dir, o.quiet);
  const json status = read_json_file(dir / "status.json");
  if (!status.contains("final_return") || status["final_return"].is_null()) throw UsageError("'" + dir.string() + "' has no final return");
  return {status["final_return"].get<double>(), status.value("env_steps", 0L)};
}

void run_mi(const MiOptions& o) {
  checked_env(o.env);
  if (o.episodes < 1 || o.stride < 1 || o.mine_steps < 1 || o.batch < 2 || o.train_steps < 0 || o.threads < 1)
    throw UsageError("--episodes, --stride, --mine-steps and --threads must be positive, --batch at least 2, --train-steps not negative");
  const ViewSweep sweep = view_sweep(o.vary, o.values);
  const std::vector<double>& values = sweep.values;
  std::vector<sim::Viewpoint> views = {sim::kExpertView};
  views.insert(views.end(), sweep.views.begin(), sweep.views.end());
  const fs::path out = o.out.empty() ? source_dir() / "results" / "mi" : fs::path(o.out);
  const std::string stem = "mi-" + o.env + "-" + o.vary;
  std::error_code ec;
  fs::create_directories(out, ec);  // check_writable names the problem when this failed
  check_writable(out / (stem + ".csv"));
  agents::set_compute_threads(o.threads);

  // The same states from every view: the expert's and the random policy's trajectories.
  std::vector<std::vector<sim::Image>> frames(views.size());
  for (const char* policy : {"expert", "random"}) {
    DemoRequest r;
    r.env = o.env;
    r.policy = policy;
    r.episodes = o.episodes;
    r.seed = o.seed;
    r.quiet = true;
    auto part = render_states_from_views(r, views, o.stride);
    for (std::size_t v = 0; v < views.size(); ++v) frames[v].insert(frames[v].end(), part[v].begin(), part[v].end());
  }
  const torch::Tensor expert_frames = stack_frames(frames[0]);

  std::string csv = "env,vary,value,view,view_gap,mi_bits,mi_bits_std,mine_train_bits,pairs,disentangail_return,disentangail_env_steps\n";
  Series mi_series, return_series;
  mi_series.label = "MI(agent view; expert view), bits";
  return_series.label = "DisentanGAIL return after " + std::to_string(o.train_steps) + " env steps";
  for (std::size_t k = 0; k < values.size(); ++k) {
    const sim::Viewpoint& view = views[k + 1];
    const std::string spec = sim::format_viewpoint(view);
    baselines::disentangail::PairedMiOptions mo;
    mo.steps = o.mine_steps;
    mo.batch = o.batch;
    mo.seed = o.seed * 1000 + k;
    const auto est = baselines::disentangail::estimate_paired_mi(stack_frames(frames[k + 1]), expert_frames, mo);
    std::string ret = "", steps = "";
    if (o.train_steps > 0) {
      const auto [r, s] = short_run_return(o, spec);
      ret = f4(r), steps = std::to_string(s);
      return_series.x.push_back(values[k]);
      return_series.y.push_back(r);
    }
    if (!o.quiet) std::fprintf(stderr, "mi %s %s=%g (%s): %.3f bits%s%s\n", o.env.c_str(), o.vary.c_str(), values[k], spec.c_str(), est.bits,
                               ret.empty() ? "" : ", DisentanGAIL return ", ret.c_str());
    csv += o.env + "," + o.vary + "," + fmt(values[k]) + "," + spec + "," + f4(sim::viewpoint_error(view)) + "," + f4(est.bits) + "," +
           f4(est.bits_std) + "," + f4(est.train_bits) + "," + std::to_string(est.pairs) + "," + ret + "," + steps + "\n";
    mi_series.x.push_back(values[k]);
    mi_series.y.push_back(est.bits);
    mi_series.band.push_back(est.bits_std);
  }
  write_file_atomic(out / (stem + ".csv"), csv);
  const std::string& axis = sweep.axis_label;
  Plot mi_plot;
  mi_plot.title = o.env + ": MI between agent-view and expert-view observations";
  mi_plot.xlabel = axis;
  mi_plot.ylabel = "MI (bits, MINE)";
  mi_plot.series.push_back(mi_series);
  write_image(out / (stem + ".png"), mi_plot.render());
  if (!return_series.x.empty()) {
    Plot rp;
    rp.title = o.env + ": DisentanGAIL from each agent view";
    rp.xlabel = axis;
    rp.ylabel = "eval return";
    rp.series.push_back(return_series);
    write_image(out / ("mi-return-" + o.env + "-" + o.vary + ".png"), rp.render());
  }
  if (!o.quiet) std::fprintf(stderr, "mi: wrote %s\n", (out / (stem + ".csv")).c_str());
}

}  // namespace

void add_mi_command(CLI::App& app) {
  auto o = std::make_shared<MiOptions>();
  CLI::App* cmd = app.add_subcommand("mi", "Mutual information between expert-view and agent-view observations of the same states (MINE), "
                                           "against one camera parameter, beside DisentanGAIL's return from those views (paper Sec. 3.2)");
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--vary", o->vary, "the camera parameter moved away from the expert's: d, a or e")->capture_default_str();
  cmd->add_option("--values", o->values, "its values (default d: 1 2 3 4 6 8; a: 30 60 90 120 150; e: -10 -25 -45 -60 -80)");
  cmd->add_option("--episodes", o->episodes, "trajectories of each policy (expert, random)")->capture_default_str();
  cmd->add_option("--stride", o->stride, "keep every N-th observation of a trajectory")->capture_default_str();
  cmd->add_option("--mine-steps", o->mine_steps, "MINE training steps per view")->capture_default_str();
  cmd->add_option("--batch", o->batch, "MINE batch (pairs)")->capture_default_str();
  cmd->add_option("--train-steps", o->train_steps, "DisentanGAIL env steps per view (0: no runs)")->capture_default_str();
  cmd->add_option("--preset", o->preset, "preset of the DisentanGAIL runs")->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of the trajectories, the estimator and the runs")->capture_default_str();
  cmd->add_option("--threads", o->threads, "compute threads")->capture_default_str();
  cmd->add_option("--runs", o->runs, "root of the run tree (runs go to RUNS/mi/...)")->capture_default_str();
  cmd->add_option("--out", o->out, "output directory (default: results/mi in the source tree)");
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->callback([o] { run_mi(*o); });
}

}  // namespace sb::bench
