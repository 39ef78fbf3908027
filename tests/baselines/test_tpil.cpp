// TPIL: the gradient-reversal layer, the frame-pair discriminator and the method's reward.
#include <gtest/gtest.h>
#include <unistd.h>

#include <torch/torch.h>

#include <filesystem>

#include "agents/sac/replay.hpp"
#include "baselines/tpil/tpil_discriminator.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "tests/learner_checks.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sb;
using namespace sb::baselines::tpil;

torch::Tensor random_frames(long n, int size) { return torch::randint(0, 256, {n, size, size, 3}, torch::kUInt8); }

std::vector<torch::Tensor> trunk_params(FramePairDiscriminator& d) {
  std::vector<torch::Tensor> out;
  for (auto* m : {static_cast<torch::nn::Module*>(d->conv1.get()), static_cast<torch::nn::Module*>(d->conv2.get()),
                  static_cast<torch::nn::Module*>(d->feature.get())})
    for (const auto& p : m->parameters()) out.push_back(p);
  return out;
}

// Gradients of `loss` with respect to `params`, leaving .grad untouched.
std::vector<torch::Tensor> grad(const torch::Tensor& loss, const std::vector<torch::Tensor>& params) {
  auto g = torch::autograd::grad({loss}, params, {}, /*retain_graph=*/true, /*create_graph=*/false, /*allow_unused=*/true);
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g[i].defined()) g[i] = torch::zeros_like(params[i]);
  return g;
}

void expect_close(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b, double scale, const char* what) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(std::string(what) + " parameter " + std::to_string(i));
    EXPECT_GT(b[i].abs().max().item<double>(), 0.0);  // the comparison is not between zeros
    EXPECT_TRUE(torch::allclose(a[i], scale * b[i], 1e-5, 1e-9)) << (a[i] - scale * b[i]).abs().max().item<double>();
  }
}

struct TpilDiscriminatorTest : ::testing::Test {
  void SetUp() override { torch::manual_seed(7); }
  DiscriminatorConfig cfg;
};

}  // namespace

TEST_F(TpilDiscriminatorTest, GradientReversalIsIdentityForwardAndMinusLambdaBackward) {
  const torch::Tensor x = torch::randn({4, 3}).set_requires_grad(true);
  const torch::Tensor y = reverse_gradient(x, 0.3);
  EXPECT_TRUE(torch::equal(y, x));
  const torch::Tensor upstream = torch::randn({4, 3});
  (y * upstream).sum().backward();
  EXPECT_TRUE(torch::allclose(x.grad(), -0.3 * upstream));
}

TEST_F(TpilDiscriminatorTest, ReversalFlipsExactlyTheTrunksDomainGradient) {
  FramePairDiscriminator d(cfg, 64);
  const long b = 8;
  const torch::Tensor o_t = random_frames(b, 64), o_tk = random_frames(b, 64);
  const torch::Tensor classes = torch::randint(0, 2, {b}, torch::kLong), domains = torch::randint(0, 2, {b}, torch::kLong);
  const auto trunk = trunk_params(d);
  const auto domain_head = d->domain_head->parameters();
  const auto class_head = d->class_head->parameters();

  // Domain loss through the layer as trained (lambda = cfg.reversal) ...
  const DiscriminatorOutput out = d->forward(o_t, o_tk);
  const torch::Tensor domain_rev = torch::cross_entropy_loss(out.domain_logits, domains);
  const torch::Tensor class_ce = torch::cross_entropy_loss(out.class_logits, classes);
  // ... and the same network composed by hand without the reversal.
  const torch::Tensor f_t = d->encode(o_t), f_tk = d->encode(o_tk);
  const torch::Tensor domain_plain = torch::cross_entropy_loss(d->domain_head->forward(f_t), domains);
  const torch::Tensor class_plain = torch::cross_entropy_loss(d->class_head->forward(torch::cat({f_t, f_tk}, 1)), classes);
  EXPECT_NEAR(domain_rev.item<double>(), domain_plain.item<double>(), 1e-6);  // identity forward

  // Trunk: exactly -lambda times; domain head: unchanged; class head: untouched by the domain loss.
  expect_close(grad(domain_rev, trunk), grad(domain_plain, trunk), -cfg.reversal, "trunk, domain loss");
  expect_close(grad(domain_rev, domain_head), grad(domain_plain, domain_head), 1.0, "domain head");
  for (const auto& g : grad(domain_rev, class_head)) EXPECT_EQ(g.abs().max().item<double>(), 0.0);
  // The class loss reaches the trunk with its own sign.
  expect_close(grad(class_ce, trunk), grad(class_plain, trunk), 1.0, "trunk, class loss");

  // The training loss is class CE + w * domain CE, and its trunk gradient decomposes that way.
  const DiscriminatorLoss loss = discriminator_loss(d, {o_t, o_tk, classes, domains});
  EXPECT_NEAR(loss.total.item<double>(), class_ce.item<double>() + cfg.domain_weight * domain_rev.item<double>(), 1e-6);
  const auto total = grad(loss.total, trunk), gc = grad(class_plain, trunk), gd = grad(domain_plain, trunk);
  for (std::size_t i = 0; i < total.size(); ++i)
    EXPECT_TRUE(torch::allclose(total[i], gc[i] - cfg.domain_weight * cfg.reversal * gd[i], 1e-4, 1e-9)) << i;

  // Only f(o_t) feeds the domain head: its trunk gradient ignores o_t+k.
  const DiscriminatorOutput other = d->forward(o_t, random_frames(b, 64));
  expect_close(grad(torch::cross_entropy_loss(other.domain_logits, domains), trunk), grad(domain_rev, trunk), 1.0, "o_t+k independence");
}

TEST_F(TpilDiscriminatorTest, ShapesThroughTheNetwork) {
  for (int size : {64, 50}) {  // 50: the reference's reacher images (odd pooled sizes)
    SCOPED_TRACE(size);
    FramePairDiscriminator d(cfg, size);
    const torch::Tensor o = random_frames(5, size);
    EXPECT_EQ(d->encode(o).sizes(), (std::vector<long>{5, cfg.features}));
    const DiscriminatorOutput out = d->forward(o, random_frames(5, size));
    EXPECT_EQ(out.class_logits.sizes(), (std::vector<long>{5, 2}));
    EXPECT_EQ(out.domain_logits.sizes(), (std::vector<long>{5, 2}));
    EXPECT_EQ(d->expert_probability(o, o).sizes(), (std::vector<long>{5}));
  }
}

TEST_F(TpilDiscriminatorTest, RewardIsAProbabilityThatFollowsTheDiscriminator) {
  FramePairDiscriminator d(cfg, 64);
  torch::optim::Adam opt(d->parameters(), torch::optim::AdamOptions(1e-3));
  // Separable toy classes: bright pairs are "expert", dark ones "novice"; domains random.
  const long n = 16;
  const torch::Tensor bright = torch::randint(160, 256, {n, 64, 64, 3}, torch::kUInt8);
  const torch::Tensor dark = torch::randint(0, 96, {n, 64, 64, 3}, torch::kUInt8);
  PairBatch batch{torch::cat({bright, dark}), torch::cat({bright.flip(0), dark.flip(0)}),
                  torch::cat({torch::full({n}, kExpert, torch::kLong), torch::full({n}, kNovice, torch::kLong)}),
                  torch::randint(0, 2, {2 * n}, torch::kLong)};
  const torch::Tensor before = d->expert_probability(batch.frames_t, batch.frames_tk);
  EXPECT_GE(before.min().item<double>(), 0.0);
  EXPECT_LE(before.max().item<double>(), 1.0);
  for (int step = 0; step < 30; ++step) {
    const DiscriminatorLoss loss = discriminator_loss(d, batch);
    opt.zero_grad();
    loss.total.backward();
    opt.step();
  }
  const torch::Tensor after = d->expert_probability(batch.frames_t, batch.frames_tk);
  EXPECT_GE(after.min().item<double>(), 0.0);
  EXPECT_LE(after.max().item<double>(), 1.0);
  EXPECT_GT((after - before).abs().max().item<double>(), 1e-3);
  EXPECT_GT(after.narrow(0, 0, n).mean().item<double>(), 0.6);   // expert pairs
  EXPECT_LT(after.narrow(0, n, n).mean().item<double>(), 0.4);   // novice pairs
}

namespace {

sim::Observation frame_obs(int value, int size) {
  sim::Observation o;
  o.image.width = o.image.height = size;
  o.image.rgb.assign(static_cast<std::size_t>(size) * size * 3, static_cast<std::uint8_t>(value));
  return o;
}

}  // namespace

TEST_F(TpilDiscriminatorTest, TransitionRewardsScoreTheFrameEachActionLedTo) {
  // Two episodes whose frame k is filled with the value 10 * k (+ 100 in the second), so any
  // position can be read back from its pixels.
  const int size = 16;
  agents::sac::Replay replay({.capacity = 100, .image_size = size, .proprio_dims = 0, .action_dims = 6, .max_stack = 1});
  for (int e = 0; e < 2; ++e) {
    replay.start_episode(frame_obs(100 * e, size));
    for (int k = 1; k <= 6; ++k) replay.append(sim::Action{}, 0.0, frame_obs(100 * e + 10 * k, size), false);
  }
  sim::Rng rng(3);
  const agents::sac::ReplayBatch batch = replay.sample(32, 3, rng);
  FramePairDiscriminator d(cfg, size);
  const torch::Tensor r = transition_rewards(d, replay, batch, 3);
  ASSERT_EQ(r.sizes(), (std::vector<long>{32, 3}));
  EXPECT_GE(r.min().item<double>(), 0.0);
  EXPECT_LE(r.max().item<double>(), 1.0);
  for (int i = 0; i < 3; ++i) {
    // Column i: the pair (o_t+i+1, o_t+i+4), the second clipped at the episode's last frame.
    const torch::Tensor next = batch.at(i + 1).contiguous();
    const auto [o, o_k] = frame_pairs(replay, next, 3);
    EXPECT_TRUE(torch::allclose(r.select(1, i), d->expert_probability(o, o_k)));
    for (long b = 0; b < batch.size(); ++b) {
      const int first = o[b][0][0][0].item<int>(), second = o_k[b][0][0][0].item<int>();
      const int episode_last = first >= 100 ? 160 : 60;
      EXPECT_EQ(second, std::min(first + 30, episode_last));
    }
  }
  // The reward follows the discriminator as it is when the batch is scored.
  torch::optim::Adam opt(d->parameters(), torch::optim::AdamOptions(1e-2));
  const auto [o, o_k] = frame_pairs(replay, batch.at(1).contiguous(), 3);
  for (int step = 0; step < 20; ++step) {
    const DiscriminatorLoss loss = discriminator_loss(d, {o, o_k, torch::full({batch.size()}, kExpert, torch::kLong), torch::zeros({batch.size()}, torch::kLong)});
    opt.zero_grad();
    loss.total.backward();
    opt.step();
  }
  const torch::Tensor r2 = transition_rewards(d, replay, batch, 3);
  EXPECT_GT(r2.select(1, 0).mean().item<double>(), r.select(1, 0).mean().item<double>() + 0.05);
}

// The reward kinds are the same D read three ways: logit = log(p / (1 - p)), neg_log_novice =
// -log(1 - p), with p = P(expert).
TEST_F(TpilDiscriminatorTest, RewardKindsAreTheExpertProbabilityTransformed) {
  FramePairDiscriminator d(cfg, 16);
  {  // a D that is not at its near-0.5 init, so the transforms differ visibly
    torch::NoGradGuard no_grad;
    for (auto& p : d->parameters()) p.add_(torch::randn_like(p) * 0.03);
  }
  const torch::Tensor a = torch::randint(0, 256, {8, 16, 16, 3}, torch::kUInt8), b = torch::randint(0, 256, {8, 16, 16, 3}, torch::kUInt8);
  const torch::Tensor p = d->expert_probability(a, b).to(torch::kDouble);
  EXPECT_TRUE(torch::allclose(d->pair_reward(a, b, "prob").to(torch::kDouble), p));
  EXPECT_TRUE(torch::allclose(d->pair_reward(a, b, "logit").to(torch::kDouble), (p / (1 - p)).log(), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(d->pair_reward(a, b, "neg_log_novice").to(torch::kDouble), -(1 - p).log(), 1e-4, 1e-4));
  EXPECT_GT(p.std().item<double>(), 1e-3);  // and not saturated: 0 < p < 1 in float
  EXPECT_LT(p.max().item<double>(), 0.999);
  EXPECT_GT(p.min().item<double>(), 0.001);
  EXPECT_THROW(d->pair_reward(a, b, "sigmoid"), std::invalid_argument);
}

// Past pairs end at the frame the action led to: (o_t-3, o_t), the first repeating the
// episode's first frame before t = 0; future pairs start there.
TEST_F(TpilDiscriminatorTest, PastPairsEndAtTheFrameAndRepeatTheEpisodesFirstFrame) {
  const int size = 16;
  agents::sac::Replay replay({.capacity = 100, .image_size = size, .proprio_dims = 0, .action_dims = 6, .max_stack = 4});
  for (int e = 0; e < 2; ++e) {
    replay.start_episode(frame_obs(100 * e, size));
    for (int k = 1; k <= 6; ++k) replay.append(sim::Action{}, 0.0, frame_obs(100 * e + 10 * k, size), false);
  }
  const torch::Tensor pos = torch::arange(0, 14, torch::kInt64);
  const auto [first, last] = past_frame_pairs(replay, pos, 3);
  const auto [at, later] = pairs_at(replay, pos, 3, "future");
  for (long i = 0; i < pos.size(0); ++i) {
    const int frame = at[i][0][0][0].item<int>(), base = frame >= 100 ? 100 : 0;
    EXPECT_EQ(last[i][0][0][0].item<int>(), frame);
    EXPECT_EQ(first[i][0][0][0].item<int>(), std::max(frame - 30, base));
    EXPECT_EQ(later[i][0][0][0].item<int>(), std::min(frame + 30, base + 60));
  }
  EXPECT_THROW(pairs_at(replay, pos, 3, "sideways"), std::invalid_argument);
}

// The penalty is positive, trains the trunk, and is zero-weighted away at lambda 0.
TEST_F(TpilDiscriminatorTest, GradientPenaltyOnTheClassLogitTrainsTheTrunk) {
  FramePairDiscriminator d(cfg, 16);
  auto frames = [] { return torch::randint(0, 256, {6, 16, 16, 3}, torch::kUInt8); };
  const torch::Tensor gp = class_gradient_penalty(d, frames(), frames(), frames(), frames(), 10.0);
  EXPECT_GT(gp.item<double>(), 0.0);
  gp.backward();
  EXPECT_GT(d->conv1->weight.grad().abs().sum().item<double>(), 0.0);
  EXPECT_EQ(class_gradient_penalty(d, frames(), frames(), frames(), frames(), 0.0).item<double>(), 0.0);
}

struct TpilMethodTest : ::testing::Test {
  static inline fs::path dir, demos;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("sb-tpil-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    demos = dir / "random.h5";  // stands in for all three datasets
    test::record_random_demos("cheetah", demos);
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  static agents::DataPaths data() { return {demos, demos, demos}; }
};

// The reference's form (reward = P(expert) on future pairs, no penalty) keeps its reward in
// [0, 1]; the default (logit on past pairs, gradient penalty) logs a positive penalty.
TEST_F(TpilMethodTest, SmokeRunLogsDiscriminatorAndRewardInRange) {
  const std::vector<std::string> reference = {"agent.reward=prob", "agent.reward_frames=future", "agent.discriminator.gp_lambda=0"};
  for (const bool literal : {true, false}) {
    SCOPED_TRACE(literal ? "reference" : "default");
    bench::RunRequest req;
    req.config = bench::resolve_config(bench::find_method("tpil"), "cheetah", "d5a60e-20", 0, "smoke", literal ? reference : std::vector<std::string>{});
    req.dir = dir / (literal ? "run-reference" : "run");
    req.quiet = true;
    req.data = data();
    bench::run_training(req);
    const auto rows = bench::read_csv(req.dir / "train.csv");
    ASSERT_GE(rows.size(), 2u);
    const auto& header = rows[0];
    auto column = [&](const std::string& name) {
      const auto it = std::find(header.begin(), header.end(), name);
      EXPECT_NE(it, header.end()) << name;
      return static_cast<std::size_t>(it - header.begin());
    };
    for (std::size_t r = 1; r < rows.size(); ++r) {
      for (const char* key : {"d_loss", "d_class_ce", "d_domain_ce", "q_loss", "reward_mean", "d_gp"})
        EXPECT_TRUE(std::isfinite(std::stod(rows[r][column(key)]))) << key;
      const double reward = std::stod(rows[r][column("reward_mean")]), gp = std::stod(rows[r][column("d_gp")]);
      if (literal) {
        EXPECT_GE(reward, 0.0);
        EXPECT_LE(reward, 1.0);
        EXPECT_EQ(gp, 0.0);
      } else {
        EXPECT_GT(gp, 0.0);
      }
    }
    EXPECT_EQ(bench::read_json_file(req.dir / "status.json")["state"], "finished");
  }
}

TEST_F(TpilMethodTest, CheckpointRoundTripContinuesIdentically) {
  const nlohmann::json cfg = bench::resolve_config(bench::find_method("tpil"), "cheetah", "d5a60e-20", 0, "smoke", {});
  test::expect_checkpoint_round_trip(cfg, data(), dir / "ck");
}

// agent.heldout_demos: the last demo episodes stay out of D's training; every D step logs D's
// class logit on fixed pairs of them beside training demos' and the agent's (a function of the
// current D, so a resumed run logs what an uninterrupted one does); D keeps at least one demo.
TEST_F(TpilMethodTest, HeldOutDemosAreProbedAndResumeExactly) {
  const auto& method = bench::find_method("tpil");
  const nlohmann::json held = bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {"agent.heldout_demos=1"});
  {
    auto learner = bench::make_learner(held, data(), {});
    sim::Env env(bench::make_env_config(held, method.needs));
    for (int e = 0; e < 2; ++e) bench::collect_episode(*learner, env, e);
    const agents::Scalars s = learner->train(2, {200, 400});
    for (const char* key : {"disc_heldout_logit", "disc_train_demo_logit", "disc_agent_logit"}) {
      ASSERT_TRUE(s.count(key)) << key;
      EXPECT_TRUE(std::isfinite(s.at(key))) << key;
    }
    EXPECT_NE(s.at("disc_heldout_logit"), s.at("disc_train_demo_logit"));  // different pairs
  }
  test::expect_checkpoint_round_trip(held, data(), dir / "ck-heldout");
  {
    const nlohmann::json plain = bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {});
    auto learner = bench::make_learner(plain, data(), {});
    sim::Env env(bench::make_env_config(plain, method.needs));
    for (int e = 0; e < 2; ++e) bench::collect_episode(*learner, env, e);
    EXPECT_FALSE(learner->train(1, {200, 400}).count("disc_heldout_logit"));
  }
  for (const char* bad : {"agent.heldout_demos=2", "agent.heldout_demos=-1"})
    EXPECT_THROW(bench::make_learner(bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {bad}), data(), {}), std::invalid_argument) << bad;
}
