// `sensorbench views`: the paper's seven named views of one robot, as a labelled grid.
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/image_io.hpp"

namespace sb::bench {

namespace {

struct ViewsOptions {
  std::string env = "walker";
  std::string out = "views.png";
  int size = 64;
  int scale = 4;
  std::uint64_t seed = 0;
  bool rest = true;
};

void run_views(const ViewsOptions& o) {
  checked_env(o.env);
  check_writable(o.out);
  sim::EnvConfig cfg;
  cfg.env = o.env;
  cfg.render_options.width = cfg.render_options.height = o.size;
  sim::Env env(cfg);
  env.reset(o.seed);
  if (o.rest) {
    // The model's reference pose (walker standing; cheetah settled from it), as in DMC's pictures.
    auto& physics = env.physics();
    physics.reset(Eigen::VectorXd::Zero(physics.dof()), Eigen::VectorXd::Zero(physics.dof()));
    if (o.env.rfind("cheetah", 0) == 0)
      for (int i = 0; i < sim::CheetahRun::kSettleControlSteps; ++i) physics.step(nullptr);
  }
  std::vector<cv::Mat> tiles;
  for (const auto& nv : sim::paper_views())
    tiles.push_back(labelled(to_bgr(env.render(nv.view), o.scale), nv.label + " " + sim::format_viewpoint(nv.view)));
  write_image(o.out, grid(tiles, 4));
}

}  // namespace

void add_views_command(CLI::App& app) {
  auto opts = std::make_shared<ViewsOptions>();
  CLI::App* cmd = app.add_subcommand("views", "Render the paper's seven named views into one labelled grid image");
  cmd->add_option("--env", opts->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--out", opts->out, "output image (.png)")->capture_default_str();
  cmd->add_option("--size", opts->size, "rendered image size in pixels (the agent sees 64)")->capture_default_str()->check(CLI::Range(8, 1024));
  cmd->add_option("--scale", opts->scale, "nearest-neighbour enlargement in the grid")->capture_default_str()->check(CLI::Range(1, 16));
  cmd->add_option("--seed", opts->seed, "episode seed (with --no-rest)")->capture_default_str();
  cmd->add_flag("!--no-rest", opts->rest, "show a random initial state instead of the reference pose");
  cmd->callback([opts] { run_views(*opts); });
}

}  // namespace sb::bench
