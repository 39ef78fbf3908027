// The harness's training loop. It owns collection, the training and evaluation schedule,
// logging and checkpoints; the learner only acts, observes and trains.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "agents/learner.hpp"

namespace sb::bench {

struct RunRequest {
  nlohmann::json config;      // resolved (see resolve_config)
  std::filesystem::path dir;  // the run directory
  bool resume = false;        // continue from the last checkpoint instead of refusing
  bool quiet = false;
  agents::DataPaths data;
};

// A run that stopped itself (a non-finite loss): status.json says failed and why; the message
// names the newest good checkpoint to --resume from.
struct TrainingFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Trains one run into request.dir. Refuses (UsageError) a directory that already holds a run
// unless request.resume is set.
void run_training(const RunRequest& request);

// The environment a method runs in, from a resolved config.
sim::EnvConfig make_env_config(const nlohmann::json& config, const agents::EnvNeeds& needs);
agents::EnvSpec make_env_spec(const sim::Env& env);
// `episode_dir`: where the learner may store finished episodes once (a training run's
// RUN/episodes); empty for acting alone.
std::unique_ptr<agents::Learner> make_learner(const nlohmann::json& config, const agents::DataPaths& data,
                                              const std::filesystem::path& episode_dir = {});
// Loads a checkpoint directory (learner.load) or an exported policy file (import_policy);
// a LibTorch failure becomes a one-line UsageError naming the file.
void load_learner_state(agents::Learner& learner, const std::filesystem::path& source);
// The newest complete checkpoint directory of a run (RUN/checkpoints/stepN with harness.json), or empty.
std::filesystem::path latest_checkpoint(const std::filesystem::path& run_dir);

struct EvalResult {
  std::vector<double> returns;
  std::vector<std::vector<sim::Viewpoint>> cameras;  // per episode, per agent step (start included)
  double mean() const;
  double stddev() const;
  sim::Viewpoint mean_final_camera() const;
  double mean_view_error(bool final) const;  // to the expert view
};

// K episodes with deterministic actions from the config's start view, with fixed seeds;
// `on_step` (if given) sees every step: episode k, agent step t (from 1), and the step.
using EvalStepHook = std::function<void(int episode, int t, const sim::Step& step)>;
EvalResult evaluate(agents::Learner& learner, const sim::EnvConfig& env_config, int episodes, std::uint64_t seed, const EvalStepHook& on_step = {});

// One training episode with the learner's exploratory actions, every transition observed.
void collect_episode(agents::Learner& learner, sim::Env& env, std::uint64_t seed);

// Seeds for training episode i and evaluation episode k of a run.
std::uint64_t train_episode_seed(std::uint64_t run_seed, long episode);
std::uint64_t eval_episode_seed(std::uint64_t run_seed, int episode);

// The commit the binary was built from: "abc1234" (with "-dirty" when the tree it was built from
// had changes), or "unknown" (benchmarks/version.hpp).
std::string git_commit();

}  // namespace sb::bench
