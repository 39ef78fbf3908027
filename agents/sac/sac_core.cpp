#include "agents/sac/sac_core.hpp"

#include <cmath>
#include <stdexcept>

#include "agents/nn.hpp"

namespace sb::agents::sac {

namespace fs = std::filesystem;
using json = nlohmann::json;

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SacConfig, input, frame_stack, conv_channels, conv_layers, feature_dims, hidden, actor_lr, critic_lr,
                                                alpha_lr, gamma, tau, initial_alpha, n_step, batch_size, shift_pad, replay_capacity, random_steps,
                                                update_after)

SacConfig SacConfig::from_json(const json& j) {
  const json known = SacConfig{}.to_json();
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw std::invalid_argument("unknown SAC config key '" + key + "'");
  SacConfig c = j.get<SacConfig>();
  if (c.input != "pixels" && c.input != "state") throw std::invalid_argument("SAC config key 'input' must be pixels or state");
  if (c.frame_stack < 1 || c.n_step < 1 || c.batch_size < 1 || c.shift_pad < 0 || c.replay_capacity < 2)
    throw std::invalid_argument("SAC config: frame_stack, n_step, batch_size must be >= 1, shift_pad >= 0, replay_capacity >= 2");
  return c;
}

json SacConfig::to_json() const {
  json j;
  nlohmann::to_json(j, *this);
  return j;
}

namespace {

constexpr double kLogStdMin = -5.0, kLogStdMax = 2.0;

// Tanh-squashed Gaussian on encoded observations; pixels: its own trunk on detached conv features.
struct ActorImpl : torch::nn::Module {
  torch::nn::Sequential trunk{nullptr}, head{nullptr};
  ActorImpl(int in, bool pixels, int feature_dims, const std::vector<int>& hidden, int action_dims) {
    if (pixels) trunk = register_module("trunk", feature_trunk(in, feature_dims));
    head = register_module("head", nn::mlp(pixels ? feature_dims : in, hidden, 2 * action_dims, nn::Act::kReLU));
  }
  std::pair<torch::Tensor, torch::Tensor> mean_logstd(const torch::Tensor& encoded) {
    const torch::Tensor h = trunk.is_empty() ? encoded : trunk->forward(encoded);
    auto out = head->forward(h).chunk(2, -1);
    const torch::Tensor log_std = kLogStdMin + 0.5 * (kLogStdMax - kLogStdMin) * (torch::tanh(out[1]) + 1);
    return {out[0], log_std};
  }
  // Reparameterised sample and its log-probability under the squashed distribution.
  std::pair<torch::Tensor, torch::Tensor> sample(const torch::Tensor& encoded) {
    auto [mean, log_std] = mean_logstd(encoded);
    const torch::Tensor std = log_std.exp();
    const torch::Tensor u = mean + std * torch::randn_like(mean);
    torch::Tensor logp = (-0.5 * ((u - mean) / std).pow(2) - log_std - 0.5 * std::log(2 * M_PI)).sum(-1, true);
    logp -= (2.0 * (std::log(2.0) - u - torch::softplus(-2.0 * u))).sum(-1, true);  // log|d tanh(u)/du|, stable
    return {torch::tanh(u), logp};
  }
  torch::Tensor mode(const torch::Tensor& encoded) { return torch::tanh(mean_logstd(encoded).first); }
};
TORCH_MODULE(Actor);

// The deployable policy: encoder (pixels) and actor. The critic trains the encoder.
struct PolicyNetImpl : torch::nn::Module {
  PixelEncoder encoder{nullptr};
  Actor actor{nullptr};
  PolicyNetImpl(const SacConfig& c, const CoreSpec& s) {
    int in = s.proprio_dims;
    if (c.input == "pixels") {
      encoder = register_module("encoder", PixelEncoder(3 * c.frame_stack, s.image_size, c.conv_channels, c.conv_layers));
      in = encoder->out_dims;
    }
    actor = register_module("actor", Actor(in, c.input == "pixels", c.feature_dims, c.hidden, s.action_dims));
  }
  torch::Tensor encode(const torch::Tensor& x) { return encoder.is_empty() ? x : encoder->forward(x); }
};
TORCH_MODULE(PolicyNet);

struct TwinCriticImpl : torch::nn::Module {
  torch::nn::Sequential trunk{nullptr}, q1{nullptr}, q2{nullptr};
  TwinCriticImpl(int in, bool pixels, int feature_dims, const std::vector<int>& hidden, int action_dims) {
    if (pixels) trunk = register_module("trunk", feature_trunk(in, feature_dims));
    const int f = pixels ? feature_dims : in;
    q1 = register_module("q1", nn::mlp(f + action_dims, hidden, 1, nn::Act::kReLU));
    q2 = register_module("q2", nn::mlp(f + action_dims, hidden, 1, nn::Act::kReLU));
  }
  torch::Tensor features(const torch::Tensor& encoded) { return trunk.is_empty() ? encoded : trunk->forward(encoded); }
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& encoded, const torch::Tensor& action) {
    const torch::Tensor x = torch::cat({features(encoded), action}, -1);
    return {q1->forward(x), q2->forward(x)};
  }
};
TORCH_MODULE(TwinCritic);

int encoder_out_dims(const SacConfig& c, const CoreSpec& s) {
  return c.input == "pixels" ? pixel_encoder_out_dims(s.image_size, c.conv_channels, c.conv_layers) : s.proprio_dims;
}

std::vector<torch::Tensor> concat(std::vector<torch::Tensor> a, const std::vector<torch::Tensor>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

ReplaySpec replay_spec(const SacConfig& c, const CoreSpec& s) {
  if (c.input == "pixels" && s.image_size <= 0) throw std::invalid_argument("SAC input 'pixels' needs images (CoreSpec.image_size > 0)");
  if (c.input == "state" && s.proprio_dims <= 0) throw std::invalid_argument("SAC input 'state' needs proprio_dims > 0");
  return {.capacity = c.replay_capacity,
          .image_size = s.image_size,
          .proprio_dims = s.proprio_dims,
          .action_dims = s.action_dims,
          .max_stack = std::max(s.max_stack, c.input == "pixels" ? c.frame_stack : 1)};
}

}  // namespace

struct SacCore::Nets {
  PolicyNet policy;
  TwinCritic critic, critic_target;
  torch::Tensor log_alpha;
  torch::optim::Adam actor_opt, critic_opt, alpha_opt;
  Nets(const SacConfig& c, const CoreSpec& s, int enc)
      : policy(c, s),
        critic(enc, c.input == "pixels", c.feature_dims, c.hidden, s.action_dims),
        critic_target(enc, c.input == "pixels", c.feature_dims, c.hidden, s.action_dims),
        log_alpha(torch::full({1}, std::log(c.initial_alpha)).set_requires_grad(true)),
        actor_opt(policy->actor->parameters(), torch::optim::AdamOptions(c.actor_lr)),
        // The encoder learns from the critic's loss only (DrQ).
        critic_opt(concat(critic->parameters(), policy->encoder.is_empty() ? std::vector<torch::Tensor>{} : policy->encoder->parameters()),
                   torch::optim::AdamOptions(c.critic_lr)),
        alpha_opt(std::vector<torch::Tensor>{log_alpha}, torch::optim::AdamOptions(c.alpha_lr)) {
    drq_init(*policy);
    drq_init(*critic);
    nn::hard_update(*critic_target, *critic);
    for (auto& p : critic_target->parameters()) p.set_requires_grad(false);
  }
};

SacCore::SacCore(const SacConfig& cfg, const CoreSpec& spec, std::uint64_t seed)
    : cfg_(cfg),
      spec_(spec),
      nets_(std::make_unique<Nets>(cfg, spec, encoder_out_dims(cfg, spec))),
      replay_(replay_spec(cfg, spec)),
      rng_(seed ^ 0xdac0ffee5ac0ull),
      target_entropy_(-static_cast<double>(spec.action_dims)) {}

SacCore::~SacCore() = default;

void SacCore::begin_episode(const sim::Observation& first, bool eval) {
  pending_start_ = !eval;
  stack_.clear();
  fresh_ = true;
  if (cfg_.input == "pixels") stack_.assign(cfg_.frame_stack, nn::image_tensor(first.image));
}

torch::Tensor SacCore::observation_tensor(const sim::Observation& obs) {
  if (cfg_.input == "state") {
    torch::Tensor t = torch::empty({1, static_cast<long>(obs.proprio.size())});
    for (std::size_t i = 0; i < obs.proprio.size(); ++i) t[0][i] = static_cast<float>(obs.proprio[i]);
    return t;
  }
  return frames_to_input(torch::stack(stack_).unsqueeze(0));
}

sim::Action SacCore::act(const sim::Observation& obs, bool deterministic) {
  // The frame stack follows every observation shown, random phase included.
  if (cfg_.input == "pixels") {
    if (stack_.empty()) throw std::logic_error("SacCore: act() before begin_episode()");
    if (!fresh_) {
      stack_.erase(stack_.begin());
      stack_.push_back(nn::image_tensor(obs.image));
    }
  }
  fresh_ = false;
  std::vector<double> a(spec_.action_dims);
  if (!deterministic && agent_steps_ < cfg_.random_steps) {
    for (double& v : a) v = rng_.uniform(-1.0, 1.0);
  } else {
    torch::NoGradGuard no_grad;
    const torch::Tensor enc = nets_->policy->encode(observation_tensor(obs));
    const torch::Tensor out = (deterministic ? nets_->policy->actor->mode(enc) : nets_->policy->actor->sample(enc).first).contiguous();
    for (int i = 0; i < spec_.action_dims; ++i) a[i] = out.data_ptr<float>()[i];
  }
  sim::Action action;
  for (int i = 0; i < sim::kMotorDims; ++i) action.motor[i] = a[i];
  for (int i = sim::kMotorDims; i < spec_.action_dims; ++i) action.sensor[i - sim::kMotorDims] = a[i];
  return action;
}

void SacCore::observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) {
  if (pending_start_) {
    replay_.start_episode(obs);
    pending_start_ = false;
  }
  replay_.append(action, step.reward, step.obs, step.terminated);
  ++agent_steps_;
}

bool SacCore::ready() const { return agent_steps_ >= cfg_.update_after && replay_.transitions() >= 1; }

ReplayBatch SacCore::sample() { return replay_.sample(cfg_.batch_size, cfg_.n_step, rng_); }

torch::Tensor SacCore::inputs(const Replay& replay, const torch::Tensor& pos, bool augment) const {
  if (cfg_.input == "state") return replay.proprio(pos);
  torch::Tensor x = frames_to_input(replay.frames(pos, cfg_.frame_stack));
  return augment ? random_shift(x, cfg_.shift_pad) : x;
}

torch::Tensor SacCore::inputs(const torch::Tensor& pos, bool augment) const { return inputs(replay_, pos, augment); }
torch::Tensor SacCore::encode(const torch::Tensor& x) { return nets_->policy->encode(x); }
torch::Tensor SacCore::critic_features(const torch::Tensor& encoded) { return nets_->critic->features(encoded); }
int SacCore::critic_feature_dims() const { return cfg_.input == "pixels" ? cfg_.feature_dims : spec_.proprio_dims; }
int SacCore::encoded_dims() const { return encoder_out_dims(cfg_, spec_); }

torch::Tensor n_step_target(const torch::Tensor& rewards, const ReplayBatch& batch, const torch::Tensor& next_value, double gamma) {
  if (rewards.dim() != 2 || rewards.size(0) != batch.size() || rewards.size(1) != batch.n)
    throw std::logic_error("n-step target: rewards must be [B, n] for a batch of B and n steps");
  const torch::Tensor powers = torch::pow(gamma, torch::arange(batch.n, torch::kDouble)).to(rewards.scalar_type());
  const torch::Tensor ret = (rewards * batch.reward_mask.to(rewards.scalar_type()) * powers.unsqueeze(0)).sum(1, true);
  const torch::Tensor discount = (torch::pow(gamma, batch.steps.to(torch::kDouble)) * batch.not_terminal.to(torch::kDouble)).to(rewards.scalar_type());
  return ret + discount.unsqueeze(1) * next_value;
}

namespace {

// Pearson correlation over a batch between the reward the method gave each transition and the
// env's (task) reward for it: what an imitation reward tells the learner about the task
// (1 for drq, whose reward is the env's); 0 where either is constant over the batch.
double env_reward_correlation(const torch::Tensor& method, const torch::Tensor& env) {
  const torch::Tensor x = method.to(torch::kDouble) - method.to(torch::kDouble).mean();
  const torch::Tensor y = env.to(torch::kDouble) - env.to(torch::kDouble).mean();
  const double sx = x.pow(2).sum().item<double>(), sy = y.pow(2).sum().item<double>();
  return sx < 1e-12 || sy < 1e-12 ? 0.0 : (x * y).sum().item<double>() / std::sqrt(sx * sy);
}

}  // namespace

Scalars SacCore::update(const ReplayBatch& batch, const RewardFn& reward_fn) {
  Nets& n = *nets_;
  const long B = batch.size();
  const torch::Tensor alpha = n.log_alpha.exp().detach();

  // Rewards from the method's current reward model, for this batch only (never stored).
  const torch::Tensor rewards = reward_fn(batch).detach().to(torch::kFloat);
  if (rewards.dim() != 2 || rewards.size(0) != B || rewards.size(1) != batch.n)
    throw std::logic_error("SacCore: the reward function must return [B, n] rewards");

  const torch::Tensor obs = inputs(batch.at(0), true);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    // The last position column is o_{t+m}: positions are clipped at the episode end.
    const torch::Tensor next = n.policy->encode(inputs(batch.at(batch.n), true));
    auto [a2, logp2] = n.policy->actor->sample(next);
    auto [tq1, tq2] = n.critic_target->forward(next, a2);
    target = n_step_target(rewards, batch, torch::min(tq1, tq2) - alpha * logp2, cfg_.gamma);
  }
  const torch::Tensor enc = n.policy->encode(obs);
  auto [q1, q2] = n.critic->forward(enc, batch.action);
  const torch::Tensor q_loss = torch::mse_loss(q1, target) + torch::mse_loss(q2, target);
  n.critic_opt.zero_grad();
  q_loss.backward();
  n.critic_opt.step();

  const torch::Tensor feat = enc.detach();
  auto [pi, logp] = n.policy->actor->sample(feat);
  auto [pq1, pq2] = n.critic->forward(feat, pi);
  const torch::Tensor actor_loss = (alpha * logp - torch::min(pq1, pq2)).mean();
  n.actor_opt.zero_grad();
  actor_loss.backward();  // also fills the critic's grads; they are zeroed before its next step
  n.actor_opt.step();

  const torch::Tensor alpha_loss = -(n.log_alpha * (logp.detach() + target_entropy_)).mean();
  n.alpha_opt.zero_grad();
  alpha_loss.backward();
  n.alpha_opt.step();

  nn::soft_update(*n.critic_target, *n.critic, cfg_.tau);
  ++updates_;
  return {{"q_loss", q_loss.item<double>()},
          {"actor_loss", actor_loss.item<double>()},
          {"alpha", n.log_alpha.exp().item<double>()},
          {"entropy", -logp.mean().item<double>()},
          {"q_mean", q1.mean().item<double>()},
          {"reward_mean", ((rewards * batch.reward_mask).sum() / batch.reward_mask.sum()).item<double>()},
          {"reward_env_corr", env_reward_correlation(rewards.select(1, 0), replay_.rewards(batch.at(0)))}};
}

void SacCore::save(const fs::path& dir) const {
  const Nets& n = *nets_;
  nn::save_atomic(n.policy, dir / "sac_policy.pt");
  nn::save_atomic(n.critic, dir / "sac_critic.pt");
  nn::save_atomic(n.critic_target, dir / "sac_critic_target.pt");
  nn::save_atomic(n.actor_opt, dir / "sac_actor_opt.pt");
  nn::save_atomic(n.critic_opt, dir / "sac_critic_opt.pt");
  nn::save_atomic(n.alpha_opt, dir / "sac_alpha_opt.pt");
  replay_.save(dir / "sac_replay.pt");
  nn::save_tensors(dir / "sac_state.pt", {{"log_alpha", n.log_alpha.detach()},
                                                  {"counters", torch::tensor({agent_steps_, updates_}, torch::kInt64)},
                                                  {"rng", nn::rng_state_tensor(rng_)},
                                                  {"torch_rng", nn::torch_rng_state()}});
}

void SacCore::load(const fs::path& dir) {
  Nets& n = *nets_;
  torch::load(n.policy, (dir / "sac_policy.pt").string());
  torch::load(n.critic, (dir / "sac_critic.pt").string());
  torch::load(n.critic_target, (dir / "sac_critic_target.pt").string());
  torch::load(n.actor_opt, (dir / "sac_actor_opt.pt").string());
  torch::load(n.critic_opt, (dir / "sac_critic_opt.pt").string());
  torch::load(n.alpha_opt, (dir / "sac_alpha_opt.pt").string());
  replay_.load(dir / "sac_replay.pt");
  auto t = nn::load_tensors(dir / "sac_state.pt", {"log_alpha", "counters", "rng", "torch_rng"});
  {
    torch::NoGradGuard no_grad;
    n.log_alpha.copy_(t["log_alpha"]);
  }
  agent_steps_ = t["counters"][0].item<long>();
  updates_ = t["counters"][1].item<long>();
  nn::restore_rng(rng_, t["rng"]);
  nn::restore_torch_rng(t["torch_rng"]);
}

void SacCore::export_policy(const fs::path& file) const { nn::save_atomic(nets_->policy, file); }

void SacCore::import_policy(const fs::path& file) {
  torch::serialize::InputArchive archive, legacy_actor;
  archive.load_from(file.string());
  // The state experts shipped in results/experts were exported before the expert learner ran
  // on this core: a bare actor whose MLP is called "trunk", the same layers as actor.head here.
  if (cfg_.input == "state" && archive.try_read("trunk", legacy_actor))
    nets_->policy->actor->head->load(legacy_actor);
  else
    nets_->policy->load(archive);
  agent_steps_ = std::max(agent_steps_, cfg_.random_steps);  // a loaded policy acts from its first step
}

}  // namespace sb::agents::sac
