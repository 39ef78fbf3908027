// DA-DAC(-AS): the discriminator's reward is recomputed from the current D on every sampled
// batch, and its loss carries the input-gradient penalty.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "agents/sac/sac_core.hpp"
#include "baselines/dadac/discriminator.hpp"
#include "benchmarks/harness/config.hpp"
#include "tests/learner_checks.hpp"

namespace sb::baselines::dadac {
namespace {

agents::sac::SacConfig tiny_pixels() {
  agents::sac::SacConfig c;
  c.conv_channels = 4;
  c.conv_layers = 2;
  c.feature_dims = 8;
  c.hidden = {16};
  c.batch_size = 16;
  c.random_steps = 100;
  c.update_after = 0;
  c.replay_capacity = 500;
  return c;
}

sim::Observation noise_obs(sim::Rng& rng) {
  sim::Observation o;
  o.image.width = o.image.height = 16;
  o.image.rgb.resize(16 * 16 * 3);
  for (auto& v : o.image.rgb) v = static_cast<std::uint8_t>(rng.uniform() * 256);
  o.proprio = {rng.normal(), rng.normal()};
  return o;
}

// Two episodes of random frames through the core's own acting path.
void collect(agents::sac::SacCore& core, sim::Rng& rng) {
  for (int e = 0; e < 2; ++e) {
    sim::Observation o = noise_obs(rng);
    core.begin_episode(o, false);
    for (int t = 0; t < 20; ++t) {
      const sim::Action a = core.act(o, false);
      sim::Step s;
      s.obs = noise_obs(rng);
      s.truncated = t == 19;
      core.observe(o, a, s);
      o = s.obs;
    }
  }
}

TEST(DadacReward, IsTheCurrentDiscriminatorsLogitOnTheReachedObservations) {
  torch::manual_seed(7);
  agents::sac::SacCore core(tiny_pixels(), {.action_dims = 9, .proprio_dims = 2, .image_size = 16, .max_stack = 3}, 3);
  sim::Rng rng(1);
  collect(core, rng);
  Discriminator disc(core.encoded_dims(), 8, std::vector<int>{16, 16});
  const agents::sac::ReplayBatch batch = core.sample();

  const torch::Tensor r1 = dac_rewards(core, disc, batch);
  ASSERT_EQ(r1.sizes(), (std::vector<long>{batch.size(), batch.n}));
  // By hand: column i is D's logit on the encoded stack of o_{t+i+1}, unaugmented.
  for (int i = 0; i < batch.n; ++i) {
    torch::NoGradGuard no_grad;
    const torch::Tensor logit = disc->forward(core.encode(core.inputs(batch.at(i + 1).contiguous(), false)));
    EXPECT_TRUE(torch::allclose(r1.select(1, i), logit.squeeze(1), 1e-5, 1e-6)) << "column " << i;
  }
  // Same batch, same D: the same rewards (no augmentation noise in the reward).
  EXPECT_TRUE(torch::equal(dac_rewards(core, disc, batch), r1));

  // One discriminator step changes D; the same batch now gets new rewards.
  torch::optim::Adam opt(disc->parameters(), torch::optim::AdamOptions(1e-2));
  const torch::Tensor expert = disc_inputs(core, core.replay(), core.replay().sample_positions(16, core.rng(), 1), true);
  const torch::Tensor agent = disc_inputs(core, core.replay(), batch.at(1).contiguous(), true);
  const DiscLoss loss = disc_loss(disc, expert, agent, 10.0);
  opt.zero_grad();
  loss.total.backward();
  opt.step();
  const torch::Tensor r2 = dac_rewards(core, disc, batch);
  EXPECT_GT((r2 - r1).abs().max().item<double>(), 1e-4);

  // The core's update asks for rewards on the batch it trains on, every time.
  int calls = 0;
  core.update(batch, [&](const agents::sac::ReplayBatch& b) {
    ++calls;
    EXPECT_TRUE(torch::equal(b.pos, batch.pos));
    return dac_rewards(core, disc, b);
  });
  core.update([&](const agents::sac::ReplayBatch& b) {
    ++calls;
    return dac_rewards(core, disc, b);
  });
  EXPECT_EQ(calls, 2);
}

TEST(DadacDiscriminator, LossIsBceOfBothHalvesPlusThePenalty) {
  torch::manual_seed(8);
  Discriminator disc(6, 4, std::vector<int>{8});
  const torch::Tensor expert = torch::randn({5, 6}) + 1.0, agent = torch::randn({5, 6}) - 1.0;
  const DiscLoss l = disc_loss(disc, expert, agent, 10.0);
  const torch::Tensor pe = torch::sigmoid(disc->forward(expert)), pa = torch::sigmoid(disc->forward(agent));
  const double bce = -(torch::log(pe).sum() + torch::log(1 - pa).sum()).item<double>() / 10.0;
  EXPECT_NEAR(l.bce.item<double>(), bce, 1e-5);
  EXPECT_GE(l.gp.item<double>(), 0.0);
  EXPECT_NEAR(l.total.item<double>(), l.bce.item<double>() + l.gp.item<double>(), 1e-6);
  // Lambda 0 leaves the BCE alone.
  EXPECT_NEAR(disc_loss(disc, expert, agent, 0.0).gp.item<double>(), 0.0, 1e-12);
}

}  // namespace
}  // namespace sb::baselines::dadac

// Both registered variants resume a killed run exactly (active camera and fixed camera).
TEST(DadacLearner, CheckpointRoundTripContinuesIdentically) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("sb-dadac-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  sb::test::record_random_demos("cheetah", dir / "random.h5");  // stands in for the expert demos
  for (const char* method : {"dadac-as", "dadac"}) {
    SCOPED_TRACE(method);
    const nlohmann::json cfg = sb::bench::resolve_config(sb::bench::find_method(method), "cheetah", "d5a60e-20", 0, "smoke", {});
    sb::test::expect_checkpoint_round_trip(cfg, {dir / "random.h5", {}, {}}, dir / (std::string("ck-") + method));
  }
  std::filesystem::remove_all(dir);
}

// agent.heldout_demos: the last demo episodes stay out of D's training and are probed every
// update beside training demos; the probe is a function of the current D, so a resumed run logs
// what an uninterrupted one does; D must keep at least one demo episode.
TEST(DadacLearner, HeldOutDemosAreProbedAndResumeExactly) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("sb-dadac-heldout-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  sb::test::record_random_demos("cheetah", dir / "random.h5");  // 2 episodes
  const sb::agents::DataPaths data{dir / "random.h5", {}, {}};
  const auto& method = sb::bench::find_method("dadac");
  const nlohmann::json held = sb::bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {"agent.heldout_demos=1"});
  {
    auto learner = sb::bench::make_learner(held, data, {});
    sb::sim::Env env(sb::bench::make_env_config(held, method.needs));
    for (int e = 0; e < 2; ++e) sb::bench::collect_episode(*learner, env, e);
    const sb::agents::Scalars s = learner->train(2, {200, 400});
    ASSERT_TRUE(s.count("disc_heldout_logit") && s.count("disc_train_demo_logit"));
    EXPECT_TRUE(std::isfinite(s.at("disc_heldout_logit")) && std::isfinite(s.at("disc_train_demo_logit")));
    EXPECT_NE(s.at("disc_heldout_logit"), s.at("disc_train_demo_logit"));  // different frames
  }
  sb::test::expect_checkpoint_round_trip(held, data, dir / "ck");
  const nlohmann::json plain = sb::bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {});
  {
    auto learner = sb::bench::make_learner(plain, data, {});
    sb::sim::Env env(sb::bench::make_env_config(plain, method.needs));
    for (int e = 0; e < 2; ++e) sb::bench::collect_episode(*learner, env, e);
    EXPECT_FALSE(learner->train(1, {200, 400}).count("disc_heldout_logit"));
  }
  EXPECT_THROW(sb::bench::make_learner(sb::bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {"agent.heldout_demos=2"}), data, {}),
               std::invalid_argument);
  EXPECT_THROW(sb::bench::make_learner(sb::bench::resolve_config(method, "cheetah", "expert", 0, "smoke", {"agent.heldout_demos=-1"}), data, {}),
               std::invalid_argument);
  std::filesystem::remove_all(dir);
}
