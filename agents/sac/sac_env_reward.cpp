// SAC on the env's reward (sac_env_reward.hpp). sac-state's defaults: 2x256 ReLU MLPs, Adam
// 3e-4, batch 256, tau 0.005, gamma 0.99 per agent step, 1-step TD targets, automatic entropy
// tuning toward -|A|, 5000 random agent steps. drq's: the core's (DA-DAC's) pixel settings.
#include "agents/sac/sac_env_reward.hpp"

#include <algorithm>

#include "agents/sac/sac_core.hpp"

namespace sb::agents {

namespace {

namespace fs = std::filesystem;

sac::SacConfig expert_sac_config() {
  sac::SacConfig c;
  c.input = "state";
  c.hidden = {256, 256};
  c.actor_lr = c.critic_lr = c.alpha_lr = 3e-4;
  c.batch_size = 256;
  c.gamma = 0.99;
  c.tau = 0.005;
  c.initial_alpha = 1.0;
  c.n_step = 1;
  c.replay_capacity = 1000000;
  c.random_steps = c.update_after = 5000;
  return c;
}

sac::SacConfig drq_sac_config() {
  sac::SacConfig c;  // the core's defaults are DA-DAC's pixel SAC
  c.input = "pixels";
  c.frame_stack = 3;
  return c;
}

sac::SacConfig checked_config(const LearnerContext& ctx, const std::string& input) {
  sac::SacConfig c = sac::SacConfig::from_json(ctx.config);
  if (c.input != input) throw std::invalid_argument("config key 'agent.input' must be " + input + " for this method");
  // No more slots than the run has agent steps: the replay never wraps in a run this long.
  c.replay_capacity = std::min<long>(c.replay_capacity, std::max<long>(ctx.total_env_steps / std::max(1, ctx.env.action_repeat) + 2, 2));
  return c;
}

class SacEnvReward final : public Learner {
 public:
  SacEnvReward(const LearnerContext& ctx, const std::string& input)
      : core_(checked_config(ctx, input),
              {.action_dims = ctx.env.motor_dims, .proprio_dims = ctx.env.proprio_size, .image_size = input == "pixels" ? ctx.env.image_size : 0,
               .max_stack = 1},
              ctx.seed) {}

  void begin_episode(const sim::Observation& first, bool eval) override { core_.begin_episode(first, eval); }
  sim::Action act(const sim::Observation& obs, bool deterministic) override { return core_.act(obs, deterministic); }
  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) override { core_.observe(obs, action, step); }

  Scalars train(int updates, const TrainProgress&) override {
    if (!core_.ready()) return {};
    // The env's reward of each transition the n-step target sums.
    const auto env_reward = [this](const sac::ReplayBatch& b) {
      std::vector<torch::Tensor> cols;
      for (int i = 0; i < b.n; ++i) cols.push_back(core_.replay().rewards(b.at(i)));
      return torch::stack(cols, 1);
    };
    Scalars mean;
    for (int u = 0; u < updates; ++u)
      for (const auto& [k, v] : core_.update(env_reward)) mean[k] += v / updates;
    mean.erase("reward_mean");  // the env's own reward: train_return says it better
    return mean;
  }

  void save(const fs::path& dir) const override { core_.save(dir); }
  void load(const fs::path& dir) override { core_.load(dir); }
  void export_policy(const fs::path& file) const override { core_.export_policy(file); }
  void import_policy(const fs::path& file) override { core_.import_policy(file); }

 private:
  sac::SacCore core_;
};

}  // namespace

MethodInfo sac_state_method() {
  MethodInfo m;
  m.name = "sac-state";
  m.summary = "SAC on proprioceptive states (the expert learner; privileged, no images)";
  m.needs = {.images = false, .active_camera = false};
  m.defaults = [] {
    // One update per agent step (train every action_repeat env steps).
    return nlohmann::json{{"run", {{"train_every", 2}, {"updates_per_train", 1}}}, {"agent", expert_sac_config().to_json()}};
  };
  m.make = [](const LearnerContext& ctx) { return std::make_unique<SacEnvReward>(ctx, "state"); };
  return m;
}

MethodInfo drq_method() {
  MethodInfo m;
  m.name = "drq";
  m.summary = "DrQ control: the pixel SAC core of DA-DAC (random shift, frame stack 3, n-step 3) on the env's reward, fixed camera";
  m.needs = {.images = true, .active_camera = false};
  m.defaults = [] {
    // One update every 2 agent steps (4 env steps at action repeat 2), as DA-DAC.
    return nlohmann::json{{"run", {{"train_every", 4}, {"updates_per_train", 1}}}, {"agent", drq_sac_config().to_json()}};
  };
  m.make = [](const LearnerContext& ctx) { return std::make_unique<SacEnvReward>(ctx, "pixels"); };
  return m;
}

}  // namespace sb::agents
