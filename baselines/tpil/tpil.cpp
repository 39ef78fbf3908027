// TPIL (Stadie, Abbeel, Sutskever 2017, "Third-Person Imitation Learning"; algorithms.md 7).
//
// A discriminator over frame pairs 3 frames apart learns expert-vs-novice with a domain head
// behind a gradient-reversal layer, so that its features cannot tell the expert's view from
// the agent's; the reference rewards the policy with P(expert | o_t, o_t+3), this port by
// default with the logit of it on the pair ending at the frame each action led to, and a
// gradient penalty on D (TpilConfig says why). Three data sources, as in
// the reference (its cyberpunk_trainer):
//   expert success: the expert demos (expert view)             class expert, domain expert
//   novice:         the agent's own recent episodes (its view)  class novice, domain agent
//   expert failure: random-policy episodes from the expert view class novice, domain expert
// Without the failure set the domain label would equal the class label and domain confusion
// would erase exactly what the class head needs.
//
// Learner choice (stated here and in the README): the reference trains with TRPO on state; the
// benchmark's agent sees only 64x64 images from its own fixed camera, so the policy learner
// here is the shared off-policy SAC from pixels (agents/sac/sac_core: frame stack, DrQ
// random shift, twin critics, n-step TD). Off-policy means the reward may not be stored: it is
// recomputed from the current discriminator every time a batch is sampled, and the "on-policy
// novice" set is the newest `novice_window` observations of the agent's replay.
// One discriminator step (batch split equally over the three sources) every `disc_every` SAC
// updates; the reference's 2 epochs per TRPO iteration has no off-policy counterpart.
#include "baselines/tpil/tpil.hpp"

#include <tuple>

#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/sac/sac_core.hpp"
#include "baselines/common/heldout_demos.hpp"
#include "baselines/tpil/tpil_discriminator.hpp"

namespace sb::baselines {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace tpil;

struct TpilConfig {
  DiscriminatorConfig disc;
  double disc_lr = 1e-3;
  int disc_batch_size = 32;    // pairs per discriminator step, split over the three sources
  int disc_every = 1;          // SAC updates per discriminator step
  int offset = 3;              // the pair's second frame: o_t+offset
  long novice_window = 5000;   // the agent's newest observations that count as "on-policy"
  // Departures from the reference, each fixing what an off-policy SAC learner needs (the
  // reference's TRPO standardises advantages and rolls out on-policy): the reference is
  // reward = prob, reward_frames = future, discriminator.gp_lambda = 0 (pair_reward and
  // transition_rewards in tpil_discriminator.hpp say what each means).
  std::string reward = "logit";
  std::string reward_frames = "past";
  double gp_lambda = 10.0;     // WGAN-GP on the class logit between expert and agent pairs (DAC's lambda)
  // Demo episodes kept out of D's training (the last ones of the file): each D step also logs
  // D's mean class logit on a fixed sample of their pairs (disc_heldout_logit) beside the same on
  // training demos (disc_train_demo_logit) and the agent's pairs of its batch (disc_agent_logit).
  int heldout_demos = 0;

  static TpilConfig from_json(const json& j) {
    TpilConfig c;
    const json& d = j.at("discriminator");
    c.disc.filters = d.at("filters");
    c.disc.features = d.at("features");
    c.disc.hidden = d.at("hidden").get<std::vector<int>>();
    c.disc.reversal = d.at("reversal");
    c.disc.domain_weight = d.at("domain_weight");
    c.disc_lr = d.at("lr");
    c.disc_batch_size = d.at("batch_size");
    c.disc_every = j.at("disc_every");
    c.offset = j.at("offset");
    c.novice_window = j.at("novice_window");
    c.reward = j.value("reward", c.reward);
    c.reward_frames = j.value("reward_frames", c.reward_frames);
    c.gp_lambda = d.value("gp_lambda", c.gp_lambda);
    c.heldout_demos = j.value("heldout_demos", c.heldout_demos);
    if (c.heldout_demos < 0) throw std::invalid_argument("config key 'agent.heldout_demos' must be >= 0");
    if (c.reward != "prob" && c.reward != "logit" && c.reward != "neg_log_novice")
      throw std::invalid_argument("config key 'agent.reward' must be prob, logit or neg_log_novice");
    if (c.reward_frames != "future" && c.reward_frames != "past") throw std::invalid_argument("config key 'agent.reward_frames' must be future or past");
    if (!(c.gp_lambda >= 0)) throw std::invalid_argument("config key 'agent.discriminator.gp_lambda' must be >= 0");
    if (c.disc_batch_size < 3) throw std::invalid_argument("tpil: discriminator.batch_size must be at least 3 (one pair per source)");
    if (c.disc_every < 1 || c.offset < 1 || c.novice_window < 1) throw std::invalid_argument("tpil: disc_every, offset and novice_window must be positive");
    return c;
  }
  json to_json() const {
    return {{"discriminator",
             {{"filters", disc.filters},
              {"features", disc.features},
              {"hidden", disc.hidden},
              {"reversal", disc.reversal},
              {"domain_weight", disc.domain_weight},
              {"lr", disc_lr},
              {"batch_size", disc_batch_size},
              {"gp_lambda", gp_lambda}}},
            {"disc_every", disc_every},
            {"offset", offset},
            {"novice_window", novice_window},
            {"reward", reward},
            {"reward_frames", reward_frames},
            {"heldout_demos", heldout_demos}};
  }
};

// A dataset's episodes in a frame-once replay (for pairs; never sampled as transitions); `file`
// names the dataset in errors.
std::unique_ptr<agents::sac::Replay> frames_replay(const agents::Dataset& ds, const fs::path& file, const agents::EnvSpec& env, int max_stack) {
  try {
    return agents::sac::replay_of_dataset(ds, {.image_size = env.image_size, .proprio_dims = env.proprio_size, .action_dims = 6, .max_stack = max_stack});
  } catch (const std::invalid_argument& e) {
    throw agents::DatasetError("'" + file.string() + "' does not fit this env: " + e.what());
  }
}
std::unique_ptr<agents::sac::Replay> load_frames(const fs::path& file, const agents::EnvSpec& env, int max_stack) {
  return frames_replay(agents::read_dataset(file), file, env, max_stack);
}

constexpr int kProbePairs = 64;  // per held-out probe set

class Tpil final : public agents::Learner {
 public:
  explicit Tpil(const agents::LearnerContext& ctx)
      : cfg_(TpilConfig::from_json(ctx.config)),
        core_(agents::sac::SacConfig::from_json(ctx.config.at("sac")),
              {.action_dims = ctx.env.motor_dims, .proprio_dims = ctx.env.proprio_size, .image_size = ctx.env.image_size, .max_stack = cfg_.offset + 1},
              ctx.seed),
        disc_(cfg_.disc, ctx.env.image_size),
        disc_opt_(disc_->parameters(), torch::optim::AdamOptions(cfg_.disc_lr)) {
    // Evaluation alone needs no data; train() refuses to run without it.
    if (!ctx.data.expert_demos.empty()) load_expert(ctx.data.expert_demos, ctx.env);
    if (!ctx.data.prior_expert_view.empty()) failure_ = load_frames(ctx.data.prior_expert_view, ctx.env, cfg_.offset + 1);
  }

  void begin_episode(const sim::Observation& first, bool eval) override {
    core_.begin_episode(first, eval);
    recording_start_ = !eval;
  }
  sim::Action act(const sim::Observation& obs, bool deterministic) override { return core_.act(obs, deterministic); }
  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) override {
    core_.observe(obs, action, step);
    // The core's replay gains the episode's first observation with its first transition.
    recorded_ += recording_start_ ? 2 : 1;
    recording_start_ = false;
  }

  agents::Scalars train(int updates, const agents::TrainProgress&) override {
    if (!expert_ || !failure_) throw agents::DatasetError("tpil needs expert demonstrations and expert-view random-policy data");
    if (!core_.ready()) return {};
    check_recorded();
    agents::Scalars sum;
    agents::Scalars d_sum;
    int d_steps = 0;
    for (int u = 0; u < updates; ++u) {
      if (sac_updates_ % cfg_.disc_every == 0) {
        add(d_sum, train_discriminator());
        ++d_steps;
      }
      ++sac_updates_;
      const agents::sac::ReplayBatch batch = core_.sample();
      add(sum, core_.update(batch, [&](const agents::sac::ReplayBatch& b) { return transition_rewards(disc_, core_.replay(), b, cfg_.offset, cfg_.reward, cfg_.reward_frames); }));
    }
    for (auto& [k, v] : sum) v /= updates;
    // Every call reports the same keys (train.csv's header comes from the first row): a call
    // without a discriminator step repeats the last one's numbers (D has not changed since).
    if (d_steps > 0) {
      for (auto& [k, v] : d_sum) v /= d_steps;
      last_d_ = d_sum;
    }
    sum.insert(last_d_.begin(), last_d_.end());
    return sum;
  }

  void save(const fs::path& dir) const override {
    core_.save(dir);
    agents::nn::save_atomic(disc_, dir / "tpil_disc.pt");
    agents::nn::save_atomic(disc_opt_, dir / "tpil_disc_opt.pt");
    agents::nn::save_tensors(dir / "tpil_state.pt",
                             {{"counters", torch::tensor({recorded_, sac_updates_, recording_start_ ? 1L : 0L}, torch::kInt64)}});
  }
  void load(const fs::path& dir) override {
    core_.load(dir);  // also restores the shared RNG and LibTorch's
    torch::load(disc_, (dir / "tpil_disc.pt").string());
    torch::load(disc_opt_, (dir / "tpil_disc_opt.pt").string());
    const torch::Tensor c = agents::nn::load_tensors(dir / "tpil_state.pt", {"counters"})["counters"];
    recorded_ = c[0].item<long>();
    sac_updates_ = c[1].item<long>();
    recording_start_ = c[2].item<long>() != 0;
  }
  void export_policy(const fs::path& file) const override { core_.export_policy(file); }
  void import_policy(const fs::path& file) override { core_.import_policy(file); }

 private:
  static void add(agents::Scalars& sum, const agents::Scalars& s) {
    for (const auto& [k, v] : s) sum[k] += v;
  }

  void load_expert(const fs::path& file, const agents::EnvSpec& env) {
    agents::Dataset ds = agents::read_dataset(file);
    const int held = cfg_.heldout_demos;
    if (held == 0) {
      expert_ = frames_replay(ds, file, env, cfg_.offset + 1);
      return;
    }
    heldout_ = frames_replay(common::split_heldout_demos(ds, held), file, env, cfg_.offset + 1);
    expert_ = frames_replay(ds, file, env, cfg_.offset + 1);
    std::tie(heldout_pos_, train_demo_pos_) = common::heldout_probe_positions(*heldout_, *expert_, kProbePairs);
  }

  // D's mean class logit on a set of pairs (no graph).
  double mean_logit(const agents::sac::Replay& replay, const torch::Tensor& pos) {
    const auto [t, k] = pairs_at(replay, pos, cfg_.offset, cfg_.reward_frames);
    return disc_->pair_reward(t, k, "logit").mean().item<double>();
  }

  // `recorded_` mirrors the replay's logical end (the core does not expose it); while the ring
  // has not wrapped the two must agree.
  void check_recorded() const {
    const agents::sac::Replay& r = core_.replay();
    if (r.size() < r.spec().capacity && r.size() != recorded_)
      throw std::logic_error("tpil: lost track of the replay's newest observation");
  }

  // Positions of the agent's newest observations with t >= 1 (reset frames are never scored).
  torch::Tensor recent_positions(int count) {
    const agents::sac::Replay& r = core_.replay();
    const long window = std::min({cfg_.novice_window, r.size(), recorded_});
    torch::Tensor pos = torch::empty({count}, torch::kInt64);
    for (int b = 0; b < count; ++b) pos[b] = recorded_ - 1 - static_cast<long>(core_.rng().uniform() * window);
    // A reset frame moves to its successor, which every stored episode has.
    return pos + r.steps_in_episode(pos).eq(0).to(torch::kInt64);
  }

  agents::Scalars train_discriminator() {
    const int n = cfg_.disc_batch_size;
    const int n_expert = (n + 2) / 3, n_novice = (n + 1) / 3, n_failure = n / 3;
    const auto [e_t, e_k] = pairs_at(*expert_, expert_->sample_positions(n_expert, core_.rng(), 1), cfg_.offset, cfg_.reward_frames);
    const auto [p_t, p_k] = pairs_at(core_.replay(), recent_positions(n_novice), cfg_.offset, cfg_.reward_frames);
    const auto [f_t, f_k] = pairs_at(*failure_, failure_->sample_positions(n_failure, core_.rng(), 1), cfg_.offset, cfg_.reward_frames);
    auto labels = [](std::initializer_list<std::pair<int, long>> parts) {
      std::vector<torch::Tensor> out;
      for (auto [count, label] : parts) out.push_back(torch::full({count}, label, torch::kInt64));
      return torch::cat(out);
    };
    const PairBatch batch{torch::cat({e_t, p_t, f_t}), torch::cat({e_k, p_k, f_k}),
                          labels({{n_expert, kExpert}, {n_novice, kNovice}, {n_failure, kNovice}}),
                          labels({{n_expert, kExpert}, {n_novice, kAgentDomain}, {n_failure, kExpert}})};
    const DiscriminatorLoss loss = discriminator_loss(disc_, batch);
    torch::Tensor gp = torch::zeros({});
    if (cfg_.gp_lambda > 0) {  // between expert and agent pairs, as many of each
      const long m = std::min(n_expert, n_novice);
      gp = class_gradient_penalty(disc_, e_t.narrow(0, 0, m), e_k.narrow(0, 0, m), p_t.narrow(0, 0, m), p_k.narrow(0, 0, m), cfg_.gp_lambda);
    }
    // What D says about each source (from the batch it trains on, before the step).
    agents::Scalars probe;
    if (heldout_) {
      probe = {{"disc_heldout_logit", mean_logit(*heldout_, heldout_pos_)},
               {"disc_train_demo_logit", mean_logit(*expert_, train_demo_pos_)},
               {"disc_agent_logit", disc_->pair_reward(p_t, p_k, "logit").mean().item<double>()}};
    }
    disc_opt_.zero_grad();
    (loss.total + gp).backward();
    disc_opt_.step();
    const torch::Tensor p = torch::softmax(loss.class_logits, 1).select(1, kExpert);
    agents::Scalars out = {{"d_loss", loss.total.item<double>()},
            {"d_gp", gp.item<double>()},
            {"d_class_ce", loss.class_ce.item<double>()},
            {"d_domain_ce", loss.domain_ce.item<double>()},
            {"d_class_acc", loss.class_accuracy},
            {"d_domain_acc", loss.domain_accuracy},
            {"d_p_expert", p.narrow(0, 0, n_expert).mean().item<double>()},
            {"d_p_novice", p.narrow(0, n_expert, n_novice).mean().item<double>()},
            {"d_p_failure", p.narrow(0, n_expert + n_novice, n_failure).mean().item<double>()}};
    out.insert(probe.begin(), probe.end());
    return out;
  }

  TpilConfig cfg_;
  agents::sac::SacCore core_;
  FramePairDiscriminator disc_;
  torch::optim::Adam disc_opt_;
  std::unique_ptr<agents::sac::Replay> expert_, failure_;  // expert success, expert-view random policy
  std::unique_ptr<agents::sac::Replay> heldout_;           // heldout_demos > 0: the demos D never trains on
  torch::Tensor heldout_pos_, train_demo_pos_;             // the probe's fixed samples
  long recorded_ = 0;           // observations the core's replay has received
  bool recording_start_ = false;
  long sac_updates_ = 0;        // schedules disc_every
  agents::Scalars last_d_;      // the latest discriminator step's numbers
};

}  // namespace

agents::MethodInfo tpil_method() {
  agents::MethodInfo m;
  m.name = "tpil";
  m.summary = "TPIL: frame-pair domain-confusion discriminator (gradient reversal, GP), logit reward on past pairs; SAC from pixels, fixed camera";
  m.needs = {.images = true, .active_camera = false};
  m.needs_expert_demos = true;
  m.needs_prior_data = true;
  m.defaults = [] {
    const TpilConfig defaults;  // a named object: GCC 12 warns (falsely) on a temporary's members here
    json agent = defaults.to_json();
    agent["sac"] = agents::sac::SacConfig{}.to_json();
    // DrQ-v2's schedule: one update every 2 agent steps (4 env steps at action repeat 2).
    return json{{"run", {{"train_every", 4}, {"updates_per_train", 1}}}, {"agent", agent}};
  };
  m.make = [](const agents::LearnerContext& ctx) { return std::make_unique<Tpil>(ctx); };
  return m;
}

}  // namespace sb::baselines
