// The model-based family: the eps schedule and reward, select-and-drop, the
// K-step return by hand, gradient ownership, checkpoint round trip, and a smoke run of every
// registered method through the harness.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <set>

#include "agents/dataset.hpp"
#include "agents/runtime.hpp"
#include "agents/sensor/discriminator.hpp"
#include "agents/sensor/objectives.hpp"
#include "agents/sensor/sensor_agent.hpp"
#include "agents/sensor/sensor_config.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "tests/learner_checks.hpp"

using namespace sb;
namespace fs = std::filesystem;

TEST(Objectives, EpsScheduleIsLinearFromPlusToMinusEps0) {
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.1, 0, 1000), 0.1);
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.1, 500, 1000), 0.0);
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.1, 750, 1000), -0.05);
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.1, 1000, 1000), -0.1);
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.1, 5000, 1000), -0.1);
  EXPECT_DOUBLE_EQ(agents::sensor::eps_schedule(0.0, 300, 1000), 0.0);
}

TEST(Objectives, EpsRewardIsMeanPlusEpsStdClamped) {
  const torch::Tensor probs = torch::tensor({{0.2f, 0.4f, 0.0f}, {0.4f, 0.8f, 0.0f}});  // [heads, N]
  const torch::Tensor r = agents::sensor::eps_reward(probs, 0.5);
  EXPECT_NEAR(r[0].item<double>(), 0.3 + 0.5 * 0.1, 1e-6);
  EXPECT_NEAR(r[1].item<double>(), 0.6 + 0.5 * 0.2, 1e-6);
  EXPECT_NEAR(r[2].item<double>(), 1e-6, 1e-9);  // clamped before the log
  const torch::Tensor low = agents::sensor::eps_reward(torch::tensor({{0.0f}, {0.02f}}), -2.0);
  EXPECT_NEAR(low[0].item<double>(), 1e-6, 1e-9);  // mu - 2 sigma < 0
  EXPECT_NEAR(agents::sensor::eps_reward(torch::tensor({{0.7f}}), 0.5)[0].item<double>(), 0.7, 1e-6);  // one head: sigma = 0
}

TEST(Objectives, SelectAndDropPicksN2DistinctHeads) {
  sim::Rng rng(1);
  std::vector<int> counts(5, 0);
  for (int i = 0; i < 3000; ++i) {
    const auto heads = agents::sensor::select_heads(5, 3, rng);
    ASSERT_EQ(heads.size(), 3u);
    EXPECT_EQ(std::set<long>(heads.begin(), heads.end()).size(), 3u);
    for (long h : heads) {
      ASSERT_GE(h, 0);
      ASSERT_LT(h, 5);
      ++counts[h];
    }
  }
  for (int c : counts) EXPECT_NEAR(c / 3000.0, 0.6, 0.05);  // each head is kept 3/5 of the time
  EXPECT_EQ(agents::sensor::select_heads(5, 5, rng), (std::vector<long>{0, 1, 2, 3, 4}));
  EXPECT_EQ(agents::sensor::select_heads(1, 1, rng), (std::vector<long>{0}));
  EXPECT_THROW(agents::sensor::select_heads(3, 4, rng), std::invalid_argument);
}

TEST(Objectives, KStepReturnByHand) {
  const torch::Tensor r = torch::tensor({{1.0f}, {2.0f}, {3.0f}});
  const torch::Tensor v = torch::tensor({{10.0f}, {20.0f}, {30.0f}, {40.0f}});
  // K = 2, gamma 0.5: v0 = 1 + 0.5*2 + 0.25*30; v1 = 2 + 0.5*3 + 0.25*40; v2 = 3 + 0.5*40.
  const torch::Tensor boot = agents::sensor::k_step_returns(r, v, 0.5, 2, true);
  EXPECT_NEAR(boot[0][0].item<double>(), 9.5, 1e-6);
  EXPECT_NEAR(boot[1][0].item<double>(), 13.5, 1e-6);
  EXPECT_NEAR(boot[2][0].item<double>(), 23.0, 1e-6);
  const torch::Tensor mc = agents::sensor::k_step_returns(r, v, 0.5, 2, false);
  EXPECT_NEAR(mc[0][0].item<double>(), 2.0, 1e-6);
  EXPECT_NEAR(mc[1][0].item<double>(), 3.5, 1e-6);
  EXPECT_NEAR(mc[2][0].item<double>(), 3.0, 1e-6);
  // K = H: the whole remaining horizon, then V at the end.
  const torch::Tensor full = agents::sensor::k_step_returns(r, v, 1.0, 3, true);
  EXPECT_NEAR(full[0][0].item<double>(), 1 + 2 + 3 + 40, 1e-6);
}

TEST(Objectives, LambdaReturnMatchesItsRecursionAndItsLimits) {
  torch::manual_seed(4);
  const long H = 6, N = 3;
  const torch::Tensor r = torch::randn({H, N}), v = torch::randn({H + 1, N});
  const double gamma = 0.9, lambda = 0.7;
  // The recursion, step by step: R_t = r_t + gamma ((1 - lambda) V_{t+1} + lambda R_{t+1}), R_H = V_H.
  torch::Tensor next = v[H];
  std::vector<torch::Tensor> rows(H);
  for (long t = H - 1; t >= 0; --t) rows[t] = next = r[t] + gamma * ((1 - lambda) * v[t + 1] + lambda * next);
  EXPECT_TRUE(torch::allclose(agents::sensor::lambda_returns(r, v, gamma, lambda), torch::stack(rows), 1e-5, 1e-5));
  // lambda = 1: the H-step return bootstrapped at V_H; lambda = 0: the one-step TD target.
  EXPECT_TRUE(torch::allclose(agents::sensor::lambda_returns(r, v, gamma, 1.0), agents::sensor::k_step_returns(r, v, gamma, H, true), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(agents::sensor::lambda_returns(r, v, gamma, 0.0), agents::sensor::k_step_returns(r, v, gamma, 1, true), 1e-5, 1e-5));
  EXPECT_THROW(agents::sensor::lambda_returns(r, v, gamma, 1.5), std::invalid_argument);
}

TEST(Objectives, TransformedRewardLogProbAndCentredLogit) {
  const torch::Tensor r = torch::tensor({0.5f, 0.8f, 0.2f, 1.0f});
  const torch::Tensor logit = agents::sensor::transformed_reward(r, "logit", 1e-6);
  EXPECT_NEAR(logit[0].item<double>(), 0.0, 1e-6);  // an indifferent D adds nothing
  EXPECT_NEAR(logit[1].item<double>(), std::log(4.0), 1e-5);
  EXPECT_NEAR(logit[2].item<double>(), -std::log(4.0), 1e-5);
  EXPECT_NEAR(logit[3].item<double>(), std::log((1 - 1e-6) / 1e-6), 0.05);  // finite at r = 1 (float: 1 - 1e-6 rounds)
  EXPECT_NEAR(agents::sensor::transformed_reward(r, "log", 1e-6)[1].item<double>(), std::log(0.8), 1e-6);
  EXPECT_NEAR(agents::sensor::transformed_reward(r, "prob", 1e-6)[1].item<double>(), 0.8, 1e-6);
  EXPECT_THROW(agents::sensor::transformed_reward(r, "exp", 1e-6), std::invalid_argument);
}

TEST(Discriminator, BatchedHeadsMatchOneAtATimeAndPenaltyIsDifferentiable) {
  agents::sensor::Ensemble d(4, 7, 16, 2);
  const torch::Tensor x = torch::randn({5, 7});
  const torch::Tensor all = d->logits_all(x);
  ASSERT_EQ(all.sizes(), (std::vector<long>{4, 5}));
  for (long h = 0; h < 4; ++h) EXPECT_TRUE(torch::allclose(d->logits(x, {h})[0], all[h], 1e-5, 1e-6));
  const torch::Tensor gp = agents::sensor::parameter_gradient_penalty(d, torch::randn({6, 7}), torch::randn({5, 7}), {1, 3}).penalty;
  const auto g = torch::autograd::grad({gp}, d->head_parameters(1), {}, true, false, true);
  EXPECT_TRUE(g[0].defined() && g[0].abs().sum().item<double>() > 0);  // second order reaches the head
  const auto dropped = torch::autograd::grad({gp}, d->head_parameters(0), {}, true, false, true);
  EXPECT_FALSE(dropped[0].defined() && dropped[0].abs().sum().item<double>() > 0);  // a dropped head is untouched
}

// V-MAIL mixes every policy pair with an expert pair drawn with replacement; "min" keeps
// min(#policy, #expert) of each. Each mix lies on the segment from its policy row to an expert row.
TEST(Discriminator, PenaltyMixesEveryPolicyPairWithAnExpertPair) {
  const torch::Tensor policy = torch::arange(6, torch::kFloat).unsqueeze(1) * 10 + 100;  // 100, 110, ..., 150
  const torch::Tensor expert = torch::tensor({{0.0f}, {1.0f}});
  const torch::Tensor all = agents::sensor::gradient_penalty_mixes(policy, expert, true);
  ASSERT_EQ(all.size(0), 6);
  for (long i = 0; i < 6; ++i) {
    const double m = all[i][0].item<double>(), p = policy[i][0].item<double>();
    EXPECT_TRUE(m <= p + 1e-4 && m >= 0) << i;  // between this row's policy value and an expert value
  }
  EXPECT_EQ(agents::sensor::gradient_penalty_mixes(policy, expert, false).size(0), 2);
  agents::sensor::Ensemble d(2, 1, 8, 1);
  const auto gp = agents::sensor::parameter_gradient_penalty(d, policy, expert, {0, 1}, true);
  EXPECT_GT(gp.grad_norm, 0.0);
  EXPECT_TRUE(std::isfinite(gp.penalty.item<double>()));
}

namespace {

nlohmann::json smoke_agent_config(const std::string& method) {
  return bench::resolve_config(bench::find_method(method), "walker", "d5a60e-20", 0, "smoke", {})["agent"];
}

agents::LearnerContext smoke_context(const std::string& method) {
  agents::LearnerContext ctx;
  ctx.config = smoke_agent_config(method);
  ctx.env.env = "walker";
  ctx.env.proprio_size = 24;
  ctx.total_env_steps = 1000;
  ctx.seed = 3;
  return ctx;
}

}  // namespace

TEST(SensorAgent, GradientsGoOnlyWhereTheyBelong) {
  for (const char* method : {"sensor", "vmail", "sensor-decoupled"}) {
    auto reach = agents::sensor_gradient_reach(smoke_context(method));
    SCOPED_TRACE(method);
    // The world-model loss trains the encoder, RSSM and decoder only.
    EXPECT_TRUE(reach["world_model"]["encoder"]);
    EXPECT_TRUE(reach["world_model"]["rssm"]);
    EXPECT_TRUE(reach["world_model"]["decoder"]);
    EXPECT_FALSE(reach["world_model"]["policy"]);
    EXPECT_FALSE(reach["world_model"]["critic"]);
    EXPECT_FALSE(reach["world_model"]["discriminator"]);
    // The discriminator loss never moves the actors or the model (its inputs are detached).
    EXPECT_TRUE(reach["discriminator"]["discriminator"]);
    EXPECT_FALSE(reach["discriminator"]["policy"]);
    EXPECT_FALSE(reach["discriminator"]["encoder"]);
    EXPECT_FALSE(reach["discriminator"]["rssm"]);
    // The actor loss reaches the policy (and G_z, G_c in it) through the dynamics, but never the
    // encoder: imagination starts from detached posteriors.
    EXPECT_TRUE(reach["actor"]["policy"]);
    if (std::string(method) != "vmail") {
      // Both actors learn from the imagined return: the camera actions move the imagined
      // latent state, and through it the discriminators' reward.
      EXPECT_TRUE(reach["actor"]["motor_policy"]);
      EXPECT_TRUE(reach["actor"]["sensor_policy"]);
    }
    EXPECT_FALSE(reach["actor"]["encoder"]);
    EXPECT_FALSE(reach["actor"]["decoder"]);
    // The critic regresses detached targets from detached features.
    EXPECT_TRUE(reach["critic"]["critic"]);
    EXPECT_FALSE(reach["critic"]["policy"]);
    EXPECT_FALSE(reach["critic"]["rssm"]);
    EXPECT_FALSE(reach["critic"]["discriminator"]);
    // Dreamer's stop-gradient on the actor's input: a_1 depends on a_0 only through the model.
    EXPECT_FALSE(reach["actor_input"]["first_action"]);
  }
  agents::LearnerContext through = smoke_context("sensor");
  through.config["actor_input_grad"] = true;
  EXPECT_TRUE(agents::sensor_gradient_reach(through)["actor_input"]["first_action"]);
}

// A fresh camera policy must leave the camera where the run starts it (mode exactly 0, samples
// small), or every "from view X" run really starts wherever the random init drives the camera.
TEST(SensorAgent, FreshCameraPolicyStartsStill) {
  sim::Observation obs;
  obs.image = {64, 64, std::vector<std::uint8_t>(64 * 64 * 3, 90)};
  obs.proprio.assign(24, 0.0);
  // RMS of the camera actions over 20 agent steps, per axis (d, a, e).
  const auto camera_axis_spreads = [&](const std::string& method, double init_std, bool deterministic, nlohmann::json extra = {}) {
    agents::LearnerContext ctx = smoke_context(method);
    ctx.config["prefill"] = 0;
    ctx.config["sensor_init_std"] = init_std;
    if (!extra.is_null()) ctx.config.merge_patch(extra);
    auto learner = bench::find_method(method).make(ctx);
    learner->begin_episode(obs, deterministic);
    std::array<double, 3> rms{};
    for (int t = 0; t < 20; ++t) {
      const sim::Action a = learner->act(obs, deterministic);
      for (int i = 0; i < 3; ++i) rms[i] += a.sensor[i] * a.sensor[i];
    }
    for (double& v : rms) v = std::sqrt(v / 20);
    return rms;
  };
  // ... and over all three axes together.
  const auto camera_action_spread = [&](const std::string& method, double init_std, bool deterministic, nlohmann::json extra = {}) {
    const auto rms = camera_axis_spreads(method, init_std, deterministic, extra);
    return std::sqrt((rms[0] * rms[0] + rms[1] * rms[1] + rms[2] * rms[2]) / 3);
  };
  for (const char* method : {"sensor", "vmail-as"}) {
    SCOPED_TRACE(method);
    EXPECT_EQ(camera_action_spread(method, 0.1, true), 0.0);
    // Samples: pre-tanh std 0.1 plus the exploration noise 0.1, so an RMS near 0.14.
    EXPECT_LT(camera_action_spread(method, 0.1, false), 0.3);
    // Dreamer's init (std 5) saturates the tanh: most samples sit near +-1.
    EXPECT_GT(camera_action_spread(method, 0.0, false), 0.7);
    // The camera's exploration noise is its own setting: 0 leaves only the policy's tiny std,
    // 0.5 dominates it; the motor noise does not touch the camera.
    EXPECT_LT(camera_action_spread(method, 1e-3, false, {{"sensor_expl_noise", 0.0}, {"expl_noise", 0.5}}), 0.01);
    EXPECT_GT(camera_action_spread(method, 1e-3, false, {{"sensor_expl_noise", 0.5}, {"expl_noise", 0.0}}), 0.3);
    // Per axis (d, a, e): noise on the angles only leaves the distance action still.
    const nlohmann::json angles_only = {{"sensor_expl_noise", 0.5}, {"sensor_expl_noise_axes", {0.0, 0.5, 0.5}}, {"expl_noise", 0.0}};
    const auto angles_rms = camera_axis_spreads(method, 1e-3, false, angles_only);
    EXPECT_LT(angles_rms[0], 0.01);
    EXPECT_GT(angles_rms[1], 0.3);
    EXPECT_GT(angles_rms[2], 0.3);
    EXPECT_THROW(camera_axis_spreads(method, 1e-3, false, {{"sensor_expl_noise_axes", {0.5, 0.5}}}), std::invalid_argument);
    EXPECT_THROW(camera_axis_spreads(method, 1e-3, false, {{"sensor_expl_noise_axes", {0.5, -0.1, 0.5}}}), std::invalid_argument);
    // The prefill's camera actions scale with prefill_sensor_scale (0: the camera stays still).
    EXPECT_EQ(camera_action_spread(method, 0.1, false, {{"prefill", 1000}, {"prefill_sensor_scale", 0.0}}), 0.0);
    EXPECT_GT(camera_action_spread(method, 0.1, false, {{"prefill", 1000}, {"prefill_sensor", "uniform"}, {"prefill_sensor_scale", 1.0}}), 0.4);
    // sensor_eval = sample: the evaluation policy draws its camera actions (mode: exactly 0).
    EXPECT_EQ(camera_action_spread(method, 0.5, true, {{"sensor_eval", "mode"}}), 0.0);
    EXPECT_GT(camera_action_spread(method, 0.5, true, {{"sensor_eval", "sample"}}), 0.1);
  }
}

// prefill_sensor = sweep: in each prefill episode every camera axis holds one action for at
// most prefill_sweep_steps[axis] steps, then stays still; the held actions differ between episodes.
TEST(SensorAgent, PrefillSweepHoldsOneCameraActionPerAxisThenStops) {
  sim::Observation obs;
  obs.image = {64, 64, std::vector<std::uint8_t>(64 * 64 * 3, 90)};
  obs.proprio.assign(24, 0.0);
  agents::LearnerContext ctx = smoke_context("sensor");
  ctx.config["prefill"] = 100000;
  ctx.config["prefill_sensor"] = "sweep";
  ctx.config["prefill_sweep_steps"] = {3, 12, 40};
  auto learner = bench::find_method("sensor").make(ctx);
  std::set<double> first_actions;
  for (int episode = 0; episode < 6; ++episode) {
    learner->begin_episode(obs, false);
    std::array<std::vector<double>, 3> seq;
    for (int t = 0; t < 50; ++t) {
      const sim::Action a = learner->act(obs, false);
      for (int i = 0; i < 3; ++i) seq[i].push_back(a.sensor[i]);
    }
    for (int i = 0; i < 3; ++i) {
      SCOPED_TRACE("axis " + std::to_string(i));
      const int limit = std::vector<int>{3, 12, 40}[i];
      int held = 0;
      while (held < 50 && seq[i][held] != 0.0) ++held;
      EXPECT_LE(held, limit);
      for (int t = 0; t < held; ++t) EXPECT_EQ(seq[i][t], seq[i][0]);
      for (int t = held; t < 50; ++t) EXPECT_EQ(seq[i][t], 0.0);
      if (held > 0) first_actions.insert(seq[i][0]);
    }
  }
  EXPECT_GT(first_actions.size(), 4u);
}

// Sums of a logged loss over the first and the last five iterations (the targets move as the
// world model trains, so single iterations are too noisy to compare).
std::pair<double, double> first_and_last_five(const std::string& key, const std::vector<agents::Scalars>& steps) {
  double first = 0, last = 0;
  for (int i = 0; i < 5; ++i) first += steps[i].at(key), last += steps[steps.size() - 1 - i].at(key);
  return {first, last};
}

// pessimism > 0: the prior ensemble trains on the replayed posteriors (its loss falls on fixed
// data), and the spread it charges the imagined steps is logged; 0 builds no ensemble at all.
TEST(SensorAgent, PessimismTrainsAPriorEnsembleAndChargesItsSpread) {
  agents::LearnerContext ctx = smoke_context("sensor");
  ctx.config["prefill"] = 0;
  ctx.config["pessimism"] = 1.0;
  ctx.config["prior_heads"] = 3;
  ctx.config["model_lr"] = 1e-3;
  torch::manual_seed(11);  // the same draws whatever ran before in this process
  // 60 updates: at 30 the loss rose in 2 of 8 seeds tried (session 21: the targets move as the
  // world model trains); at 60 it fell in all 8, to 0.28-0.63 of its start.
  const auto steps = agents::sensor_iterations(ctx, 60);
  ASSERT_TRUE(steps.front().count("prior_loss") && steps.front().count("prior_spread_imagined"));
  // The targets move as the world model trains, so compare the first and last five updates.
  const auto [first, last] = first_and_last_five("prior_loss", steps);
  EXPECT_LT(last, 0.8 * first);
  EXPECT_GT(steps.back().at("prior_spread_imagined"), 0.0);
  ctx.config["pessimism"] = 0.0;
  EXPECT_FALSE(agents::sensor_iterations(ctx, 1).front().count("prior_loss"));
  ctx.config["prior_heads"] = 1;
  EXPECT_THROW(agents::sensor_iterations(ctx, 1), std::invalid_argument);
}

// camera_head > 0: a head on the posterior GRU state learns the agent's camera pose with the
// world model (its loss falls on synthetic episodes whose pose integrates the camera actions),
// its gradient reaches the RSSM and stays out of the policy; 0 builds no head.
TEST(SensorAgent, CameraHeadLearnsThePoseFromTheDeterministicState) {
  agents::LearnerContext ctx = smoke_context("sensor");
  ctx.config["prefill"] = 0;
  ctx.config["camera_head"] = 1.0;
  ctx.config["model_lr"] = 1e-3;
  torch::manual_seed(13);
  const auto steps = agents::sensor_iterations(ctx, 40);
  ASSERT_TRUE(steps.front().count("camera_head_loss"));
  const auto [first, last] = first_and_last_five("camera_head_loss", steps);
  EXPECT_LT(last, 0.7 * first);
  auto reach = agents::sensor_gradient_reach(ctx);
  for (const char* g : {"camera_head", "rssm", "encoder"}) EXPECT_TRUE(reach["world_model"][g]) << g;
  EXPECT_FALSE(reach["world_model"]["policy"]);
  EXPECT_FALSE(reach["actor"]["camera_head"]);  // imagination never reads the head
  ctx.config["camera_head"] = 0.0;
  EXPECT_FALSE(agents::sensor_iterations(ctx, 1).front().count("camera_head_loss"));
  ctx.config["camera_head"] = -1.0;
  EXPECT_THROW(agents::sensor_iterations(ctx, 1), std::invalid_argument);
}

// dreamer (agent.reward_source = env): the reward head learns the env's reward with the world
// model, no discriminator trains, and the losses reach what Dreamer's do.
TEST(SensorAgent, DreamerRewardHeadLearnsTheEnvRewardWithoutADiscriminator) {
  agents::LearnerContext ctx = smoke_context("dreamer");
  ctx.config["prefill"] = 0;
  ctx.config["model_lr"] = 1e-3;
  torch::manual_seed(5);
  const auto steps = agents::sensor_iterations(ctx, 40);
  ASSERT_TRUE(steps.front().count("reward_loss"));
  const auto [first, last] = first_and_last_five("reward_loss", steps);
  EXPECT_LT(last, 0.7 * first);  // synthetic reward: the first action that led to the step
  for (const char* d : {"d_loss", "d_expert", "d_imagined", "gp", "eps", "reward_head_std"}) EXPECT_FALSE(steps.back().count(d)) << d;
  EXPECT_EQ(steps.back().at("discriminator_ms"), 0.0);
  EXPECT_TRUE(std::isfinite(steps.back().at("reward")));
  auto reach = agents::sensor_gradient_reach(smoke_context("dreamer"));
  for (const char* g : {"encoder", "rssm", "decoder", "reward_head"}) EXPECT_TRUE(reach["world_model"][g]) << g;
  EXPECT_FALSE(reach["world_model"]["policy"]);
  EXPECT_FALSE(reach["world_model"]["critic"]);
  EXPECT_FALSE(reach.count("discriminator"));
  EXPECT_TRUE(reach["actor"]["policy"]);  // through the reward head and the dynamics
  EXPECT_FALSE(reach["actor"]["encoder"]);
  EXPECT_TRUE(reach["critic"]["critic"]);
  EXPECT_FALSE(reach["critic"]["policy"]);
  EXPECT_FALSE(reach["actor_input"]["first_action"]);
  // The sensor family keeps its discriminator and has no reward head.
  EXPECT_FALSE(agents::sensor_iterations(smoke_context("vmail"), 1).front().count("reward_loss"));
  ctx.config["reward_source"] = "oracle";
  EXPECT_THROW(agents::sensor_iterations(ctx, 1), std::invalid_argument);
}

// discriminator_scores (what `view-probe` reads): one D output in (0, 1) per step pair of a
// recorded episode, and after D has trained on bright expert and dark agent episodes it scores
// a bright episode above a dark one, further apart than an untrained D does. sensor-decoupled
// scores through its two RSSMs; dreamer has no discriminator and scores nothing.
TEST(SensorAgent, DiscriminatorScoresOfRecordedEpisodesFollowWhatDLearned) {
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) {
      EXPECT_GT(x, 0.0);
      EXPECT_LT(x, 1.0);
      s += x;
    }
    return s / static_cast<double>(v.size());
  };
  agents::LearnerContext ctx = smoke_context("sensor");
  ctx.config["prefill"] = 0;
  ctx.config["disc_lr"] = 1e-3;
  ctx.config["gp_weight"] = 0.0;
  ctx.config["disc_negatives"] = "replay";  // D on the agent's real (dark) pairs, as the probe scores real pairs
  torch::manual_seed(7);
  const auto trained = agents::sensor_score_separation(ctx, 80, 12);
  ASSERT_EQ(trained.expert_like.size(), 11u);
  ASSERT_EQ(trained.agent_like.size(), 11u);
  const double gap = mean(trained.expert_like) - mean(trained.agent_like);
  EXPECT_GT(gap, 0.1);
  torch::manual_seed(7);
  const auto untrained = agents::sensor_score_separation(ctx, 0, 12);
  EXPECT_LT(std::abs(mean(untrained.expert_like) - mean(untrained.agent_like)), gap / 2);
  // Imagination with the camera still and no prior step is the posterior itself: the real scores.
  ASSERT_EQ(trained.imagined_still.size(), 11u);
  for (std::size_t t = 0; t < 11; ++t) EXPECT_NEAR(trained.imagined_still[t], trained.real_again[t], 1e-5) << t;
  ASSERT_EQ(trained.imagined_moved.size(), 4u);  // starts 0, 2, 4, 6: three prior steps and the next action fit in 12 steps
  mean(trained.imagined_moved);
  const auto decoupled = agents::sensor_score_separation(smoke_context("sensor-decoupled"), 1, 12);
  EXPECT_EQ(decoupled.expert_like.size(), 11u);
  mean(decoupled.expert_like);
  EXPECT_TRUE(agents::sensor_score_separation(smoke_context("dreamer"), 0, 12).expert_like.empty());
}

// target_critic_every = 3: the target lags the critic after 1 and 2 updates, matches it after 3.
TEST(SensorAgent, TargetCriticCopiesTheCriticEveryNUpdates) {
  agents::LearnerContext ctx = smoke_context("sensor");
  ctx.config["prefill"] = 0;
  ctx.config["return_kind"] = "lambda";
  ctx.config["target_critic_every"] = 3;
  EXPECT_GT(agents::sensor_target_critic_gap(ctx, 1), 0.0);
  EXPECT_GT(agents::sensor_target_critic_gap(ctx, 2), 0.0);
  EXPECT_EQ(agents::sensor_target_critic_gap(ctx, 3), 0.0);
  ctx.config["target_critic_every"] = 0;
  EXPECT_EQ(agents::sensor_target_critic_gap(ctx, 1), -1.0);
}

namespace {

struct MethodRunTest : ::testing::Test {
  static inline fs::path dir, demos;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("sb-methods-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    demos = dir / "random.h5";  // stands in for expert data
    test::record_random_demos("walker", demos);
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  // A smoke-preset walker SENSOR run from Hard with one --set, into dir/name; its train.csv.
  static std::vector<std::vector<std::string>> train_with(const std::string& set, const std::string& name) {
    bench::RunRequest req;
    req.config = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {set});
    req.dir = dir / name;
    req.quiet = true;
    req.data.expert_demos = req.data.prior_expert_view = req.data.prior_agent_view = demos;
    bench::run_training(req);
    return bench::read_csv(req.dir / "train.csv");
  }
};

}  // namespace

// Issue 15's camera defaults: the active-camera methods start from what the camera study
// chose, and their paper_literal overrides (the `paper-literal` ablation variant) give back the
// paper's form of exactly those keys; the fixed-camera methods keep the paper's and have none.
TEST(Methods, ActiveCameraDefaultsAreTheStudysChoiceAndPaperLiteralRestoresThePaper) {
  const agents::sensor::SensorConfig paper;
  for (const char* method : {"sensor", "sensor-decoupled", "vmail-as"}) {
    SCOPED_TRACE(method);
    const auto& m = bench::find_method(method);
    const auto chosen = agents::sensor::parse_sensor_config(bench::resolve_config(m, "cheetah", "d5a60e-20", 0, "small", {})["agent"]);
    EXPECT_EQ(chosen.reward, "logit");
    EXPECT_TRUE(chosen.bootstrap);
    EXPECT_EQ(chosen.return_kind, "lambda");
    EXPECT_EQ(chosen.target_critic_every, 100);
    EXPECT_EQ(chosen.prefill_sensor, "sweep");
    EXPECT_EQ(chosen.camera_head, 1.0);
    ASSERT_FALSE(m.paper_literal.empty());
    const auto literal = agents::sensor::parse_sensor_config(bench::resolve_config(m, "cheetah", "d5a60e-20", 0, "small", m.paper_literal)["agent"]);
    EXPECT_EQ(literal.reward, std::string(method) == "vmail-as" ? "prob" : "log");
    EXPECT_EQ(literal.bootstrap, std::string(method) != "vmail-as");
    EXPECT_EQ(literal.return_kind, paper.return_kind);
    EXPECT_EQ(literal.target_critic_every, paper.target_critic_every);
    EXPECT_EQ(literal.prefill_sensor, paper.prefill_sensor);
    EXPECT_EQ(literal.camera_head, paper.camera_head);
    // Nothing else moves: the two configs differ only in the keys the overrides name.
    nlohmann::json a = chosen, b = literal;
    for (const char* key : {"reward", "bootstrap", "return_kind", "target_critic_every", "prefill_sensor", "camera_head"}) a.erase(key), b.erase(key);
    EXPECT_EQ(a, b);
  }
  for (const char* method : {"vmail", "dreamer"}) {
    SCOPED_TRACE(method);
    const auto& m = bench::find_method(method);
    EXPECT_TRUE(m.paper_literal.empty());
    const auto c = agents::sensor::parse_sensor_config(bench::resolve_config(m, "cheetah", "expert", 0, "small", {})["agent"]);
    EXPECT_EQ(c.prefill_sensor, paper.prefill_sensor);
    EXPECT_EQ(c.camera_head, paper.camera_head);
  }
}

TEST_F(MethodRunTest, EveryRegisteredMethodRunsOnSmoke) {
  for (const auto& m : bench::methods()) {
    SCOPED_TRACE(m.name);
    bench::RunRequest req;
    req.config = bench::resolve_config(m, "walker", "d5a60e-20", 0, "smoke", {});
    req.dir = dir / m.name;
    req.quiet = true;
    req.data.expert_demos = req.data.prior_expert_view = req.data.prior_agent_view = demos;
    bench::run_training(req);
    const auto rows = bench::read_csv(req.dir / "eval.csv");
    ASSERT_EQ(rows.size(), 4u);
    for (std::size_t r = 1; r < rows.size(); ++r) EXPECT_TRUE(std::isfinite(std::stod(rows[r][2])));
    EXPECT_EQ(bench::read_json_file(req.dir / "status.json")["state"], "finished");
    {  // every method's train.csv has the training episodes' return and camera error
      const auto train = bench::read_csv(req.dir / "train.csv");
      ASSERT_GE(train.size(), 2u);
      for (const char* key : {"train_return", "train_view_error"}) {
        const auto col = std::find(train[0].begin(), train[0].end(), key);
        ASSERT_NE(col, train[0].end()) << key;
        EXPECT_TRUE(std::isfinite(std::stod(train.back()[col - train[0].begin()]))) << key;
      }
      if (m.name == "sensor") {  // and the model-based actors' std
        for (const char* key : {"motor_std", "sensor_std", "gp_grad_norm"})
          EXPECT_NE(std::find(train[0].begin(), train[0].end(), key), train[0].end()) << key;
      }
    }
    if (m.name == "sensor" || m.name == "vmail") {  // the camera-gradient probe: active cameras only
      const auto train = bench::read_csv(req.dir / "train.csv");
      ASSERT_GE(train.size(), 2u);
      const auto col = std::find(train[0].begin(), train[0].end(), "cam_grad_reward_a");
      ASSERT_EQ(col != train[0].end(), m.name == "sensor");
      if (col != train[0].end()) {
        EXPECT_TRUE(std::isfinite(std::stod(train.back()[col - train[0].begin()])));
      }
    }
    // The exported policy evaluates.
    auto learner = bench::make_learner(req.config, {});
    learner->import_policy(req.dir / "policy.pt");
    const auto result = bench::evaluate(*learner, bench::make_env_config(req.config, m.needs), 1, 0);
    EXPECT_TRUE(std::isfinite(result.mean()));
    EXPECT_EQ(result.cameras[0].size(), 51u);  // the start and 50 agent steps
  }
}

// agent.disc_negatives: D trains on imagined pairs (Algorithm 1), replayed posterior pairs, or
// both concatenated; each path runs, logs D's output on both kinds, trains D on other data
// (other losses), and a bad value is refused.
TEST_F(MethodRunTest, DiscriminatorNegativesSwitchRunsEachSource) {
  std::set<std::string> d_losses;  // D's loss on the same seed and data differs with its negatives
  for (const char* negatives : {"imagined", "replay", "both"}) {
    SCOPED_TRACE(negatives);
    const auto train = train_with(std::string("agent.disc_negatives=") + negatives, std::string("negatives-") + negatives);
    ASSERT_GE(train.size(), 2u);
    for (const char* key : {"d_loss", "d_expert", "d_imagined", "d_replay"}) {
      const auto col = std::find(train[0].begin(), train[0].end(), key);
      ASSERT_NE(col, train[0].end()) << key;
      const double v = std::stod(train.back()[col - train[0].begin()]);
      EXPECT_TRUE(std::isfinite(v)) << key;
      if (std::string(key) == "d_loss") d_losses.insert(train.back()[col - train[0].begin()]);
      if (std::string(key) != "d_loss") {
        EXPECT_TRUE(v > 0 && v < 1) << key;
      }
    }
  }
  EXPECT_EQ(d_losses.size(), 3u);
  nlohmann::json cfg = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {});
  cfg["agent"]["disc_negatives"] = "posterior";
  agents::DataPaths data;
  data.expert_demos = demos;
  EXPECT_THROW(bench::make_learner(cfg, data), std::exception);
}

// agent.disc_input=deter: D reads the GRU state alone (its first layer narrower by the stochastic
// width), the run trains with finite D outputs and differs from the default's; the decoupled
// model and a bad value are refused.
TEST_F(MethodRunTest, DiscriminatorOnTheGruStateAloneRuns) {
  std::set<std::string> d_losses;
  for (const char* input : {"feat", "deter"}) {
    SCOPED_TRACE(input);
    const auto train = train_with(std::string("agent.disc_input=") + input, std::string("disc-input-") + input);
    ASSERT_GE(train.size(), 2u);
    for (const char* key : {"d_loss", "d_expert", "d_imagined"}) {
      const auto col = std::find(train[0].begin(), train[0].end(), key);
      ASSERT_NE(col, train[0].end()) << key;
      EXPECT_TRUE(std::isfinite(std::stod(train.back()[col - train[0].begin()]))) << key;
      if (std::string(key) == "d_loss") d_losses.insert(train.back()[col - train[0].begin()]);
    }
  }
  EXPECT_EQ(d_losses.size(), 2u);
  agents::DataPaths data;
  data.expert_demos = demos;
  for (const auto& [key, value] : std::vector<std::pair<std::string, nlohmann::json>>{{"disc_input", "stoch"}, {"decoupled", true}}) {
    nlohmann::json cfg = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {"agent.disc_input=deter"});
    cfg["agent"][key] = value;
    EXPECT_THROW(bench::make_learner(cfg, data), std::exception) << key;
  }
}

// A run directory made before a config key existed still loads: the key takes its default.
TEST_F(MethodRunTest, ConfigOfAnOlderRunWithoutANewerKeyStillLoads) {
  nlohmann::json cfg = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {});
  cfg["agent"].erase("sensor_init_std");
  agents::DataPaths data;
  data.expert_demos = demos;
  EXPECT_NO_THROW(bench::make_learner(cfg, data));
  cfg["agent"]["batch_size"] = "eight";  // a stored value still wins over the default, and is checked
  EXPECT_ANY_THROW(bench::make_learner(cfg, data));
}

// A run made before agent.camera_head existed stores no value for it and ran without the head;
// its default is 1 since issue 15's choice, yet such a run loads without one (as it ran) and a
// resume under the new defaults is refused, naming the key, instead of silently adding the head.
TEST_F(MethodRunTest, OlderRunWithoutAKeyWhoseDefaultChangedLoadsAndResumesAsItRan) {
  const auto& sensor = bench::find_method("sensor");
  nlohmann::json old = bench::resolve_config(sensor, "walker", "d5a60e-20", 0, "smoke", sensor.paper_literal);
  old["agent"].erase("camera_head");
  agents::DataPaths data;
  data.expert_demos = demos;
  const fs::path saved = dir / "older-run-checkpoint", saved_now = dir / "newer-run-checkpoint";
  fs::create_directories(saved);
  fs::create_directories(saved_now);
  bench::make_learner(old, data)->save(saved);
  EXPECT_FALSE(fs::exists(saved / "camera_head.pt"));
  nlohmann::json now = old;
  now["agent"]["camera_head"] = 1.0;  // the stored key wins: a new run keeps its head
  bench::make_learner(now, data)->save(saved_now);
  EXPECT_TRUE(fs::exists(saved_now / "camera_head.pt"));

  const fs::path run = dir / "older-run";
  fs::create_directories(run);
  bench::write_json_file(run / "config.json", {{"resolved", old}});
  bench::RunRequest req;
  req.dir = run;
  req.resume = true;
  req.data = data;
  std::vector<std::string> as_it_ran = sensor.paper_literal;
  as_it_ran.erase(std::remove(as_it_ran.begin(), as_it_ran.end(), std::string("agent.camera_head=0")), as_it_ran.end());
  req.config = bench::resolve_config(sensor, "walker", "d5a60e-20", 0, "smoke", as_it_ran);  // camera_head: the new default, 1
  try {
    bench::run_training(req);
    ADD_FAILURE() << "a resume that adds the camera head was accepted";
  } catch (const bench::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("/agent/camera_head"), std::string::npos) << e.what();
  }
}

// An evaluation whose camera policy samples (agent.sensor_eval=sample) draws the same numbers
// whatever ran before it in the process (the camera study's sampled rows regenerate), and the
// caller's LibTorch stream goes on as if the evaluation had not run.
TEST_F(MethodRunTest, SampledEvaluationIsReproducibleAndLeavesTheCallersStream) {
  nlohmann::json cfg = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {"agent.sensor_eval=sample"});
  agents::DataPaths data;
  data.expert_demos = demos;
  auto learner = bench::make_learner(cfg, data);
  const sim::EnvConfig env = bench::make_env_config(cfg, bench::find_method("sensor").needs);
  agents::seed_torch(5);
  const double untouched = torch::randn({1}).item<double>();
  agents::seed_torch(5);
  const bench::EvalResult first = bench::evaluate(*learner, env, 1, 3);
  EXPECT_EQ(torch::randn({1}).item<double>(), untouched);
  for (int i = 0; i < 7; ++i) torch::randn({100});  // other draws in between
  const bench::EvalResult second = bench::evaluate(*learner, env, 1, 3);
  EXPECT_EQ(first.returns, second.returns);
  ASSERT_EQ(first.cameras.size(), 1u);
  ASSERT_EQ(first.cameras[0].size(), second.cameras[0].size());
  bool camera_moved = false;
  for (std::size_t t = 0; t < first.cameras[0].size(); ++t) {
    EXPECT_EQ(first.cameras[0][t], second.cameras[0][t]);
    camera_moved = camera_moved || !(first.cameras[0][t] == first.cameras[0][0]);
  }
  EXPECT_TRUE(camera_moved);  // the sampled camera actions did move it: the check has something to compare
}

TEST_F(MethodRunTest, CheckpointRoundTripContinuesIdentically) {
  for (const char* method : {"sensor", "bc"}) {
    SCOPED_TRACE(method);
    const nlohmann::json cfg = bench::resolve_config(bench::find_method(method), "walker", "d5a60e-20", 0, "smoke", {});
    agents::DataPaths data;
    data.expert_demos = demos;
    test::expect_checkpoint_round_trip(cfg, data, dir / (std::string("ck-") + method), {.warm_episodes = 3, .updates = 2, .total_env_steps = 1000, .episode_dir = {}});
  }
  // With an episode store (as in a run): the checkpoint holds no images, the episodes come back
  // from the store, and the run continues identically.
  const nlohmann::json cfg = bench::resolve_config(bench::find_method("sensor"), "walker", "d5a60e-20", 0, "smoke", {});
  agents::DataPaths data;
  data.expert_demos = demos;
  const fs::path ck = dir / "ck-sensor-store", store = dir / "ck-sensor-store-episodes";
  test::expect_checkpoint_round_trip(cfg, data, ck, {.warm_episodes = 3, .updates = 2, .total_env_steps = 1000, .episode_dir = store});
  EXPECT_TRUE(fs::exists(store / "agent-0000003.ep"));  // 3 warm episodes, then one more after the save
  EXPECT_LT(fs::file_size(ck / "agent_state.pt"), 100000u);
  // A checkpoint with the replay inside (made without a store, as before the store existed)
  // resumed into a run with a store: its episodes move into the store, and the next
  // checkpoint, without images, loads again.
  const fs::path old_ck = dir / "ck-sensor", migrated = dir / "ck-sensor-migrated-episodes", again = dir / "ck-sensor-again";
  auto b = bench::make_learner(cfg, data, migrated);
  b->load(old_ck);
  EXPECT_TRUE(fs::exists(migrated / "agent-0000000.ep"));
  fs::create_directories(again);
  b->save(again);
  auto c = bench::make_learner(cfg, data, migrated);
  EXPECT_NO_THROW(c->load(again));
}
