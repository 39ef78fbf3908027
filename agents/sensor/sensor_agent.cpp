// The SENSOR family's agent (sensor_agent_impl.hpp says how its three files divide it): its
// life cycle here, acting, recording episodes, checkpoints and the replay, and the methods
// (sensor, vmail, vmail-as, sensor-decoupled) as configurations of it.
#include "agents/sensor/sensor_agent.hpp"

#include <cmath>
#include <cstring>

#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/sensor/sensor_agent_impl.hpp"

namespace sb::agents {

namespace sensor {

namespace {

std::string non_finite_text(double v) { return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf"; }

}  // namespace

using nn::image_tensor;

SensorAgent::SensorAgent(const LearnerContext& ctx)
    : cfg_(parse_sensor_config(ctx.config)),
      env_(ctx.env),
      rng_(ctx.seed ^ 0x5E4507ull),
      total_env_steps_(ctx.total_env_steps),
      store_(ctx.episode_dir) {
  wm::WorldModelConfig wc = wm::parse_world_model(cfg_.world_model);
  wc.decoupled = cfg_.decoupled;
  wc.action_dims = 9;
  wc.motor_dims = 6;
  model_ = wm::WorldModel(wc);
  policy_ = Policy(cfg_, model_->feat_dims(), model_->part_ranges());
  nn::Act elu = nn::Act::kELU;
  critic_ = nn::mlp(model_->feat_dims(), std::vector<int>(cfg_.critic_layers, cfg_.critic_units), 1, elu);
  if (!env_reward()) disc_ = Ensemble(cfg_.ensemble[0], disc_state_dims() + disc_action_dims(), cfg_.disc_units, cfg_.disc_layers);
  wm::glorot_init(*policy_);
  if (cfg_.sensor_init_std > 0) policy_->start_camera_still(cfg_.sensor_init_std);
  policy_->bound_camera_mean(cfg_.sensor_mean_bound);
  wm::glorot_init(*critic_);
  if (cfg_.target_critic_every > 0) {
    target_critic_ = std::dynamic_pointer_cast<torch::nn::SequentialImpl>(critic_->clone());
    for (auto& p : target_critic_->parameters()) p.set_requires_grad(false);  // the actor's gradient flows through its input only
  }
  const double wd = cfg_.weight_decay >= 0 ? cfg_.weight_decay : (ctx.env.env == "cheetah" ? 0.001 : 0.0);
  auto adamw = [&](std::vector<torch::Tensor> params, double lr) {
    return std::make_unique<torch::optim::AdamW>(params, torch::optim::AdamWOptions(lr).weight_decay(wd).eps(1e-7));
  };
  if (env_reward()) {
    reward_head_ = nn::mlp(model_->feat_dims(), std::vector<int>(cfg_.reward_layers, cfg_.reward_units), 1, elu);
    wm::glorot_init(*reward_head_);
  }
  if (cfg_.camera_head > 0) {
    camera_head_ = nn::mlp(wc.deter * (cfg_.decoupled ? 2 : 1), {cfg_.state_units}, 3, elu);
    wm::glorot_init(*camera_head_);
  }
  model_opt_ = adamw(model_parameters(), cfg_.model_lr);
  actor_opt_ = adamw(policy_->parameters(), cfg_.actor_lr);
  critic_opt_ = adamw(critic_->parameters(), cfg_.critic_lr);
  if (!disc_.is_empty())
    for (int h = 0; h < cfg_.ensemble[0]; ++h) disc_opts_.push_back(adamw(disc_->head_parameters(h), cfg_.disc_lr));
  if (cfg_.pessimism > 0) {
    prior_ensemble_ = Ensemble(cfg_.prior_heads, model_->feat_dims() + 9, cfg_.disc_units, cfg_.disc_layers, posterior_mean_dims());
    prior_opt_ = adamw(prior_ensemble_->parameters(), cfg_.model_lr);
  }
  if (!ctx.data.expert_demos.empty()) load_expert(ctx.data.expert_demos);
  noise_scale_ = torch::full({1, 9}, cfg_.expl_noise);
  noise_scale_.narrow(1, 6, 3).fill_(cfg_.sensor_expl_noise < 0 ? cfg_.expl_noise : cfg_.sensor_expl_noise);
  for (std::size_t i = 0; i < cfg_.sensor_expl_noise_axes.size(); ++i) noise_scale_[0][6 + static_cast<long>(i)] = cfg_.sensor_expl_noise_axes[i];
  any_noise_ = noise_scale_.max().item<double>() > 0;
}

void SensorAgent::begin_episode(const sim::Observation& first, bool eval) {
  {
    c10::InferenceMode inference;
    state_ = model_->initial(1);
    prev_action_ = torch::zeros({1, 9});
  }
  if (!eval) {
    pending_images_ = {image_tensor(first.image)};
    pending_actions_ = {torch::zeros({9})};
    pending_rewards_ = {0.0f};
    pending_cameras_ = {camera_tensor(first.camera)};
    if (cfg_.prefill_sensor == "sweep" && env_steps_seen_ < cfg_.prefill)
      for (int i = 0; i < 3; ++i) {
        sweep_action_[i] = cfg_.prefill_sensor_scale * rng_.uniform(-1.0, 1.0);
        sweep_steps_left_[i] = static_cast<int>(rng_.uniform() * (cfg_.prefill_sweep_steps[i] + 1));
      }
  }
}

sim::Action SensorAgent::act(const sim::Observation& obs, bool deterministic) {
  sim::Action a;
  if (!deterministic && env_steps_seen_ < cfg_.prefill) {
    for (double& m : a.motor) m = rng_.uniform(-1.0, 1.0);
    if (cfg_.active_sensing && cfg_.prefill_sensor == "sweep") {
      for (int i = 0; i < 3; ++i) a.sensor[i] = sweep_steps_left_[i]-- > 0 ? sweep_action_[i] : 0.0;
    } else if (cfg_.active_sensing) {
      for (double& s : a.sensor) s = cfg_.prefill_sensor_scale * rng_.uniform(-1.0, 1.0);
    }
    prev_action_ = action_tensor(a).unsqueeze(0);
    return a;
  }
  // Inference mode: no autograd bookkeeping at all (state_ and prev_action_ never meet a
  // training graph). The image is read in place; preprocess makes the float copy.
  c10::InferenceMode inference;
  const sim::Image& img = obs.image;
  const torch::Tensor pixels = torch::from_blob(const_cast<std::uint8_t*>(img.rgb.data()), {1, img.height, img.width, 3}, torch::kUInt8);
  const torch::Tensor embed = model_->encoder->forward(wm::preprocess(pixels));
  state_ = model_->posterior_step(state_, prev_action_, embed, /*sample=*/!deterministic);
  torch::Tensor action = policy_->forward(state_.feat(), deterministic, deterministic && cfg_.sensor_eval == "sample");
  if (!deterministic && any_noise_) action = (action + noise_scale_ * torch::randn_like(action)).clamp(-1, 1);
  if (!cfg_.active_sensing) action.narrow(-1, 6, 3).zero_();
  prev_action_ = action;
  const float* p = action.data_ptr<float>();
  for (int i = 0; i < 6; ++i) a.motor[i] = p[i];
  for (int i = 0; i < 3; ++i) a.sensor[i] = p[6 + i];
  return a;
}

void SensorAgent::observe(const sim::Observation&, const sim::Action& action, const sim::Step& step) {
  env_steps_seen_ += env_.action_repeat;
  pending_images_.push_back(image_tensor(step.obs.image));
  sim::Action applied = action;
  if (!cfg_.active_sensing) applied.sensor = {0, 0, 0};
  for (double& v : applied.motor) v = std::clamp(v, -1.0, 1.0);
  for (double& v : applied.sensor) v = std::clamp(v, -1.0, 1.0);
  pending_actions_.push_back(action_tensor(applied));
  pending_rewards_.push_back(static_cast<float>(step.reward));
  pending_cameras_.push_back(camera_tensor(step.obs.camera));
  if (step.terminated || step.truncated) {
    if (static_cast<int>(pending_images_.size()) >= cfg_.seq_len) {
      agent_.push_back({torch::stack(pending_images_), torch::stack(pending_actions_), torch::tensor(pending_rewards_), torch::stack(pending_cameras_)});
      if (store_.enabled()) store_.write("agent", static_cast<long>(agent_.size()) - 1, to_stored(agent_.back()));
    }
    pending_images_.clear();
    pending_actions_.clear();
    pending_rewards_.clear();
    pending_cameras_.clear();
  }
}

Scalars SensorAgent::train(int updates, const TrainProgress& progress) {
  if (env_steps_seen_ < cfg_.prefill || agent_.empty() || (!env_reward() && expert_.empty())) return {};
  nn::Bf16MatmulScope precision(cfg_.bf16_matmul);
  Scalars sum;
  for (int u = 0; u < updates; ++u) {
    const Scalars s = iteration(progress);
    // Every loss and gradient norm of the update just made (iterations_ counts it): a NaN or
    // Inf stops the run here, before anything is checkpointed. The world model's are named
    // first, since a NaN there spreads to every later loss of the update.
    for (const char* first : {"model_loss", "model_grad_norm"})
      if (!std::isfinite(s.at(first))) throw NonFiniteError(std::string(first) + " is " + non_finite_text(s.at(first)) + " at update " + std::to_string(iterations_));
    for (const auto& [k, v] : s) {
      if (!std::isfinite(v)) throw NonFiniteError(k + " is " + non_finite_text(v) + " at update " + std::to_string(iterations_));
      sum[k] += v / updates;
    }
  }
  if (cfg_.active_sensing && cfg_.camera_probe) {
    const auto t0 = Clock::now();
    for (const auto& [k, v] : camera_gradient_probe(progress)) sum[k] = v;
    sum["diagnostics_ms"] = ms_since(t0);  // logging, not training: bench-train leaves it out
  }
  return sum;
}

void SensorAgent::save(const fs::path& dir) const {
  nn::save_atomic(model_, dir / "world_model.pt");
  nn::save_atomic(policy_, dir / "policy.pt");
  nn::save_atomic(critic_, dir / "critic.pt");
  if (!target_critic_.is_empty()) nn::save_atomic(target_critic_, dir / "critic_target.pt");
  if (!prior_ensemble_.is_empty()) nn::save_atomic(prior_ensemble_, dir / "prior_ensemble.pt"), nn::save_atomic(*prior_opt_, dir / "prior_opt.pt");
  if (!disc_.is_empty()) nn::save_atomic(disc_, dir / "discriminator.pt");
  if (!reward_head_.is_empty()) nn::save_atomic(reward_head_, dir / "reward_head.pt");
  if (!camera_head_.is_empty()) nn::save_atomic(camera_head_, dir / "camera_head.pt");
  nn::save_atomic(*model_opt_, dir / "model_opt.pt");
  nn::save_atomic(*actor_opt_, dir / "actor_opt.pt");
  nn::save_atomic(*critic_opt_, dir / "critic_opt.pt");
  for (std::size_t h = 0; h < disc_opts_.size(); ++h) nn::save_atomic(*disc_opts_[h], dir / ("disc_opt" + std::to_string(h) + ".pt"));
  std::vector<torch::Tensor> imgs, acts, rews, cams;
  std::vector<long> lengths;
  for (const auto& e : agent_)
    imgs.push_back(e.images), acts.push_back(e.actions), rews.push_back(e.rewards), cams.push_back(e.camera), lengths.push_back(e.images.size(0));
  std::map<std::string, torch::Tensor> t = {{"counters", torch::tensor({env_steps_seen_, iterations_}, torch::kInt64)},
                                            {"rng", nn::rng_state_tensor(rng_)},
                                            {"torch_rng", nn::torch_rng_state()},
                                            {"lengths", torch::tensor(lengths.empty() ? std::vector<long>{0} : lengths, torch::kInt64)},
                                            {"n_episodes", torch::tensor({static_cast<long>(agent_.size())}, torch::kInt64)}};
  // With an episode store the replay is already on disk (written as each episode ended): the
  // checkpoint names how many episodes it covers, nothing more.
  if (!store_.enabled()) {
    t["images"] = imgs.empty() ? torch::zeros({0}, torch::kUInt8) : torch::cat(imgs);
    t["actions"] = acts.empty() ? torch::zeros({0}) : torch::cat(acts);
    t["rewards"] = rews.empty() ? torch::zeros({0}) : torch::cat(rews);
    t["cameras"] = cams.empty() ? torch::zeros({0, 3}) : torch::cat(cams);
  }
  nn::save_tensors(dir / "agent_state.pt", t);
}

void SensorAgent::load(const fs::path& dir) {
  torch::load(model_, (dir / "world_model.pt").string());
  torch::load(policy_, (dir / "policy.pt").string());
  torch::load(critic_, (dir / "critic.pt").string());
  if (!target_critic_.is_empty()) torch::load(target_critic_, (dir / "critic_target.pt").string());
  if (!prior_ensemble_.is_empty()) torch::load(prior_ensemble_, (dir / "prior_ensemble.pt").string()), torch::load(*prior_opt_, (dir / "prior_opt.pt").string());
  if (!disc_.is_empty()) torch::load(disc_, (dir / "discriminator.pt").string());
  if (!reward_head_.is_empty()) torch::load(reward_head_, (dir / "reward_head.pt").string());
  if (!camera_head_.is_empty()) torch::load(camera_head_, (dir / "camera_head.pt").string());
  torch::load(*model_opt_, (dir / "model_opt.pt").string());
  torch::load(*actor_opt_, (dir / "actor_opt.pt").string());
  torch::load(*critic_opt_, (dir / "critic_opt.pt").string());
  for (std::size_t h = 0; h < disc_opts_.size(); ++h) torch::load(*disc_opts_[h], (dir / ("disc_opt" + std::to_string(h) + ".pt")).string());
  // An optimiser's archive holds its learning rate; the config's wins, so that a run resumed
  // with a smaller one (after a non-finite loss) uses it.
  set_lr(*model_opt_, cfg_.model_lr), set_lr(*actor_opt_, cfg_.actor_lr), set_lr(*critic_opt_, cfg_.critic_lr);
  for (auto& o : disc_opts_) set_lr(*o, cfg_.disc_lr);
  if (prior_opt_) set_lr(*prior_opt_, cfg_.model_lr);
  auto t = nn::load_tensors(dir / "agent_state.pt", {"counters", "rng", "torch_rng", "lengths", "n_episodes"}, {"images", "actions", "rewards", "cameras"});
  env_steps_seen_ = t["counters"][0].item<long>();
  iterations_ = t["counters"][1].item<long>();
  nn::restore_rng(rng_, t["rng"]);
  nn::restore_torch_rng(t["torch_rng"]);
  agent_.clear();
  const long n_episodes = t["n_episodes"][0].item<long>();
  if (n_episodes < 0 || n_episodes > t["lengths"].numel()) throw std::runtime_error("agent_state.pt: bad episode count");
  if (t.count("images")) {  // the replay inside the checkpoint (no episode store)
    long offset = 0;
    for (long e = 0; e < n_episodes; ++e) {
      const long n = t["lengths"][e].item<long>();
      if (n < 1 || offset + n > t["images"].size(0) || offset + n > t["actions"].size(0)) throw std::runtime_error("agent_state.pt: replay shorter than its lengths");
      // Checkpoints from before rewards were recorded have none: zeros (only agent.reward_source = env reads them).
      // and from before camera poses were: NaN poses, which agent.camera_head leaves out of its loss.
      const bool has_rewards = t.count("rewards") && t["rewards"].size(0) >= offset + n;
      const bool has_cameras = t.count("cameras") && t["cameras"].size(0) >= offset + n;
      agent_.push_back({t["images"].narrow(0, offset, n).clone(), t["actions"].narrow(0, offset, n).clone(),
                        has_rewards ? t["rewards"].narrow(0, offset, n).clone() : torch::zeros({n}),
                        has_cameras ? t["cameras"].narrow(0, offset, n).clone() : torch::full({n, 3}, NAN)});
      offset += n;
    }
    // A checkpoint made before the episode store (or without one) resumed into a run that has
    // one: its episodes go into the store now, so that later checkpoints can leave them out.
    if (store_.enabled())
      for (std::size_t e = 0; e < agent_.size(); ++e) store_.write("agent", static_cast<long>(e), to_stored(agent_[e]));
  } else if (store_.enabled()) {  // the first n_episodes files of the store; later ones are from after this checkpoint
    for (long e = 0; e < n_episodes; ++e) {
      SeqEpisode ep = from_stored(store_.read("agent", e));
      if (ep.images.size(0) != t["lengths"][e].item<long>()) throw std::runtime_error("episode " + std::to_string(e) + " of the store does not match the checkpoint");
      agent_.push_back(std::move(ep));
    }
  }  // else: loaded for acting alone (eval, robustness), the replay is not needed
}

void SensorAgent::export_policy(const fs::path& file) const {
  // The acting policy needs the world model's filter too: both go in one archive.
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive m, p;
  model_->save(m);
  policy_->save(p);
  archive.write("world_model", m);
  archive.write("policy", p);
  nn::save_archive_atomic(archive, file);
}

void SensorAgent::import_policy(const fs::path& file) {
  torch::serialize::InputArchive archive, m, p;
  archive.load_from(file.string());
  archive.read("world_model", m);
  archive.read("policy", p);
  model_->load(m);
  policy_->load(p);
  env_steps_seen_ = std::max(env_steps_seen_, cfg_.prefill);
}

void SensorAgent::set_lr(torch::optim::AdamW& opt, double lr) {
  for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
}

// Stored action rows are the 9 actions, then the reward: [T, 10] (stores written before rewards
// were recorded have [T, 9]; their rewards read as 0).
StoredEpisode SensorAgent::to_stored(const SeqEpisode& e) {
  StoredEpisode s;
  // One float table per step: 9 action columns, the reward, the camera pose.
  const torch::Tensor img = e.images.contiguous(), act = torch::cat({e.actions, e.rewards.unsqueeze(1), e.camera}, 1).contiguous();
  s.image_shape = img.sizes().vec();
  s.action_shape = act.sizes().vec();
  s.images.assign(img.data_ptr<std::uint8_t>(), img.data_ptr<std::uint8_t>() + img.numel());
  s.actions.assign(act.data_ptr<float>(), act.data_ptr<float>() + act.numel());
  return s;
}

SeqEpisode SensorAgent::from_stored(const StoredEpisode& s) const {
  if (s.image_shape.size() != 4 || s.image_shape[1] != env_.image_size || s.image_shape[2] != env_.image_size || s.image_shape[3] != 3 ||
      s.action_shape.size() != 2 || s.action_shape[0] != s.image_shape[0] ||
      (s.action_shape[1] != 9 && s.action_shape[1] != 10 && s.action_shape[1] != 13))
    throw std::runtime_error("episode store: an episode has the wrong shape");
  torch::Tensor img = torch::empty(s.image_shape, torch::kUInt8), act = torch::empty(s.action_shape);
  std::memcpy(img.data_ptr<std::uint8_t>(), s.images.data(), s.images.size());
  std::memcpy(act.data_ptr<float>(), s.actions.data(), s.actions.size() * sizeof(float));
  // Stores from before rewards (9 columns) or camera poses (10) were recorded: zeros, NaN poses.
  const torch::Tensor rewards = s.action_shape[1] >= 10 ? act.select(1, 9).clone() : torch::zeros({s.action_shape[0]});
  const torch::Tensor camera = s.action_shape[1] == 13 ? act.narrow(1, 10, 3).clone() : torch::full({s.action_shape[0], 3}, NAN);
  return {img, act.narrow(1, 0, 9).clone(), rewards, camera};
}

std::pair<torch::Tensor, torch::Tensor> episode_tensors(const Episode& ep, int image_size) {
  if (ep.actions.size() != ep.images.size())
    throw std::invalid_argument("episode has " + std::to_string(ep.images.size()) + " images but " + std::to_string(ep.actions.size()) + " actions");
  std::vector<torch::Tensor> imgs, acts;
  for (std::size_t t = 0; t < ep.images.size(); ++t) {
    if (ep.images[t].width != image_size || ep.images[t].height != image_size)
      throw std::invalid_argument("episode images are " + std::to_string(ep.images[t].width) + " px, the agent's " + std::to_string(image_size));
    imgs.push_back(image_tensor(ep.images[t]));
    acts.push_back(action_tensor(ep.actions[t]));
  }
  return {torch::stack(imgs), torch::stack(acts)};
}

void SensorAgent::load_expert(const fs::path& file) {
  const Dataset ds = read_dataset(file);
  if (ds.info.env != env_.env) throw DatasetError("dataset '" + file.string() + "' is for " + ds.info.env + ", not " + env_.env);
  if (ds.image_size != env_.image_size) throw DatasetError("dataset '" + file.string() + "' has " + std::to_string(ds.image_size) + " px images");
  for (const auto& ep : ds.episodes) {
    const long n = static_cast<long>(ep.images.size());
    if (n < cfg_.seq_len) continue;
    auto [images, actions] = episode_tensors(ep, env_.image_size);
    actions.narrow(1, 6, 3).zero_();  // the expert's camera never moves
    std::vector<torch::Tensor> camera;
    for (const sim::Viewpoint& v : ep.camera) camera.push_back(camera_tensor(v));
    // The imitation methods never read its rewards; its poses are no label either (camera_head trains on the agent's alone).
    expert_.push_back({images, actions, torch::zeros({n}), camera.size() == static_cast<std::size_t>(n) ? torch::stack(camera) : torch::full({n, 3}, NAN)});
  }
  if (expert_.empty()) throw DatasetError("dataset '" + file.string() + "' has no episode of at least seq_len = " + std::to_string(cfg_.seq_len) + " steps");
}

// B chunks of L consecutive steps, each from a uniformly chosen episode of `pools`.
SensorAgent::Batch SensorAgent::sample(const std::vector<const std::vector<SeqEpisode>*>& pools) {
  long total = 0;
  for (const auto* p : pools) total += static_cast<long>(p->size());
  std::vector<torch::Tensor> imgs, acts, rews, cams;
  std::vector<long> first_rows;
  for (int b = 0; b < cfg_.batch_size; ++b) {
    long k = static_cast<long>(rng_.uniform() * total);
    const SeqEpisode* ep = nullptr;
    for (std::size_t i = 0; i < pools.size(); ++i) {
      if (k < static_cast<long>(pools[i]->size())) {
        ep = &(*pools[i])[k];
        if (i == 0) first_rows.push_back(b);
        break;
      }
      k -= static_cast<long>(pools[i]->size());
    }
    const long len = ep->images.size(0);
    const long start = static_cast<long>(rng_.uniform() * (len - cfg_.seq_len + 1));
    imgs.push_back(ep->images.narrow(0, start, cfg_.seq_len));
    acts.push_back(ep->actions.narrow(0, start, cfg_.seq_len));
    rews.push_back(ep->rewards.narrow(0, start, cfg_.seq_len));
    cams.push_back(ep->camera.narrow(0, start, cfg_.seq_len));
  }
  return {torch::stack(imgs), torch::stack(acts), torch::stack(rews), torch::stack(cams), first_rows};
}

}  // namespace sensor

namespace {

using json = nlohmann::json;
using sensor::SensorConfig;

MethodInfo make_method(const std::string& name, const std::string& summary, bool active, bool separate, std::vector<int> ens, double eps0,
                       bool decoupled, const std::string& reward, bool bootstrap) {
  MethodInfo m;
  m.name = name;
  m.summary = summary;
  m.needs = {.images = true, .active_camera = active};
  m.needs_expert_demos = true;
  // The active-camera methods' defaults depart from the paper where issue 15's camera study
  // measured it (results/camera/, README "Methods"): the paper's form sends the camera to a
  // range corner from every hard view; with these the 100k cheetah study's camera converges to
  // one point near the expert view from all four views (for one of the two training views).
  // A zero-centred reward (D's logit), Dreamer's lambda-return with a slow target critic, a
  // prefill whose camera sweeps a box instead of random-walking into the corners, and a head
  // that makes the world model's GRU state carry the camera pose. One list: the defaults take
  // these values, and paper_literal sets each key back to the method's paper form.
  static const std::vector<std::pair<std::string, json>> camera_defaults = {
      {"reward", "logit"}, {"bootstrap", true}, {"return_kind", "lambda"}, {"target_critic_every", 100}, {"prefill_sensor", "sweep"}, {"camera_head", 1.0}};
  const json paper = SensorConfig{.active_sensing = active, .separate_actors = separate, .decoupled = decoupled, .ensemble = ens, .eps0 = eps0,
                                  .reward = reward, .bootstrap = bootstrap};
  m.defaults = [=] {
    json agent = paper;
    if (active)
      for (const auto& [key, value] : camera_defaults) agent[key] = value;
    // V-MAIL's schedule: train every 1000 env steps; the presets set the number of updates.
    return json{{"run", {{"train_every", 1000}, {"updates_per_train", 100}}}, {"agent", agent}};
  };
  if (active)
    for (const auto& [key, value] : camera_defaults) {
      const json& was = paper.at(key);  // written as a --set line reads it back: 0.0 as 0, strings bare
      const bool whole = was.is_number_float() && was.get<double>() == std::floor(was.get<double>());
      m.paper_literal.push_back("agent." + key + "=" +
                                (was.is_string() ? was.get<std::string>() : whole ? std::to_string(static_cast<long long>(was.get<double>())) : was.dump()));
    }
  m.make = [](const LearnerContext& ctx) { return std::make_unique<sensor::SensorAgent>(ctx); };
  return m;
}

}  // namespace

// Dreamer v1 (Hafner et al. 2020) with the true reward, built from the family's parts: the same
// world model plus a reward head, one actor, lambda-returns (0.95) bootstrapped by the critic
// being trained, gamma 0.99, horizon 15, the actor's input stop-gradiented, action noise 0.3,
// no weight decay, fixed expert camera. The control that says what the world model and the
// actor-critic can reach when the reward is right (issue 16).
MethodInfo dreamer_method() {
  MethodInfo m;
  m.name = "dreamer";
  m.summary = "Dreamer v1 control: the family's world model + a reward head on the env's reward, lambda-return actor-critic, fixed camera";
  m.needs = {.images = true, .active_camera = false};
  m.needs_expert_demos = false;
  m.defaults = [] {
    return json{{"run", {{"train_every", 1000}, {"updates_per_train", 100}}},
                {"agent", SensorConfig{.active_sensing = false, .separate_actors = false, .ensemble = {1, 1}, .eps0 = 0.0, .reward = "prob",
                                       .return_kind = "lambda", .lambda = 0.95, .weight_decay = 0.0, .expl_noise = 0.3,
                                       .reward_source = "env"}}};
  };
  m.make = [](const LearnerContext& ctx) { return std::make_unique<sensor::SensorAgent>(ctx); };
  return m;
}

MethodInfo sensor_method() {
  return make_method("sensor", "SENSOR: world model, separate motor/sensor actors, D-(5,3), eps-reward (eps0 0.1)", true, true, {5, 3}, 0.1, false,
                     "log", true);
}
MethodInfo vmail_method() {
  return make_method("vmail", "V-MAIL: world model, one actor, one discriminator, fixed camera", false, false, {1, 1}, 0.0, false, "prob", false);
}
MethodInfo vmail_as_method() {
  return make_method("vmail-as", "V-MAIL with active sensing: one actor over concat(a^z, a^c)", true, false, {1, 1}, 0.0, false, "prob", false);
}
MethodInfo sensor_decoupled_method() {
  return make_method("sensor-decoupled", "SENSOR with two RSSMs (motor, sensor) and a joint decoder", true, true, {5, 3}, 0.1, true, "log", true);
}

}  // namespace sb::agents
