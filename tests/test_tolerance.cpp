#include <gtest/gtest.h>

#include <cmath>

#include "sim/tasks.hpp"
#include "sim/tolerance.hpp"

using namespace sb::sim;

TEST(Tolerance, InsideBoundsIsOne) {
  EXPECT_DOUBLE_EQ(tolerance(1.5, {1.2, kInf, 0.6}), 1.0);
  EXPECT_DOUBLE_EQ(tolerance(1.2, {1.2, kInf, 0.6}), 1.0);  // bounds are inclusive
}

TEST(Tolerance, ZeroMarginIsAStep) {
  EXPECT_DOUBLE_EQ(tolerance(0.9, {1.0, 2.0, 0.0}), 0.0);
  EXPECT_DOUBLE_EQ(tolerance(1.0, {1.0, 2.0, 0.0}), 1.0);
}

TEST(Tolerance, WalkerStandingGaussianOracles) {
  const ToleranceSpec standing{1.2, kInf, 0.6, Sigmoid::kGaussian, 0.1};
  EXPECT_NEAR(tolerance(0.9, standing), std::pow(10.0, -0.25), 1e-12);
  EXPECT_NEAR(tolerance(0.6, standing), 0.1, 1e-12);
  EXPECT_NEAR(tolerance(0.3, standing), std::pow(10.0, -2.25), 1e-12);
}

TEST(Tolerance, LinearMoveOracles) {
  const ToleranceSpec move{1.0, kInf, 0.5, Sigmoid::kLinear, 0.5};
  EXPECT_NEAR(tolerance(0.5, move), 0.5, 1e-12);
  EXPECT_NEAR(tolerance(1.3, move), 1.0, 1e-12);
  EXPECT_NEAR(tolerance(-0.2, move), 0.0, 1e-12);
  EXPECT_NEAR(tolerance(0.0, move), 0.0, 1e-12);
}

TEST(Tolerance, EverySigmoidHitsValueAtMargin) {
  for (Sigmoid s : {Sigmoid::kGaussian, Sigmoid::kHyperbolic, Sigmoid::kLongTail, Sigmoid::kReciprocal, Sigmoid::kCosine,
                    Sigmoid::kLinear, Sigmoid::kQuadratic, Sigmoid::kTanhSquared}) {
    const ToleranceSpec spec{0.0, 1.0, 2.0, s, 0.3};
    EXPECT_NEAR(tolerance(3.0, spec), 0.3, 1e-9) << static_cast<int>(s);   // one margin above
    EXPECT_NEAR(tolerance(-2.0, spec), 0.3, 1e-9) << static_cast<int>(s);  // one margin below
    EXPECT_NEAR(tolerance(1.0 + 1e-9, spec), 1.0, 1e-6) << static_cast<int>(s);
    const double half = tolerance(2.0, spec);
    EXPECT_GT(half, 0.3);
    EXPECT_LT(half, 1.0);
  }
}

TEST(Tolerance, SigmoidShapes) {
  // Values at half a margin, from the closed forms in sim.md section 3.
  const double v1 = 0.1, d = 0.5;
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kGaussian), std::exp(-0.5 * d * d * -2 * std::log(v1)), 1e-12);
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kHyperbolic), 1 / std::cosh(d * std::acosh(1 / v1)), 1e-12);
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kLongTail), 1 / (d * d * (1 / v1 - 1) + 1), 1e-12);
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kReciprocal), 1 / (d * (1 / v1 - 1) + 1), 1e-12);
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kLinear), 1 - d * 0.9, 1e-12);
  EXPECT_NEAR(sigmoid_value(d, v1, Sigmoid::kQuadratic), 1 - d * d * 0.9, 1e-12);
  // Linear, quadratic and cosine reach exactly 0 beyond their support.
  EXPECT_EQ(sigmoid_value(5.0, v1, Sigmoid::kLinear), 0.0);
  EXPECT_EQ(sigmoid_value(5.0, v1, Sigmoid::kQuadratic), 0.0);
  EXPECT_EQ(sigmoid_value(5.0, v1, Sigmoid::kCosine), 0.0);
}

TEST(Tolerance, RejectsBadArguments) {
  EXPECT_THROW(tolerance(0, {2.0, 1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(tolerance(0, {0.0, 1.0, -1.0}), std::invalid_argument);
  EXPECT_THROW(tolerance(5, {0.0, 1.0, 1.0, Sigmoid::kGaussian, 0.0}), std::invalid_argument);
  EXPECT_THROW(parse_sigmoid("sigmoidal"), std::invalid_argument);
  EXPECT_EQ(parse_sigmoid("long_tail"), Sigmoid::kLongTail);
}

TEST(Rewards, WalkerClosedForms) {
  // Upright, at rest, tall enough: (3*1 + 1)/4 * (5*0 + 1)/6 = 1/6.
  EXPECT_NEAR(WalkerWalk::reward_from(1.3, 1.0, 0.0), 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(WalkerWalk::reward_from(1.2, 1.0, 1.0), 1.0, 1e-12);
  EXPECT_NEAR(WalkerWalk::reward_from(1.2, 1.0, 0.5), (5 * 0.5 + 1) / 6.0, 1e-12);
  // Lying flat on the floor: standing ~ 0, upright (1 + 0)/2.
  EXPECT_NEAR(WalkerWalk::reward_from(0.07, 0.0, 0.0), (3 * std::pow(0.1, std::pow(1.13 / 0.6, 2)) + 0.5) / 4 / 6, 1e-9);
}

TEST(Rewards, CheetahClosedForms) {
  EXPECT_NEAR(CheetahRun::reward_from(5.0), 0.5, 1e-12);
  EXPECT_NEAR(CheetahRun::reward_from(12.0), 1.0, 1e-12);
  EXPECT_NEAR(CheetahRun::reward_from(-1.0), 0.0, 1e-12);
  EXPECT_NEAR(CheetahRun::reward_from(0.0), 0.0, 1e-12);
}
