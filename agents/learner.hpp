// The plug-in interface every method implements. The harness (benchmarks/) owns the loop:
// it collects with act(), hands each transition to observe(), calls train() on its schedule,
// evaluates with deterministic actions and checkpoints through save()/load().
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/env.hpp"

namespace sb::agents {

struct Episode;  // agents/dataset.hpp

// What a method needs from the environment it acts in.
struct EnvNeeds {
  bool images = true;          // render 64x64 observations
  bool active_camera = false;  // false: the camera stays at the start view (sensor actions ignored)
};

// Facts about the environment a learner is built for.
struct EnvSpec {
  std::string env;             // "walker" | "cheetah"
  int proprio_size = 0;
  int motor_dims = sim::kMotorDims;
  int sensor_dims = sim::kSensorDims;
  int image_size = 64;
  int action_repeat = 2;
  int episode_agent_steps = 500;
  sim::Viewpoint start_view;
  sim::SensorRanges sensor_ranges;
};

// Datasets a learner may read (HDF5, see agents/dataset.hpp). Empty paths: not provided.
struct DataPaths {
  std::filesystem::path expert_demos;        // expert episodes from the expert view
  std::filesystem::path prior_expert_view;   // random-policy episodes from the expert view
  std::filesystem::path prior_agent_view;    // random-policy episodes from the agent's view
};

struct LearnerContext {
  nlohmann::json config;       // the resolved "agent" section
  EnvSpec env;
  DataPaths data;
  std::uint64_t seed = 0;
  long total_env_steps = 0;    // the run's budget, for schedules
  // Where a learner may keep its finished episodes once each (agents/episode_store.hpp), so
  // that checkpoints hold weights and counters only. Empty: checkpoints carry the replay, and a
  // learner loaded from one for acting alone may leave its replay out.
  std::filesystem::path episode_dir;
};

struct TrainProgress {
  long env_steps = 0;
  long total_env_steps = 0;
  // Test-only fault (run.fault_nan_at_update): the learner's main loss becomes NaN at this update
  // of the run (1-based, counted over resumptions); 0 = never.
  long fault_nan_at_update = 0;
};

// Thrown by train() as soon as a loss or gradient norm is NaN or Inf; what() names it
// ("world-model loss is nan at update 412"). The harness stops the run there and keeps the
// newest checkpoint, which predates the damage.
struct NonFiniteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A learner's file that cannot be written whole (a full disk, a file-size limit, a read-only
// directory); what() names the file. Reported as one line with exit 2, like bad input.
struct StorageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Scalars = std::map<std::string, double>;

class Learner {
 public:
  virtual ~Learner() = default;
  // Resets per-episode state (recurrent latents, frame stacks) at each episode start.
  virtual void begin_episode(const sim::Observation& first, bool eval) = 0;
  virtual sim::Action act(const sim::Observation& obs, bool deterministic) = 0;
  // One training transition: `obs` was seen, `action` taken, `step` came back.
  virtual void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) = 0;
  // `updates` gradient steps; returns named scalars (losses, rates) for train.csv. May return
  // an empty map while there is not enough data yet.
  virtual Scalars train(int updates, const TrainProgress& progress) = 0;
  // Everything needed to resume bit-identically (weights, optimisers, replay, RNG states).
  virtual void save(const std::filesystem::path& dir) const = 0;
  virtual void load(const std::filesystem::path& dir) = 0;
  // The deployable policy alone (e.g. results/experts/cheetah.pt), and loading it back.
  virtual void export_policy(const std::filesystem::path& file) const = 0;
  virtual void import_policy(const std::filesystem::path& file) = 0;
  // Analytic floating-point operations of one training update, by phase, named like the
  // phase's `*_ms` scalar with `_flops` instead (e.g. world_model_flops); empty if unknown.
  // Convention: a trained pass costs 3x its forward (backward = 2x forward).
  virtual Scalars update_flops() const { return {}; }
  // Diagnostics (`sensorbench view-probe`): what the learner's discriminator makes of a recorded
  // episode (images and actions, agents/dataset.hpp): entry t is D's output in (0, 1), averaged
  // over its ensemble, for the pair of step t and the action after it. Empty for a learner
  // without a discriminator on its own latent states.
  virtual std::vector<double> discriminator_scores(const Episode&) { return {}; }
  // The same for states the learner's model imagines: from the posterior at every `stride`-th
  // step t of the episode, camera_moves.size() prior steps, step k with the episode's motor
  // action and camera action camera_moves[k]; one value per start, D of the last imagined state
  // with the episode's next motor action and a still camera (what the real pair of step
  // t + camera_moves.size() would be, had the camera moved so).
  virtual std::vector<double> imagined_discriminator_scores(const Episode&, const std::vector<std::array<double, 3>>& camera_moves, int stride) {
    (void)camera_moves, (void)stride;
    return {};
  }
  // What the model shows where that imagination ends: its decoder's mean image of the last
  // imagined state, one per start (the same starts). Empty for a learner without a decoder.
  virtual std::vector<sim::Image> imagined_end_frames(const Episode&, const std::vector<std::array<double, 3>>& camera_moves, int stride) {
    (void)camera_moves, (void)stride;
    return {};
  }
};

// A registered method: its name, its defaults and its factory.
struct MethodInfo {
  std::string name;
  std::string summary;
  EnvNeeds needs;
  bool needs_expert_demos = false;
  bool needs_prior_data = false;
  // {"run": {...harness overrides...}, "agent": {...every agent key with its default...}}
  std::function<nlohmann::json()> defaults;
  std::function<std::unique_ptr<Learner>(const LearnerContext&)> make;
  // Whether a run with this resolved agent config learns from the simulator's true state rather
  // than images alone (flagged `privileged` in every report table).
  std::function<bool(const nlohmann::json& agent)> privileged = [](const nlohmann::json&) { return false; };
  // Config overrides ("agent.key=value") that restore the paper's own form where this method's
  // defaults depart from it on measured evidence (issue 15's camera defaults); `ablation` runs
  // them as its `paper-literal` variant. Empty: the defaults are the paper's.
  std::vector<std::string> paper_literal;
};

}  // namespace sb::agents
