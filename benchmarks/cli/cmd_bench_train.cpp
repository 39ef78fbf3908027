// `sensorbench bench-train`: milliseconds per training iteration of a method at a preset's
// sizes, split into world model, discriminator and actor-critic parts (medians).
#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "agents/runtime.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/stats.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchTrainOptions {
  std::string method = "sensor", env = "cheetah", view = "d5a60e-20", preset = "paper";
  std::vector<std::string> sets;
  std::string losses_dir;  // non-empty: write every iteration's scalars to DIR/losses.csv
  int iters = 3, warmup = 1, threads = 1, act_steps = 200, profile_top = 0;
  std::uint64_t seed = 0;  // the learner's and LibTorch's seed (the stand-in data stay the same)
  bool json = false, profile_shapes = false;
};


// One row per iteration (warm-up included): the learner's scalars, for side-by-side loss curves
// of two settings (e.g. fp32 vs bf16) from the same seed and stand-in data.
void write_losses(const fs::path& dir, const std::vector<agents::Scalars>& history) {
  std::vector<std::string> header{"iteration"};
  for (const auto& [k, v] : history.front()) header.push_back(k);
  std::string csv;
  for (std::size_t c = 0; c < header.size(); ++c) csv.append(c ? "," : "").append(header[c]);
  csv += "\n";
  for (std::size_t i = 0; i < history.size(); ++i) {
    csv += std::to_string(i);
    for (std::size_t c = 1; c < header.size(); ++c) {
      const auto it = history[i].find(header[c]);
      csv.append(",");
      if (it != history[i].end()) csv.append(fmt(it->second));
    }
    csv += "\n";
  }
  write_file_atomic(dir / "losses.csv", csv);
}

void run_bench_train(const BenchTrainOptions& o) {
  const agents::MethodInfo& method = find_method(o.method);
  checked_env(o.env);
  const std::string view = sim::format_viewpoint(checked_view(o.view));
  std::vector<std::string> sets = o.sets;
  if (method.defaults()["agent"].contains("prefill")) sets.push_back("agent.prefill=0");  // train from the first call
  nlohmann::json config = resolve_config(method, o.env, view, o.seed, o.preset, sets);
  agents::set_compute_threads(o.threads);
  agents::seed_torch(o.seed);

  // Stand-in data with the real shapes: random-policy episodes as the "expert".
  const fs::path tmp = fs::temp_directory_path() / ("sb-bench-train-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  // Removed on every way out of this function, a thrown error included (a kill still leaves it).
  struct RemoveOnExit {
    fs::path dir;
    ~RemoveOnExit() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } remove_tmp{tmp};
  agents::DataPaths data;
  if (method.needs_expert_demos || method.needs_prior_data) {
    DemoRequest r;
    r.env = o.env;
    r.policy = "random";
    r.episodes = 2;
    r.quiet = true;
    r.time_limit = config["run"]["time_limit"];
    r.image_size = config["sim"]["image_size"];
    record_dataset(r, tmp / "random.h5");
    data.expert_demos = data.prior_expert_view = data.prior_agent_view = tmp / "random.h5";
  }
  auto learner = make_learner(config, data);
  sim::Env env(make_env_config(config, method.needs));
  for (int episode = 0; episode < 2; ++episode) collect_episode(*learner, env, episode);
  const agents::TrainProgress progress{1000, config["run"]["env_steps"].get<long>()};
  std::map<std::string, std::vector<double>> parts;
  std::vector<double> totals;
  std::vector<agents::Scalars> history;
  for (int i = 0; i < o.warmup + o.iters; ++i) {
    const auto t0 = Clock::now();
    const agents::Scalars s = learner->train(1, progress);
    // Once-per-call logging (a learner's `diagnostics_ms`, e.g. SENSOR's camera-gradient probe)
    // is not part of an update: a run amortises it over run.updates_per_train updates, a
    // one-update call here would count it in full.
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (s.empty()) throw std::runtime_error("the learner did not train (not enough data?)");
    history.push_back(s);
    if (i < o.warmup) continue;  // oneDNN primitive creation, allocator growth (deps.md P11)
    totals.push_back(ms - (s.count("diagnostics_ms") ? s.at("diagnostics_ms") : 0.0));
    for (const auto& [k, v] : s)
      if (k.size() > 3 && k.substr(k.size() - 3) == "_ms") parts[k].push_back(v);
  }
  // The op profile: one more update, outside the timed ones (the profiler slows ops down).
  nlohmann::json profile;
  if (o.profile_top > 0) {
    agents::start_op_profile(o.profile_shapes);
    learner->train(1, progress);
    profile = agents::stop_op_profile(o.profile_top);
  }
  // Acting as the harness collects: one stochastic act() per agent step on fresh renders (the
  // env step itself is not timed; nothing is observed, so the learner's data stay as they were).
  std::vector<double> act_ms;
  nlohmann::json act_profile;
  {
    sim::Observation obs = env.reset(7);
    learner->begin_episode(obs, false);
    for (int k = 0; k < o.act_steps + (o.profile_top > 0); ++k) {
      const bool profiled = k == o.act_steps;  // with --profile, one more call: profiled, not timed
      if (profiled) agents::start_op_profile(o.profile_shapes);
      const auto t0 = Clock::now();
      const sim::Action a = learner->act(obs, false);
      if (profiled) act_profile = agents::stop_op_profile(o.profile_top);
      else act_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      const sim::Step st = env.step(a);
      obs = st.obs;
      if (st.terminated || st.truncated) obs = env.reset(8 + k), learner->begin_episode(obs, false);
    }
  }
  if (!o.losses_dir.empty()) write_losses(o.losses_dir, history);
  // Achieved GFLOP/s per phase from the learner's analytic counts, against a GEMM measured here
  // with the same threads and the world model's dtype.
  // The dtype of the products: bf16 where the learner's switches put them there.
  const bool bf16 = config["agent"].value("bf16_matmul", false) ||
                    (config["agent"].contains("world_model") && config["agent"]["world_model"].value("bf16", false));
  const double peak_fp32 = agents::gemm_peak_gflops(false), peak_bf16 = agents::gemm_peak_gflops(true);
  const double peak = bf16 ? peak_bf16 : peak_fp32;
  const agents::Scalars flops = learner->update_flops();
  const auto& agent = config["agent"];
  const std::string kernels = agents::aten_cpu_kernels();
  std::printf("%s on %s, preset %s, %d thread(s), %s kernels: %.1f ms per training iteration (median of %d after %d warm-up)\n", o.method.c_str(),
              o.env.c_str(), o.preset.c_str(), o.threads, kernels.c_str(), median(totals), o.iters, o.warmup);
  for (const auto& [k, v] : parts) {
    const auto f = flops.find(k.substr(0, k.size() - 3) + "_flops");
    if (f == flops.end()) std::printf("  %-18s %10.1f ms\n", k.c_str(), median(v));
    else std::printf("  %-18s %10.1f ms  %8.3f GFLOP  %6.2f GFLOP/s\n", k.c_str(), median(v), f->second / 1e9, f->second / median(v) / 1e6);
  }
  std::printf("  %-18s %10.3f ms (median of %d stochastic act() calls)\n", "act", median(act_ms), o.act_steps);
  std::printf("  %-18s %10.1f GFLOP/s (%s GEMM, %d thread(s); fp32 %.1f, bf16 %.1f)\n", "peak", peak, bf16 ? "bf16" : "fp32", o.threads,
              peak_fp32, peak_bf16);
  for (const auto& [title, rows] : {std::pair<const char*, const nlohmann::json&>{"update", profile}, {"act", act_profile}}) {
    if (!rows.is_null()) std::printf("  profile of one %s:\n", title);
    for (const auto& row : rows)
      std::printf("  op %-40s %6ld calls %9.3f ms self %9.3f ms total %8.3f ms longest\n", row["op"].get<std::string>().c_str(), row["calls"].get<long>(),
                  row["self_ms"].get<double>(), row["total_ms"].get<double>(), row["max_self_ms"].get<double>());
  }
  if (o.json) {
    nlohmann::json j = {{"method", o.method}, {"env", o.env},          {"preset", o.preset},         {"threads", o.threads},
                        {"iters", o.iters},   {"ms_per_iteration", median(totals)}, {"iteration_runs_ms", totals}};
    for (const auto& [k, v] : parts) j[k] = median(v);
    j["act_ms"] = median(act_ms);
    j["aten_cpu_kernels"] = kernels;
    j["peak_gflops"] = peak;
    j["peak_dtype"] = bf16 ? "bf16" : "fp32";
    j["peak_gflops_fp32"] = peak_fp32;
    j["peak_gflops_bf16"] = peak_bf16;
    for (const auto& [k, f] : flops) {
      j[k] = f;
      const std::string ms_key = k.substr(0, k.size() - 6) + "_ms";
      if (parts.count(ms_key)) j[k.substr(0, k.size() - 6) + "_gflops"] = f / median(parts[ms_key]) / 1e6;
    }
    if (!profile.is_null()) j["profile"] = profile;
    if (!act_profile.is_null()) j["act_profile"] = act_profile;
    for (const char* k : {"world_model_ms", "discriminator_ms", "actor_critic_ms"})
      if (!j.contains(k)) j[k] = 0.0;
    if (agent.contains("batch_size")) j["batch_size"] = agent["batch_size"];
    if (agent.contains("seq_len")) j["seq_len"] = agent["seq_len"];
    if (agent.contains("world_model")) j["world_model"] = agent["world_model"];
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void add_bench_train_command(CLI::App& app) {
  auto o = std::make_shared<BenchTrainOptions>();
  CLI::App* cmd = app.add_subcommand("bench-train", "Time full training iterations of a method at a preset's sizes");
  cmd->add_option("--method", o->method, "method")->capture_default_str();
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--view", o->view, "start view")->capture_default_str();
  cmd->add_option("--preset", o->preset, "preset whose sizes to time")->capture_default_str();
  cmd->add_option("--set", o->sets, "config override (repeatable)");
  cmd->add_option("--iters", o->iters, "timed iterations")->capture_default_str()->check(CLI::Range(1, 10000));
  cmd->add_option("--warmup", o->warmup, "untimed iterations first")->capture_default_str()->check(CLI::Range(0, 100));
  cmd->add_option("--threads", o->threads, "compute threads")->capture_default_str()->check(CLI::Range(1, 64));
  cmd->add_flag("--json", o->json, "print one JSON object as the last line");
  cmd->add_option("--seed", o->seed, "seed of the learner and of LibTorch (the stand-in data do not change)")->capture_default_str();
  cmd->add_option("--act-steps", o->act_steps, "stochastic act() calls timed for act_ms")->capture_default_str()->check(CLI::Range(1, 100000));
  auto* profile = cmd->add_option("--profile", o->profile_top, "profile one more update and print its N costliest ops by self time")->check(CLI::Range(1, 1000));
  cmd->add_flag("--profile-shapes", o->profile_shapes, "with --profile: tell an op's calls apart by their input shapes")->needs(profile);
  cmd->add_option("--losses", o->losses_dir, "write every iteration's losses and timings to DIR/losses.csv");
  cmd->callback([o] { run_bench_train(*o); });
}

}  // namespace sb::bench
