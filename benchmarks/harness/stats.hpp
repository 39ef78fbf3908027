#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace sb::bench {

// Median (NaN for no values): benchmarks quote medians of several runs.
inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Mean (NaN for no values).
inline double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

// Mean of the values that are not NaN (NaN when none is): a run without a camera or without an
// evaluation at some step adds nothing rather than poisoning the group's mean.
inline double mean_skipping_nan(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (!std::isnan(x)) s += x, ++n;
  return n ? s / n : NAN;
}

}  // namespace sb::bench
