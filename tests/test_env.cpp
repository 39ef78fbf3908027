// Env-level checks: rewards on constructed states, rendering, action repeat, camera control,
// determinism of images and the random-policy returns DMC shows.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numeric>

#include "sim/env.hpp"

using namespace sb::sim;

namespace {

EnvConfig config(const char* env, Viewpoint view = kExpertView, bool render = true) {
  EnvConfig c;
  c.env = env;
  c.start_view = view;
  c.render = render;
  return c;
}

bool is_robot_colour(const Image& img, int row, int col) {
  const int r = img.at(row, col, 0), g = img.at(row, col, 1), b = img.at(row, col, 2);
  return r > 90 && r > g + 20 && g > b;  // orange: (0.7, 0.5, 0.3) under light
}

Action random_action(Rng& rng) {
  Action a;
  for (double& m : a.motor) m = rng.uniform(-1, 1);
  return a;
}

}  // namespace

TEST(EnvRewards, CheetahStillIsZeroAndFiveMetresPerSecondIsHalf) {
  Env env(config("cheetah", kExpertView, false));
  env.reset(0);
  auto& p = env.physics();
  EXPECT_NEAR(env.task().reward(p), 0.0, 0.01);  // settled, at rest
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(p.dof());
  qd[0] = 5.0;  // the whole robot slides at 5 m/s
  p.reset(p.q(), qd);
  EXPECT_NEAR(p.com_velocity().x(), 5.0, 1e-9);
  EXPECT_NEAR(env.task().reward(p), 0.5, 1e-9);
}

TEST(EnvRewards, WalkerUprightAtRestGivesOneSixth) {
  Env env(config("walker", kExpertView, false));
  auto& p = env.physics();
  p.reset(Eigen::VectorXd::Zero(p.dof()), Eigen::VectorXd::Zero(p.dof()));  // standing, torso at 1.3
  EXPECT_NEAR(env.task().reward(p), 1.0 / 6.0, 1e-12);
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(p.dof());
  qd[0] = 1.0;
  p.reset(Eigen::VectorXd::Zero(p.dof()), qd);
  EXPECT_NEAR(env.task().reward(p), 1.0, 1e-12);
}

TEST(EnvObservations, SizesAndLayout) {
  Env walker(config("walker", kExpertView, false)), cheetah(config("cheetah", kExpertView, false));
  const Observation w = walker.reset(1), c = cheetah.reset(1);
  ASSERT_EQ(w.proprio.size(), 24u);
  ASSERT_EQ(c.proprio.size(), 17u);
  // Walker orientation pairs are (cos, sin) of each body's pitch.
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(w.proprio[2 * i] * w.proprio[2 * i] + w.proprio[2 * i + 1] * w.proprio[2 * i + 1], 1.0, 1e-9);
  EXPECT_NEAR(w.proprio[14], walker.physics().link_pose(0).translation().z(), 1e-9);  // torso height
  EXPECT_TRUE(w.image.rgb.empty());
}

TEST(EnvRender, TorsoIsNearTheImageCentreAtTheExpertView) {
  for (const char* name : {"walker", "cheetah"}) {
    Env env(config(name));
    const Observation obs = env.reset(2);
    ASSERT_EQ(obs.image.width, 64);
    ASSERT_EQ(obs.image.height, 64);
    // The camera looks at the torso origin; the rendered torso must cover the image centre.
    const Eigen::Vector3d torso_origin = env.physics().spec().links[0].pivot + Eigen::Vector3d(env.physics().q()[0], 0, env.physics().q()[1]);
    EXPECT_NEAR((env.lookat() - torso_origin).norm(), 0.0, 1e-12);
    int robot_near_centre = 0;
    for (int r = 29; r <= 34; ++r)
      for (int c = 29; c <= 34; ++c) robot_near_centre += is_robot_colour(obs.image, r, c);
    EXPECT_GT(robot_near_centre, 3) << name << ": the torso should cover the image centre";
  }
}

TEST(EnvRender, ViewsDifferAndImagesAreNotUniform) {
  Env env(config("walker"));
  env.reset(4);
  const Image expert = env.render(kExpertView), hard = env.render({5, 60, -20});
  std::size_t differing = 0;
  for (std::size_t i = 0; i < expert.rgb.size(); ++i) differing += std::abs(expert.rgb[i] - hard.rgb[i]) > 8;
  EXPECT_GT(differing, expert.rgb.size() / 10);
  for (const Image* img : {&expert, &hard}) {
    const double mean = std::accumulate(img->rgb.begin(), img->rgb.end(), 0.0) / img->rgb.size();
    double var = 0.0;
    for (auto v : img->rgb) var += (v - mean) * (v - mean);
    EXPECT_GT(std::sqrt(var / img->rgb.size()), 10.0);
  }
}

TEST(EnvRender, SameSeedGivesIdenticalImageBytes) {
  auto run = [] {
    Env env(config("cheetah", {5, 60, -20}));
    Rng rng(9);
    std::vector<std::uint8_t> bytes = env.reset(9).image.rgb;
    for (int t = 0; t < 50; ++t) {
      const Step s = env.step(random_action(rng));
      bytes.insert(bytes.end(), s.obs.image.rgb.begin(), s.obs.image.rgb.end());
    }
    return bytes;
  };
  EXPECT_TRUE(run() == run());
}

TEST(EnvRender, ManyEnvironmentsInOneProcess) {
  // Interleaved rendering from two contexts gives the same images as one env alone.
  Env a(config("walker")), b(config("cheetah", {1, 120, -30}));
  const Image a0 = a.reset(1).image, b0 = b.reset(1).image;
  Env solo(config("walker"));
  EXPECT_TRUE(solo.reset(1).image == a0);
  EXPECT_TRUE(b.render() == b0);
  EXPECT_FALSE(a0 == b0);
}

TEST(EnvStep, ActionRepeatSumsRewardsAndTruncatesAtTheTimeLimit) {
  EnvConfig one = config("walker", kExpertView, false), two = one;
  one.action_repeat = 1;
  Env e1(one), e2(two);
  e1.reset(3);
  e2.reset(3);
  Action act;
  act.motor = {0.3, -0.2, 0.1, 0.5, -0.4, 0.2};
  for (int t = 0; t < 10; ++t) {
    const double r = e1.step(act).reward + e1.step(act).reward;
    EXPECT_NEAR(e2.step(act).reward, r, 1e-12);
  }
  EXPECT_EQ(e2.max_agent_steps(), 500);
  Step last;
  int steps = 10;
  while (!(last = e2.step(act)).truncated) ++steps;
  EXPECT_EQ(steps + 1, 500);
  EXPECT_EQ(e2.control_steps(), 1000);
  EXPECT_FALSE(last.terminated);
}

TEST(EnvStep, SensorActionsMoveAndClipTheCamera) {
  EnvConfig c = config("cheetah", {5, 60, -20}, false);
  c.sensor_scale = {0.5, 2.0, 1.0};
  Env env(c);
  EXPECT_EQ(env.reset(0).camera, (Viewpoint{5, 60, -20}));
  Action a;
  a.sensor = {1.0, -1.0, 3.0};  // the last is clipped to 1
  EXPECT_EQ(env.step(a).obs.camera, (Viewpoint{5.5, 58, -19}));
  a.sensor = {-1, -1, 1};
  Viewpoint v;
  for (int t = 0; t < 40; ++t) v = env.step(a).obs.camera;
  EXPECT_EQ(v, (Viewpoint{0, 0, 0}));  // clipped to the ranges
  EXPECT_EQ(env.reset(1).camera, (Viewpoint{5, 60, -20}));  // each episode restarts the camera

  c.fixed_camera = true;
  Env fixed(c);
  fixed.reset(0);
  a.sensor = {1, 1, 1};
  EXPECT_EQ(fixed.step(a).obs.camera, (Viewpoint{5, 60, -20}));
}

TEST(EnvStep, RandomPolicyReturnsLookLikeDmc) {
  // DMC's random policies: walker-walk scores tens, cheetah-run single digits to tens.
  for (const char* name : {"walker", "cheetah"}) {
    Env env(config(name, kExpertView, false));
    Rng rng(21);
    std::vector<double> returns;
    for (int episode = 0; episode < 5; ++episode) {
      env.reset(100 + episode);
      double ret = 0.0;
      Step s;
      do {
        s = env.step(random_action(rng));
        ret += s.reward;
      } while (!s.terminated && !s.truncated);
      returns.push_back(ret);
    }
    const double mean = std::accumulate(returns.begin(), returns.end(), 0.0) / returns.size();
    std::cout << "[ random returns ] " << name << ":";
    for (double r : returns) std::cout << " " << r;
    std::cout << "  mean " << mean << "\n";
    RecordProperty(std::string(name) + "_random_return", std::to_string(mean));
    if (std::string(name) == "walker") {
      EXPECT_GT(mean, 10.0);
      EXPECT_LT(mean, 150.0);
    } else {
      EXPECT_GT(mean, 0.5);
      EXPECT_LT(mean, 60.0);
    }
  }
}
