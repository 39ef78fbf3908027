// `sensorbench train`: one run of one method into one directory.
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::bench {

namespace {

struct TrainOptions {
  std::string method, env, view = "d3a90e-45", preset = "small", out, demos;
  std::vector<std::string> sets;
  std::uint64_t seed = 0;
  int threads = 0;
  long steps = 0;
  bool resume = false, quiet = false;
};

void run_train(const TrainOptions& o) {
  const agents::MethodInfo& method = find_method(o.method);
  checked_env(o.env);
  const std::string view = sim::format_viewpoint(checked_view(o.view));
  std::vector<std::string> sets = o.sets;
  if (o.threads > 0) sets.push_back("run.threads=" + std::to_string(o.threads));
  if (o.steps > 0) sets.push_back("run.env_steps=" + std::to_string(o.steps));
  RunRequest req;
  req.config = resolve_config(method, o.env, view, o.seed, o.preset, sets);
  req.dir = o.out;
  req.resume = o.resume;
  req.quiet = o.quiet;
  req.data = prepare_datasets(method, req.config, o.demos, o.quiet);
  run_training(req);
  if (!o.quiet) std::printf("finished %s on %s from %s: %s\n", o.method.c_str(), o.env.c_str(), view.c_str(), o.out.c_str());
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cmd = app.add_subcommand("train", "Train one method on one env from one start view into a run directory");
  cmd->add_option("--method", o->method, "method name (see `sensorbench methods`)")->required();
  cmd->add_option("--env", o->env, "walker or cheetah")->required();
  cmd->add_option("--view", o->view, "start viewpoint of the agent's camera")->capture_default_str();
  cmd->add_option("--preset", o->preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--set", o->sets, "override a config key, e.g. --set agent.eps0=0.3 (repeatable)");
  cmd->add_option("--demos", o->demos, "expert demonstrations (HDF5); default: built on demand under data/");
  cmd->add_option("--seed", o->seed, "run seed")->capture_default_str();
  cmd->add_option("--threads", o->threads, "compute threads (default: the preset's run.threads)")->check(CLI::Range(1, 64));
  cmd->add_option("--steps", o->steps, "env steps of training (shorthand for --set run.env_steps=N)")->check(CLI::Range(1L, 1000000000L));
  cmd->add_option("--out", o->out, "run directory")->required();
  cmd->add_flag("--resume", o->resume, "continue the run in --out from its last checkpoint");
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->callback([o] { run_train(*o); });
}

}  // namespace sb::bench
