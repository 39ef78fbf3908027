// `sensorbench bench-env`: control steps per second of the physics alone, of physics plus a
// render per step, and of the renderer alone. Reported as medians over --repeats runs.
#include <algorithm>
#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/stats.hpp"

namespace sb::bench {

namespace {

using Clock = std::chrono::steady_clock;

struct BenchEnvOptions {
  std::string env = "cheetah";
  std::string view = "d3a90e-45";
  int steps = 20000;
  int repeats = 1;
  int size = 64;
  int supersample = sim::RenderOptions{}.supersample;
  bool reflection = true;
  bool json = false;
};

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


// Control steps per second under a random policy; episode resets are excluded from the clock.
double rollout_rate(sim::Env& env, int steps, std::uint64_t seed) {
  sim::Rng rng(seed);
  env.reset(seed);
  double busy = 0.0;
  for (int t = 0; t < steps;) {
    const sim::Action a = random_motor_action(rng);
    const auto t0 = Clock::now();
    const sim::Step s = env.step(a);
    busy += seconds_since(t0);
    ++t;
    if (s.terminated || s.truncated) env.reset(seed + t);
  }
  return steps / busy;
}

void run_bench_env(const BenchEnvOptions& o) {
  checked_env(o.env);
  const sim::Viewpoint view = checked_view(o.view);
  sim::EnvConfig cfg;
  cfg.env = o.env;
  cfg.start_view = view;
  cfg.action_repeat = 1;  // one render per control step
  cfg.render_options.width = cfg.render_options.height = o.size;
  cfg.render_options.supersample = o.supersample;
  cfg.render_options.reflection = o.reflection;
  sim::EnvConfig physics_cfg = cfg;
  physics_cfg.render = false;
  sim::Env physics_env(physics_cfg), render_env(cfg);

  std::vector<double> physics_rates, env_rates, render_rates, reset_ms;
  for (int r = 0; r < o.repeats; ++r) {
    physics_rates.push_back(rollout_rate(physics_env, o.steps, 1000 + r));
    env_rates.push_back(rollout_rate(render_env, o.steps, 1000 + r));
    sim::Image img;
    const int frames = std::min(o.steps, 5000);
    auto t0 = Clock::now();
    for (int i = 0; i < frames; ++i) render_env.render(view, img);
    render_rates.push_back(frames / seconds_since(t0));
    t0 = Clock::now();
    for (int i = 0; i < 10; ++i) physics_env.reset(77 + i);
    reset_ms.push_back(seconds_since(t0) * 100.0);
  }
  const double physics = median(physics_rates), env = median(env_rates), render = median(render_rates);
  const auto& spec = physics_env.physics().spec();
  std::printf("%s: %d control steps x %d repeats (%d Bullet sub-steps of %.4g s each), %dx%d images\n", o.env.c_str(), o.steps, o.repeats,
              spec.substeps, spec.physics_dt, o.size, o.size);
  std::printf("  physics only      %10.0f control steps/s  (%.1f us/step)\n", physics, 1e6 / physics);
  std::printf("  physics + render  %10.0f control steps/s  (%.1f us/step)\n", env, 1e6 / env);
  std::printf("  render only       %10.0f frames/s         (%.1f us/frame)\n", render, 1e6 / render);
  std::printf("  reset             %10.2f ms\n", median(reset_ms));
  if (o.json) {
    nlohmann::json j = {{"env", o.env},
                        {"steps", o.steps},
                        {"repeats", o.repeats},
                        {"image_size", o.size},
                        {"physics_steps_per_s", physics},
                        {"env_steps_per_s", env},
                        {"render_fps", render},
                        {"physics_us_per_step", 1e6 / physics},
                        {"render_us_per_frame", 1e6 / render},
                        {"reset_ms", median(reset_ms)},
                        {"physics_runs", physics_rates},
                        {"env_runs", env_rates},
                        {"render_runs", render_rates}};
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void add_bench_env_command(CLI::App& app) {
  auto opts = std::make_shared<BenchEnvOptions>();
  CLI::App* cmd = app.add_subcommand("bench-env", "Measure physics and rendering speed (single thread)");
  cmd->add_option("--env", opts->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--view", opts->view, "camera viewpoint")->capture_default_str();
  cmd->add_option("--steps", opts->steps, "control steps per measurement")->capture_default_str()->check(CLI::Range(1, 100000000));
  cmd->add_option("--repeats", opts->repeats, "measurements; the median is reported")->capture_default_str()->check(CLI::Range(1, 100));
  cmd->add_option("--size", opts->size, "image size in pixels")->capture_default_str()->check(CLI::Range(8, 1024));
  cmd->add_option("--supersample", opts->supersample, "anti-aliasing: render s x s samples per pixel")->capture_default_str()->check(CLI::Range(1, 4));
  cmd->add_flag("!--no-reflection", opts->reflection, "skip the floor reflection");
  cmd->add_flag("--json", opts->json, "print one JSON object as the last line");
  cmd->callback([opts] { run_bench_env(*opts); });
}

}  // namespace sb::bench
