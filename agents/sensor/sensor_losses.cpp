// One training iteration of the SENSOR family's agent (sensor_agent_impl.hpp has the
// iteration's order and where gradients go), and the losses it is made of.
#include <limits>

#include "agents/nn.hpp"
#include "agents/sensor/objectives.hpp"
#include "agents/sensor/sensor_agent_impl.hpp"

namespace sb::agents::sensor {

std::vector<torch::Tensor> SensorAgent::model_parameters() const {
  std::vector<torch::Tensor> p = model_->parameters();
  if (!reward_head_.is_empty())
    for (const auto& t : reward_head_->parameters()) p.push_back(t);
  if (!camera_head_.is_empty())
    for (const auto& t : camera_head_->parameters()) p.push_back(t);
  return p;
}

// Dreamer's reward loss, -log N(r; r_hat, 1) up to a constant: it trains the head and, through
// the posterior features, the world model.
torch::Tensor SensorAgent::reward_head_loss(const Batch& batch, const wm::WorldModelImpl::Loss& wl) {
  return 0.5 * (nn::mlp_forward(reward_head_, wl.observed.post_feat).squeeze(-1) - batch.rewards).pow(2).mean();
}

// Squared error of the pose the head reads from the posterior GRU states of the agent's rows,
// over the steps whose pose is known (replays recorded before poses were have NaN ones); 0 when
// the batch drew no such step.
torch::Tensor SensorAgent::camera_head_loss(const Batch& batch, const wm::WorldModelImpl::Loss& wl) {
  if (batch.first_pool_rows.empty()) return torch::zeros({});
  const torch::Tensor rows = torch::tensor(batch.first_pool_rows, torch::kLong);
  std::vector<torch::Tensor> deter;
  for (const wm::State& part : wl.observed.post) deter.push_back(part.deter);
  const torch::Tensor pred = nn::mlp_forward(camera_head_, torch::cat(deter, -1).index_select(0, rows));
  const torch::Tensor target = batch.camera.index_select(0, rows);
  const torch::Tensor known = target.isfinite().all(-1).to(torch::kFloat);
  const torch::Tensor sq = (pred - torch::nan_to_num(target)).pow(2).sum(-1);
  return 0.5 * (sq * known).sum() / known.sum().clamp_min(1);
}

// Returns the gradient norm before clipping.
double SensorAgent::clip_and_step(torch::optim::Optimizer& opt, const std::vector<torch::Tensor>& params) {
  const double norm = torch::nn::utils::clip_grad_norm_(params, cfg_.grad_clip);
  opt.step();
  return norm;
}

// Sets .grad of `params` from d loss / d params only, leaving every other tensor untouched.
void SensorAgent::set_grads(const torch::Tensor& loss, const std::vector<torch::Tensor>& params, bool retain) {
  const auto grads = torch::autograd::grad({loss}, params, {}, retain, false, /*allow_unused=*/true);
  for (std::size_t i = 0; i < params.size(); ++i) {
    torch::Tensor p = params[i];
    p.mutable_grad() = grads[i].defined() ? grads[i] : torch::zeros_like(p);
  }
}

// H steps of the current policies through the prior, from detached start states.
SensorAgent::Imagined SensorAgent::imagine(const wm::LatentState& start) {
  wm::LatentState s = start.detach();
  std::vector<torch::Tensor> feats{s.feat()}, acts;
  for (long h = 0; h < cfg_.horizon; ++h) {
    const torch::Tensor a = policy_->forward(cfg_.actor_input_grad ? feats.back() : feats.back().detach(), false);
    acts.push_back(a);
    s = model_->img_step(s, a);
    feats.push_back(s.feat());
  }
  return {torch::stack(feats), torch::stack(acts), acts.front()};
}

torch::Tensor SensorAgent::policy_pairs(const Imagined& im) const {
  const long H = im.act.size(0);
  return torch::cat({disc_state(im.feat.narrow(0, 0, H)), im.act.narrow(-1, 0, disc_action_dims())}, -1).flatten(0, 1);
}

// Posterior (s_t, a_{t+1}) pairs of filtered sequences (a_{t+1} is the action taken after s_t), detached.
torch::Tensor SensorAgent::posterior_pairs(const torch::Tensor& post_feat, const torch::Tensor& actions) const {
  const long T = post_feat.size(1);
  return torch::cat({disc_state(post_feat.narrow(1, 0, T - 1)), actions.narrow(1, 1, T - 1).narrow(-1, 0, disc_action_dims())}, -1).flatten(0, 1).detach();
}

// Expert posterior pairs, without gradients.
torch::Tensor SensorAgent::expert_pairs() {
  torch::NoGradGuard no_grad;
  const Batch e = sample({&expert_});
  const long B = e.images.size(0), T = e.images.size(1);
  const torch::Tensor embed = model_->encoder->forward(wm::preprocess(e.images)).reshape({B, T, -1});
  return posterior_pairs(model_->observe(embed, e.actions).post_feat, e.actions);
}

// The agent rows of the world-model batch as posterior pairs (empty when it drew none).
torch::Tensor SensorAgent::replay_pairs(const Batch& batch, const wm::WorldModelImpl::Loss& wl) const {
  if (batch.first_pool_rows.empty()) return {};
  const torch::Tensor rows = torch::tensor(batch.first_pool_rows, torch::kLong);
  return posterior_pairs(wl.observed.post_feat.index_select(0, rows), batch.actions.index_select(0, rows));
}

SensorAgent::DiscLoss SensorAgent::discriminator_loss(const torch::Tensor& policy_in, const torch::Tensor& expert_in, const std::vector<long>& heads) {
  DiscLoss l;
  l.expert_logits = disc_->logits(expert_in, heads);
  l.policy_logits = disc_->logits(policy_in, heads);
  l.bce = torch::binary_cross_entropy_with_logits(l.expert_logits, torch::ones_like(l.expert_logits)) +
          torch::binary_cross_entropy_with_logits(l.policy_logits, torch::zeros_like(l.policy_logits));
  if (cfg_.gp_weight > 0) {
    const sensor::GradientPenalty gp = sensor::parameter_gradient_penalty(disc_, policy_in, expert_in, heads, cfg_.gp_mix == "all");
    l.gp = gp.penalty;
    l.gp_grad_norm = gp.grad_norm;
  } else {
    l.gp = torch::zeros({});
  }
  l.total = l.bce * static_cast<double>(heads.size()) + cfg_.gp_weight * l.gp;  // summed over the selected heads
  return l;
}

SensorAgent::ActorCriticLoss SensorAgent::actor_critic_loss(const Imagined& im, double eps) {
  const long H = im.act.size(0), N = im.feat.size(1);
  ActorCriticLoss l;
  if (env_reward()) {  // the reward head's prediction for the state each imagined step reaches
    l.reward = nn::mlp_forward(reward_head_, im.feat.narrow(0, 1, H)).squeeze(-1);
    l.return_reward = l.reward;
  } else {
    l.head_probs = torch::sigmoid(disc_->logits_all(policy_pairs(im))).reshape({cfg_.ensemble[0], H, N});
    l.reward = sensor::eps_reward(l.head_probs, eps, cfg_.min_reward);
    l.return_reward = sensor::transformed_reward(l.reward, cfg_.reward, cfg_.min_reward);
  }
  if (!prior_ensemble_.is_empty()) {
    l.spread = prior_spread(im.feat.narrow(0, 0, H).flatten(0, 1), im.act.flatten(0, 1)).reshape({H, N});
    l.return_reward = l.return_reward - cfg_.pessimism * l.spread;
  }
  // The returns bootstrap from V at steps k0..H only (K-step: min(K, H), all at H when K = H;
  // lambda: 1), so the critic runs with gradients on those rows alone; the rest stay zero and
  // are never read. A target critic, when there is one, gives these values.
  const long k0 = first_bootstrap_row(H);
  torch::nn::Sequential& value_net = target_critic_.is_empty() ? critic_ : target_critic_;
  l.values = cfg_.bootstrap ? torch::cat({torch::zeros({k0, N}), nn::mlp_forward(value_net, im.feat.narrow(0, k0, H + 1 - k0)).squeeze(-1)})
                            : torch::zeros({H + 1, N});  // [H+1, N]
  const torch::Tensor returns = cfg_.return_kind == "lambda" ? sensor::lambda_returns(l.return_reward, l.values, cfg_.gamma, cfg_.lambda)
                                                             : sensor::k_step_returns(l.return_reward, l.values, cfg_.gamma, cfg_.return_k, cfg_.bootstrap);
  l.actor = -returns.mean();
  const torch::Tensor v_pred = nn::mlp_forward(critic_, im.feat.narrow(0, 0, H).detach()).squeeze(-1);
  l.critic = 0.5 * (v_pred - returns.detach()).pow(2).mean();
  return l;
}

torch::Tensor SensorAgent::prior_spread(const torch::Tensor& feat, const torch::Tensor& act) {
  return prior_ensemble_->outputs(torch::cat({feat, act}, -1), all_prior_heads()).std(0, /*unbiased=*/false).mean(-1);
}

std::vector<long> SensorAgent::all_prior_heads() const {
  std::vector<long> h(cfg_.prior_heads);
  for (int i = 0; i < cfg_.prior_heads; ++i) h[i] = i;
  return h;
}

// One step on the replayed posteriors of the world-model batch: (s_t, a_{t+1}) -> mean of s_{t+1}.
Scalars SensorAgent::train_prior_ensemble(const Batch& batch, const wm::WorldModelImpl::Loss& wl) {
  const torch::Tensor feat = wl.observed.post_feat.detach();  // [B, T, F]
  std::vector<torch::Tensor> means;
  for (const auto& p : wl.observed.post) means.push_back(p.mean.detach());
  const torch::Tensor target = (means.size() == 1 ? means[0] : torch::cat(means, -1));
  const long T = feat.size(1);
  const torch::Tensor in = torch::cat({feat.narrow(1, 0, T - 1), batch.actions.narrow(1, 1, T - 1)}, -1).flatten(0, 1);
  const torch::Tensor pred = prior_ensemble_->outputs(in, all_prior_heads());  // [K, M, S]
  const torch::Tensor loss = (pred - target.narrow(1, 1, T - 1).flatten(0, 1).unsqueeze(0)).pow(2).sum(-1).mean();
  const auto params = prior_ensemble_->parameters();
  set_grads(loss, params, false);
  clip_and_step(*prior_opt_, params);
  return {{"prior_loss", loss.item<double>()}, {"prior_spread_replay", pred.detach().std(0, false).mean().item<double>()}};
}

std::vector<torch::Tensor> SensorAgent::disc_params(const std::vector<long>& heads) const {
  std::vector<torch::Tensor> p;
  for (long h : heads)
    for (auto& t : disc_->head_parameters(h)) p.push_back(t);
  return p;
}

// Step 3, the discriminators: the selected heads only. d_imagined and d_replay are D's mean
// output on the imagined pairs and on the agent's replayed posterior pairs, whichever D trains
// on: a gap between them means D tells prior from posterior features, not agent from expert.
// They are read off the logits of D's own step (before it) where D saw those pairs, and from a
// separate pass only where it did not.
void SensorAgent::discriminator_step(const Batch& batch, const wm::WorldModelImpl::Loss& wl, const Imagined& im, Scalars& out) {
  auto t0 = Clock::now();
  const std::vector<long> heads = sensor::select_heads(cfg_.ensemble[0], cfg_.ensemble[1], rng_);
  const torch::Tensor imagined_in = policy_pairs(im).detach(), replay_in = replay_pairs(batch, wl);
  const bool uses_imagined = cfg_.disc_negatives != "replay", uses_replay = cfg_.disc_negatives != "imagined";
  torch::Tensor imagined_logits, replay_logits;
  if (!uses_replay || replay_in.defined()) {  // a batch without agent rows (rare) skips a D step that needs them
    const torch::Tensor negatives = !uses_replay ? imagined_in : !uses_imagined ? replay_in : torch::cat({imagined_in, replay_in});
    const DiscLoss dl = discriminator_loss(negatives, expert_pairs(), heads);
    const auto d_params = disc_params(heads);
    set_grads(dl.total, d_params, false);
    for (long h : heads) clip_and_step(*disc_opts_[h], disc_->head_parameters(h));
    out["d_loss"] = dl.bce.item<double>();
    out["gp"] = dl.gp.item<double>();
    out["gp_grad_norm"] = dl.gp_grad_norm;
    out["d_expert"] = torch::sigmoid(dl.expert_logits).mean().item<double>();
    const torch::Tensor logits = dl.policy_logits.detach();  // [heads, negatives]
    if (uses_imagined) imagined_logits = logits.narrow(1, 0, imagined_in.size(0));
    if (uses_replay) replay_logits = logits.narrow(1, logits.size(1) - replay_in.size(0), replay_in.size(0));
  }
  out["discriminator_ms"] = ms_since(t0);
  {
    torch::NoGradGuard no_grad;
    if (!imagined_logits.defined()) imagined_logits = disc_->logits(imagined_in, heads);
    if (!replay_logits.defined() && replay_in.defined()) replay_logits = disc_->logits(replay_in, heads);
    out["d_imagined"] = torch::sigmoid(imagined_logits).mean().item<double>();
    if (replay_logits.defined()) out["d_replay"] = torch::sigmoid(replay_logits).mean().item<double>();
  }
}

Scalars SensorAgent::iteration(const TrainProgress& progress) {
  Scalars out;
  // 1. World model on B_E u B_pi.
  auto t0 = Clock::now();
  const Batch batch = sample({&agent_, &expert_});
  const wm::WorldModelImpl::Loss wl = model_->loss(batch.images, batch.actions);
  torch::Tensor model_loss = wl.total;
  if (env_reward()) {
    const torch::Tensor reward_loss = reward_head_loss(batch, wl);
    model_loss = model_loss + reward_loss;
    out["reward_loss"] = reward_loss.item<double>();
  }
  if (!camera_head_.is_empty()) {
    const torch::Tensor camera_loss = camera_head_loss(batch, wl);
    model_loss = model_loss + cfg_.camera_head * camera_loss;
    out["camera_head_loss"] = camera_loss.item<double>();
  }
  if (progress.fault_nan_at_update == iterations_ + 1) model_loss = model_loss * std::numeric_limits<float>::quiet_NaN();  // run.fault_nan_at_update
  const auto model_params = model_parameters();
  set_grads(model_loss, model_params, false);
  out["model_grad_norm"] = clip_and_step(*model_opt_, model_params);
  out["world_model_ms"] = ms_since(t0);
  out["model_loss"] = model_loss.item<double>();
  out["recon_loss"] = wl.recon.item<double>();
  out["kl"] = wl.kl.item<double>();
  if (!prior_ensemble_.is_empty())
    for (const auto& [k, v] : train_prior_ensemble(batch, wl)) out[k] = v;

  // 2. Imagination from the detached posteriors, through the updated model.
  t0 = Clock::now();
  const Imagined im = imagine(wl.observed.flat_post);
  const double imagine_ms = ms_since(t0);
  const auto [motor_std, sensor_std] = policy_->last_std();
  out["motor_std"] = motor_std;
  if (cfg_.active_sensing) out["sensor_std"] = sensor_std;

  // 3. Discriminators (none when the reward is the env's).
  if (env_reward()) {
    out["discriminator_ms"] = 0.0;
  } else {
    discriminator_step(batch, wl, im, out);
  }

  // 4. Critic and actors on the eps-reward of all N1 (updated) heads, or the reward head's.
  t0 = Clock::now();
  const double eps = sensor::eps_schedule(cfg_.eps0, progress.env_steps, progress.total_env_steps);
  const ActorCriticLoss al = actor_critic_loss(im, eps);
  const auto actor_params = policy_->parameters();
  set_grads(al.actor, actor_params, true);
  out["actor_grad_norm"] = clip_and_step(*actor_opt_, actor_params);
  const auto critic_params = critic_->parameters();
  set_grads(al.critic, critic_params, false);
  out["critic_grad_norm"] = clip_and_step(*critic_opt_, critic_params);
  if (!target_critic_.is_empty() && (iterations_ + 1) % cfg_.target_critic_every == 0) {
    torch::NoGradGuard no_grad;
    const auto src = critic_->parameters();
    auto dst = target_critic_->parameters();
    for (std::size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  out["actor_critic_ms"] = ms_since(t0) + imagine_ms;
  out["actor_loss"] = al.actor.item<double>();
  out["critic_loss"] = al.critic.item<double>();
  out["reward"] = al.reward.mean().item<double>();
  if (al.head_probs.defined()) out["reward_head_std"] = al.head_probs.std(0, false).mean().item<double>();
  if (al.spread.defined()) out["prior_spread_imagined"] = al.spread.mean().item<double>();
  if (!env_reward()) out["eps"] = eps;
  out["iteration_ms"] = out["world_model_ms"] + out["discriminator_ms"] + out["actor_critic_ms"];
  ++iterations_;
  return out;
}

}  // namespace sb::agents::sensor
