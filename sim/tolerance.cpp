#include "sim/tolerance.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace sb::sim {

Sigmoid parse_sigmoid(std::string_view name) {
  if (name == "gaussian") return Sigmoid::kGaussian;
  if (name == "hyperbolic") return Sigmoid::kHyperbolic;
  if (name == "long_tail") return Sigmoid::kLongTail;
  if (name == "reciprocal") return Sigmoid::kReciprocal;
  if (name == "cosine") return Sigmoid::kCosine;
  if (name == "linear") return Sigmoid::kLinear;
  if (name == "quadratic") return Sigmoid::kQuadratic;
  if (name == "tanh_squared") return Sigmoid::kTanhSquared;
  throw std::invalid_argument("unknown sigmoid '" + std::string(name) + "'");
}

namespace {
void require_open_unit(double v, const char* sigmoid) {
  if (!(v > 0.0 && v < 1.0))
    throw std::invalid_argument(std::string("value_at_margin must be in (0, 1) for the ") + sigmoid + " sigmoid");
}
void require_half_open_unit(double v, const char* sigmoid) {
  if (!(v >= 0.0 && v < 1.0))
    throw std::invalid_argument(std::string("value_at_margin must be in [0, 1) for the ") + sigmoid + " sigmoid");
}
}  // namespace

double sigmoid_value(double d, double v1, Sigmoid sigmoid) {
  switch (sigmoid) {
    case Sigmoid::kGaussian: {
      require_open_unit(v1, "gaussian");
      const double s = std::sqrt(-2.0 * std::log(v1));
      return std::exp(-0.5 * (d * s) * (d * s));
    }
    case Sigmoid::kHyperbolic: {
      require_open_unit(v1, "hyperbolic");
      const double s = std::acosh(1.0 / v1);
      return 1.0 / std::cosh(d * s);
    }
    case Sigmoid::kLongTail: {
      require_open_unit(v1, "long_tail");
      const double s = std::sqrt(1.0 / v1 - 1.0);
      return 1.0 / ((d * s) * (d * s) + 1.0);
    }
    case Sigmoid::kReciprocal: {
      require_open_unit(v1, "reciprocal");
      const double s = 1.0 / v1 - 1.0;
      return 1.0 / (std::abs(d) * s + 1.0);
    }
    case Sigmoid::kCosine: {
      require_half_open_unit(v1, "cosine");
      const double s = std::acos(2.0 * v1 - 1.0) / std::numbers::pi;
      const double ds = d * s;
      return std::abs(ds) < 1.0 ? (1.0 + std::cos(std::numbers::pi * ds)) / 2.0 : 0.0;
    }
    case Sigmoid::kLinear: {
      require_half_open_unit(v1, "linear");
      const double ds = d * (1.0 - v1);
      return std::abs(ds) < 1.0 ? 1.0 - ds : 0.0;
    }
    case Sigmoid::kQuadratic: {
      require_half_open_unit(v1, "quadratic");
      const double ds = d * std::sqrt(1.0 - v1);
      return std::abs(ds) < 1.0 ? 1.0 - ds * ds : 0.0;
    }
    case Sigmoid::kTanhSquared: {
      require_open_unit(v1, "tanh_squared");
      const double s = std::atanh(std::sqrt(1.0 - v1));
      const double t = std::tanh(d * s);
      return 1.0 - t * t;
    }
  }
  throw std::invalid_argument("unknown sigmoid");
}

double tolerance(double x, const ToleranceSpec& spec) {
  if (spec.lower > spec.upper) throw std::invalid_argument("tolerance: lower bound must not exceed upper bound");
  if (spec.margin < 0.0) throw std::invalid_argument("tolerance: margin must be non-negative");
  if (x >= spec.lower && x <= spec.upper) return 1.0;
  if (spec.margin == 0.0) return 0.0;
  const double d = (x < spec.lower ? spec.lower - x : x - spec.upper) / spec.margin;
  return sigmoid_value(d, spec.value_at_margin, spec.sigmoid);
}

}  // namespace sb::sim
