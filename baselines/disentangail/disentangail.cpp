// DisentanGAIL as a harness Learner. Per training call (the reference trains after each
// collected trajectory of n agent steps with n discriminator, n MINE and n SAC updates):
//   1. `disc_updates_per_update` x M discriminator updates, each on fresh stacks of the agent
//      replay, the expert demonstrations and the two prior sets, followed by the statistics
//      networks' and the dual coefficient's steps (discriminator.cpp);
//   2. the adaptive expert-constraint rule on the round's mean MI estimate;
//   3. M SAC updates; the core asks for the rewards of every sampled batch, and they are
//      computed then from the current preprocessor mean and discriminator: never stored.
// Every stack the discriminator reads ends at an observation that followed an action (t >= 1),
// as the reference's buffers hold post-step frames; reward r_t judges the stack ending at
// o_{t+1}. Frame stacks repeat the episode's first frame before t = 0 (the shared replay's
// convention, applied to expert, prior and agent data alike; the reference pads with black).
#include "baselines/disentangail/disentangail.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/sac/sac_core.hpp"
#include "baselines/disentangail/discriminator.hpp"
#include "baselines/disentangail/learner.hpp"

namespace sb::baselines::disentangail {

namespace fs = std::filesystem;
using json = nlohmann::json;

// The reference's learner (training_notebook.ipynb): SAC 256-256, lr 1e-3, batch 256,
// gamma 0.99, polyak 0.995, entropy coefficient from 0.2 toward -|A|, a 10,000-transition
// buffer, 5000 random steps, training from 512 steps, one-step TD.
agents::sac::SacConfig default_state_sac() {
  agents::sac::SacConfig c;
  c.input = "state";
  c.hidden = {256, 256};
  c.actor_lr = c.critic_lr = c.alpha_lr = 1e-3;
  c.gamma = 0.99;
  c.tau = 0.005;
  c.initial_alpha = 0.2;
  c.n_step = 1;
  c.batch_size = 256;
  c.replay_capacity = 10000;
  c.random_steps = 5000;
  c.update_after = 512;
  return c;
}

// The image learner: the core's DrQ-v2-style pixel SAC as it comes.
agents::sac::SacConfig default_pixel_sac() {
  agents::sac::SacConfig c;
  c.input = "pixels";
  return c;
}

LearnerConfig parse_learner_config(const json& j) {
  LearnerConfig c;
  c.learner = j.at("learner").get<std::string>();
  if (c.learner != "state" && c.learner != "pixels")
    throw std::invalid_argument("agent.learner must be state or pixels (got '" + c.learner + "')");
  const std::string section = c.learner == "state" ? "sac_state" : "sac_pixels";
  c.sac = agents::sac::SacConfig::from_json(j.at(section));
  if (c.sac.input != c.learner) throw std::invalid_argument("agent." + section + ".input must be " + c.learner);
  c.disc = parse_discriminator(j.at("discriminator"));
  c.disc_updates_per_update = j.at("disc_updates_per_update").get<double>();
  if (!(c.disc_updates_per_update > 0.0)) throw std::invalid_argument("agent.disc_updates_per_update must be > 0");
  return c;
}

json default_agent_config() {
  return {{"learner", "state"},
          {"sac_state", default_state_sac().to_json()},
          {"sac_pixels", default_pixel_sac().to_json()},
          {"discriminator", to_json(DiscriminatorConfig{})},
          {"disc_updates_per_update", 1.0}};
}

namespace {

// A dataset as a replay of its episodes (frames once, stacks assembled on reading).
std::unique_ptr<agents::sac::Replay> dataset_replay(const fs::path& file, int image_size, int proprio_dims, int stack) {
  const agents::Dataset ds = agents::read_dataset(file);
  if (ds.image_size != image_size)
    throw agents::DatasetError("dataset '" + file.string() + "' has " + std::to_string(ds.image_size) + "-pixel images, the run uses " +
                               std::to_string(image_size));
  long observations = 0;
  for (const auto& ep : ds.episodes) observations += static_cast<long>(ep.actions.size());
  if (observations < 2) throw agents::DatasetError("dataset '" + file.string() + "' holds no transitions");
  return agents::sac::replay_of_dataset(ds, {.image_size = image_size, .proprio_dims = proprio_dims, .max_stack = stack});
}

}  // namespace

DisentanGail::DisentanGail(const agents::LearnerContext& ctx)
    : cfg_(parse_learner_config(ctx.config)), image_size_(ctx.env.image_size), proprio_dims_(ctx.env.proprio_size), disc_(cfg_.disc, image_size_) {
  agents::sac::CoreSpec spec;
  spec.action_dims = sim::kMotorDims;
  spec.proprio_dims = proprio_dims_;
  spec.image_size = image_size_;  // the discriminator reads the agent's frames even with a state learner
  spec.max_stack = std::max(cfg_.disc.stack, cfg_.sac.input == "pixels" ? cfg_.sac.frame_stack : 1);
  core_ = std::make_unique<agents::sac::SacCore>(cfg_.sac, spec, ctx.seed);
  const long capacity = core_->replay().spec().capacity;
  cache_latents_ = torch::zeros({capacity, disc_.pre->frame_dims});
  cache_pos_ = torch::full({capacity}, -1L, torch::kInt64);
  cache_version_ = torch::full({capacity}, -1L, torch::kInt64);
  // Evaluation alone (an imported policy) needs no data; training checks for it.
  const int stack = cfg_.disc.stack;
  if (!ctx.data.expert_demos.empty()) expert_ = dataset_replay(ctx.data.expert_demos, image_size_, proprio_dims_, stack);
  if (!ctx.data.prior_expert_view.empty()) prior_expert_ = dataset_replay(ctx.data.prior_expert_view, image_size_, proprio_dims_, stack);
  if (!ctx.data.prior_agent_view.empty()) prior_agent_ = dataset_replay(ctx.data.prior_agent_view, image_size_, proprio_dims_, stack);
}

DisentanGail::~DisentanGail() = default;

void DisentanGail::begin_episode(const sim::Observation& first, bool eval) { core_->begin_episode(first, eval); }
sim::Action DisentanGail::act(const sim::Observation& obs, bool deterministic) { return core_->act(obs, deterministic); }
void DisentanGail::observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) { core_->observe(obs, action, step); }

torch::Tensor DisentanGail::sample_stacks(disentangail::Source source, int batch) {
  const agents::sac::Replay* replay = nullptr;
  switch (source) {
    case Source::kAgent: replay = &core_->replay(); break;
    case Source::kExpert: replay = expert_.get(); break;
    case Source::kPriorAgent: replay = prior_agent_.get(); break;
    case Source::kPriorExpert: replay = prior_expert_.get(); break;
  }
  return replay->frames(replay->sample_positions(batch, core_->rng(), /*min_step=*/1), cfg_.disc.stack);
}

torch::Tensor DisentanGail::stack_frame_positions(const torch::Tensor& pos) const {
  // The replay's stacking rule (replay.cpp frames()): frame k of S, oldest first, sits
  // min(S-1-k, t) observations back. Positions read here always hold their whole history.
  const int S = cfg_.disc.stack;
  const torch::Tensor t = core_->replay().steps_in_episode(pos);
  const torch::Tensor back = torch::arange(S - 1, -1, -1, torch::kInt64).unsqueeze(0);  // [1, S]: S-1, ..., 0
  return pos.unsqueeze(1) - torch::minimum(back, t.unsqueeze(1));                         // [B, S]
}

torch::Tensor DisentanGail::agent_latents(const torch::Tensor& pos) {
  const long capacity = cache_pos_.size(0);
  const torch::Tensor frame_pos = stack_frame_positions(pos).flatten();
  const torch::Tensor slots = frame_pos.remainder(capacity);
  const torch::Tensor fresh = cache_pos_.index_select(0, slots).eq(frame_pos) & cache_version_.index_select(0, slots).eq(disc_.version());
  const torch::Tensor stale = std::get<0>(torch::_unique(frame_pos.masked_select(fresh.logical_not())));
  if (stale.numel() > 0) {
    const torch::Tensor frames = core_->replay().frames(stale, 1);
    const torch::Tensor latents = disc_.mean_latents(frames);  // [M, frame_dims]
    const torch::Tensor stale_slots = stale.remainder(capacity);
    cache_latents_.index_copy_(0, stale_slots, latents);
    cache_pos_.index_copy_(0, stale_slots, stale);
    cache_version_.index_fill_(0, stale_slots, disc_.version());
  }
  return cache_latents_.index_select(0, slots).view({pos.size(0), -1});
}

torch::Tensor DisentanGail::batch_rewards(const agents::sac::ReplayBatch& b) {
  // Column i: the transition o_{t+i} -> o_{t+i+1}, judged on the stack ending at o_{t+i+1}.
  const torch::Tensor next = b.pos.narrow(1, 1, b.n).contiguous().flatten();
  return disc_.reward_from_latents(agent_latents(next)).view({b.size(), b.n});
}

agents::Scalars DisentanGail::train(int updates, const agents::TrainProgress&) {
  if (!expert_ || !prior_expert_ || !prior_agent_)
    throw agents::DatasetError("disentangail needs expert demonstrations and prior data from both views");
  if (!core_->ready() || updates <= 0) return {};
  agents::Scalars sums;
  auto add = [&](const std::map<std::string, double>& s) {
    for (const auto& [k, v] : s) sums[k] += v;
  };
  const StackSampler sampler = [this](Source s, int n) { return sample_stacks(s, n); };
  const int d_updates = std::max(1, static_cast<int>(std::lround(updates * cfg_.disc_updates_per_update)));
  const auto t0 = std::chrono::steady_clock::now();
  for (int u = 0; u < d_updates; ++u) {
    StackBatches batches;
    batches.agent = sample_stacks(Source::kAgent, cfg_.disc.agent_batch);
    batches.expert = sample_stacks(Source::kExpert, cfg_.disc.expert_batch);
    if (cfg_.disc.negative_priors || cfg_.disc.prior_mi_coef > 0.0) {
      batches.prior_agent = sample_stacks(Source::kPriorAgent, cfg_.disc.agent_batch);
      batches.prior_expert = sample_stacks(Source::kPriorExpert, cfg_.disc.expert_batch);
    }
    add(disc_.update(batches, sampler));
  }
  agents::Scalars out;
  for (const auto& [k, v] : sums) out[k] = v / d_updates;
  if (out.count("mi")) disc_.adapt_mi_coef(out["mi"]);
  out["mi_coef"] = disc_.mi_coef();  // after this round's rule
  const auto t1 = std::chrono::steady_clock::now();
  out["disc_ms"] = std::chrono::duration<double, std::milli>(t1 - t0).count() / d_updates;  // per discriminator update

  agents::Scalars sac_sums;
  const agents::sac::RewardFn reward = [this](const agents::sac::ReplayBatch& b) { return batch_rewards(b); };
  for (int u = 0; u < updates; ++u)
    for (const auto& [k, v] : core_->update(reward)) sac_sums[k] += v;
  for (const auto& [k, v] : sac_sums) out[k] = v / updates;
  out["sac_ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count() / updates;  // rewards included
  return out;
}

void DisentanGail::save(const fs::path& dir) const {
  core_->save(dir);  // SAC nets, optimisers, replay, its RNG and LibTorch's generator
  disc_.save(dir);
  // The latent cache is derived data (rebuilt on demand), so it is not saved.
}

void DisentanGail::load(const fs::path& dir) {
  core_->load(dir);
  disc_.load(dir);
  cache_pos_.fill_(-1);
}

void DisentanGail::export_policy(const fs::path& file) const { core_->export_policy(file); }
void DisentanGail::import_policy(const fs::path& file) { core_->import_policy(file); }

}  // namespace sb::baselines::disentangail

namespace sb::baselines {

agents::MethodInfo disentangail_method() {
  using json = nlohmann::json;
  agents::MethodInfo m;
  m.name = "disentangail";
  m.summary =
      "DisentanGAIL: Gaussian per-frame preprocessor on 4-frame stacks, spectrally normalised discriminator, MINE expert (adaptive) and "
      "prior (dual) MI constraints, mixed reward; agent.learner=state (default) is a privileged state learner (SAC on proprio), "
      "agent.learner=pixels the image SAC; fixed camera";
  m.needs = {.images = true, .active_camera = false};
  m.needs_expert_demos = true;
  m.needs_prior_data = true;
  m.privileged = [](const nlohmann::json& agent) { return agent.value("learner", "state") == "state"; };
  m.defaults = [] {
    // One training call per 1000-step episode with one update per agent step in it: the
    // reference's n D / MI / SAC updates after each n-step trajectory.
    return json{{"run", {{"train_every", 1000}, {"updates_per_train", 500}}}, {"agent", disentangail::default_agent_config()}};
  };
  m.make = [](const agents::LearnerContext& ctx) { return std::make_unique<disentangail::DisentanGail>(ctx); };
  return m;
}

}  // namespace sb::baselines
