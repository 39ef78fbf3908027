// dm_control's rewards.tolerance: 1 inside [lower, upper], decaying outside by a sigmoid that
// equals `value_at_margin` at distance `margin` from the nearest bound.
#pragma once

#include <limits>
#include <string_view>

namespace sb::sim {

enum class Sigmoid { kGaussian, kHyperbolic, kLongTail, kReciprocal, kCosine, kLinear, kQuadratic, kTanhSquared };

Sigmoid parse_sigmoid(std::string_view name);  // throws std::invalid_argument

struct ToleranceSpec {
  double lower = 0.0;
  double upper = 0.0;
  double margin = 0.0;
  Sigmoid sigmoid = Sigmoid::kGaussian;
  double value_at_margin = 0.1;
};

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Sigmoid value S(d) for a normalised distance d >= 0 with S(0) = 1 and S(1) = value_at_margin.
double sigmoid_value(double d, double value_at_margin, Sigmoid sigmoid);

// Throws std::invalid_argument for lower > upper, margin < 0 or a value_at_margin the sigmoid
// does not allow.
double tolerance(double x, const ToleranceSpec& spec);

}  // namespace sb::sim
