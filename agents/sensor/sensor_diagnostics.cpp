// What the SENSOR family's agent measures rather than trains: an iteration's analytic FLOPs,
// the camera-gradient probe logged to train.csv, D's scores of recorded episodes
// (`view-probe`), and the test hooks on synthetic episodes.
#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/sensor/objectives.hpp"
#include "agents/sensor/sensor_agent.hpp"
#include "agents/sensor/sensor_agent_impl.hpp"

namespace sb::agents {

namespace sensor {

// One iteration's analytic FLOPs, phase by phase as `iteration` times them (the camera
// probe is a diagnostic, not counted). A trained pass counts 3x its forward (backward: input
// and weight gradients), a pass the gradient only flows through (the model, D and the critic
// under the actor's loss) 2x, the gradient penalty 7x (forward, the parameter gradient with
// its graph, and that graph's backward).
Scalars SensorAgent::update_flops() const {
  const double BT = static_cast<double>(cfg_.batch_size) * cfg_.seq_len, H = cfg_.horizon, N = BT, HN = H * N;
  const double expert_pairs = cfg_.batch_size * (cfg_.seq_len - 1.0);
  double d_head = 0;  // one head, per row: its weight matrices (biases are [1, out])
  if (!disc_.is_empty())
    for (const auto& t : disc_->head_parameters(0))
      if (t.size(0) > 1) d_head += 2.0 * t.numel();
  const double n1 = cfg_.ensemble[0], n2 = cfg_.ensemble[1];
  const double negatives = cfg_.disc_negatives == "imagined" ? HN : cfg_.disc_negatives == "replay" ? expert_pairs : HN + expert_pairs;
  const double policy = wm::dense_flops_per_row(*policy_), critic = wm::dense_flops_per_row(*critic_);
  Scalars f;
  f["world_model_flops"] = 3 * (model_->encoder_flops(BT) + model_->obs_step_flops(BT) + model_->decoder_flops(BT));
  f["discriminator_flops"] = disc_.is_empty() ? 0.0 : model_->encoder_flops(BT) + model_->obs_step_flops(BT)                  // expert posteriors
                             + 3 * n2 * d_head * (negatives + expert_pairs)                            // BCE
                             + 7 * n2 * d_head * (cfg_.gp_mix == "all" ? negatives : std::min(negatives, expert_pairs))  // penalty
                             + (cfg_.disc_negatives == "imagined" ? n2 * d_head * expert_pairs : 0.0);  // logged d_replay
  const double boot_rows = cfg_.bootstrap ? (H + 1 - first_bootstrap_row(static_cast<long>(H))) * N : 0.0;
  f["actor_critic_flops"] = 3 * HN * policy + 2 * (model_->img_step_flops(HN) + n1 * d_head * HN + critic * boot_rows)  // actor
                            + 3 * critic * HN;                                                                     // critic
  if (!reward_head_.is_empty()) {  // trained with the world model; the actor's gradient flows through it
    const double reward = wm::dense_flops_per_row(*reward_head_);
    f["world_model_flops"] += 3 * reward * BT;
    f["actor_critic_flops"] += 2 * reward * HN;
  }
  if (!camera_head_.is_empty()) f["world_model_flops"] += 3 * wm::dense_flops_per_row(*camera_head_) * BT;  // at most every row
  if (!prior_ensemble_.is_empty()) {  // its training beside the world model's, its spread under the actor's loss
    double head = 0;
    for (const auto& t : prior_ensemble_->head_parameters(0))
      if (t.size(0) > 1) head += 2.0 * t.numel();
    f["world_model_flops"] += 3 * cfg_.prior_heads * head * expert_pairs;
    f["actor_critic_flops"] += 2 * cfg_.prior_heads * head * HN;
  }
  return f;
}

// What the camera policy climbs: the mean gradient of the actor's objective (the imagined
// K-step return) with respect to the first imagined camera action, split into the part from
// the log-rewards and the part from the critic's bootstrap (returns are linear in both).
// Positive = the objective rises when that camera coordinate's action grows. Once per
// train() call, on a fresh batch, no parameter changes.
Scalars SensorAgent::camera_gradient_probe(const TrainProgress& progress) {
  const Batch batch = sample({&agent_, &expert_});
  const wm::WorldModelImpl::Loss wl = model_->loss(batch.images, batch.actions);
  const Imagined im = imagine(wl.observed.flat_post);
  const ActorCriticLoss l = actor_critic_loss(im, sensor::eps_schedule(cfg_.eps0, progress.env_steps, progress.total_env_steps));
  const auto returns = [&](const torch::Tensor& r, const torch::Tensor& v, bool boot) {
    return cfg_.return_kind == "lambda" ? sensor::lambda_returns(r, v, cfg_.gamma, cfg_.lambda)
                                        : sensor::k_step_returns(r, v, cfg_.gamma, cfg_.return_k, boot);
  };
  const torch::Tensor from_reward = returns(l.return_reward, torch::zeros_like(l.values), false).mean();
  const torch::Tensor from_value =
      cfg_.bootstrap ? returns(torch::zeros_like(l.return_reward), l.values, true).mean() : torch::zeros({}, torch::requires_grad());
  Scalars out;
  const char* names[] = {"d", "a", "e"};
  for (const auto& [part, objective] : {std::pair<std::string, torch::Tensor>{"reward", from_reward}, {"value", from_value}}) {
    const auto g = torch::autograd::grad({objective}, {im.first_action}, {}, /*retain_graph=*/true, false, /*allow_unused=*/true)[0];
    for (int i = 0; i < 3; ++i)
      out["cam_grad_" + part + "_" + names[i]] = g.defined() ? g.narrow(-1, 6 + i, 1).mean().item<double>() * g.size(0) : 0.0;
  }
  return out;
}

// For the gradient-ownership test: every loss of one iteration from the same parameters,
// and for each, which parameter groups receive a non-zero gradient from it.
std::map<std::string, std::map<std::string, bool>> SensorAgent::gradient_reach() {
  const Batch batch = sample({&agent_, &expert_});
  const wm::WorldModelImpl::Loss wl = model_->loss(batch.images, batch.actions);
  const Imagined im = imagine(wl.observed.flat_post);
  std::vector<long> all(cfg_.ensemble[0]);
  for (int i = 0; i < cfg_.ensemble[0]; ++i) all[i] = i;
  const ActorCriticLoss al = actor_critic_loss(im, 0.1);
  std::map<std::string, std::vector<torch::Tensor>> groups = {
      {"encoder", model_->encoder->parameters()}, {"decoder", model_->decoder->parameters()},
      {"rssm", [&] { std::vector<torch::Tensor> p; for (auto& r : model_->rssms) for (auto& t : r->parameters()) p.push_back(t); return p; }()},
      {"policy", policy_->parameters()}, {"critic", critic_->parameters()}};
  std::vector<std::pair<std::string, torch::Tensor>> losses = {{"world_model", wl.total}, {"actor", al.actor}, {"critic", al.critic}};
  if (!camera_head_.is_empty()) {
    groups["camera_head"] = camera_head_->parameters();
    losses[0].second = losses[0].second + cfg_.camera_head * camera_head_loss(batch, wl);
  }
  if (env_reward()) {
    groups["reward_head"] = reward_head_->parameters();
    losses[0].second = wl.total + reward_head_loss(batch, wl);
  } else {
    groups["discriminator"] = disc_params(all);
    losses.push_back({"discriminator", discriminator_loss(policy_pairs(im).detach(), expert_pairs(), all).total});
  }
  auto params_of = [](std::initializer_list<torch::nn::Module*> mods) {
    std::vector<torch::Tensor> p;
    for (auto* m : mods)
      for (auto& t : m->parameters()) p.push_back(t);
    return p;
  };
  std::map<std::string, std::vector<torch::Tensor>> all_groups = groups;
  if (cfg_.separate_actors) {
    all_groups["motor_policy"] = params_of({policy_->g_z.ptr().get(), policy_->pi_z.ptr().get()});
    if (cfg_.active_sensing) all_groups["sensor_policy"] = params_of({policy_->g_c.ptr().get(), policy_->pi_c.ptr().get()});
  }
  std::map<std::string, std::map<std::string, bool>> reach;
  // Whether the second imagined action depends on the first through the actor's input (it
  // always does through the dynamics' state, which the actor sees stop-gradiented by default).
  if (im.act.size(0) > 1) {
    const auto g = torch::autograd::grad({im.act[1].sum()}, {im.first_action}, {}, true, false, true)[0];
    reach["actor_input"]["first_action"] = g.defined() && g.abs().sum().item<double>() > 0;
  }
  for (const auto& [name, loss] : losses)
    for (const auto& [g, params] : all_groups) {
      const auto grads = torch::autograd::grad({loss}, params, {}, /*retain_graph=*/true, false, /*allow_unused=*/true);
      bool any = false;
      for (const auto& gr : grads) any = any || (gr.defined() && gr.abs().sum().item<double>() > 0);
      reach[name][g] = any;
    }
  return reach;
}

// For the target-critic test: after `iterations` updates, max |critic - target critic| over
// the weights (-1 without a target critic).
std::vector<Scalars> SensorAgent::iterations_on_synthetic(int iterations) {
  std::vector<Scalars> out;
  for (int i = 0; i < iterations; ++i) out.push_back(iteration({.env_steps = cfg_.prefill, .total_env_steps = total_env_steps_}));
  return out;
}

double SensorAgent::target_critic_gap_after(int iterations) {
  for (int i = 0; i < iterations; ++i) iteration({.env_steps = cfg_.prefill, .total_env_steps = total_env_steps_});
  if (target_critic_.is_empty()) return -1;
  double gap = 0;
  const auto a = critic_->parameters(), b = target_critic_->parameters();
  for (std::size_t i = 0; i < a.size(); ++i) gap = std::max(gap, (a[i] - b[i]).abs().max().item<double>());
  return gap;
}

namespace {

// A pose that follows the camera actions (row t sums 0.1 x actions 0..t, clipped to [-1, 1]),
// as the env's does, so that a camera head can learn it from the GRU state.
torch::Tensor synthetic_camera(const torch::Tensor& actions) {
  return (0.1 * actions.narrow(1, 6, 3)).cumsum(0).clamp(-1, 1);
}

std::vector<double> to_vector(const torch::Tensor& t) {
  const torch::Tensor d = t.to(torch::kDouble).contiguous();
  return {d.data_ptr<double>(), d.data_ptr<double>() + d.numel()};
}

}  // namespace

// D on the posterior pairs of one recorded episode, as D sees the expert's pairs in training
// (filtered from a zero state over the whole episode).
std::vector<double> SensorAgent::discriminator_scores(const Episode& ep) {
  if (env_reward() || ep.images.size() < 2) return {};
  torch::NoGradGuard no_grad;
  const auto [frames, acts] = episode_tensors(ep, env_.image_size);
  const torch::Tensor images = frames.unsqueeze(0), actions = acts.unsqueeze(0);
  const long T = images.size(1);
  const torch::Tensor embed = model_->encoder->forward(wm::preprocess(images)).reshape({1, T, -1});
  const torch::Tensor pairs = posterior_pairs(model_->observe(embed, actions).post_feat, actions);
  return to_vector(torch::sigmoid(disc_->logits_all(pairs)).reshape({cfg_.ensemble[0], T - 1}).mean(0));
}

// Imagination as the actors see it (prior steps from posterior starts), with the camera moved
// by the given actions instead of the sensor policy's.
SensorAgent::CameraImagination SensorAgent::imagine_camera_moves(const Episode& ep, const std::vector<std::array<double, 3>>& camera_moves, int stride) {
  if (stride < 1) throw std::invalid_argument("stride must be positive");
  CameraImagination out;
  if (ep.images.size() < 2) return out;
  const auto [frames, acts] = episode_tensors(ep, env_.image_size);
  out.actions = acts;
  const torch::Tensor images = frames.unsqueeze(0), actions = acts.unsqueeze(0);
  const long T = images.size(1), K = static_cast<long>(camera_moves.size());
  for (long t = 0; t + K + 1 < T; t += stride) out.starts.push_back(t);
  if (out.starts.empty()) return out;
  const torch::Tensor embed = model_->encoder->forward(wm::preprocess(images)).reshape({1, T, -1});
  const wm::LatentState post = model_->observe(embed, actions).flat_post;
  const torch::Tensor idx = torch::tensor(out.starts, torch::kLong);
  for (const wm::State& p : post.parts)
    out.end.parts.push_back({p.mean.index_select(0, idx), p.std.index_select(0, idx), p.stoch.index_select(0, idx), p.deter.index_select(0, idx)});
  for (long k = 0; k < K; ++k) {
    torch::Tensor a = acts.index_select(0, idx + (k + 1)).clone();
    for (int i = 0; i < 3; ++i) a.select(1, 6 + i).fill_(camera_moves[k][i]);
    out.end = model_->img_step(out.end, a);
  }
  return out;
}

std::vector<double> SensorAgent::imagined_discriminator_scores(const Episode& ep, const std::vector<std::array<double, 3>>& camera_moves, int stride) {
  if (env_reward()) return {};
  torch::NoGradGuard no_grad;
  const CameraImagination im = imagine_camera_moves(ep, camera_moves, stride);
  if (im.starts.empty()) return {};
  const long K = static_cast<long>(camera_moves.size());
  torch::Tensor next = im.actions.index_select(0, torch::tensor(im.starts, torch::kLong) + (K + 1)).clone();
  next.narrow(1, 6, 3).zero_();
  const torch::Tensor pairs = torch::cat({disc_state(im.end.feat()), next.narrow(-1, 0, disc_action_dims())}, -1);
  return to_vector(torch::sigmoid(disc_->logits_all(pairs)).reshape({cfg_.ensemble[0], static_cast<long>(im.starts.size())}).mean(0));
}

std::vector<sim::Image> SensorAgent::imagined_end_frames(const Episode& ep, const std::vector<std::array<double, 3>>& camera_moves, int stride) {
  torch::NoGradGuard no_grad;
  const CameraImagination im = imagine_camera_moves(ep, camera_moves, stride);
  if (im.starts.empty()) return {};
  // The decoder's mean image in [-0.5, 0.5] (wm::preprocess's range) back to 8-bit RGB, HWC.
  const torch::Tensor rgb = ((model_->decoder->forward(im.end.feat()) + 0.5) * 255.0).round().clamp(0, 255).to(torch::kUInt8).permute({0, 2, 3, 1}).contiguous();
  std::vector<sim::Image> out;
  for (long i = 0; i < rgb.size(0); ++i) {
    sim::Image img{static_cast<int>(rgb.size(2)), static_cast<int>(rgb.size(1)), {}};
    const std::uint8_t* p = rgb[i].data_ptr<std::uint8_t>();
    img.rgb.assign(p, p + rgb[i].numel());
    out.push_back(std::move(img));
  }
  return out;
}

void SensorAgent::add_distinct_synthetic_episodes(int episodes, int length) {
  for (int e = 0; e < episodes; ++e)
    for (auto* pool : {&agent_, &expert_}) {
      const int lo = pool == &expert_ ? 150 : 0;
      const torch::Tensor images = torch::randint(lo, lo + 101, {length, env_.image_size, env_.image_size, 3}, torch::kUInt8);
      const torch::Tensor actions = torch::rand({length, 9}) * 2 - 1;
      pool->push_back({images, actions, torch::zeros({length}), synthetic_camera(actions)});
    }
  env_steps_seen_ = std::max(env_steps_seen_, cfg_.prefill);
}

void SensorAgent::add_synthetic_episodes(int episodes, int length) {
  for (int e = 0; e < episodes; ++e)
    for (auto* pool : {&agent_, &expert_}) {
      const torch::Tensor images = torch::randint(0, 256, {length, env_.image_size, env_.image_size, 3}, torch::kUInt8);
      const torch::Tensor actions = torch::rand({length, 9}) * 2 - 1;
      // reward: the first action that led here, which the model can learn; the pose integrates the camera actions
      pool->push_back({images, actions, actions.select(1, 0).clone(), synthetic_camera(actions)});
    }
  env_steps_seen_ = std::max(env_steps_seen_, cfg_.prefill);
}

}  // namespace sensor

namespace {

int agent_seq_len(const LearnerContext& ctx) { return ctx.config.at("seq_len").get<int>() + 2; }

}  // namespace

std::map<std::string, std::map<std::string, bool>> sensor_gradient_reach(const LearnerContext& ctx) {
  sensor::SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.gradient_reach();
}

std::vector<Scalars> sensor_iterations(const LearnerContext& ctx, int iterations) {
  sensor::SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.iterations_on_synthetic(iterations);
}

ScoreSeparation sensor_score_separation(const LearnerContext& ctx, int iterations, int length) {
  sensor::SensorAgent agent(ctx);
  agent.add_distinct_synthetic_episodes(2, agent_seq_len(ctx));
  agent.iterations_on_synthetic(iterations);
  auto episode = [&](int lo) {
    Episode ep;
    torch::Tensor pixels = torch::randint(lo, lo + 101, {length, ctx.env.image_size * ctx.env.image_size * 3}, torch::kUInt8);
    for (int t = 0; t < length; ++t) {
      sim::Image img;
      img.width = img.height = ctx.env.image_size;
      img.rgb.assign(pixels[t].data_ptr<std::uint8_t>(), pixels[t].data_ptr<std::uint8_t>() + pixels.size(1));
      ep.images.push_back(img);
      sim::Action a;
      for (double& m : a.motor) m = 0.5;
      ep.actions.push_back(a);
    }
    return ep;
  };
  ScoreSeparation out;
  const Episode bright = episode(150);
  out.expert_like = agent.discriminator_scores(bright);
  out.agent_like = agent.discriminator_scores(episode(0));
  torch::manual_seed(99);
  out.real_again = agent.discriminator_scores(bright);
  torch::manual_seed(99);
  out.imagined_still = agent.imagined_discriminator_scores(bright, {}, 1);
  out.imagined_moved = agent.imagined_discriminator_scores(bright, std::vector<std::array<double, 3>>(3, {1.0, 0.0, 0.0}), 2);
  return out;
}

double sensor_target_critic_gap(const LearnerContext& ctx, int iterations) {
  sensor::SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.target_critic_gap_after(iterations);
}

}  // namespace sb::agents
