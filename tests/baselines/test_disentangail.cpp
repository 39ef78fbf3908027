// DisentanGAIL: spectral norm against an SVD, MINE on constructed variables, shapes through
// the preprocessor and discriminator, the coefficient rules (adaptive, dual, and the
// reference's crash cases: no expert constraint, unequal batch sizes), rewards recomputed
// from the current discriminator (through the latent cache), and a checkpoint round trip in
// both learner modes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "baselines/disentangail/discriminator.hpp"
#include "baselines/disentangail/learner.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "tests/learner_checks.hpp"

using namespace sb;
using namespace sb::baselines::disentangail;
namespace fs = std::filesystem;

namespace {

// Uniform-colour frame stacks [B, S, H, W, 3]: `level` +- `spread` per stack.
torch::Tensor flat_stacks(int batch, int stack, int size, double level, double spread) {
  const torch::Tensor v = (level + spread * (2 * torch::rand({batch, 1, 1, 1, 1}) - 1)).clamp(0, 255);
  return v.expand({batch, stack, size, size, 3}).to(torch::kUInt8).contiguous();
}

DiscriminatorConfig tiny_config() {
  DiscriminatorConfig c;
  c.pre_filters = {4, 4, 2};  // 16x16 -> 2x2x2 = 8 values: 4 mean, 4 std per frame
  c.hidden = {16, 16};
  c.mi_hidden = {16, 16};
  c.stack = 2;
  c.expert_batch = c.agent_batch = 32;
  return c;
}

}  // namespace

TEST(DisentangailSpectralNorm, LargestSingularValueIsOneAfterPowerIterations) {
  torch::manual_seed(1);
  SpectralLinear layer(64, 32);
  {
    torch::NoGradGuard no_grad;
    layer->weight.mul_(7.0);
  }
  const torch::Tensor x = torch::randn({4, 64});
  const torch::Tensor u0 = layer->u.clone();
  layer->forward(x, false);
  EXPECT_TRUE(torch::equal(layer->u, u0)) << "no power iteration outside training passes";
  const double before = torch::linalg::svdvals(layer->normalised_weight(false), c10::nullopt).max().item<double>();
  EXPECT_GT(before, 1.05) << "a random u underestimates sigma";
  for (int i = 0; i < 100; ++i) layer->forward(x, true);
  const double after = torch::linalg::svdvals(layer->normalised_weight(false), c10::nullopt).max().item<double>();
  EXPECT_NEAR(after, 1.0, 1e-3);
  // u is a buffer: it travels with the module's saved state.
  bool found = false;
  for (const auto& b : layer->named_buffers()) found = found || b.key() == "u";
  EXPECT_TRUE(found);
  const fs::path file = fs::temp_directory_path() / ("sb-dg-sn-" + std::to_string(::getpid()) + ".pt");
  torch::save(layer, file.string());
  SpectralLinear copy(64, 32);
  torch::load(copy, file.string());
  fs::remove(file);
  EXPECT_TRUE(torch::equal(copy->u, layer->u));
}

TEST(DisentangailMine, EstimateIsNearZeroForIndependentAndPositiveForIdenticalVariables) {
  torch::manual_seed(2);
  // x = (x0, noise): with `dependent`, x0 is the label itself (y = x0, a deterministic
  // function of x: I = H(y) = 1 bit for balanced labels); otherwise x0 is noise too.
  auto latents = [](long n, double label, bool dependent) {
    torch::Tensor x = torch::randn({n, 4});
    if (dependent) x.select(1, 0).fill_(label);
    return x;
  };
  auto estimate = [&](bool dependent) {
    StatisticsNet t(4, std::vector<int>{32, 32});
    torch::optim::Adam opt(t->parameters(), torch::optim::AdamOptions(3e-3));
    torch::Tensor ema = torch::ones({1});
    for (int i = 0; i < 400; ++i) {
      auto [loss, est] = mine_loss(t, mi_samples(latents(128, 0, dependent), latents(128, 1, dependent)), ema, 0.99);
      opt.zero_grad();
      loss.backward();
      opt.step();
    }
    torch::NoGradGuard no_grad;  // a fresh, large evaluation sample
    return dv_bound_bits(t, mi_samples(latents(4096, 0, dependent), latents(4096, 1, dependent))).item<double>();
  };
  const double independent = estimate(false), identical = estimate(true);
  EXPECT_LT(std::abs(independent), 0.05) << independent;
  EXPECT_GT(identical, 0.8) << identical;
  EXPECT_LE(identical, 1.0 + 0.05) << "a binary label carries at most one bit";
}

// `sensorbench mi`'s estimator on image pairs: a bright square at one of 16 positions in a,
// and in b the same position (b a function of a: I = H = 4 bits at most) or an independent
// one (I = 0). The held-out estimate separates the two and respects the bound.
TEST(DisentangailMine, PairedImageEstimateSeparatesMatchedFromIndependentPairs) {
  torch::manual_seed(5);
  const long n = 1200;
  auto squares = [&](const torch::Tensor& pos) {
    torch::Tensor img = torch::zeros({n, 32, 32, 3}, torch::kUInt8);
    for (long i = 0; i < n; ++i) {
      const long p = pos[i].item<long>(), r = (p / 4) * 8, c = (p % 4) * 8;
      img[i].slice(0, r, r + 8).slice(1, c, c + 8).fill_(255);
    }
    return img;
  };
  const torch::Tensor pa = torch::randint(16, {n}, torch::kLong), pb = torch::randint(16, {n}, torch::kLong);
  PairedMiOptions o;
  o.steps = 400;
  o.lr = 1e-3;
  const PairedMiEstimate matched = estimate_paired_mi(squares(pa), squares(pa), o);
  const PairedMiEstimate independent = estimate_paired_mi(squares(pa), squares(pb), o);
  EXPECT_EQ(matched.pairs, n);
  EXPECT_GT(matched.bits, 2.0) << matched.bits;
  EXPECT_LE(matched.bits, 4.0 + 0.2) << "16 equally likely positions carry at most 4 bits";
  EXPECT_LT(std::abs(independent.bits), 0.3) << independent.bits;
  EXPECT_THROW(estimate_paired_mi(squares(pa), squares(pa).slice(0, 0, 10), o), std::invalid_argument);
}

TEST(DisentangailNets, ShapesThroughPreprocessorAndDiscriminator) {
  torch::manual_seed(3);
  DiscriminatorConfig c;  // the paper's sizes at 64x64
  DisentanglingDiscriminator d(c, 64);
  EXPECT_EQ(d.pre->frame_dims, 32);  // 8x8x1 = 64 values: 32 means, 32 stds
  const torch::Tensor stacks = torch::randint(0, 256, {5, 4, 64, 64, 3}, torch::kUInt8);
  auto [mean, std] = d.pre->distribution(stacks.flatten(0, 1));
  EXPECT_EQ(mean.sizes(), (std::vector<long>{20, 32}));
  EXPECT_EQ(std.sizes(), (std::vector<long>{20, 32}));
  EXPECT_GE(std.min().item<double>(), 0.5 * std::exp(-1.0) - 1e-6);
  EXPECT_LE(std.max().item<double>(), 0.5 * std::exp(1.0) + 1e-6);
  const torch::Tensor lat = d.mean_latents(stacks);
  EXPECT_EQ(lat.sizes(), (std::vector<long>{5, 128}));
  // Frame order inside the stack matters (the stack is concatenated, not pooled).
  EXPECT_TRUE(torch::allclose(lat.narrow(1, 0, 32), mean.view({5, 4, 32}).select(1, 0)));
  const torch::Tensor p = d.probability(stacks), r = d.reward(stacks);
  EXPECT_EQ(r.sizes(), (std::vector<long>{5}));
  EXPECT_TRUE(torch::allclose(r, torch::log(p + 1e-7) - torch::log(1 - p + 1e-7), 1e-5, 1e-5));
  EXPECT_EQ(d.disc->layers.size(), 3u);
  EXPECT_EQ(d.disc->layers[0]->weight.sizes(), (std::vector<long>{32, 128}));
}

TEST(DisentangailNets, CoefficientRulesAndTheReferenceCrashCases) {
  torch::manual_seed(4);
  DiscriminatorConfig c = tiny_config();
  DisentanglingDiscriminator d(c, 16);
  d.adapt_mi_coef(1.0);
  EXPECT_DOUBLE_EQ(d.mi_coef(), 0.75);   // above max_mi 0.99: x1.5
  d.adapt_mi_coef(0.7);
  EXPECT_DOUBLE_EQ(d.mi_coef(), 0.75);   // between the thresholds: unchanged
  d.adapt_mi_coef(0.1);
  EXPECT_DOUBLE_EQ(d.mi_coef(), 0.5);    // below min_mi 0.495: /1.5
  for (int i = 0; i < 30; ++i) d.adapt_mi_coef(1.0);
  EXPECT_DOUBLE_EQ(d.mi_coef(), 5.0);    // clipped
  for (int i = 0; i < 60; ++i) d.adapt_mi_coef(0.0);
  EXPECT_DOUBLE_EQ(d.mi_coef(), 1e-4);

  // Dual prior coefficient: prior data whose views differ in colour carry domain information,
  // so the coefficient climbs from 1; identical prior views let it fall to its floor.
  for (bool views_differ : {true, false}) {
    SCOPED_TRACE(views_differ);
    DisentanglingDiscriminator dd(c, 16);
    const StackSampler sample = [&](Source s, int n) {
      const bool expert_side = s == Source::kExpert || s == Source::kPriorExpert;
      return flat_stacks(n, c.stack, 16, expert_side && views_differ ? 200 : 60, 40);
    };
    double last_prior_mi = 0;
    for (int i = 0; i < 60; ++i) {
      const auto out = dd.update({sample(Source::kAgent, 32), sample(Source::kExpert, 32), sample(Source::kPriorAgent, 32), sample(Source::kPriorExpert, 32)},
                                 sample);
      last_prior_mi = out.at("prior_mi");
    }
    if (views_differ) {
      EXPECT_GT(dd.prior_mi_coef(), 1.0) << "prior MI " << last_prior_mi;
    } else {
      EXPECT_LT(dd.prior_mi_coef(), 1.0) << "prior MI " << last_prior_mi;
    }
  }

  // No expert constraint (the reference raised AttributeError on _adaptive_kl) and unequal
  // expert/agent batch sizes (the reference reshaped one by the other's size).
  c.mi_coef = 0.0;
  c.expert_batch = 6;
  c.agent_batch = 10;
  DisentanglingDiscriminator off(c, 16);
  const StackSampler sample = [&](Source s, int n) { return flat_stacks(n, c.stack, 16, s == Source::kExpert ? 200 : 60, 40); };
  const auto out = off.update({sample(Source::kAgent, 10), sample(Source::kExpert, 6), sample(Source::kPriorAgent, 10), sample(Source::kPriorExpert, 6)}, sample);
  EXPECT_EQ(out.count("d_mi_penalty"), 0u);
  EXPECT_EQ(out.count("mi"), 1u) << "the statistics networks still measure the demo MI (prior constraint on)";
  off.adapt_mi_coef(1.0);
  EXPECT_DOUBLE_EQ(off.mi_coef(), 0.0);
  const MiSamples s = mi_samples(torch::zeros({40, 3}), torch::ones({24, 3}));
  EXPECT_EQ(s.joint.sizes(), (std::vector<long>{64, 4}));
  EXPECT_DOUBLE_EQ(s.joint.select(1, 3).sum().item<double>(), 24.0);     // expert frames labelled 1
  EXPECT_DOUBLE_EQ(s.marginal.select(1, 3).sum().item<double>(), 24.0);  // a permutation of the labels
}

TEST(DisentangailNets, MiPenaltyMakesTheEncoderDomainInvariant) {
  // Expert and agent frames differ only in brightness: without the constraint the encoder
  // carries the domain (the BCE separates them); with a large fixed coefficient it must not.
  auto final_mi = [](double coef) {
    torch::manual_seed(5);
    DiscriminatorConfig c = tiny_config();
    c.mi_coef = coef;
    c.prior_mi_coef = 0.0;
    c.negative_priors = false;
    DisentanglingDiscriminator d(c, 16);
    const StackSampler sample = [&](Source s, int n) { return flat_stacks(n, c.stack, 16, s == Source::kExpert ? 190 : 70, 40); };
    double mi = 0;
    for (int i = 0; i < 260; ++i) {
      const auto out = d.update({sample(Source::kAgent, 32), sample(Source::kExpert, 32), {}, {}}, sample);
      if (i >= 240) mi += out.at("mi") / 20;  // the mean clipped estimate of the last 20 updates
    }
    return mi;
  };
  const double free = final_mi(1e-6), constrained = final_mi(20.0);
  EXPECT_GT(free, 0.5) << "unconstrained encoder";
  EXPECT_LT(constrained, 0.25 * free) << "free " << free << " constrained " << constrained;
}

namespace {

struct DisentangailLearnerTest : ::testing::Test {
  static inline fs::path dir;
  static inline agents::DataPaths data;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("sb-dg-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    test::record_random_demos("walker", dir / "random.h5");
    data.expert_demos = data.prior_expert_view = data.prior_agent_view = dir / "random.h5";
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }

  static nlohmann::json config(const std::string& learner) {
    return bench::resolve_config(bench::find_method("disentangail"), "walker", "d5a60e-20", 0, "smoke", {"agent.learner=\"" + learner + "\""});
  }
};

}  // namespace

TEST_F(DisentangailLearnerTest, RewardIsRecomputedFromTheCurrentDiscriminator) {
  const nlohmann::json cfg = config("state");
  auto owned = bench::make_learner(cfg, data);
  auto& dg = dynamic_cast<DisentanGail&>(*owned);
  sim::Env env(bench::make_env_config(cfg, bench::find_method("disentangail").needs));
  for (int e = 0; e < 2; ++e) bench::collect_episode(dg, env, e);
  const agents::sac::Replay& replay = dg.core().replay();

  // The cache's stacking rule is the replay's.
  const agents::sac::ReplayBatch b = dg.core().sample();
  const torch::Tensor next = b.pos.narrow(1, 1, b.n).contiguous().flatten();
  const int S = dg.discriminator().config().stack;
  const torch::Tensor direct_frames = replay.frames(next, S);
  EXPECT_TRUE(torch::equal(replay.frames(dg.stack_frame_positions(next).flatten(), 1).view(direct_frames.sizes()), direct_frames));

  const torch::Tensor r1 = dg.batch_rewards(b);
  EXPECT_EQ(r1.sizes(), (std::vector<long>{b.size(), b.n}));
  EXPECT_TRUE(torch::allclose(r1.flatten(), dg.discriminator().reward(direct_frames), 1e-5, 1e-5)) << "cached = direct";
  EXPECT_TRUE(torch::equal(dg.batch_rewards(b), r1)) << "same networks, same rewards";

  dg.train(2, {200, 400});  // discriminator updates, then SAC updates that read rewards
  const torch::Tensor r2 = dg.batch_rewards(b);
  EXPECT_GT((r2 - r1).abs().max().item<double>(), 1e-6) << "the same transitions get the new discriminator's rewards";
  EXPECT_TRUE(torch::allclose(r2.flatten(), dg.discriminator().reward(direct_frames), 1e-5, 1e-5));
}

TEST_F(DisentangailLearnerTest, CheckpointRoundTripContinuesIdenticallyInBothLearnerModes) {
  for (const char* learner : {"state", "pixels"}) {
    SCOPED_TRACE(learner);
    const nlohmann::json cfg = config(learner);
    EXPECT_EQ(cfg["agent"]["learner"], learner);
    test::expect_checkpoint_round_trip(cfg, data, dir / (std::string("ck-") + learner));
  }
}

TEST_F(DisentangailLearnerTest, ConfigFlagsThePrivilegedLearnerAndRejectsBadValues) {
  const auto& m = bench::find_method("disentangail");
  EXPECT_NE(m.summary.find("privileged state learner"), std::string::npos);
  EXPECT_TRUE(m.needs_prior_data);
  EXPECT_FALSE(m.needs.active_camera);
  nlohmann::json agent = m.defaults()["agent"];
  EXPECT_EQ(agent["learner"], "state");
  EXPECT_TRUE(m.privileged(agent));  // the report flags the state learner, not the image one
  EXPECT_FALSE(m.privileged(config("pixels")["agent"]));
  EXPECT_FALSE(bench::find_method("tpil").privileged(bench::find_method("tpil").defaults()["agent"]));
  EXPECT_NO_THROW(parse_learner_config(agent));
  agent["learner"] = "camera";
  EXPECT_THROW(parse_learner_config(agent), std::invalid_argument);
  agent = m.defaults()["agent"];
  agent["sac_state"]["input"] = "pixels";
  EXPECT_THROW(parse_learner_config(agent), std::invalid_argument);
  agent = m.defaults()["agent"];
  agent["discriminator"]["reward"] = "logit";
  EXPECT_THROW(parse_learner_config(agent), std::invalid_argument);
}
