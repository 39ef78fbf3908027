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

}  // namespace sb::bench
