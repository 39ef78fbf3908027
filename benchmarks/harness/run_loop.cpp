#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/version.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "agents/dataset.hpp"
#include "agents/runtime.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/progress.hpp"

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// CPU seconds (user + system) this process has used so far.
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// A number for status.json and the loop state, null where it is unknown (NaN).
json number_or_null(double x) { return std::isnan(x) ? json() : json(x); }

// Everything the loop itself must remember across a kill: counters and schedule.
struct LoopState {
  long env_steps = 0, episodes = 0, updates = 0;
  long next_train = 0, next_eval = 0, next_ckpt = 0, next_log = 0;
  long eval_rows = 0, train_rows = 0, camera_rows = 0, episode_rows = 0;
  double wall_s = 0.0;
  // CPU seconds of the training loop up to the checkpoint, summed over resumes; NaN once a part of
  // the run is unknown (resumed from a checkpoint made before this counter existed).
  double cpu_s = 0.0;
  double last_eval = NAN;
  std::map<std::string, double> accum;  // train scalars since the last train.csv row
  long accum_count = 0;
  // Training episodes finished since the last train.csv row: summed return and final view error.
  double episode_return_sum = 0.0, episode_view_error_sum = 0.0;
  long episode_count = 0;

  json to_json() const {
    return {{"env_steps", env_steps},     {"episodes", episodes},       {"updates", updates},         {"next_train", next_train},
            {"next_eval", next_eval},     {"next_ckpt", next_ckpt},     {"next_log", next_log},       {"eval_rows", eval_rows},
            {"train_rows", train_rows},   {"camera_rows", camera_rows}, {"episode_rows", episode_rows}, {"wall_s", wall_s},           {"cpu_s", number_or_null(cpu_s)}, {"last_eval", number_or_null(last_eval)},
            {"accum", accum},             {"accum_count", accum_count}, {"episode_return_sum", episode_return_sum},
            {"episode_view_error_sum", episode_view_error_sum},           {"episode_count", episode_count}};
  }
  static LoopState from_json(const json& j) {
    LoopState s;
    s.env_steps = j.at("env_steps");
    s.episodes = j.at("episodes");
    s.updates = j.at("updates");
    s.next_train = j.at("next_train");
    s.next_eval = j.at("next_eval");
    s.next_ckpt = j.at("next_ckpt");
    s.next_log = j.at("next_log");
    s.eval_rows = j.at("eval_rows");
    s.train_rows = j.at("train_rows");
    s.camera_rows = j.at("camera_rows");
    s.episode_rows = j.value("episode_rows", 0L);  // absent in checkpoints made before eval_episodes.csv
    s.wall_s = j.at("wall_s");
    s.cpu_s = j.contains("cpu_s") && j.at("cpu_s").is_number() ? j.at("cpu_s").get<double>() : NAN;  // absent before the counter
    s.last_eval = j.at("last_eval").is_null() ? NAN : j.at("last_eval").get<double>();
    s.accum = j.at("accum").get<std::map<std::string, double>>();
    s.accum_count = j.at("accum_count");
    s.episode_return_sum = j.value("episode_return_sum", 0.0);  // absent in checkpoints made before these columns
    s.episode_view_error_sum = j.value("episode_view_error_sum", 0.0);
    s.episode_count = j.value("episode_count", 0L);
    return s;
  }
};

}  // namespace

fs::path latest_checkpoint(const fs::path& run_dir) {
  const fs::path root = run_dir / "checkpoints";
  fs::path best;
  long best_step = -1;
  if (!fs::is_directory(root)) return best;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("step", 0) != 0 || !fs::exists(e.path() / "harness.json")) continue;
    const long step = std::stol(name.substr(4));
    if (step > best_step) best_step = step, best = e.path();
  }
  return best;
}

namespace {

// Bytes of the regular files under `dir` (what a checkpoint wrote).
std::uintmax_t directory_bytes(const fs::path& dir) {
  std::uintmax_t n = 0;
  if (!dir.empty() && fs::is_directory(dir))
    for (const auto& e : fs::recursive_directory_iterator(dir))
      if (e.is_regular_file()) n += e.file_size();
  return n;
}

// FNV-1a 64 of every file the learner wrote into a checkpoint directory, by name: harness.json
// lists them so that a resume refuses a checkpoint damaged since (a torn or overwritten file can
// otherwise load: random bytes in an optimiser's moments load fine and diverge updates later).
json checkpoint_hashes(const fs::path& dir) {
  json files = json::object();
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "harness.json") files[fs::relative(e.path(), dir).string()] = agents::file_fnv1a64(e.path());
  return files;
}

// Throws UsageError naming the first file of `ckpt` that is missing or differs from harness.json's
// hash (checkpoints written before the hashes were recorded have none to check).
void verify_checkpoint(const fs::path& ckpt, const json& harness) {
  if (!harness.contains("files")) return;
  for (const auto& [name, hash] : harness["files"].items()) {
    const fs::path f = ckpt / name;
    if (!fs::is_regular_file(f)) throw UsageError("corrupt checkpoint '" + ckpt.string() + "': " + name + " is missing");
    if (!hash.is_string() || agents::file_fnv1a64(f) != hash.get<std::string>())
      throw UsageError("corrupt checkpoint '" + ckpt.string() + "': " + name + " has changed since it was written (damaged?)");
  }
}

// A checkpoint that cannot be written whole (a full disk, a file-size limit) leaves the previous
// one as it was and ends the run with one line: the newest complete checkpoint is only replaced
// after its successor is complete.
void write_checkpoint(const fs::path& run_dir, const LoopState& state, const agents::Learner& learner) {
  const fs::path root = run_dir / "checkpoints";
  const std::string name = "step" + std::to_string(state.env_steps);
  const fs::path tmp = root / (".tmp-" + name), final_dir = root / name;
  try {
    fs::create_directories(root);
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    learner.save(tmp);
    json harness = state.to_json();
    harness["files"] = checkpoint_hashes(tmp);
    write_json_file(tmp / "harness.json", harness);  // last: marks the checkpoint complete
  } catch (const std::exception& e) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    const fs::path previous = latest_checkpoint(run_dir);
    std::string why = e.what();
    throw UsageError("cannot write the checkpoint at env step " + std::to_string(state.env_steps) + " (" + why.substr(0, why.find('\n')) + "); " +
                     (previous.empty() ? std::string("there is no earlier checkpoint") : "the previous one, " + previous.string() + ", is intact") +
                     ": free space and rerun with --resume");
  }
  fs::remove_all(final_dir);
  fs::rename(tmp, final_dir);
  for (const auto& e : fs::directory_iterator(root))  // keep only the newest
    if (e.path() != final_dir) fs::remove_all(e.path());
}

// Keys that may differ between a stored run and its resumption: the budget, the threads, the
// checkpoint cadence (resume is exact from any checkpoint, so a long run can go on checkpointing
// more often, e.g. when sessions end by SIGKILL), the test-only fault, and the learning rates (agent.*lr, at any depth), so that a run stopped by a
// non-finite loss can go on from its last good checkpoint with a smaller one.
void erase_learning_rates(json& j) {
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end();) {
    const std::string& k = it.key();
    const bool lr = k == "lr" || (k.size() > 3 && k.compare(k.size() - 3, 3, "_lr") == 0);
    if (lr && it->is_number()) {
      it = j.erase(it);
    } else {
      erase_learning_rates(*it);
      ++it;
    }
  }
}
json comparable(json cfg) {
  cfg["run"].erase("threads");
  cfg["run"].erase("env_steps");
  cfg["run"].erase("checkpoint_every");
  cfg["run"].erase("fault_nan_at_update");
  if (cfg.contains("agent")) erase_learning_rates(cfg["agent"]);
  return cfg;
}

// The key paths in which `current` differs from a stored run's config. A key added to the code
// after the run was made is absent from its stored config, and the run behaved as `defaults`
// (older_run_defaults: what such a run ran with) says, so an added key at that value is no
// change; at any other value it is (e.g. agent.camera_head, whose default became 1 after it was
// added at 0: resuming a run without it needs --set agent.camera_head=0).
std::vector<std::string> config_changes(const json& stored, const json& current, const json& defaults) {
  std::vector<std::string> changes;
  for (const json& op : json::diff(comparable(stored), comparable(current))) {
    const std::string path = op.value("path", std::string("?"));
    if (op.value("op", std::string()) == "add") {
      const json::json_pointer ptr(path);
      if (defaults.contains(ptr) && defaults.at(ptr) == op["value"]) continue;
    }
    changes.push_back(path);
  }
  return changes;
}

}  // namespace

std::uint64_t train_episode_seed(std::uint64_t run_seed, long episode) { return mix(mix(run_seed) ^ static_cast<std::uint64_t>(episode)); }
std::uint64_t eval_episode_seed(std::uint64_t run_seed, int episode) { return mix(mix(run_seed ^ 0xE7A1E7A1ull) + static_cast<std::uint64_t>(episode)); }

std::string git_commit() { return build_commit(); }

sim::EnvConfig make_env_config(const json& config, const agents::EnvNeeds& needs) {
  sim::EnvConfig c;
  c.env = config.at("env");
  c.start_view = sim::parse_viewpoint(config.at("view").get<std::string>());
  const json& s = config.at("sim");
  c.action_repeat = s.at("action_repeat");
  c.render = needs.images;
  c.fixed_camera = !needs.active_camera;
  const auto scale = s.at("sensor_scale").get<std::vector<double>>();
  if (scale.size() != 3) throw UsageError("config key 'sim.sensor_scale' must list 3 numbers");
  c.sensor_scale = {scale[0], scale[1], scale[2]};
  c.lookat = s.at("lookat") == "com" ? sim::LookAt::kCenterOfMass : sim::LookAt::kTorso;
  c.render_options.width = c.render_options.height = s.at("image_size");
  c.render_options.supersample = s.at("supersample");
  c.time_limit = config.at("run").at("time_limit");
  return c;
}

agents::EnvSpec make_env_spec(const sim::Env& env) {
  agents::EnvSpec spec;
  spec.env = env.config().env;
  spec.proprio_size = env.proprio_size();
  spec.image_size = env.config().render_options.width;
  spec.action_repeat = env.config().action_repeat;
  spec.episode_agent_steps = env.max_agent_steps();
  spec.start_view = env.config().start_view;
  return spec;
}

std::unique_ptr<agents::Learner> make_learner(const json& config, const agents::DataPaths& data, const fs::path& episode_dir) {
  const agents::MethodInfo& method = find_method(config.at("method"));
  sim::EnvConfig ec = make_env_config(config, method.needs);
  ec.render = false;  // only the spec is needed here
  const sim::Env probe(ec);
  agents::LearnerContext ctx;
  // Keys added to a method after a run was made take what the run ran with (older_run_defaults),
  // so older run directories still load (for eval, strips, robustness); every stored key keeps its value.
  ctx.config = older_run_defaults(method).at("agent");
  ctx.config.merge_patch(config.at("agent"));
  ctx.env = make_env_spec(probe);
  ctx.data = data;
  ctx.seed = config.at("seed");
  ctx.total_env_steps = config.at("run").at("env_steps");
  ctx.episode_dir = episode_dir;
  return method.make(ctx);
}

void load_learner_state(agents::Learner& learner, const fs::path& source) {
  try {
    if (fs::is_directory(source)) learner.load(source);
    else learner.import_policy(source);
  } catch (const UsageError&) {
    throw;
  } catch (const std::exception& e) {
    const std::string why = e.what();
    throw UsageError("corrupt checkpoint '" + source.string() + "': " + why.substr(0, why.find('\n')));
  }
}

double EvalResult::mean() const { return returns.empty() ? NAN : std::accumulate(returns.begin(), returns.end(), 0.0) / returns.size(); }

double EvalResult::stddev() const {
  if (returns.empty()) return NAN;
  const double m = mean();
  double v = 0.0;
  for (double r : returns) v += (r - m) * (r - m);
  return std::sqrt(v / returns.size());
}

sim::Viewpoint EvalResult::mean_final_camera() const {
  sim::Viewpoint v{0, 0, 0};
  for (const auto& c : cameras) v.d += c.back().d, v.a += c.back().a, v.e += c.back().e;
  const double n = std::max<std::size_t>(1, cameras.size());
  return {v.d / n, v.a / n, v.e / n};
}

double EvalResult::mean_view_error(bool final) const {
  double sum = 0.0;
  for (const auto& c : cameras) sum += sim::viewpoint_error(final ? c.back() : c.front());
  return cameras.empty() ? NAN : sum / cameras.size();
}

void collect_episode(agents::Learner& learner, sim::Env& env, std::uint64_t seed) {
  sim::Observation obs = env.reset(seed);
  learner.begin_episode(obs, false);
  for (;;) {
    const sim::Action a = learner.act(obs, false);
    const sim::Step s = env.step(a);
    learner.observe(obs, a, s);
    obs = s.obs;
    if (s.terminated || s.truncated) break;
  }
}

EvalResult evaluate(agents::Learner& learner, const sim::EnvConfig& env_config, int episodes, std::uint64_t seed, const EvalStepHook& on_step) {
  sim::Env env(env_config);
  EvalResult result;
  for (int k = 0; k < episodes; ++k) {
    // A sampling evaluation policy (agent.sensor_eval=sample) draws from LibTorch's generator:
    // seeded per episode, so that the same run, view and seed give the same numbers in any
    // process, and put back after, so that training's stream does not depend on evaluations.
    const agents::ScopedTorchSeed torch_rng(eval_episode_seed(seed ^ 0x5EED70C4ull, k));
    sim::Observation obs = env.reset(eval_episode_seed(seed, k));
    learner.begin_episode(obs, true);
    std::vector<sim::Viewpoint> cams{obs.camera};
    double ret = 0.0;
    for (;;) {
      const sim::Step s = env.step(learner.act(obs, true));
      ret += s.reward;
      obs = s.obs;
      cams.push_back(obs.camera);
      if (on_step) on_step(k, static_cast<int>(cams.size()) - 1, s);
      if (s.terminated || s.truncated) break;
    }
    result.returns.push_back(ret);
    result.cameras.push_back(std::move(cams));
  }
  return result;
}

void run_training(const RunRequest& req) {
  const fs::path& dir = req.dir;
  json config = req.config;
  const fs::path config_file = dir / "config.json";
  const bool existing = fs::exists(config_file);
  const agents::MethodInfo& method = find_method(config["method"]);
  if (existing && !req.resume)
    throw UsageError("run directory '" + dir.string() + "' already holds a run; pass --resume to continue it");
  const json stored = existing ? read_json_file(config_file) : json::object();
  if (existing) {
    json stored_resolved = stored.value("resolved", json::object());
    const std::vector<std::string> changes = config_changes(stored_resolved, config, older_run_defaults(method));
    if (!changes.empty()) throw UsageError("--resume with a different config than the stored run's (" + changes.front() + ")");
  }
  const bool fresh_dir = !fs::exists(dir);
  try {
    fs::create_directories(dir);
    write_file_atomic(dir / ".write-test", "");
    fs::remove(dir / ".write-test");
  } catch (const std::exception& e) {
    std::string why = e.what();
    throw UsageError("cannot create the run directory '" + dir.string() + "': " + why.substr(0, why.find('\n')));
  }
  agents::set_compute_threads(config["run"]["threads"]);
  agents::seed_torch(config["seed"].get<std::uint64_t>());

  const sim::EnvConfig env_cfg = make_env_config(config, method.needs);
  // The learner validates its config keys; one that is bad input must not leave behind the
  // empty run directory this call created.
  std::unique_ptr<agents::Learner> learner;
  try {
    learner = make_learner(config, req.data, dir / "episodes");
  } catch (...) {
    std::error_code ignored;
    if (fresh_dir) fs::remove_all(dir, ignored);
    throw;
  }

  LoopState st;
  const fs::path ckpt = req.resume ? latest_checkpoint(dir) : fs::path();
  if (!ckpt.empty()) {
    const json harness = read_json_file(ckpt / "harness.json");
    st = LoopState::from_json(harness);
    verify_checkpoint(ckpt, harness);
    try {
      learner->load(ckpt);
    } catch (const std::exception& e) {
      std::string why = e.what();
      why = why.substr(0, why.find('\n'));  // LibTorch appends a multi-line backtrace
      throw UsageError("corrupt checkpoint '" + ckpt.string() + "': " + why);
    }
  }
  const json run = config["run"];
  const long total = run["env_steps"], train_every = run["train_every"], eval_every = run["eval_every"];
  const long ckpt_every = run["checkpoint_every"], log_every = run["log_every"];
  const int updates_per_train = run["updates_per_train"], eval_episodes = run["eval_episodes"];
  const long fault_nan_at_update = run.value("fault_nan_at_update", 0L);
  const std::uint64_t seed = config["seed"];
  if (ckpt.empty()) {
    st.next_train = train_every;
    st.next_eval = 0;
    st.next_ckpt = ckpt_every;
    st.next_log = log_every;
  }

  json record = {{"resolved", config},
                 {"git_commit", git_commit()},
                 {"versions", agents::library_versions()},
                 {"data", {{"expert_demos", req.data.expert_demos.string()},
                           {"prior_expert_view", req.data.prior_expert_view.string()},
                           {"prior_agent_view", req.data.prior_agent_view.string()}}}};
  if (existing) record["resumed_from_env_step"] = st.env_steps;
  // `resolved` holds this start's threads only (a resume may change them); each start is kept
  // so that a cell's wall pace can be read against the threads it ran with.
  json starts = stored.value("starts", json::array());
  starts.push_back({{"env_step", st.env_steps}, {"threads", run["threads"]}, {"git_commit", record["git_commit"]}});
  record["starts"] = starts;
  write_json_file(config_file, record);
  write_json_file(dir / "status.json", {{"state", "running"}, {"env_steps", st.env_steps}, {"total_env_steps", total}});

  CsvWriter eval_csv, train_csv, camera_csv, episodes_csv;
  eval_csv.open(dir / "eval.csv",
                {"env_step", "wall_s", "return_mean", "return_std", "episodes", "camera_d", "camera_a", "camera_e", "view_error_start", "view_error_final"},
                st.eval_rows);
  camera_csv.open(dir / "camera.csv", {"env_step", "episode", "t", "d", "a", "e"}, st.camera_rows);
  // Each evaluation episode's return, for statistics over episodes (the report's interquartile mean).
  episodes_csv.open(dir / "eval_episodes.csv", {"env_step", "episode", "return"}, st.episode_rows);
  if (fs::exists(dir / "train.csv")) train_csv.open(dir / "train.csv", {}, st.train_rows);

  const auto t_start = Clock::now();
  const double wall_before = st.wall_s;
  auto wall = [&] { return wall_before + std::chrono::duration<double>(Clock::now() - t_start).count(); };
  // CPU like wall: this invocation's share since the loop started, on top of what the checkpoint
  // carried (a killed invocation's CPU after its last checkpoint is lost, as its wall time is).
  const double cpu_start = process_cpu_s(), cpu_before = st.cpu_s;
  auto cpu = [&] { return cpu_before + (process_cpu_s() - cpu_start); };
  Progress progress(config["method"].get<std::string>() + " " + config["env"].get<std::string>(), total, req.quiet);
  double rate_wall = wall();
  long rate_steps = st.env_steps, rate_updates = st.updates;

  long last_purge = st.env_steps;  // when release_free_memory last ran
  auto do_eval = [&] {
    const EvalResult r = evaluate(*learner, env_cfg, eval_episodes, seed);
    const sim::Viewpoint cam = r.mean_final_camera();
    eval_csv.row({std::to_string(st.env_steps), fmt(wall()), fmt(r.mean()), fmt(r.stddev()), std::to_string(eval_episodes), fmt(cam.d), fmt(cam.a),
                  fmt(cam.e), fmt(r.mean_view_error(false)), fmt(r.mean_view_error(true))});
    for (std::size_t k = 0; k < r.cameras.size(); ++k)
      for (std::size_t t = 0; t < r.cameras[k].size(); ++t) {
        const auto& c = r.cameras[k][t];
        camera_csv.row({std::to_string(st.env_steps), std::to_string(k), std::to_string(t), fmt(c.d), fmt(c.a), fmt(c.e)});
      }
    for (std::size_t k = 0; k < r.returns.size(); ++k) episodes_csv.row({std::to_string(st.env_steps), std::to_string(k), fmt(r.returns[k])});
    st.last_eval = r.mean();
    st.eval_rows = eval_csv.rows();
    st.camera_rows = camera_csv.rows();
    st.episode_rows = episodes_csv.rows();
    while (st.next_eval <= st.env_steps) st.next_eval += eval_every;
  };
  auto write_train_row = [&] {
    if (st.accum_count == 0) return;
    const double now = wall();
    const double sps = (st.env_steps - rate_steps) / std::max(1e-9, now - rate_wall);
    const double ups = (st.updates - rate_updates) / std::max(1e-9, now - rate_wall);
    // The training episodes' own return and final camera error (the stochastic policy, with
    // exploration noise), next to the deterministic evaluations of eval.csv.
    const std::string ep_return = st.episode_count ? fmt(st.episode_return_sum / st.episode_count) : "";
    const std::string ep_error = st.episode_count ? fmt(st.episode_view_error_sum / st.episode_count) : "";
    if (!train_csv.is_open()) {
      std::vector<std::string> header = {"env_step", "wall_s", "updates", "env_steps_per_s", "updates_per_s", "train_return", "train_view_error"};
      for (const auto& [k, v] : st.accum) header.push_back(k);
      train_csv.open(dir / "train.csv", header, 0);
    }
    std::vector<std::string> row = {std::to_string(st.env_steps), fmt(now), std::to_string(st.updates), fmt(sps), fmt(ups)};
    for (std::size_t i = 5; i < train_csv.header().size(); ++i) {
      const std::string& key = train_csv.header()[i];
      if (key == "train_return" || key == "train_view_error") {
        row.push_back(key == "train_return" ? ep_return : ep_error);
        continue;
      }
      const auto it = st.accum.find(key);
      row.push_back(it == st.accum.end() ? "" : fmt(it->second / st.accum_count));
    }
    st.episode_return_sum = st.episode_view_error_sum = 0.0;
    st.episode_count = 0;
    train_csv.row(row);
    st.train_rows = train_csv.rows();
    st.accum.clear();
    st.accum_count = 0;
    rate_wall = now, rate_steps = st.env_steps, rate_updates = st.updates;
  };

  json last_checkpoint;  // what the newest checkpoint cost: env step, seconds, bytes (status.json)
  // A NaN or Inf ends the run at once: status.json says failed and why, the newest checkpoint
  // (written before the damage) stays, and --resume goes on from it.
  auto stop_diverged = [&](const std::string& what) {
    const fs::path good = latest_checkpoint(dir);
    const std::string msg = "training diverged at env step " + std::to_string(st.env_steps) + ": " + what + "; " +
                            (good.empty() ? std::string("no checkpoint yet, so rerun from the start (e.g. with a smaller learning rate through --set)")
                                          : "the newest good checkpoint is " + good.string() +
                                                ": rerun with --resume to go on from it (e.g. with a smaller learning rate through --set)");
    write_json_file(dir / "status.json", {{"state", "failed"}, {"error", msg}, {"env_steps", st.env_steps}, {"total_env_steps", total}});
    throw TrainingFailed(msg);
  };
  if (st.env_steps == 0 && st.eval_rows == 0) do_eval();  // the untrained policy, at step 0
  sim::Env env(env_cfg);
  while (st.env_steps < total) {
    sim::Observation obs = env.reset(train_episode_seed(seed, st.episodes));
    learner->begin_episode(obs, false);
    double episode_return = 0.0;
    for (;;) {
      const int before = env.control_steps();
      const sim::Action action = learner->act(obs, false);
      const sim::Step step = env.step(action);
      learner->observe(obs, action, step);
      obs = step.obs;
      episode_return += step.reward;
      st.env_steps += env.control_steps() - before;
      while (st.env_steps >= st.next_train) {
        agents::Scalars stats;
        try {
          stats = learner->train(updates_per_train, {st.env_steps, total, fault_nan_at_update});
        } catch (const agents::NonFiniteError& e) {
          stop_diverged(e.what());
        }
        // Learners that do not check each update themselves are caught here, one call later.
        for (const auto& [k, v] : stats)
          if (!std::isfinite(v)) stop_diverged(k + " is " + fmt(v) + " (mean over the " + std::to_string(updates_per_train) + " updates of this call)");
        if (!stats.empty()) {
          st.updates += updates_per_train;
          for (const auto& [k, v] : stats) st.accum[k] += v;
          ++st.accum_count;
        }
        st.next_train += train_every;
        // A purge costs one update's page faults; once per 1,000 env steps is enough (runtime.hpp).
        if (st.env_steps - last_purge >= 1000) agents::release_free_memory(), last_purge = st.env_steps;
      }
      if (st.env_steps >= st.next_log) {
        write_train_row();
        while (st.next_log <= st.env_steps) st.next_log += log_every;
      }
      progress.update(st.env_steps, st.last_eval, static_cast<double>(st.updates));
      if (step.terminated || step.truncated || st.env_steps >= total) break;
    }
    ++st.episodes;
    st.episode_return_sum += episode_return;
    st.episode_view_error_sum += sim::viewpoint_error(obs.camera);
    ++st.episode_count;
    if (st.env_steps >= st.next_eval || st.env_steps >= total) do_eval();
    if (st.env_steps >= st.next_ckpt || st.env_steps >= total) {
      st.wall_s = wall();
      st.cpu_s = cpu();
      const auto t0 = Clock::now();
      write_checkpoint(dir, st, *learner);
      last_checkpoint = {{"env_steps", st.env_steps},
                         {"seconds", std::chrono::duration<double>(Clock::now() - t0).count()},
                         {"bytes", directory_bytes(latest_checkpoint(dir))}};
      while (st.next_ckpt <= st.env_steps) st.next_ckpt += ckpt_every;
      write_json_file(dir / "status.json", {{"state", "running"},
                                            {"env_steps", st.env_steps},
                                            {"total_env_steps", total},
                                            {"wall_s", st.wall_s},
                                            {"cpu_s", number_or_null(st.cpu_s)},
                                            {"last_checkpoint", last_checkpoint}});
    }
  }
  progress.finish();
  learner->export_policy(dir / "policy.pt");
  write_json_file(dir / "status.json", {{"state", "finished"},
                                        {"env_steps", st.env_steps},
                                        {"total_env_steps", total},
                                        {"wall_s", wall()},
                                        {"cpu_s", number_or_null(cpu())},
                                        {"last_checkpoint", last_checkpoint},
                                        {"final_return", number_or_null(st.last_eval)}});
}

}  // namespace sb::bench
