// DA-DAC(-AS): off-policy adversarial imitation from pixels. Per update:
//   1. sample an agent batch of n-step transitions from the replay (frames stacked at sampling);
//   2. one discriminator step: expert frame stacks (the demos, expert view) against the
//      observations the agent's transitions reached, both random-shifted, encoded by the
//      current shared encoder without gradient; D's own trunk and MLP; BCE + gradient
//      penalty (lambda 10) on its input;
//   3. one SAC step (twin critics, n-step TD) whose rewards are the new D's logits on this
//      batch, recomputed now (ROT computes them once per episode and lets them go stale).
// The paper-size defaults are ROT's pixel DAC (algorithms.md 6.2) at 64x64: lr 1e-4, tau 0.01,
// batch 256 with an expert half of 128, n-step 3, replay 150k, 2000 random agent steps, updates
// every 2 agent steps from agent step 6000 (12k frames), frame stack 3, gamma 0.99, 2x1024
// MLPs. Deviations: the learner is SAC (the shared core) where ROT uses DDPG with scheduled
// noise; D has its own trunk on the conv features where ROT reads the critic trunk's output
// (why: discriminator.hpp).
#include "baselines/dadac/dadac.hpp"

#include <chrono>
#include <tuple>

#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/sac/sac_core.hpp"
#include "baselines/common/heldout_demos.hpp"
#include "baselines/dadac/discriminator.hpp"

namespace sb::baselines {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct DadacConfig {
  json sac;
  bool active_camera = true;          // actor outputs motor + 3 camera actions
  int disc_features = 50;             // D's own trunk (Linear, LayerNorm, tanh) on the conv features
  std::vector<int> disc_hidden{1024, 1024};
  double disc_lr = 1e-4, gp_lambda = 10.0;
  int expert_batch = 128;             // expert stacks per D step, matched by as many agent ones
  // Demo episodes kept out of D's training (the last ones of the file): D's logit on a fixed
  // sample of them (disc_heldout_logit) beside the same on training demos (disc_train_demo_logit)
  // tells a D that memorised its demos from one that rates unseen expert frames as expert.
  int heldout_demos = 0;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(DadacConfig, sac, active_camera, disc_features, disc_hidden, disc_lr, gp_lambda, expert_batch, heldout_demos)

// Stacks per probe set (held-out and training demos): the probe runs every update (a function
// of the current D alone, so a resumed run logs what an uninterrupted one does), at about a
// quarter of a D step's cost, and only when heldout_demos > 0.
constexpr int kProbeStacks = 64;

agents::sac::SacConfig default_sac() {
  agents::sac::SacConfig c;  // the core's defaults are already DAC's
  c.input = "pixels";
  c.frame_stack = 3;
  return c;
}

json default_config(bool active_camera) {
  DadacConfig c;
  c.sac = default_sac().to_json();
  c.active_camera = active_camera;
  return c;
}

class Dadac final : public agents::Learner {
 public:
  explicit Dadac(const agents::LearnerContext& ctx)
      : cfg_(ctx.config.get<DadacConfig>()),
        core_(agents::sac::SacConfig::from_json(cfg_.sac), spec(ctx, cfg_), ctx.seed),
        disc_(core_.encoded_dims(), cfg_.disc_features, cfg_.disc_hidden),
        disc_opt_(disc_->parameters(), torch::optim::AdamOptions(cfg_.disc_lr)) {
    if (core_.config().input != "pixels") throw std::invalid_argument("config key 'agent.sac.input': DA-DAC learns from pixels");
    if (cfg_.expert_batch < 1 || cfg_.expert_batch > core_.config().batch_size)
      throw std::invalid_argument("config key 'agent.expert_batch' must be in [1, agent.sac.batch_size]");
    if (cfg_.heldout_demos < 0) throw std::invalid_argument("config key 'agent.heldout_demos' must be >= 0");
    if (!ctx.data.expert_demos.empty()) load_expert(ctx.data.expert_demos);  // evaluation alone needs no data
  }

  static agents::sac::CoreSpec spec(const agents::LearnerContext& ctx, const DadacConfig& c) {
    return {.action_dims = ctx.env.motor_dims + (c.active_camera ? ctx.env.sensor_dims : 0),
            .proprio_dims = ctx.env.proprio_size,
            .image_size = ctx.env.image_size,
            .max_stack = 0};
  }

  // Demos in a replay shaped like the agent's.
  std::unique_ptr<agents::sac::Replay> demo_replay(const agents::Dataset& ds) const {
    return agents::sac::replay_of_dataset(ds, core_.replay().spec());
  }

  void load_expert(const fs::path& file) {
    agents::Dataset ds = agents::read_dataset(file);
    const int held = cfg_.heldout_demos;
    if (held > 0) {
      heldout_ = demo_replay(common::split_heldout_demos(ds, held));
      expert_ = demo_replay(ds);
      std::tie(heldout_pos_, train_demo_pos_) = common::heldout_probe_positions(*heldout_, *expert_, kProbeStacks);
      return;
    }
    expert_ = demo_replay(ds);
  }

  // D's mean logit on fixed demo samples, unaugmented (as the reward).
  double mean_logit(const agents::sac::Replay& demos, const torch::Tensor& pos) {
    torch::NoGradGuard no_grad;
    return disc_->forward(dadac::disc_inputs(core_, demos, pos, false)).mean().item<double>();
  }

  void begin_episode(const sim::Observation& first, bool eval) override { core_.begin_episode(first, eval); }
  sim::Action act(const sim::Observation& obs, bool deterministic) override { return core_.act(obs, deterministic); }
  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) override { core_.observe(obs, action, step); }

  agents::Scalars train(int updates, const agents::TrainProgress&) override {
    if (!expert_) throw agents::DatasetError("dadac needs expert demonstrations");
    if (!core_.ready()) return {};
    agents::Scalars sum;
    const int e = cfg_.expert_batch;
    using Clock = std::chrono::steady_clock;
    auto ms_since = [](Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); };
    for (int u = 0; u < updates; ++u) {
      const auto t0 = Clock::now();
      const agents::sac::ReplayBatch batch = core_.sample();
      // Discriminator step: expert stacks (any reached observation, t >= 1) vs the reached
      // observations o_{t+1} of the first e agent transitions.
      const torch::Tensor expert_pos = expert_->sample_positions(e, core_.rng(), 1);
      const torch::Tensor agent_pos = batch.at(1).narrow(0, 0, e).contiguous();
      const auto loss = dadac::disc_loss(disc_, dadac::disc_inputs(core_, *expert_, expert_pos, true),
                                         dadac::disc_inputs(core_, core_.replay(), agent_pos, true), cfg_.gp_lambda);
      disc_opt_.zero_grad();
      loss.total.backward();
      disc_opt_.step();
      const double disc_ms = ms_since(t0);

      const auto t1 = Clock::now();
      double reward_ms = 0.0;
      agents::Scalars s = core_.update(batch, [&](const agents::sac::ReplayBatch& b) {
        const auto t2 = Clock::now();
        torch::Tensor r = dadac::dac_rewards(core_, disc_, b);
        reward_ms = ms_since(t2);
        return r;
      });
      s["sac_ms"] = ms_since(t1) - reward_ms;
      s["reward_ms"] = reward_ms;
      s["disc_ms"] = disc_ms;
      s["disc_loss"] = loss.bce.item<double>();
      s["disc_gp"] = loss.gp.item<double>();
      s["disc_expert_logit"] = loss.expert_logit.mean().item<double>();
      s["disc_agent_logit"] = loss.policy_logit.mean().item<double>();
      if (heldout_) {
        s["disc_heldout_logit"] = mean_logit(*heldout_, heldout_pos_);
        s["disc_train_demo_logit"] = mean_logit(*expert_, train_demo_pos_);
      }
      for (const auto& [k, v] : s) sum[k] += v;
    }
    for (auto& [k, v] : sum) v /= updates;
    return sum;
  }

  void save(const fs::path& dir) const override {
    core_.save(dir);
    agents::nn::save_atomic(disc_, dir / "dac_disc.pt");
    agents::nn::save_atomic(disc_opt_, dir / "dac_disc_opt.pt");
  }
  void load(const fs::path& dir) override {
    core_.load(dir);
    torch::load(disc_, (dir / "dac_disc.pt").string());
    torch::load(disc_opt_, (dir / "dac_disc_opt.pt").string());
  }
  void export_policy(const fs::path& file) const override { core_.export_policy(file); }
  void import_policy(const fs::path& file) override { core_.import_policy(file); }

 private:
  DadacConfig cfg_;
  agents::sac::SacCore core_;
  dadac::Discriminator disc_;
  torch::optim::Adam disc_opt_;
  std::unique_ptr<agents::sac::Replay> expert_;
  // heldout_demos > 0: the held-out demos and the probe's fixed samples.
  std::unique_ptr<agents::sac::Replay> heldout_;
  torch::Tensor heldout_pos_, train_demo_pos_;
};

agents::MethodInfo make_method(bool active_camera) {
  agents::MethodInfo m;
  m.name = active_camera ? "dadac-as" : "dadac";
  m.summary = active_camera ? "DA-DAC-AS: pixel DAC (DrQ random shift, frame stack 3, GP discriminator, fresh logit reward, n-step SAC), motor + camera actions"
                            : "DA-DAC: pixel DAC (DrQ random shift, frame stack 3, GP discriminator, fresh logit reward, n-step SAC), fixed camera";
  m.needs = {.images = true, .active_camera = active_camera};
  m.needs_expert_demos = true;
  m.defaults = [active_camera] {
    // One update every 2 agent steps (4 env steps at action repeat 2), as ROT.
    return json{{"run", {{"train_every", 4}, {"updates_per_train", 1}}}, {"agent", default_config(active_camera)}};
  };
  m.make = [](const agents::LearnerContext& ctx) { return std::make_unique<Dadac>(ctx); };
  return m;
}

}  // namespace

agents::MethodInfo dadac_as_method() { return make_method(true); }
agents::MethodInfo dadac_method() { return make_method(false); }

}  // namespace sb::baselines
