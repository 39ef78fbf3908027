// `sensorbench render`: roll out a simple policy from one viewpoint; a frame strip and a video.
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/image_io.hpp"

namespace sb::bench {

namespace {

struct RenderOptions {
  std::string env = "walker";
  std::string view = "d3a90e-45";
  int steps = 100;
  std::string policy = "random";
  std::string out = "strip.png";
  std::string video;
  int frames = 10;
  int size = 64;
  int scale = 3;
  std::uint64_t seed = 0;
};

void run_render(const RenderOptions& o) {
  checked_env(o.env);
  const sim::Viewpoint view = checked_view(o.view);
  if (o.policy != "random" && o.policy != "zero") throw UsageError("unknown --policy '" + o.policy + "' (known: random, zero)");
  check_writable(o.out);
  sim::EnvConfig cfg;
  cfg.env = o.env;
  cfg.start_view = view;
  cfg.action_repeat = 1;
  cfg.render_options.width = cfg.render_options.height = o.size;
  sim::Env env(cfg);
  sim::Rng rng(o.seed + 1);
  sim::Observation obs = env.reset(o.seed);
  std::unique_ptr<VideoFile> video;
  if (!o.video.empty()) video = std::make_unique<VideoFile>(o.video, cv::Size(o.size * o.scale, o.size * o.scale), 1.0 / (env.physics().spec().physics_dt * env.physics().spec().substeps));
  const int every = std::max(1, o.steps / o.frames);
  std::vector<cv::Mat> tiles;
  double ret = 0.0;
  for (int t = 0; t <= o.steps; ++t) {
    const cv::Mat frame = to_bgr(obs.image, o.scale);
    if (video) video->add(frame);
    if (t % every == 0 && static_cast<int>(tiles.size()) < o.frames) tiles.push_back(labelled(frame, "t=" + std::to_string(t)));
    if (t == o.steps) break;
    const sim::Action action = o.policy == "random" ? random_motor_action(rng) : sim::Action{};
    const sim::Step step = env.step(action);
    ret += step.reward;
    obs = step.obs;
    if (step.terminated || step.truncated) obs = env.reset(o.seed + t + 1);
  }
  write_image(o.out, grid(tiles, static_cast<int>(tiles.size())));
  if (video) video->close();
  std::printf("%s from %s, %d control steps, policy %s: return %.2f -> %s%s%s\n", o.env.c_str(), sim::format_viewpoint(view).c_str(), o.steps,
              o.policy.c_str(), ret, o.out.c_str(), o.video.empty() ? "" : ", ", o.video.c_str());
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto opts = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand("render", "Roll out a random or zero policy and save a frame strip (and a video)");
  cmd->add_option("--env", opts->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--view", opts->view, "camera viewpoint, e.g. d5a60e-20, or expert|easy|medium|hard")->capture_default_str();
  cmd->add_option("--steps", opts->steps, "control steps to simulate")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--policy", opts->policy, "random or zero")->capture_default_str();
  cmd->add_option("--out", opts->out, "frame strip image (.png)")->capture_default_str();
  cmd->add_option("--video", opts->video, "also write every frame to this video (.mp4 or .avi)");
  cmd->add_option("--frames", opts->frames, "frames in the strip")->capture_default_str()->check(CLI::Range(1, 100));
  cmd->add_option("--size", opts->size, "rendered image size in pixels")->capture_default_str()->check(CLI::Range(8, 1024));
  cmd->add_option("--scale", opts->scale, "nearest-neighbour enlargement")->capture_default_str()->check(CLI::Range(1, 16));
  cmd->add_option("--seed", opts->seed, "episode and policy seed")->capture_default_str();
  cmd->callback([opts] { run_render(*opts); });
}

}  // namespace sb::bench
