// SAC from proprioception. Defaults: 2x256 ReLU MLPs, Adam 3e-4, batch 256, tau 0.005,
// gamma 0.99 per agent step, automatic entropy tuning toward -|A|, 5000 random agent steps.
#include "agents/sac/sac_state.hpp"

#include <cmath>

#include "agents/nn.hpp"

namespace sb::agents {

namespace {

namespace fs = std::filesystem;

constexpr double kLogStdMin = -5.0, kLogStdMax = 2.0;

struct SacConfig {
  std::vector<int> hidden{256, 256};
  double actor_lr = 3e-4, critic_lr = 3e-4, alpha_lr = 3e-4;
  int batch_size = 256;
  double gamma = 0.99, tau = 0.005, initial_alpha = 1.0;
  long buffer_size = 1000000;
  long random_steps = 5000;  // agent steps of uniform random actions before learning

};

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SacConfig, hidden, actor_lr, critic_lr, alpha_lr, batch_size, gamma, tau, initial_alpha, buffer_size, random_steps)

// Tanh-squashed Gaussian policy.
struct ActorImpl : torch::nn::Module {
  torch::nn::Sequential trunk;
  int action_dims;
  ActorImpl(int obs, int act, const std::vector<int>& hidden) : action_dims(act) {
    trunk = register_module("trunk", nn::mlp(obs, hidden, 2 * act, nn::Act::kReLU));
  }
  std::pair<torch::Tensor, torch::Tensor> mean_logstd(const torch::Tensor& obs) {
    auto out = trunk->forward(obs).chunk(2, -1);
    torch::Tensor log_std = torch::tanh(out[1]);
    log_std = kLogStdMin + 0.5 * (kLogStdMax - kLogStdMin) * (log_std + 1);
    return {out[0], log_std};
  }
  // Reparameterised sample and its log-probability under the squashed distribution.
  std::pair<torch::Tensor, torch::Tensor> sample(const torch::Tensor& obs) {
    auto [mean, log_std] = mean_logstd(obs);
    const torch::Tensor std = log_std.exp();
    const torch::Tensor u = mean + std * torch::randn_like(mean);
    const torch::Tensor a = torch::tanh(u);
    torch::Tensor logp = (-0.5 * ((u - mean) / std).pow(2) - log_std - 0.5 * std::log(2 * M_PI)).sum(-1, true);
    // log|d tanh(u)/du| = 2 (log 2 - u - softplus(-2u)), numerically stable.
    logp -= (2.0 * (std::log(2.0) - u - torch::softplus(-2.0 * u))).sum(-1, true);
    return {a, logp};
  }
  torch::Tensor mode(const torch::Tensor& obs) { return torch::tanh(mean_logstd(obs).first); }
};
TORCH_MODULE(Actor);

struct TwinQImpl : torch::nn::Module {
  torch::nn::Sequential q1, q2;
  TwinQImpl(int obs, int act, const std::vector<int>& hidden) {
    q1 = register_module("q1", nn::mlp(obs + act, hidden, 1, nn::Act::kReLU));
    q2 = register_module("q2", nn::mlp(obs + act, hidden, 1, nn::Act::kReLU));
  }
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& obs, const torch::Tensor& act) {
    const torch::Tensor x = torch::cat({obs, act}, -1);
    return {q1->forward(x), q2->forward(x)};
  }
};
TORCH_MODULE(TwinQ);

// Fixed-capacity ring buffer of transitions, as float tensors.
struct Replay {
  torch::Tensor obs, action, reward, next_obs, not_done;
  long size = 0, next = 0, capacity = 0;
  void init(long cap, int obs_dims, int act_dims) {
    capacity = cap;
    obs = torch::zeros({cap, obs_dims});
    next_obs = torch::zeros({cap, obs_dims});
    action = torch::zeros({cap, act_dims});
    reward = torch::zeros({cap, 1});
    not_done = torch::zeros({cap, 1});
  }
  void add(const std::vector<double>& o, const sim::Action& a, double r, const std::vector<double>& o2, bool terminal) {
    auto put = [&](torch::Tensor& t, const double* v, int n) {
      float* row = t[next].data_ptr<float>();
      for (int i = 0; i < n; ++i) row[i] = static_cast<float>(v[i]);
    };
    put(obs, o.data(), static_cast<int>(o.size()));
    put(next_obs, o2.data(), static_cast<int>(o2.size()));
    put(action, a.motor.data(), static_cast<int>(a.motor.size()));
    reward[next] = r;
    not_done[next] = terminal ? 0.0 : 1.0;  // time-limit truncation still bootstraps
    next = (next + 1) % capacity;
    size = std::min(size + 1, capacity);
  }
};

torch::Tensor to_tensor(const std::vector<double>& v) {
  torch::Tensor t = torch::empty({1, static_cast<long>(v.size())});
  float* p = t.data_ptr<float>();
  for (std::size_t i = 0; i < v.size(); ++i) p[i] = static_cast<float>(v[i]);
  return t;
}

class SacState final : public Learner {
 public:
  explicit SacState(const LearnerContext& ctx)
      : cfg_(ctx.config.get<SacConfig>()),
        obs_dims_(ctx.env.proprio_size),
        act_dims_(ctx.env.motor_dims),
        actor_(obs_dims_, act_dims_, cfg_.hidden),
        critic_(obs_dims_, act_dims_, cfg_.hidden),
        critic_target_(obs_dims_, act_dims_, cfg_.hidden),
        log_alpha_(torch::full({1}, std::log(cfg_.initial_alpha)).set_requires_grad(true)),
        actor_opt_(actor_->parameters(), torch::optim::AdamOptions(cfg_.actor_lr)),
        critic_opt_(critic_->parameters(), torch::optim::AdamOptions(cfg_.critic_lr)),
        alpha_opt_(std::vector<torch::Tensor>{log_alpha_}, torch::optim::AdamOptions(cfg_.alpha_lr)),
        target_entropy_(-static_cast<double>(act_dims_)),
        rng_(ctx.seed ^ 0x5ac5ac5ac5ac5acull) {
    nn::hard_update(*critic_target_, *critic_);
    replay_.init(std::min<long>(cfg_.buffer_size, std::max<long>(ctx.total_env_steps / std::max(1, ctx.env.action_repeat) + 1, 1)),
                 obs_dims_, act_dims_);
  }

  void begin_episode(const sim::Observation&, bool) override {}

  sim::Action act(const sim::Observation& obs, bool deterministic) override {
    sim::Action a;
    if (!deterministic && agent_steps_ < cfg_.random_steps) {
      for (double& m : a.motor) m = rng_.uniform(-1.0, 1.0);
      return a;
    }
    torch::NoGradGuard no_grad;
    const torch::Tensor o = to_tensor(obs.proprio);
    const torch::Tensor out = deterministic ? actor_->mode(o) : actor_->sample(o).first;
    const float* p = out.data_ptr<float>();
    for (int i = 0; i < act_dims_; ++i) a.motor[i] = p[i];
    return a;
  }

  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) override {
    replay_.add(obs.proprio, action, step.reward, step.obs.proprio, step.terminated);
    ++agent_steps_;
  }

  Scalars train(int updates, const TrainProgress&) override {
    if (agent_steps_ < cfg_.random_steps || replay_.size < cfg_.batch_size) return {};
    double q_loss_sum = 0, actor_loss_sum = 0, entropy_sum = 0, q_sum = 0;
    for (int u = 0; u < updates; ++u) {
      const torch::Tensor idx = torch::randint(replay_.size, {cfg_.batch_size}, torch::kInt64);
      const torch::Tensor o = replay_.obs.index_select(0, idx), a = replay_.action.index_select(0, idx);
      const torch::Tensor r = replay_.reward.index_select(0, idx), o2 = replay_.next_obs.index_select(0, idx);
      const torch::Tensor nd = replay_.not_done.index_select(0, idx);
      const torch::Tensor alpha = log_alpha_.exp().detach();

      torch::Tensor target;
      {
        torch::NoGradGuard no_grad;
        auto [a2, logp2] = actor_->sample(o2);
        auto [tq1, tq2] = critic_target_->forward(o2, a2);
        target = r + cfg_.gamma * nd * (torch::min(tq1, tq2) - alpha * logp2);
      }
      auto [q1, q2] = critic_->forward(o, a);
      const torch::Tensor q_loss = torch::mse_loss(q1, target) + torch::mse_loss(q2, target);
      critic_opt_.zero_grad();
      q_loss.backward();
      critic_opt_.step();

      auto [pi, logp] = actor_->sample(o);
      auto [pq1, pq2] = critic_->forward(o, pi);
      const torch::Tensor actor_loss = (alpha * logp - torch::min(pq1, pq2)).mean();
      actor_opt_.zero_grad();
      actor_loss.backward();  // also fills the critic's grads; they are zeroed before its next step
      actor_opt_.step();

      const torch::Tensor alpha_loss = -(log_alpha_ * (logp.detach() + target_entropy_)).mean();
      alpha_opt_.zero_grad();
      alpha_loss.backward();
      alpha_opt_.step();

      nn::soft_update(*critic_target_, *critic_, cfg_.tau);
      q_loss_sum += q_loss.item<double>();
      actor_loss_sum += actor_loss.item<double>();
      entropy_sum += -logp.mean().item<double>();
      q_sum += q1.mean().item<double>();
    }
    ++updates_done_;
    const double n = updates;
    return {{"q_loss", q_loss_sum / n}, {"actor_loss", actor_loss_sum / n}, {"alpha", log_alpha_.exp().item<double>()},
            {"entropy", entropy_sum / n}, {"q_mean", q_sum / n}};
  }

  void save(const fs::path& dir) const override {
    nn::save_atomic(actor_, dir / "actor.pt");
    nn::save_atomic(critic_, dir / "critic.pt");
    nn::save_atomic(critic_target_, dir / "critic_target.pt");
    nn::save_atomic(actor_opt_, dir / "actor_opt.pt");
    nn::save_atomic(critic_opt_, dir / "critic_opt.pt");
    nn::save_atomic(alpha_opt_, dir / "alpha_opt.pt");
    const long n = replay_.size;
    nn::save_tensors(dir / "state.pt", {{"log_alpha", log_alpha_.detach()},
                                         {"counters", torch::tensor({agent_steps_, updates_done_, replay_.size, replay_.next}, torch::kInt64)},
                                         {"rng", nn::rng_state_tensor(rng_)},
                                         {"torch_rng", nn::torch_rng_state()},
                                         {"obs", replay_.obs.narrow(0, 0, n)},
                                         {"action", replay_.action.narrow(0, 0, n)},
                                         {"reward", replay_.reward.narrow(0, 0, n)},
                                         {"next_obs", replay_.next_obs.narrow(0, 0, n)},
                                         {"not_done", replay_.not_done.narrow(0, 0, n)}});
  }

  void load(const fs::path& dir) override {
    torch::load(actor_, (dir / "actor.pt").string());
    torch::load(critic_, (dir / "critic.pt").string());
    torch::load(critic_target_, (dir / "critic_target.pt").string());
    torch::load(actor_opt_, (dir / "actor_opt.pt").string());
    torch::load(critic_opt_, (dir / "critic_opt.pt").string());
    torch::load(alpha_opt_, (dir / "alpha_opt.pt").string());
    auto t = nn::load_tensors(dir / "state.pt", {"log_alpha", "counters", "rng", "torch_rng", "obs", "action", "reward", "next_obs", "not_done"});
    {
      torch::NoGradGuard no_grad;
      log_alpha_.copy_(t["log_alpha"]);
    }
    agent_steps_ = t["counters"][0].item<long>();
    updates_done_ = t["counters"][1].item<long>();
    const long n = t["counters"][2].item<long>();
    replay_.size = n;
    replay_.next = t["counters"][3].item<long>();
    for (auto [name, dst] : {std::pair{"obs", &replay_.obs}, {"action", &replay_.action}, {"reward", &replay_.reward},
                             {"next_obs", &replay_.next_obs}, {"not_done", &replay_.not_done}})
      dst->narrow(0, 0, n).copy_(t[name]);
    nn::restore_rng(rng_, t["rng"]);
    nn::restore_torch_rng(t["torch_rng"]);
  }

  void export_policy(const fs::path& file) const override { nn::save_atomic(actor_, file); }
  void import_policy(const fs::path& file) override {
    torch::load(actor_, file.string());
    agent_steps_ = cfg_.random_steps;  // a loaded policy acts from its first step
  }

 private:
  SacConfig cfg_;
  int obs_dims_, act_dims_;
  Actor actor_;
  TwinQ critic_, critic_target_;
  torch::Tensor log_alpha_;
  torch::optim::Adam actor_opt_, critic_opt_, alpha_opt_;
  double target_entropy_;
  Replay replay_;
  sim::Rng rng_;
  long agent_steps_ = 0, updates_done_ = 0;
};

}  // namespace

MethodInfo sac_state_method() {
  MethodInfo m;
  m.name = "sac-state";
  m.summary = "SAC on proprioceptive states (the expert learner; privileged, no images)";
  m.needs = {.images = false, .active_camera = false};
  m.defaults = [] {
    // One update per agent step (train every action_repeat env steps).
    return nlohmann::json{{"run", {{"train_every", 2}, {"updates_per_train", 1}}}, {"agent", SacConfig{}}};
  };
  m.make = [](const LearnerContext& ctx) { return std::make_unique<SacState>(ctx); };
  return m;
}

}  // namespace sb::agents
