// One readable file for the SENSOR family. Per training iteration, in Algorithm 1's order:
//   1. world model: reconstruction + beta KL on sequences from B_E u B_pi;
//   2. imagination: H steps of the current policies in the updated model from the (detached)
//      posterior states of that batch;
//   3. discriminators: select N2 of N1 heads, GAIL loss on imagined (s, a) vs expert
//      posterior (s, a) (a = concat(a^z, a^c), the expert's a^c = 0), plus V-MAIL's
//      parameter-gradient penalty;
//   4. critic and actors: eps-reward from all N1 heads, K-step returns of log r bootstrapped
//      with V; the critic regresses them, the actors and G_z, G_c maximise them.
// Gradients go only where they belong: each loss is differentiated with respect to its own
// parameter group (torch::autograd::grad), imagination starts and D inputs are detached.
#include "agents/sensor/sensor_agent.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "agents/dataset.hpp"
#include "agents/episode_store.hpp"
#include "agents/nn.hpp"
#include "agents/sensor/discriminator.hpp"
#include "agents/sensor/objectives.hpp"
#include "agents/sensor/policy.hpp"
#include "agents/sensor/sensor_config.hpp"
#include "agents/world_model/world_model.hpp"

namespace sb::agents {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using sensor::Policy;
using sensor::SensorConfig;
using sensor::parse_sensor_config;

// Episodes as tensors: images uint8 [T+1, S, S, 3], actions float [T+1, 9].
struct SeqEpisode {
  torch::Tensor images, actions;
};

using nn::image_tensor;

torch::Tensor action_tensor(const sim::Action& a) {
  torch::Tensor t = torch::empty({9});
  float* p = t.data_ptr<float>();
  for (int i = 0; i < 6; ++i) p[i] = static_cast<float>(a.motor[i]);
  for (int i = 0; i < 3; ++i) p[6 + i] = static_cast<float>(a.sensor[i]);
  return t;
}

std::string non_finite_text(double v) { return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf"; }

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class SensorAgent final : public Learner {
 public:
  explicit SensorAgent(const LearnerContext& ctx)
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
    critic_ = register_critic(nn::mlp(model_->feat_dims(), std::vector<int>(cfg_.critic_layers, cfg_.critic_units), 1, elu));
    disc_ = sensor::Ensemble(cfg_.ensemble[0], model_->feat_dims() + disc_action_dims(), cfg_.disc_units, cfg_.disc_layers);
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
    model_opt_ = adamw(model_->parameters(), cfg_.model_lr);
    actor_opt_ = adamw(policy_->parameters(), cfg_.actor_lr);
    critic_opt_ = adamw(critic_->parameters(), cfg_.critic_lr);
    for (int h = 0; h < cfg_.ensemble[0]; ++h) disc_opts_.push_back(adamw(disc_->head_parameters(h), cfg_.disc_lr));
    if (cfg_.pessimism > 0) {
      prior_ensemble_ = sensor::Ensemble(cfg_.prior_heads, model_->feat_dims() + 9, cfg_.disc_units, cfg_.disc_layers, posterior_mean_dims());
      prior_opt_ = adamw(prior_ensemble_->parameters(), cfg_.model_lr);
    }
    if (!ctx.data.expert_demos.empty()) load_expert(ctx.data.expert_demos);
    noise_scale_ = torch::full({1, 9}, cfg_.expl_noise);
    noise_scale_.narrow(1, 6, 3).fill_(cfg_.sensor_expl_noise < 0 ? cfg_.expl_noise : cfg_.sensor_expl_noise);
  }

  void begin_episode(const sim::Observation& first, bool eval) override {
    {
      c10::InferenceMode inference;
      state_ = model_->initial(1);
      prev_action_ = torch::zeros({1, 9});
    }
    if (!eval) {
      pending_images_ = {image_tensor(first.image)};
      pending_actions_ = {torch::zeros({9})};
      if (cfg_.prefill_sensor == "sweep" && env_steps_seen_ < cfg_.prefill)
        for (int i = 0; i < 3; ++i) {
          sweep_action_[i] = cfg_.prefill_sensor_scale * rng_.uniform(-1.0, 1.0);
          sweep_steps_left_[i] = static_cast<int>(rng_.uniform() * (cfg_.prefill_sweep_steps[i] + 1));
        }
    }
  }

  sim::Action act(const sim::Observation& obs, bool deterministic) override {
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
    if (!deterministic) {
      const double sensor_noise = cfg_.sensor_expl_noise < 0 ? cfg_.expl_noise : cfg_.sensor_expl_noise;
      if (cfg_.expl_noise > 0 || sensor_noise > 0) action = (action + noise_scale_ * torch::randn_like(action)).clamp(-1, 1);
    }
    if (!cfg_.active_sensing) action.narrow(-1, 6, 3).zero_();
    prev_action_ = action;
    const float* p = action.data_ptr<float>();
    for (int i = 0; i < 6; ++i) a.motor[i] = p[i];
    for (int i = 0; i < 3; ++i) a.sensor[i] = p[6 + i];
    return a;
  }

  void observe(const sim::Observation&, const sim::Action& action, const sim::Step& step) override {
    env_steps_seen_ += env_.action_repeat;
    pending_images_.push_back(image_tensor(step.obs.image));
    sim::Action applied = action;
    if (!cfg_.active_sensing) applied.sensor = {0, 0, 0};
    for (double& v : applied.motor) v = std::clamp(v, -1.0, 1.0);
    for (double& v : applied.sensor) v = std::clamp(v, -1.0, 1.0);
    pending_actions_.push_back(action_tensor(applied));
    if (step.terminated || step.truncated) {
      if (static_cast<int>(pending_images_.size()) >= cfg_.seq_len) {
        agent_.push_back({torch::stack(pending_images_), torch::stack(pending_actions_)});
        if (store_.enabled()) store_.write("agent", static_cast<long>(agent_.size()) - 1, to_stored(agent_.back()));
      }
      pending_images_.clear();
      pending_actions_.clear();
    }
  }

  Scalars train(int updates, const TrainProgress& progress) override {
    if (env_steps_seen_ < cfg_.prefill || agent_.empty() || expert_.empty()) return {};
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

  void save(const fs::path& dir) const override {
    nn::save_atomic(model_, dir / "world_model.pt");
    nn::save_atomic(policy_, dir / "policy.pt");
    nn::save_atomic(critic_, dir / "critic.pt");
    if (!target_critic_.is_empty()) nn::save_atomic(target_critic_, dir / "critic_target.pt");
    if (!prior_ensemble_.is_empty()) nn::save_atomic(prior_ensemble_, dir / "prior_ensemble.pt"), nn::save_atomic(*prior_opt_, dir / "prior_opt.pt");
    nn::save_atomic(disc_, dir / "discriminator.pt");
    nn::save_atomic(*model_opt_, dir / "model_opt.pt");
    nn::save_atomic(*actor_opt_, dir / "actor_opt.pt");
    nn::save_atomic(*critic_opt_, dir / "critic_opt.pt");
    for (std::size_t h = 0; h < disc_opts_.size(); ++h) nn::save_atomic(*disc_opts_[h], dir / ("disc_opt" + std::to_string(h) + ".pt"));
    std::vector<torch::Tensor> imgs, acts;
    std::vector<long> lengths;
    for (const auto& e : agent_) imgs.push_back(e.images), acts.push_back(e.actions), lengths.push_back(e.images.size(0));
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
    }
    nn::save_tensors(dir / "agent_state.pt", t);
  }

  void load(const fs::path& dir) override {
    torch::load(model_, (dir / "world_model.pt").string());
    torch::load(policy_, (dir / "policy.pt").string());
    torch::load(critic_, (dir / "critic.pt").string());
    if (!target_critic_.is_empty()) torch::load(target_critic_, (dir / "critic_target.pt").string());
    if (!prior_ensemble_.is_empty()) torch::load(prior_ensemble_, (dir / "prior_ensemble.pt").string()), torch::load(*prior_opt_, (dir / "prior_opt.pt").string());
    torch::load(disc_, (dir / "discriminator.pt").string());
    torch::load(*model_opt_, (dir / "model_opt.pt").string());
    torch::load(*actor_opt_, (dir / "actor_opt.pt").string());
    torch::load(*critic_opt_, (dir / "critic_opt.pt").string());
    for (std::size_t h = 0; h < disc_opts_.size(); ++h) torch::load(*disc_opts_[h], (dir / ("disc_opt" + std::to_string(h) + ".pt")).string());
    // An optimiser's archive holds its learning rate; the config's wins, so that a run resumed
    // with a smaller one (after a non-finite loss) uses it.
    set_lr(*model_opt_, cfg_.model_lr), set_lr(*actor_opt_, cfg_.actor_lr), set_lr(*critic_opt_, cfg_.critic_lr);
    for (auto& o : disc_opts_) set_lr(*o, cfg_.disc_lr);
    if (prior_opt_) set_lr(*prior_opt_, cfg_.model_lr);
    auto t = nn::load_tensors(dir / "agent_state.pt", {"counters", "rng", "torch_rng", "lengths", "n_episodes"}, {"images", "actions"});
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
        agent_.push_back({t["images"].narrow(0, offset, n).clone(), t["actions"].narrow(0, offset, n).clone()});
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

  // One iteration's analytic FLOPs, phase by phase as `iteration` times them (the camera
  // probe is a diagnostic, not counted). A trained pass counts 3x its forward (backward: input
  // and weight gradients), a pass the gradient only flows through (the model, D and the critic
  // under the actor's loss) 2x, the gradient penalty 7x (forward, the parameter gradient with
  // its graph, and that graph's backward).
  Scalars update_flops() const override {
    const double BT = static_cast<double>(cfg_.batch_size) * cfg_.seq_len, H = cfg_.horizon, N = BT, HN = H * N;
    const double expert_pairs = cfg_.batch_size * (cfg_.seq_len - 1.0);
    double d_head = 0;  // one head, per row: its weight matrices (biases are [1, out])
    for (const auto& t : disc_->head_parameters(0))
      if (t.size(0) > 1) d_head += 2.0 * t.numel();
    const double n1 = cfg_.ensemble[0], n2 = cfg_.ensemble[1];
    const double negatives = cfg_.disc_negatives == "imagined" ? HN : cfg_.disc_negatives == "replay" ? expert_pairs : HN + expert_pairs;
    const double policy = wm::dense_flops_per_row(*policy_), critic = wm::dense_flops_per_row(*critic_);
    Scalars f;
    f["world_model_flops"] = 3 * (model_->encoder_flops(BT) + model_->obs_step_flops(BT) + model_->decoder_flops(BT));
    f["discriminator_flops"] = model_->encoder_flops(BT) + model_->obs_step_flops(BT)                  // expert posteriors
                               + 3 * n2 * d_head * (negatives + expert_pairs)                            // BCE
                               + 7 * n2 * d_head * (cfg_.gp_mix == "all" ? negatives : std::min(negatives, expert_pairs))  // penalty
                               + (cfg_.disc_negatives == "imagined" ? n2 * d_head * expert_pairs : 0.0);  // logged d_replay
    const double boot_rows = cfg_.bootstrap ? (H + 1 - first_bootstrap_row(static_cast<long>(H))) * N : 0.0;
    f["actor_critic_flops"] = 3 * HN * policy + 2 * (model_->img_step_flops(HN) + n1 * d_head * HN + critic * boot_rows)  // actor
                              + 3 * critic * HN;                                                                     // critic
    if (!prior_ensemble_.is_empty()) {  // its training beside the world model's, its spread under the actor's loss
      double head = 0;
      for (const auto& t : prior_ensemble_->head_parameters(0))
        if (t.size(0) > 1) head += 2.0 * t.numel();
      f["world_model_flops"] += 3 * cfg_.prior_heads * head * expert_pairs;
      f["actor_critic_flops"] += 2 * cfg_.prior_heads * head * HN;
    }
    return f;
  }

  void export_policy(const fs::path& file) const override {
    // The acting policy needs the world model's filter too: both go in one archive.
    torch::serialize::OutputArchive archive;
    torch::serialize::OutputArchive m, p;
    model_->save(m);
    policy_->save(p);
    archive.write("world_model", m);
    archive.write("policy", p);
    nn::save_archive_atomic(archive, file);
  }

  void import_policy(const fs::path& file) override {
    torch::serialize::InputArchive archive, m, p;
    archive.load_from(file.string());
    archive.read("world_model", m);
    archive.read("policy", p);
    model_->load(m);
    policy_->load(p);
    env_steps_seen_ = std::max(env_steps_seen_, cfg_.prefill);
  }

 private:
  torch::nn::Sequential register_critic(torch::nn::Sequential net) { return net; }

  static void set_lr(torch::optim::AdamW& opt, double lr) {
    for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
  }
  static double lr_of(const torch::optim::AdamW& opt) {
    return static_cast<const torch::optim::AdamWOptions&>(opt.param_groups().front().options()).lr();
  }

  static StoredEpisode to_stored(const SeqEpisode& e) {
    StoredEpisode s;
    const torch::Tensor img = e.images.contiguous(), act = e.actions.contiguous();
    s.image_shape = img.sizes().vec();
    s.action_shape = act.sizes().vec();
    s.images.assign(img.data_ptr<std::uint8_t>(), img.data_ptr<std::uint8_t>() + img.numel());
    s.actions.assign(act.data_ptr<float>(), act.data_ptr<float>() + act.numel());
    return s;
  }
  SeqEpisode from_stored(const StoredEpisode& s) const {
    if (s.image_shape.size() != 4 || s.image_shape[1] != env_.image_size || s.image_shape[2] != env_.image_size || s.image_shape[3] != 3 ||
        s.action_shape.size() != 2 || s.action_shape[0] != s.image_shape[0] || s.action_shape[1] != 9)
      throw std::runtime_error("episode store: an episode has the wrong shape");
    torch::Tensor img = torch::empty(s.image_shape, torch::kUInt8), act = torch::empty(s.action_shape);
    std::memcpy(img.data_ptr<std::uint8_t>(), s.images.data(), s.images.size());
    std::memcpy(act.data_ptr<float>(), s.actions.data(), s.actions.size() * sizeof(float));
    return {img, act};
  }

  void load_expert(const fs::path& file) {
    const Dataset ds = read_dataset(file);
    if (ds.info.env != env_.env) throw DatasetError("dataset '" + file.string() + "' is for " + ds.info.env + ", not " + env_.env);
    if (ds.image_size != env_.image_size) throw DatasetError("dataset '" + file.string() + "' has " + std::to_string(ds.image_size) + " px images");
    for (const auto& ep : ds.episodes) {
      std::vector<torch::Tensor> imgs, acts;
      for (std::size_t t = 0; t < ep.images.size(); ++t) {
        imgs.push_back(image_tensor(ep.images[t]));
        sim::Action a = ep.actions[t];
        a.sensor = {0, 0, 0};  // the expert's camera never moves
        acts.push_back(action_tensor(a));
      }
      if (static_cast<int>(imgs.size()) >= cfg_.seq_len) expert_.push_back({torch::stack(imgs), torch::stack(acts)});
    }
    if (expert_.empty()) throw DatasetError("dataset '" + file.string() + "' has no episode of at least seq_len = " + std::to_string(cfg_.seq_len) + " steps");
  }

  struct Batch {
    torch::Tensor images, actions;
    std::vector<long> first_pool_rows;  // batch rows drawn from pools[0]
  };
  // B chunks of L consecutive steps, each from a uniformly chosen episode of `pools`.
  Batch sample(const std::vector<const std::vector<SeqEpisode>*>& pools) {
    long total = 0;
    for (const auto* p : pools) total += static_cast<long>(p->size());
    std::vector<torch::Tensor> imgs, acts;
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
    }
    return {torch::stack(imgs), torch::stack(acts), first_rows};
  }

  // Returns the gradient norm before clipping.
  double clip_and_step(torch::optim::Optimizer& opt, const std::vector<torch::Tensor>& params) {
    const double norm = torch::nn::utils::clip_grad_norm_(params, cfg_.grad_clip);
    opt.step();
    return norm;
  }

  // Sets .grad of `params` from d loss / d params only, leaving every other tensor untouched.
  static void set_grads(const torch::Tensor& loss, const std::vector<torch::Tensor>& params, bool retain) {
    const auto grads = torch::autograd::grad({loss}, params, {}, retain, false, /*allow_unused=*/true);
    for (std::size_t i = 0; i < params.size(); ++i) {
      torch::Tensor p = params[i];
      p.mutable_grad() = grads[i].defined() ? grads[i] : torch::zeros_like(p);
    }
  }

  struct Imagined {
    torch::Tensor feat, act;        // [H+1, N, F], [H, N, 9]
    torch::Tensor first_action;     // act[0] as the model consumed it (for gradient probes)
  };

  // H steps of the current policies through the prior, from detached start states.
  Imagined imagine(const wm::LatentState& start) {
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

  // D inputs: (s_t, a^z_t) pairs.
  int disc_action_dims() const { return cfg_.disc_action == "all" ? 9 : 6; }

  torch::Tensor policy_pairs(const Imagined& im) const {
    const long H = im.act.size(0);
    return torch::cat({im.feat.narrow(0, 0, H), im.act.narrow(-1, 0, disc_action_dims())}, -1).flatten(0, 1);
  }

  // Posterior (s_t, a_{t+1}) pairs of filtered sequences (a_{t+1} is the action taken after s_t), detached.
  torch::Tensor posterior_pairs(const torch::Tensor& post_feat, const torch::Tensor& actions) const {
    const long T = post_feat.size(1);
    return torch::cat({post_feat.narrow(1, 0, T - 1), actions.narrow(1, 1, T - 1).narrow(-1, 0, disc_action_dims())}, -1).flatten(0, 1).detach();
  }

  // Expert posterior pairs, without gradients.
  torch::Tensor expert_pairs() {
    torch::NoGradGuard no_grad;
    const Batch e = sample({&expert_});
    const long B = e.images.size(0), T = e.images.size(1);
    const torch::Tensor embed = model_->encoder->forward(wm::preprocess(e.images)).reshape({B, T, -1});
    return posterior_pairs(model_->observe(embed, e.actions).post_feat, e.actions);
  }

  // The agent rows of the world-model batch as posterior pairs (empty when it drew none).
  torch::Tensor replay_pairs(const Batch& batch, const wm::WorldModelImpl::Loss& wl) const {
    if (batch.first_pool_rows.empty()) return {};
    const torch::Tensor rows = torch::tensor(batch.first_pool_rows, torch::kLong);
    return posterior_pairs(wl.observed.post_feat.index_select(0, rows), batch.actions.index_select(0, rows));
  }

  struct DiscLoss {
    torch::Tensor total, bce, gp, expert_logits, policy_logits;
    double gp_grad_norm = 0;  // mean over heads of ||d mean(logit) / d params|| at the mixes
  };
  DiscLoss discriminator_loss(const torch::Tensor& policy_in, const torch::Tensor& expert_in, const std::vector<long>& heads) {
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

  struct ActorCriticLoss {
    torch::Tensor actor, critic, reward, head_probs;
    torch::Tensor return_reward, values;  // the transformed reward the return sums ([H, N]) and V ([H+1, N])
    torch::Tensor spread;                 // agent.pessimism: the prior ensemble's spread per imagined step ([H, N])
  };
  ActorCriticLoss actor_critic_loss(const Imagined& im, double eps) {
    const long H = im.act.size(0), N = im.feat.size(1);
    ActorCriticLoss l;
    l.head_probs = torch::sigmoid(disc_->logits_all(policy_pairs(im))).reshape({cfg_.ensemble[0], H, N});
    l.reward = sensor::eps_reward(l.head_probs, eps, cfg_.min_reward);
    l.return_reward = sensor::transformed_reward(l.reward, cfg_.reward, cfg_.min_reward);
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

  // agent.pessimism's ensemble: its targets (the posterior means of every part, concatenated),
  // its inputs (feature, full action), and the spread of its heads' predictions.
  int posterior_mean_dims() const { return model_->cfg.stoch * (cfg_.decoupled ? 2 : 1); }
  torch::Tensor prior_spread(const torch::Tensor& feat, const torch::Tensor& act) {
    return prior_ensemble_->outputs(torch::cat({feat, act}, -1), all_prior_heads()).std(0, /*unbiased=*/false).mean(-1);
  }
  std::vector<long> all_prior_heads() const {
    std::vector<long> h(cfg_.prior_heads);
    for (int i = 0; i < cfg_.prior_heads; ++i) h[i] = i;
    return h;
  }
  // One step on the replayed posteriors of the world-model batch: (s_t, a_{t+1}) -> mean of s_{t+1}.
  Scalars train_prior_ensemble(const Batch& batch, const wm::WorldModelImpl::Loss& wl) {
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

  long first_bootstrap_row(long H) const { return cfg_.return_kind == "lambda" ? 1 : std::min<long>(cfg_.return_k, H); }

  // What the camera policy climbs: the mean gradient of the actor's objective (the imagined
  // K-step return) with respect to the first imagined camera action, split into the part from
  // the log-rewards and the part from the critic's bootstrap (returns are linear in both).
  // Positive = the objective rises when that camera coordinate's action grows. Once per
  // train() call, on a fresh batch, no parameter changes.
  Scalars camera_gradient_probe(const TrainProgress& progress) {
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

  std::vector<torch::Tensor> disc_params(const std::vector<long>& heads) const {
    std::vector<torch::Tensor> p;
    for (long h : heads)
      for (auto& t : disc_->head_parameters(h)) p.push_back(t);
    return p;
  }

  Scalars iteration(const TrainProgress& progress) {
    Scalars out;
    // 1. World model on B_E u B_pi.
    auto t0 = Clock::now();
    const Batch batch = sample({&agent_, &expert_});
    const wm::WorldModelImpl::Loss wl = model_->loss(batch.images, batch.actions);
    torch::Tensor model_loss = wl.total;
    if (progress.fault_nan_at_update == iterations_ + 1) model_loss = model_loss * std::numeric_limits<float>::quiet_NaN();  // run.fault_nan_at_update
    const auto model_params = model_->parameters();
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

    // 3. Discriminators: the selected heads only. d_imagined and d_replay are D's mean output on
    // the imagined pairs and on the agent's replayed posterior pairs, whichever D trains on: a
    // gap between them means D tells prior from posterior features, not agent from expert. They
    // are read off the logits of D's own step (before it) where D saw those pairs, and from a
    // separate pass only where it did not.
    t0 = Clock::now();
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

    // 4. Critic and actors on the eps-reward of all N1 (updated) heads.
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
    out["reward_head_std"] = al.head_probs.std(0, false).mean().item<double>();
    if (al.spread.defined()) out["prior_spread_imagined"] = al.spread.mean().item<double>();
    out["eps"] = eps;
    out["iteration_ms"] = out["world_model_ms"] + out["discriminator_ms"] + out["actor_critic_ms"];
    ++iterations_;
    return out;
  }

 public:
  // For the gradient-ownership test: every loss of one iteration from the same parameters,
  // and for each, which parameter groups receive a non-zero gradient from it.
  std::map<std::string, std::map<std::string, bool>> gradient_reach() {
    const Batch batch = sample({&agent_, &expert_});
    const wm::WorldModelImpl::Loss wl = model_->loss(batch.images, batch.actions);
    const Imagined im = imagine(wl.observed.flat_post);
    std::vector<long> all(cfg_.ensemble[0]);
    for (int i = 0; i < cfg_.ensemble[0]; ++i) all[i] = i;
    const DiscLoss dl = discriminator_loss(policy_pairs(im).detach(), expert_pairs(), all);
    const ActorCriticLoss al = actor_critic_loss(im, 0.1);
    const std::map<std::string, std::vector<torch::Tensor>> groups = {
        {"encoder", model_->encoder->parameters()}, {"decoder", model_->decoder->parameters()},
        {"rssm", [&] { std::vector<torch::Tensor> p; for (auto& r : model_->rssms) for (auto& t : r->parameters()) p.push_back(t); return p; }()},
        {"policy", policy_->parameters()}, {"critic", critic_->parameters()}, {"discriminator", disc_params(all)}};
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
    for (const auto& [name, loss] : std::vector<std::pair<std::string, torch::Tensor>>{
             {"world_model", wl.total}, {"discriminator", dl.total}, {"actor", al.actor}, {"critic", al.critic}})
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
  std::vector<Scalars> iterations_on_synthetic(int iterations) {
    std::vector<Scalars> out;
    for (int i = 0; i < iterations; ++i) out.push_back(iteration({.env_steps = cfg_.prefill, .total_env_steps = total_env_steps_}));
    return out;
  }

  double target_critic_gap_after(int iterations) {
    for (int i = 0; i < iterations; ++i) iteration({.env_steps = cfg_.prefill, .total_env_steps = total_env_steps_});
    if (target_critic_.is_empty()) return -1;
    double gap = 0;
    const auto a = critic_->parameters(), b = target_critic_->parameters();
    for (std::size_t i = 0; i < a.size(); ++i) gap = std::max(gap, (a[i] - b[i]).abs().max().item<double>());
    return gap;
  }

  void add_synthetic_episodes(int episodes, int length) {
    for (int e = 0; e < episodes; ++e)
      for (auto* pool : {&agent_, &expert_})
        pool->push_back({torch::randint(0, 256, {length, env_.image_size, env_.image_size, 3}, torch::kUInt8), torch::rand({length, 9}) * 2 - 1});
    env_steps_seen_ = std::max(env_steps_seen_, cfg_.prefill);
  }

 private:
  SensorConfig cfg_;
  EnvSpec env_;
  sim::Rng rng_;
  long total_env_steps_;
  EpisodeStore store_;
  wm::WorldModel model_{nullptr};
  Policy policy_{nullptr};
  torch::nn::Sequential critic_{nullptr};
  torch::nn::Sequential target_critic_{nullptr};  // agent.target_critic_every > 0 only
  sensor::Ensemble prior_ensemble_{nullptr};      // agent.pessimism > 0 only
  std::unique_ptr<torch::optim::AdamW> prior_opt_;
  sensor::Ensemble disc_{nullptr};
  std::unique_ptr<torch::optim::AdamW> model_opt_, actor_opt_, critic_opt_;
  std::vector<std::unique_ptr<torch::optim::AdamW>> disc_opts_;
  std::vector<SeqEpisode> agent_, expert_;
  std::vector<torch::Tensor> pending_images_, pending_actions_;
  wm::LatentState state_;
  torch::Tensor prev_action_;
  torch::Tensor noise_scale_;  // [1, 9]: exploration noise per action dimension
  std::array<double, 3> sweep_action_{};  // agent.prefill_sensor = sweep: this episode's camera action per axis
  std::array<int, 3> sweep_steps_left_{};  // and for how many more agent steps it is held
  long env_steps_seen_ = 0, iterations_ = 0;
};

int agent_seq_len(const LearnerContext& ctx) { return ctx.config.at("seq_len").get<int>() + 2; }

MethodInfo make_method(const std::string& name, const std::string& summary, bool active, bool separate, std::vector<int> ens, double eps0,
                       bool decoupled, const std::string& reward, bool bootstrap) {
  MethodInfo m;
  m.name = name;
  m.summary = summary;
  m.needs = {.images = true, .active_camera = active};
  m.needs_expert_demos = true;
  m.defaults = [=] {
    // V-MAIL's schedule: train every 1000 env steps; the presets set the number of updates.
    return json{{"run", {{"train_every", 1000}, {"updates_per_train", 100}}},
                {"agent", SensorConfig{.active_sensing = active, .separate_actors = separate, .decoupled = decoupled, .ensemble = ens,
                                       .eps0 = eps0, .reward = reward, .bootstrap = bootstrap}}};
  };
  m.make = [](const LearnerContext& ctx) { return std::make_unique<SensorAgent>(ctx); };
  return m;
}

}  // namespace

std::map<std::string, std::map<std::string, bool>> sensor_gradient_reach(const LearnerContext& ctx) {
  SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.gradient_reach();
}

std::vector<Scalars> sensor_iterations(const LearnerContext& ctx, int iterations) {
  SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.iterations_on_synthetic(iterations);
}

double sensor_target_critic_gap(const LearnerContext& ctx, int iterations) {
  SensorAgent agent(ctx);
  agent.add_synthetic_episodes(2, agent_seq_len(ctx));
  return agent.target_critic_gap_after(iterations);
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
