// `sensorbench demos`: record expert demonstrations or random-policy prior data to HDF5.
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/image_io.hpp"

namespace sb::bench {

void add_demos_command(CLI::App& app) {
  auto r = std::make_shared<DemoRequest>();
  auto out = std::make_shared<std::string>();
  auto expert = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("demos", "Record expert demonstrations (or random-policy prior data) into an HDF5 dataset");
  cmd->add_option("--env", r->env, "walker or cheetah")->required();
  cmd->add_option("--view", r->view, "camera viewpoint of the recording")->capture_default_str();
  cmd->add_option("--episodes", r->episodes, "episodes to record")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--policy", r->policy, "expert (the shipped weights) or random")->capture_default_str();
  cmd->add_option("--expert", *expert, "expert weights (default results/experts/<env>.pt)");
  cmd->add_option("--seed", r->seed, "seed of the episodes")->capture_default_str();
  cmd->add_option("--time-limit", r->time_limit, "control steps per episode")->capture_default_str()->check(CLI::Range(2, 100000));
  cmd->add_option("--out", *out, "output file (.h5)")->required();
  cmd->add_flag("--quiet", r->quiet, "no per-episode lines");
  cmd->callback([r, out, expert] {
    checked_env(r->env);
    r->view = sim::format_viewpoint(checked_view(r->view));
    r->expert = *expert;
    const std::filesystem::path file = *out;
    if (!file.parent_path().empty()) std::filesystem::create_directories(file.parent_path());
    check_writable(file);
    const double mean = record_dataset(*r, file);
    std::printf("wrote %d %s episodes of %s from %s to %s (mean return %.1f)\n", r->episodes, r->policy.c_str(), r->env.c_str(), r->view.c_str(),
                out->c_str(), mean);
  });
}

}  // namespace sb::bench
