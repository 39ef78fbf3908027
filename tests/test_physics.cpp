// Physics checks from sim.md sections 1, 2, 5 and 7: masses, the planar constraint, stability,
// determinism, joint limits and free fall.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/physics.hpp"
#include "sim/rng.hpp"
#include "sim/tasks.hpp"

using namespace sb::sim;

TEST(RobotSpec, WalkerMassesMatchMujoco) {
  const RobotSpec s = walker_spec();
  ASSERT_EQ(s.links.size(), 7u);
  EXPECT_NEAR(s.links[0].mass, 10.6730, 1e-3);
  EXPECT_NEAR(s.links[1].mass, 4.0579, 1e-3);
  EXPECT_NEAR(s.links[2].mass, 2.7814, 1e-3);
  EXPECT_NEAR(s.links[3].mass, 2.0944, 1e-3);
  EXPECT_NEAR(s.links[0].inertia.x(), 0.44316, 1e-4);
  EXPECT_NEAR(s.links[3].inertia.x(), 0.00249, 1e-5);
  EXPECT_NEAR(s.links[3].inertia.z(), 0.01394, 1e-5);
  EXPECT_NEAR(s.links[1].inertia.y(), 0.09330 + 0.01, 1e-4);  // armature folded in
  PlanarPhysics p(s);
  EXPECT_NEAR(p.total_mass(), 28.540, 2e-3);
  EXPECT_NEAR(p.com_position().x(), 0.0088, 1e-3);
  EXPECT_NEAR(p.com_position().z(), 0.7723, 1e-3);
  EXPECT_NEAR(p.lowest_point(), 0.0, 1e-12);  // feet touch the floor at qpos0
  EXPECT_EQ(actuated_count(s), 6);
}

TEST(RobotSpec, CheetahMassesMatchMujoco) {
  const RobotSpec s = cheetah_spec();
  ASSERT_EQ(s.links.size(), 7u);
  PlanarPhysics p(s);
  EXPECT_NEAR(p.total_mass(), 14.0, 1e-9);  // settotalmass
  EXPECT_NEAR(s.links[0].mass, 6.2502, 1e-3);
  EXPECT_NEAR(s.links[0].com.x(), 0.1524, 1e-3);
  EXPECT_NEAR(s.links[0].com.z(), 0.7254, 1e-3);
  EXPECT_NEAR(s.links[0].inertia.y(), 0.89712, 1e-3);
  EXPECT_NEAR(s.links[1].mass, 1.5435, 1e-3);
  EXPECT_NEAR(s.links[6].mass, 0.8845, 1e-3);
  EXPECT_NEAR(s.links[6].inertia.y(), 0.00353 + 0.1, 1e-4);
  EXPECT_NEAR(p.com_position().x(), 0.0378, 1e-3);
  EXPECT_NEAR(p.com_position().z(), 0.551, 1e-3);
  EXPECT_NEAR(p.lowest_point(), 0.076, 2e-3);  // the back foot hangs 7.6 cm above the floor
}

namespace {

Eigen::VectorXd random_ctrl(Rng& rng, int n, bool maximal) {
  Eigen::VectorXd u(n);
  for (int i = 0; i < n; ++i) u[i] = maximal ? (rng.uniform() < 0.5 ? -1.0 : 1.0) : rng.uniform(-1, 1);
  return u;
}

}  // namespace

class PerRobot : public ::testing::TestWithParam<const char*> {};

TEST_P(PerRobot, PlanarConstraintHolds) {
  auto task = make_task(GetParam());
  PlanarPhysics p(task->robot());
  Rng rng(3);
  task->initialize_episode(p, rng);
  double worst = 0.0;
  for (int t = 0; t < 1000; ++t) {
    p.step(random_ctrl(rng, p.num_actuators(), false));
    for (int i = 0; i < static_cast<int>(p.spec().links.size()); ++i) {
      const Eigen::Isometry3d pose = p.link_pose(i);
      const Eigen::Matrix3d r = pose.linear();
      // y stays put, and the rotation is about y only (no roll, no yaw).
      worst = std::max({worst, std::abs(pose.translation().y() - p.spec().links[i].com.y()), std::abs(r(1, 1) - 1.0), std::abs(r(0, 1)),
                        std::abs(r(1, 0)), std::abs(r(2, 1)), std::abs(r(1, 2))});
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST_P(PerRobot, NoBlowUpUnderRandomMaximalActions) {
  auto task = make_task(GetParam());
  PlanarPhysics p(task->robot());
  Rng rng(11);
  for (int episode = 0; episode < 10; ++episode) {
    task->initialize_episode(p, rng);
    double max_speed = 0.0;
    for (int t = 0; t < 1000; ++t) {
      p.step(random_ctrl(rng, p.num_actuators(), true));
      ASSERT_TRUE(p.healthy()) << "episode " << episode << " step " << t;
      max_speed = std::max(max_speed, p.qd().cwiseAbs().maxCoeff());
    }
    EXPECT_LT(max_speed, 200.0) << "episode " << episode;
    EXPECT_GT(p.lowest_point(), -0.05) << "sank into the floor, episode " << episode;
    EXPECT_LT(p.com_position().z(), 3.0) << "flew off, episode " << episode;
  }
}

TEST_P(PerRobot, SameSeedAndActionsGiveIdenticalStates) {
  auto task = make_task(GetParam());
  auto rollout = [&] {
    PlanarPhysics p(task->robot());
    Rng rng(5);
    task->initialize_episode(p, rng);
    std::vector<double> trace;
    for (int t = 0; t < 300; ++t) {
      p.step(random_ctrl(rng, p.num_actuators(), false));
      const Eigen::VectorXd q = p.q(), qd = p.qd();
      trace.insert(trace.end(), q.data(), q.data() + q.size());
      trace.insert(trace.end(), qd.data(), qd.data() + qd.size());
    }
    return trace;
  };
  const auto a = rollout(), b = rollout();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b) << "trajectories differ bit-wise";
}

TEST_P(PerRobot, JointLimitsHoldUnderFullTorque) {
  auto task = make_task(GetParam());
  PlanarPhysics p(task->robot());
  for (double sign : {-1.0, 1.0}) {
    // Held high in the air, every joint pushed into one end of its range for 1 s.
    Eigen::VectorXd q = Eigen::VectorXd::Zero(p.dof());
    q[1] = 20.0;
    p.reset(q, Eigen::VectorXd::Zero(p.dof()));
    Eigen::VectorXd u = Eigen::VectorXd::Constant(p.num_actuators(), sign);
    const double control_dt = p.spec().physics_dt * p.spec().substeps;
    double worst = 0.0;
    for (int t = 0; t * control_dt < 1.0; ++t) {
      p.step(u);
      const Eigen::VectorXd qn = p.q();
      for (int i = 1; i < static_cast<int>(p.spec().links.size()); ++i) {
        const LinkSpec& l = p.spec().links[i];
        worst = std::max({worst, l.lower - qn[2 + i], qn[2 + i] - l.upper});
      }
    }
    EXPECT_LT(worst, 0.05) << "limit overshoot (rad), sign " << sign;
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, PerRobot, ::testing::Values("walker", "cheetah"));

TEST(Physics, FreeFallHasNoHiddenDrag) {
  PlanarPhysics p(walker_spec());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(p.dof());
  q[1] = 50.0;
  p.reset(q, Eigen::VectorXd::Zero(p.dof()));
  const double dt = p.spec().physics_dt;
  const int n = 10 * p.spec().substeps;
  for (int t = 0; t < 10; ++t) p.step(nullptr);
  // Semi-implicit Euler: z_n = z_0 - g dt^2 n (n + 1) / 2.
  EXPECT_NEAR(p.q()[1], 50.0 - 9.81 * dt * dt * n * (n + 1) / 2.0, 1e-9);
  EXPECT_NEAR(p.qd()[1], -9.81 * dt * n, 1e-9);
  EXPECT_NEAR(p.qd()[0], 0.0, 1e-12);
}

TEST(Physics, WalkerStandsAtQpos0) {
  PlanarPhysics p(walker_spec());
  EXPECT_NEAR(p.link_pose(0).translation().z(), 1.3, 1e-12);
  for (int t = 0; t < 4; ++t) p.step(nullptr);  // 0.1 s: contacts hold it
  EXPECT_NEAR(p.link_pose(0).translation().z(), 1.3, 0.01);
  EXPECT_GT(p.lowest_point(), -0.01);
}

TEST(Physics, GroundFrictionStopsASlidingRobot) {
  // Cheetah resting on its feet, root shoved forward at 2 m/s: friction (mu = 1) must stop it.
  auto task = make_task("cheetah");
  PlanarPhysics p(task->robot());
  Rng rng(1);
  task->initialize_episode(p, rng);
  Eigen::VectorXd qd = p.qd();
  qd[0] = 2.0;
  p.reset(p.q(), qd);
  for (int t = 0; t < 500; ++t) p.step(nullptr);  // 5 s: the legs' springs rock it, then it rests
  EXPECT_LT(std::abs(p.com_velocity().x()), 0.01);
  EXPECT_GT(p.q()[0], 0.0);
  EXPECT_LT(p.q()[0], 0.5);  // v^2 / (2 mu g) = 0.2 m for a sliding block; without friction ~10 m
}
