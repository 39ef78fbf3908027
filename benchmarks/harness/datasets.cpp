#include "benchmarks/harness/datasets.hpp"

#include <cstdio>
#include <cstdlib>
#include <functional>

#include "agents/dataset.hpp"
#include "agents/runtime.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/file_lock.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::bench {

namespace fs = std::filesystem;

fs::path data_dir() {
  if (const char* d = std::getenv("SENSORBENCH_DATA"); d && *d) return d;
  return source_dir() / "data";
}

fs::path experts_dir() { return source_dir() / "results" / "experts"; }

fs::path default_expert(const std::string& env) { return experts_dir() / (env + ".pt"); }

namespace {

// The expert acts through the state-based learner that trained it.
std::unique_ptr<agents::Learner> load_expert(const std::string& env, const fs::path& weights) {
  if (!fs::exists(weights))
    throw UsageError("no expert weights at '" + weights.string() + "' (train one: sensorbench train --method sac-state --env " + env +
                     " --preset expert --out runs/expert-" + env + ")");
  const agents::MethodInfo& sac = find_method("sac-state");
  sim::EnvConfig ec;
  ec.env = env;
  ec.render = false;
  const sim::Env probe(ec);
  agents::LearnerContext ctx;
  ctx.config = sac.defaults()["agent"];
  ctx.env = make_env_spec(probe);
  ctx.total_env_steps = 1;
  auto learner = sac.make(ctx);
  try {
    learner->import_policy(weights);
  } catch (const std::exception& e) {
    std::string why = e.what();
    throw UsageError("corrupt expert weights '" + weights.string() + "': " + why.substr(0, why.find('\n')));
  }
  return learner;
}

std::uint64_t episode_seed(std::uint64_t seed, int k) { return train_episode_seed(seed ^ 0xDE305DE305ull, k); }

// The environment a dataset is recorded in: the run's rendering settings, a fixed camera.
sim::EnvConfig demo_env_config(const DemoRequest& r) {
  sim::EnvConfig ec;
  ec.env = r.env;
  ec.start_view = sim::parse_viewpoint(r.view);
  ec.fixed_camera = true;  // the expert's camera never moves; sensor actions are 0
  ec.action_repeat = r.action_repeat;
  ec.time_limit = r.time_limit;
  ec.render_options.width = ec.render_options.height = r.image_size;
  ec.render_options.supersample = r.supersample;
  ec.lookat = r.lookat == "com" ? sim::LookAt::kCenterOfMass : sim::LookAt::kTorso;
  ec.sensor_scale = r.sensor_scale;
  return ec;
}

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

}  // namespace

std::string dataset_cache_key(const DemoRequest& r) {
  sim::Env env(demo_env_config(r));
  const sim::Observation obs = env.reset(episode_seed(r.seed, 0));
  const std::uint64_t render = fnv1a(obs.image.rgb.data(), obs.image.rgb.size());
  std::string expert = "none";
  if (r.policy == "expert") {
    const fs::path weights = r.expert.empty() ? default_expert(r.env) : r.expert;
    auto learner = load_expert(r.env, weights);
    learner->begin_episode(obs, true);
    const sim::Action a = learner->act(obs, true);
    expert = agents::file_fnv1a64(weights) + ":" + std::to_string(fnv1a(a.motor.data(), sizeof(double) * a.motor.size()));
  }
  const nlohmann::json key = {{"env", r.env},           {"policy", r.policy},     {"view", r.view},       {"episodes", r.episodes},
                              {"seed", r.seed},         {"time_limit", r.time_limit}, {"action_repeat", r.action_repeat},
                              {"image_size", r.image_size}, {"supersample", r.supersample}, {"lookat", r.lookat},
                              {"sensor_scale", r.sensor_scale}, {"render", std::to_string(render)}, {"expert", expert}};
  const std::string text = key.dump();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(text.data(), text.size())));
  return hex;
}

namespace {

// The request's policy: the expert (loaded, so that bad weights fail before anything is
// written) or nullptr for uniform random motor actions.
std::unique_ptr<agents::Learner> request_policy(const DemoRequest& r) {
  if (r.policy != "expert" && r.policy != "random") throw UsageError("unknown --policy '" + r.policy + "' (known: expert, random)");
  if (r.episodes < 1) throw UsageError("--episodes must be positive");
  if (r.policy == "random") return nullptr;
  return load_expert(r.env, r.expert.empty() ? default_expert(r.env) : r.expert);
}

// The request's episodes in `env` with `expert` (nullptr: random), the camera still.
// on_step(k, obs, action, reward) sees every observation, the reset one first (with a zero
// action and reward); returns each episode's return.
using StepFn = std::function<void(int, const sim::Observation&, const sim::Action&, double)>;
std::vector<double> roll_out(const DemoRequest& r, sim::Env& env, agents::Learner* expert, const StepFn& on_step) {
  sim::Rng rng(r.seed ^ 0x4A4D0ull);
  std::vector<double> returns;
  for (int k = 0; k < r.episodes; ++k) {
    sim::Observation obs = env.reset(episode_seed(r.seed, k));
    if (expert) expert->begin_episode(obs, true);
    on_step(k, obs, sim::Action{}, 0.0);
    double ret = 0.0;
    int steps = 0;
    for (;;) {
      sim::Action a;
      if (expert) a = expert->act(obs, true);
      else for (double& m : a.motor) m = rng.uniform(-1.0, 1.0);
      a.sensor = {0.0, 0.0, 0.0};
      const sim::Step s = env.step(a);
      obs = s.obs;
      ret += s.reward;
      ++steps;
      on_step(k, obs, a, s.reward);
      if (s.terminated || s.truncated) break;
    }
    if (steps != env.max_agent_steps()) throw std::runtime_error("episode ended early (physics diverged)");
    returns.push_back(ret);
    if (!r.quiet) std::fprintf(stderr, "%s %s episode %d/%d: return %.1f\n", r.env.c_str(), r.policy.c_str(), k + 1, r.episodes, ret);
  }
  return returns;
}

void append_step(agents::Episode& ep, const sim::Observation& o, const sim::Action& a, double reward) {
  ep.images.push_back(o.image);
  ep.actions.push_back(a);
  ep.rewards.push_back(static_cast<float>(reward));
  ep.proprio.emplace_back(o.proprio.begin(), o.proprio.end());
  ep.camera.push_back(o.camera);
}

}  // namespace

std::vector<agents::Episode> record_episodes(const DemoRequest& r) {
  const auto expert = request_policy(r);
  sim::Env env(demo_env_config(r));
  std::vector<agents::Episode> episodes;
  roll_out(r, env, expert.get(), [&](int k, const sim::Observation& o, const sim::Action& a, double reward) {
    if (k >= static_cast<int>(episodes.size())) episodes.emplace_back();
    append_step(episodes.back(), o, a, reward);
  });
  return episodes;
}

double record_dataset(const DemoRequest& r, const fs::path& out) {
  const sim::Viewpoint view = sim::parse_viewpoint(r.view);
  const auto expert = request_policy(r);
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  const agents::ScopedComputeThreads one_thread(1);  // the caller's count comes back at the end
  const sim::EnvConfig ec = demo_env_config(r);
  sim::Env env(ec);
  agents::DatasetInfo info;
  info.env = r.env;
  info.view = sim::format_viewpoint(view);
  info.policy = r.policy;
  info.commit = git_commit();
  info.action_repeat = r.action_repeat;
  info.time_limit = env.time_limit();
  info.seed = r.seed;
  if (r.policy == "expert") info.expert_hash = agents::file_fnv1a64(r.expert.empty() ? default_expert(r.env) : r.expert);
  agents::DatasetWriter writer(out, info, r.episodes, env.max_agent_steps(), r.image_size, env.proprio_size());
  agents::Episode ep;
  int current = 0;
  const std::vector<double> returns = roll_out(r, env, expert.get(), [&](int k, const sim::Observation& o, const sim::Action& a, double reward) {
    if (k != current) writer.add(ep), ep = agents::Episode{}, current = k;
    append_step(ep, o, a, reward);
  });
  writer.add(ep);
  writer.close();
  double sum = 0.0;
  for (double v : returns) sum += v;
  return sum / r.episodes;
}

std::vector<std::vector<sim::Image>> render_states_from_views(const DemoRequest& r, const std::vector<sim::Viewpoint>& views, int stride) {
  if (stride < 1) throw UsageError("--stride must be positive");
  const auto expert = request_policy(r);
  const agents::ScopedComputeThreads one_thread(1);  // the caller's count comes back at the end
  sim::Env env(demo_env_config(r));
  std::vector<std::vector<sim::Image>> frames(views.size());
  int t = 0, current = -1;
  roll_out(r, env, expert.get(), [&](int k, const sim::Observation&, const sim::Action&, double) {
    if (k != current) t = 0, current = k;
    if (t++ % stride != 0) return;
    for (std::size_t v = 0; v < views.size(); ++v) frames[v].push_back(env.render(views[v]));
  });
  return frames;
}

DemoRequest demo_request_for(const nlohmann::json& config, const std::string& policy, const std::string& view, bool quiet) {
  const nlohmann::json& sim_cfg = config.at("sim");
  DemoRequest r;
  r.env = config.at("env");
  r.view = view;
  r.policy = policy;
  r.action_repeat = sim_cfg.at("action_repeat");
  r.time_limit = config.at("run").at("time_limit");
  r.image_size = sim_cfg.at("image_size");
  r.supersample = sim_cfg.at("supersample");
  r.lookat = sim_cfg.at("lookat");
  const auto scale = sim_cfg.at("sensor_scale").get<std::vector<double>>();
  if (scale.size() != 3) throw UsageError("config key 'sim.sensor_scale' must list 3 numbers");
  r.sensor_scale = {scale[0], scale[1], scale[2]};
  r.quiet = quiet;
  return r;
}

void train_or_resume(const nlohmann::json& config, const std::filesystem::path& dir, bool quiet) {
  RunRequest req;
  req.config = config;
  req.dir = dir;
  req.resume = std::filesystem::exists(dir / "config.json");
  req.quiet = quiet;
  req.data = prepare_datasets(find_method(config.at("method")), config, "", quiet);
  run_training(req);
}

agents::DataPaths prepare_datasets(const agents::MethodInfo& method, const nlohmann::json& config, const std::string& demos, bool quiet) {
  agents::DataPaths paths;
  const std::string env = config.at("env"), view = config.at("view");
  const DemoRequest base = demo_request_for(config, "expert", DemoRequest{}.view, quiet);
  // A cached file is reused only if it was made the same way: its name carries the cache key
  // (every setting, the renderer's and the expert's fingerprints), and its header must agree.
  auto ensure = [&](DemoRequest r, const std::string& tag) {
    const fs::path file = data_dir() / (env + "-" + r.policy + "-" + r.view + "-" + std::to_string(r.episodes) + "ep-" + tag + "-" + dataset_cache_key(r) + ".h5");
    // Matrix cells and cluster tasks may need the same file at once: one builds, the others wait.
    fs::create_directories(file.parent_path());
    const FileLock lock(file.string() + ".lock", true);
    bool fresh = false;
    if (fs::exists(file)) {
      try {
        const agents::DatasetInfo info = agents::read_dataset_info(file);
        fresh = info.env == env && info.policy == r.policy && info.action_repeat == r.action_repeat && info.time_limit == r.time_limit &&
                (r.policy != "expert" || info.expert_hash == agents::file_fnv1a64(default_expert(env)));
      } catch (const agents::DatasetError&) {
        fresh = false;
      }
    }
    if (!fresh) {
      if (!quiet) std::fprintf(stderr, "building %s\n", file.c_str());
      record_dataset(r, file);
    }
    return file;
  };
  if (method.needs_expert_demos) {
    if (!demos.empty()) {
      try {
        agents::read_dataset_info(demos);
      } catch (const agents::DatasetError& e) {
        throw UsageError(e.what());
      }
      paths.expert_demos = demos;
    } else {
      DemoRequest r = base;
      r.episodes = config.at("run").value("demo_episodes", 10);
      paths.expert_demos = ensure(r, "expert");
    }
  }
  if (method.needs_prior_data) {
    DemoRequest r = base;
    r.policy = "random";
    r.episodes = config.at("run").value("prior_episodes", 10);
    paths.prior_expert_view = ensure(r, "prior");
    r.view = view;
    paths.prior_agent_view = ensure(r, "prior");
  }
  return paths;
}

}  // namespace sb::bench
