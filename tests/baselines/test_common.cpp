// The SAC core (agents/sac: replay, pixel nets, SAC) that the expert learner and the
// adversarial-imitation baselines share, and the baselines' gradient penalty (baselines/common).
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "agents/nn.hpp"
#include "agents/sac/pixel_nets.hpp"
#include "agents/sac/replay.hpp"
#include "agents/sac/sac_core.hpp"
#include "baselines/common/gradient_penalty.hpp"

namespace sb::baselines::common {
namespace {

using namespace sb::agents::sac;

namespace fs = std::filesystem;
namespace F = torch::nn::functional;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sb_test_common_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// An observation whose frame and proprio encode (episode, t), so reads can be checked exactly.
sim::Observation tagged_obs(int episode, int t, int size = 8, int proprio = 2) {
  sim::Observation o;
  o.image.width = o.image.height = size;
  o.image.rgb.assign(static_cast<std::size_t>(size) * size * 3, static_cast<std::uint8_t>(10 * episode + t));
  o.proprio = {static_cast<double>(episode), static_cast<double>(t)};
  o.proprio.resize(proprio);
  return o;
}

sim::Action tagged_action(int episode, int t) {
  sim::Action a;
  a.motor[0] = episode;
  a.motor[1] = t;
  a.sensor[2] = -t;
  return a;
}

// Episodes of the given lengths (transitions); reward of o_t -> o_{t+1} is 100 e + t.
void fill(Replay& r, const std::vector<int>& lengths, bool last_terminal = false) {
  for (std::size_t e = 0; e < lengths.size(); ++e) {
    r.start_episode(tagged_obs(static_cast<int>(e), 0));
    for (int t = 0; t < lengths[e]; ++t)
      r.append(tagged_action(static_cast<int>(e), t), 100.0 * e + t, tagged_obs(static_cast<int>(e), t + 1),
               last_terminal && e + 1 == lengths.size() && t + 1 == lengths[e]);
  }
}

ReplaySpec tiny_spec(long capacity = 100, int action_dims = 9) {
  return {.capacity = capacity, .image_size = 8, .proprio_dims = 2, .action_dims = action_dims, .max_stack = 3};
}

TEST(RandomShift, KeepsShapeMovesContentAndKeepsPixelValues) {
  torch::manual_seed(1);
  const long B = 16, C = 9, H = 64, W = 64;
  // Distinct values per pixel so that a shifted copy identifies its offset.
  const torch::Tensor x = torch::arange(B * C * H * W, torch::kFloat).reshape({B, C, H, W});
  const int pad = 4;
  const torch::Tensor y = random_shift(x, pad);
  ASSERT_EQ(y.sizes(), x.sizes());
  const torch::Tensor padded = F::pad(x, F::PadFuncOptions({pad, pad, pad, pad}).mode(torch::kReplicate));
  int moved = 0;
  for (long b = 0; b < B; ++b) {
    bool found = false;
    for (int dy = 0; dy <= 2 * pad && !found; ++dy)
      for (int dx = 0; dx <= 2 * pad && !found; ++dx)
        if (torch::equal(y[b], padded[b].narrow(1, dy, H).narrow(2, dx, W))) {
          found = true;
          moved += (dy != pad || dx != pad);
        }
    EXPECT_TRUE(found) << "image " << b << " is not an integer shift of its replicate-padded input";
  }
  EXPECT_GT(moved, B / 2) << "most of 16 images should move (each stays put with probability 1/81)";
  EXPECT_FALSE(torch::equal(y, x));
  // Every output value is a pixel of the same image and channel.
  for (long b = 0; b < 2; ++b) {
    const auto in = x[b][0].flatten();
    const auto out = y[b][0].flatten();
    std::set<float> values(in.data_ptr<float>(), in.data_ptr<float>() + in.numel());
    for (long i = 0; i < out.numel(); ++i) ASSERT_TRUE(values.count(out.data_ptr<float>()[i]));
  }
  EXPECT_TRUE(torch::equal(random_shift(x, 0), x));
}

TEST(FramesToInput, StacksOldestFrameChannelsFirstInHalfRange) {
  const torch::Tensor f = torch::arange(2 * 2 * 3 * 4 * 3, torch::kInt64).remainder(256).to(torch::kUInt8).reshape({2, 2, 3, 4, 3});
  const torch::Tensor x = frames_to_input(f);
  ASSERT_EQ(x.sizes(), (std::vector<long>{2, 6, 3, 4}));
  EXPECT_TRUE(x.is_contiguous(torch::MemoryFormat::ChannelsLast));
  for (long b = 0; b < 2; ++b)
    for (long c = 0; c < 6; ++c)
      for (long y = 0; y < 3; ++y)
        for (long w = 0; w < 4; ++w)
          ASSERT_NEAR(x[b][c][y][w].item<float>(), f[b][c / 3][y][w][c % 3].item<int>() / 255.0 - 0.5, 1e-6);
  EXPECT_EQ(frames_to_input(f.select(1, 0)).size(1), 3);  // single frames
}

TEST(DrqInit, OrthogonalWeightsZeroBiases) {
  torch::manual_seed(5);
  torch::nn::Sequential net(torch::nn::Linear(6, 4), torch::nn::ReLU(), torch::nn::Linear(4, 4));
  drq_init(*net);
  for (const auto& p : net->named_parameters()) {
    if (p.key().find("bias") != std::string::npos) {
      EXPECT_EQ(p.value().abs().max().item<float>(), 0.0f);
    } else {
      const torch::Tensor w = p.value();  // rows orthonormal (out <= in)
      EXPECT_TRUE(torch::allclose(w.matmul(w.t()), torch::eye(w.size(0)), 1e-5, 1e-5)) << p.key();
    }
  }
}

TEST(GradientPenalty, MatchesFiniteDifferenceInputGradient) {
  torch::manual_seed(2);
  auto net = agents::nn::mlp(5, {7, 7}, 1, agents::nn::Act::kTanh);
  net->to(torch::kDouble);
  auto f = [&](const torch::Tensor& x) { return net->forward(x); };
  const torch::Tensor x = torch::randn({4, 5}, torch::kDouble);
  const torch::Tensor g = input_gradient(f, x);
  // Central differences of each row's logit.
  torch::Tensor fd = torch::zeros_like(x);
  const double eps = 1e-6;
  {
    torch::NoGradGuard no_grad;
    for (long b = 0; b < 4; ++b)
      for (long i = 0; i < 5; ++i) {
        torch::Tensor xp = x.clone(), xm = x.clone();
        xp[b][i] += eps;
        xm[b][i] -= eps;
        fd[b][i] = (f(xp)[b][0] - f(xm)[b][0]) / (2 * eps);
      }
  }
  EXPECT_TRUE(torch::allclose(g.detach(), fd, 1e-6, 1e-8)) << g << fd;
  const double expected = 10.0 * (fd.norm(2, 1) - 1.0).pow(2).mean().item<double>();
  const torch::Tensor gp = gradient_penalty_at(f, x, 10.0);
  EXPECT_NEAR(gp.item<double>(), expected, 1e-7);
  // The penalty trains the discriminator's parameters (create_graph).
  gp.backward();
  double grad_norm = 0.0;
  for (const auto& p : net->parameters()) grad_norm += p.grad().defined() ? p.grad().norm().item<double>() : 0.0;
  EXPECT_GT(grad_norm, 0.0);
  // At interpolates: the same formula at u a + (1 - u) b with the u drawn from the generator.
  const torch::Tensor a = torch::randn({4, 5}, torch::kDouble), b = torch::randn({4, 5}, torch::kDouble);
  torch::manual_seed(3);
  const double random_gp = gradient_penalty(f, a, b, 10.0).item<double>();
  torch::manual_seed(3);
  const torch::Tensor u = torch::rand({4, 1});
  EXPECT_NEAR(random_gp, gradient_penalty_at(f, u * a + (1 - u) * b, 10.0).item<double>(), 1e-9);
}

TEST(Replay, FrameStacksRepeatTheFirstFrameAndOffsetsStopAtTheEpisodeEnd) {
  Replay r(tiny_spec());
  fill(r, {4, 5});  // episode 0: o_0..o_4 at positions 0..4; episode 1: o_0..o_5 at 5..10
  ASSERT_EQ(r.size(), 11);
  const torch::Tensor pos = torch::tensor({0L, 1L, 3L, 6L}, torch::kInt64);
  const torch::Tensor f = r.frames(pos, 3);
  ASSERT_EQ(f.sizes(), (std::vector<long>{4, 3, 8, 8, 3}));
  auto tag = [&](long b, int k) { return f[b][k][0][0][0].item<int>(); };
  EXPECT_EQ(tag(0, 0), 0);  // t = 0: the first frame three times
  EXPECT_EQ(tag(0, 2), 0);
  EXPECT_EQ(tag(1, 0), 0);  // t = 1: o_0, o_0, o_1
  EXPECT_EQ(tag(1, 1), 0);
  EXPECT_EQ(tag(1, 2), 1);
  EXPECT_EQ(tag(2, 0), 1);  // t = 3: o_1, o_2, o_3
  EXPECT_EQ(tag(2, 2), 3);
  EXPECT_EQ(tag(3, 0), 10);  // episode 1, t = 1: never reaches into episode 0
  EXPECT_EQ(tag(3, 2), 11);
  const torch::Tensor ahead = r.advance(pos, 3);
  EXPECT_EQ(ahead[0].item<long>(), 3);
  EXPECT_EQ(ahead[2].item<long>(), 4);  // o_4 is episode 0's last observation
  EXPECT_EQ(r.advance(torch::tensor({4L}, torch::kInt64), 7)[0].item<long>(), 4);
  EXPECT_EQ(r.advance(torch::tensor({9L}, torch::kInt64), 3)[0].item<long>(), 10);
  // Actions and proprio at o_t; the sensor part is stored with 9 action dims.
  const torch::Tensor a = r.actions(torch::tensor({7L}, torch::kInt64));
  EXPECT_EQ(a[0][0].item<float>(), 1.0f);
  EXPECT_EQ(a[0][1].item<float>(), 2.0f);
  EXPECT_EQ(a[0][8].item<float>(), -2.0f);
  EXPECT_EQ(r.proprio(torch::tensor({7L}, torch::kInt64))[0][1].item<float>(), 2.0f);
  EXPECT_EQ(r.rewards(torch::tensor({7L}, torch::kInt64))[0].item<float>(), 102.0f);
  EXPECT_THROW(r.frames(pos, 4), std::invalid_argument);
}

TEST(Replay, NStepBatchesNeverCrossAnEpisodeEnd) {
  Replay r(tiny_spec());
  fill(r, {4, 2}, /*last_terminal=*/true);
  sim::Rng rng(5);
  const ReplayBatch batch = r.sample(512, 3, rng);
  ASSERT_EQ(batch.pos.sizes(), (std::vector<long>{512, 4}));
  std::set<long> starts;
  for (long b = 0; b < 512; ++b) {
    const long p = batch.pos[b][0].item<long>();
    starts.insert(p);
    const long last = p < 5 ? 4 : 7;  // episode ends
    ASSERT_NE(p, last) << "an episode's last observation has no transition";
    const long m = batch.steps[b].item<long>();
    EXPECT_EQ(m, std::min(3L, last - p));
    for (int i = 0; i <= 3; ++i) EXPECT_EQ(batch.pos[b][i].item<long>(), p + std::min<long>(i, m));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(batch.reward_mask[b][i].item<float>(), i < m ? 1.0f : 0.0f);
    EXPECT_EQ(batch.not_terminal[b].item<float>(), p + m == 7 ? 0.0f : 1.0f);  // episode 1 ends terminal
    EXPECT_EQ(batch.action[b][1].item<float>(), static_cast<float>(p < 5 ? p : p - 5));
  }
  EXPECT_EQ(starts, (std::set<long>{0, 1, 2, 3, 5, 6}));
}

TEST(NStepTarget, MatchesAHandComputedReturn) {
  // Two rows, n = 3: row 0 has all three steps, row 1 only two (the episode ends) and a
  // terminal last observation.
  ReplayBatch batch;
  batch.n = 3;
  batch.pos = torch::tensor({0L, 1L, 2L, 3L, 5L, 6L, 7L, 7L}, torch::kInt64).reshape({2, 4});
  batch.steps = torch::tensor({3L, 2L}, torch::kInt64);
  batch.reward_mask = torch::tensor({1.f, 1.f, 1.f, 1.f, 1.f, 0.f}).reshape({2, 3});
  batch.not_terminal = torch::tensor({1.f, 0.f});
  const torch::Tensor rewards = torch::tensor({1.f, 2.f, 3.f, 4.f, 5.f, 1000.f}).reshape({2, 3});
  const torch::Tensor next_v = torch::tensor({10.f, 20.f}).reshape({2, 1});
  const torch::Tensor y = n_step_target(rewards, batch, next_v, 0.9);
  EXPECT_NEAR(y[0][0].item<double>(), 1 + 0.9 * 2 + 0.81 * 3 + 0.729 * 10, 1e-5);
  EXPECT_NEAR(y[1][0].item<double>(), 4 + 0.9 * 5, 1e-5);  // no bootstrap after a terminal, column 2 ignored
  batch.not_terminal = torch::tensor({1.f, 1.f});
  EXPECT_NEAR(n_step_target(rewards, batch, next_v, 0.9)[1][0].item<double>(), 4 + 0.9 * 5 + 0.81 * 20, 1e-5);  // truncation bootstraps
}

TEST(Replay, RingKeepsOnlyObservationsWithTheirHistory) {
  Replay r(tiny_spec(/*capacity=*/10));
  fill(r, {6, 6});  // 14 observations into 10 slots: positions 4..13 remain
  EXPECT_EQ(r.size(), 10);
  sim::Rng rng(9);
  const ReplayBatch batch = r.sample(400, 2, rng);
  for (long b = 0; b < 400; ++b) {
    const long p = batch.pos[b][0].item<long>();
    // Episode 0 is o_0..o_6 at 0..6: o_4 would need o_2, o_3 (overwritten), o_5 needs o_3,
    // o_6 is its last; episode 1 is 7..13 and 13 is its last.
    EXPECT_GE(p, 7);
    EXPECT_NE(p, 13);
  }
  const torch::Tensor f = r.frames(torch::tensor({12L}, torch::kInt64), 3);
  EXPECT_EQ(f[0][0][0][0][0].item<int>(), 13);  // episode 1, t = 3..5
  EXPECT_EQ(f[0][2][0][0][0].item<int>(), 15);
}

TEST(Replay, SaveLoadRoundTrip) {
  const fs::path dir = temp_dir("replay");
  Replay a(tiny_spec(/*capacity=*/12));
  fill(a, {5, 9});  // wraps
  a.save(dir / "replay.pt");
  Replay b(tiny_spec(12));
  b.load(dir / "replay.pt");
  EXPECT_EQ(b.size(), a.size());
  const torch::Tensor all = torch::arange(16 - 12, 16, torch::kInt64);
  EXPECT_TRUE(torch::equal(a.frames(all, 3), b.frames(all, 3)));
  EXPECT_TRUE(torch::equal(a.proprio(all), b.proprio(all)));
  EXPECT_TRUE(torch::equal(a.actions(all), b.actions(all)));
  EXPECT_TRUE(torch::equal(a.rewards(all), b.rewards(all)));
  sim::Rng r1(3), r2(3);
  const ReplayBatch x = a.sample(64, 3, r1), y = b.sample(64, 3, r2);
  EXPECT_TRUE(torch::equal(x.pos, y.pos));
  EXPECT_TRUE(torch::equal(x.not_terminal, y.not_terminal));
  // Recording continues identically after a load.
  a.start_episode(tagged_obs(7, 0));
  b.start_episode(tagged_obs(7, 0));
  EXPECT_TRUE(torch::equal(a.frames(torch::tensor({16L}, torch::kInt64), 3), b.frames(torch::tensor({16L}, torch::kInt64), 3)));
  Replay other(tiny_spec(12, 6));
  EXPECT_THROW(other.load(dir / "replay.pt"), std::invalid_argument);
  fs::remove_all(dir);
}

TEST(Replay, DatasetActionsAreTheOnesTakenAtEachObservation) {
  agents::Dataset ds;
  ds.image_size = 8;
  agents::Episode ep;
  for (int t = 0; t <= 3; ++t) {
    sim::Observation o = tagged_obs(0, t);
    ep.images.push_back(o.image);
    ep.proprio.emplace_back(o.proprio.begin(), o.proprio.end());
    sim::Action a;
    a.motor[0] = t;  // produced o_t
    ep.actions.push_back(a);
    ep.rewards.push_back(static_cast<float>(t));
    ep.camera.push_back(sim::kExpertView);
  }
  ds.episodes = {ep, ep};
  Replay r(tiny_spec(100, 6));
  r.add_dataset(ds);
  EXPECT_EQ(r.size(), 8);
  const torch::Tensor pos = torch::tensor({0L, 2L, 3L, 4L}, torch::kInt64);
  const torch::Tensor a = r.actions(pos);
  EXPECT_EQ(a[0][0].item<float>(), 1.0f);  // taken at o_0: the dataset's action row 1
  EXPECT_EQ(a[1][0].item<float>(), 3.0f);
  EXPECT_EQ(a[2][0].item<float>(), 0.0f);  // the last observation: none
  EXPECT_EQ(r.rewards(pos)[0].item<float>(), 1.0f);
  EXPECT_EQ(r.advance(torch::tensor({2L}, torch::kInt64), 5)[0].item<long>(), 3);
  EXPECT_EQ(r.frames(torch::tensor({4L}, torch::kInt64), 2)[0][0][0][0][0].item<int>(), 0);  // second episode starts afresh
  sim::Rng rng(1);
  const torch::Tensor s = r.sample_positions(200, rng, 1);
  for (long i = 0; i < 200; ++i) EXPECT_NE(r.steps_in_episode(s.narrow(0, i, 1))[0].item<long>(), 0);
}

// A pixel core small enough for unit tests: ready after 10 agent steps.
SacConfig tiny_pixel_config(int batch_size) {
  SacConfig c;
  c.conv_channels = 4;
  c.conv_layers = 2;
  c.feature_dims = 8;
  c.hidden = {16};
  c.batch_size = batch_size;
  c.random_steps = 5;
  c.update_after = 10;
  c.replay_capacity = 200;
  return c;
}

// A tiny pixel core: save after some updates, keep going; a core loaded from the save must
// produce the same losses and actions (everything, RNG states included, is in the checkpoint).
TEST(SacCore, SaveLoadResumesIdentically) {
  const SacConfig c = tiny_pixel_config(8);
  const CoreSpec spec{.action_dims = 9, .proprio_dims = 2, .image_size = 16, .max_stack = 3};
  auto obs_at = [](int t) {
    sim::Observation o;
    o.image.width = o.image.height = 16;
    o.image.rgb.resize(16 * 16 * 3);
    for (std::size_t i = 0; i < o.image.rgb.size(); ++i) o.image.rgb[i] = static_cast<std::uint8_t>((i * 7 + t * 13) % 251);
    o.proprio = {0.1 * t, -0.2 * t};
    return o;
  };
  // Rewards from the replay's own proprio of the reached observations: a function of the batch.
  auto reward_of = [](SacCore& core) {
    return RewardFn([&core](const ReplayBatch& b) {
      return core.replay().proprio(b.pos.narrow(1, 1, b.n).reshape({-1})).select(1, 0).reshape({b.size(), b.n});
    });
  };
  auto run_episode = [&](SacCore& core, int len) {
    sim::Observation o = obs_at(0);
    core.begin_episode(o, false);
    for (int t = 0; t < len; ++t) {
      const sim::Action a = core.act(o, false);
      sim::Step s;
      s.obs = obs_at(t + 1);
      s.reward = 1.0;
      s.truncated = t + 1 == len;
      core.observe(o, a, s);
      o = s.obs;
    }
  };
  torch::manual_seed(4);
  const fs::path dir = temp_dir("core");
  SacCore a(c, spec, 11);
  run_episode(a, 12);
  ASSERT_TRUE(a.ready());
  for (int u = 0; u < 3; ++u) a.update(reward_of(a));
  // Built before the save: its weight init draws from LibTorch's generator, which the save records.
  SacCore b(c, spec, 99);  // different seed: everything must come from the checkpoint
  a.save(dir);
  std::vector<double> la, lb;
  for (SacCore* core : {&a, &b}) {
    if (core == &b) b.load(dir);  // restores LibTorch's generator as it was at the save
    run_episode(*core, 6);
    auto& out = core == &a ? la : lb;
    for (int u = 0; u < 2; ++u) {
      const auto s = core->update(reward_of(*core));
      out.push_back(s.at("q_loss"));
      out.push_back(s.at("actor_loss"));
      out.push_back(s.at("alpha"));
    }
    core->begin_episode(obs_at(0), true);
    const sim::Action act = core->act(obs_at(0), true);
    out.push_back(act.motor[0]);
    out.push_back(act.sensor[2]);
  }
  ASSERT_EQ(la.size(), lb.size());
  for (std::size_t i = 0; i < la.size(); ++i) EXPECT_DOUBLE_EQ(la[i], lb[i]) << i;
  fs::remove_all(dir);
}

// reward_env_corr: the batch correlation of the method's reward with the env's, +1 for the env's
// own reward, -1 for its negative, 0 for a constant one (what train.csv says of an imitation reward).
TEST(SacCore, LogsTheCorrelationOfItsRewardWithTheEnvReward) {
  const SacConfig c = tiny_pixel_config(16);
  torch::manual_seed(6);
  SacCore core(c, {.action_dims = 6, .proprio_dims = 2, .image_size = 16, .max_stack = 3}, 3);
  sim::Observation o;
  o.image.width = o.image.height = 16;
  o.image.rgb.assign(16 * 16 * 3, 7);
  o.proprio = {0, 0};
  core.begin_episode(o, false);
  for (int t = 0; t < 40; ++t) {
    const sim::Action a = core.act(o, false);
    sim::Step s;
    s.obs = o;
    s.reward = t % 5;
    s.truncated = t + 1 == 40;
    core.observe(o, a, s);
  }
  ASSERT_TRUE(core.ready());
  auto env_reward = [&core](double sign) {
    return RewardFn([&core, sign](const ReplayBatch& b) {
      std::vector<torch::Tensor> cols;
      for (int i = 0; i < b.n; ++i) cols.push_back(sign * core.replay().rewards(b.at(i)));
      return torch::stack(cols, 1);
    });
  };
  EXPECT_NEAR(core.update(env_reward(1)).at("reward_env_corr"), 1.0, 1e-9);
  EXPECT_NEAR(core.update(env_reward(-2)).at("reward_env_corr"), -1.0, 1e-9);
  EXPECT_EQ(core.update([](const ReplayBatch& b) { return torch::full({b.size(), b.n}, 0.5); }).at("reward_env_corr"), 0.0);
}

TEST(SacConfig, RejectsUnknownKeysAndBadValues) {
  EXPECT_THROW(SacConfig::from_json({{"n_steps", 3}}), std::invalid_argument);
  EXPECT_THROW(SacConfig::from_json({{"input", "depth"}}), std::invalid_argument);
  EXPECT_EQ(SacConfig::from_json({{"input", "state"}, {"n_step", 5}}).n_step, 5);
  EXPECT_EQ(SacConfig::from_json(SacConfig{}.to_json()).to_json(), SacConfig{}.to_json());
}

}  // namespace
}  // namespace sb::baselines::common
