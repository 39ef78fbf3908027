// `sensorbench eval`: evaluate a trained run, a checkpoint or an exported policy.
#include <memory>
#include <nlohmann/json.hpp>

#include "agents/runtime.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/report/report.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;

struct EvalOptions {
  std::string run, method, checkpoint, env, view, preset = "small";
  std::vector<std::string> sets;
  int episodes = 10;
  std::uint64_t seed = 0;
  bool json = false;
  std::string trace;  // per-step CSV
};

void run_eval(const EvalOptions& o) {
  nlohmann::json config;
  fs::path source;
  if (!o.run.empty()) {
    if (!o.method.empty() || !o.checkpoint.empty()) throw UsageError("use either --run or --method with --checkpoint, not both");
    const fs::path cfg_file = fs::path(o.run) / "config.json";
    if (!fs::exists(cfg_file)) throw UsageError("'" + o.run + "' is not a run directory (no config.json)");
    config = read_json_file(cfg_file).at("resolved");
    source = fs::path(o.run) / "policy.pt";
    if (!fs::exists(source)) {
      // An unfinished run: its newest checkpoint.
      source = latest_checkpoint(o.run);
      if (source.empty()) throw UsageError("run '" + o.run + "' has neither policy.pt nor a checkpoint");
    }
  } else {
    if (o.method.empty() || o.checkpoint.empty() || o.env.empty()) throw UsageError("give --run DIR, or --method, --checkpoint and --env");
    checked_env(o.env);
    config = resolve_config(find_method(o.method), o.env, o.view.empty() ? "d3a90e-45" : o.view, o.seed, o.preset, o.sets);
    source = o.checkpoint;
    if (!fs::exists(source)) throw UsageError("checkpoint '" + source.string() + "' does not exist");
  }
  if (!o.view.empty()) config["view"] = sim::format_viewpoint(checked_view(o.view));
  agents::set_compute_threads(1);
  const agents::MethodInfo& method = find_method(config.at("method"));
  auto learner = make_learner(config, {});  // acting needs no datasets
  load_learner_state(*learner, source);
  // --trace: every agent step's reward, camera, view error and proprioceptive observation, to
  // tell when in an episode the camera or the body goes wrong.
  std::string trace;
  EvalStepHook hook;
  if (!o.trace.empty()) {
    check_writable(o.trace);
    hook = [&trace](int k, int t, const sim::Step& s) {
      if (trace.empty()) {
        trace = "episode,t,reward,camera_d,camera_a,camera_e,view_error";
        for (std::size_t i = 0; i < s.obs.proprio.size(); ++i) trace += ",proprio_" + std::to_string(i);
        trace += "\n";
      }
      trace += std::to_string(k) + "," + std::to_string(t) + "," + f4(s.reward) + "," + f4(s.obs.camera.d) + "," + f4(s.obs.camera.a) + "," +
               f4(s.obs.camera.e) + "," + f4(sim::viewpoint_error(s.obs.camera));
      for (double x : s.obs.proprio) trace += "," + f4(x);
      trace += "\n";
    };
  }
  const EvalResult r = evaluate(*learner, make_env_config(config, method.needs), o.episodes, config.at("seed").get<std::uint64_t>() + o.seed, hook);
  if (!o.trace.empty()) write_file_atomic(o.trace, trace);
  const sim::Viewpoint cam = r.mean_final_camera();
  std::printf("%s on %s from %s: return %.1f +- %.1f over %d episodes; final camera %s, view error %.3f -> %.3f\n",
              config["method"].get<std::string>().c_str(), config["env"].get<std::string>().c_str(), config["view"].get<std::string>().c_str(), r.mean(),
              r.stddev(), o.episodes, viewpoint_text(cam).c_str(), r.mean_view_error(false), r.mean_view_error(true));
  if (o.json) {
    nlohmann::json j = {{"method", config["method"]},
                        {"env", config["env"]},
                        {"view", config["view"]},
                        {"episodes", o.episodes},
                        {"return_mean", r.mean()},
                        {"return_std", r.stddev()},
                        {"returns", r.returns},
                        {"final_camera", {cam.d, cam.a, cam.e}},
                        {"view_error_start", r.mean_view_error(false)},
                        {"view_error_final", r.mean_view_error(true)},
                        {"source", source.string()}};
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a run (--run DIR) or a checkpoint/policy file (--method M --checkpoint F --env E)");
  cmd->add_option("--run", o->run, "run directory (uses policy.pt, else the newest checkpoint)");
  cmd->add_option("--method", o->method, "method of --checkpoint");
  cmd->add_option("--checkpoint", o->checkpoint, "checkpoint directory or exported policy file (e.g. results/experts/cheetah.pt)");
  cmd->add_option("--env", o->env, "env of --checkpoint");
  cmd->add_option("--view", o->view, "start viewpoint (default: the run's, or the expert view)");
  cmd->add_option("--preset", o->preset, "preset for --method (sizes must match the checkpoint)")->capture_default_str();
  cmd->add_option("--set", o->sets, "config override for --method");
  cmd->add_option("--episodes", o->episodes, "evaluation episodes")->capture_default_str()->check(CLI::Range(1, 10000));
  cmd->add_option("--seed", o->seed, "offset of the evaluation seeds")->capture_default_str();
  cmd->add_flag("--json", o->json, "print one JSON object as the last line");
  cmd->add_option("--trace", o->trace, "write every agent step (reward, camera, view error, proprio) to this CSV");
  cmd->callback([o] { run_eval(*o); });
}

void add_methods_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("methods", "List the registered methods and presets");
  cmd->callback([] {
    for (const auto& m : methods()) std::printf("%-18s %s\n", m.name.c_str(), m.summary.c_str());
    std::printf("\npresets:");
    for (const auto& p : preset_names()) std::printf(" %s", p.c_str());
    std::printf("\n");
  });
}

}  // namespace sb::bench
