#include "benchmarks/report/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/rng.hpp"

namespace sb::bench {

double interquartile_mean(std::vector<double> x) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(x.begin(), x.end());
  const std::size_t cut = x.size() / 4;
  double sum = 0;
  for (std::size_t i = cut; i < x.size() - cut; ++i) sum += x[i];
  return sum / static_cast<double>(x.size() - 2 * cut);
}

namespace {

// numpy.percentile's default (linear between the closest ranks) on sorted values.
double percentile(const std::vector<double>& sorted, double q) {
  const double pos = q / 100.0 * static_cast<double>(sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos)), hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

}  // namespace

Interval stratified_bootstrap(const std::vector<std::vector<std::vector<double>>>& groups, const GroupStatistic& stat, int resamples) {
  sim::Rng rng(0x1A7E4B0071ull);  // fixed: the same interval on every regeneration
  std::vector<double> stats;
  stats.reserve(resamples);
  std::vector<std::vector<double>> sample(groups.size());
  for (int b = 0; b < resamples; ++b) {
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const auto& seeds = groups[g];
      sample[g].clear();
      for (std::size_t i = 0; i < seeds.size(); ++i) {
        const auto& s = seeds[static_cast<std::size_t>(rng.uniform() * static_cast<double>(seeds.size()))];
        sample[g].insert(sample[g].end(), s.begin(), s.end());
      }
    }
    stats.push_back(stat(sample));
  }
  std::sort(stats.begin(), stats.end());
  return {percentile(stats, 2.5), percentile(stats, 97.5)};
}

IqmInterval iqm_interval(const std::vector<std::vector<double>>& per_seed, int resamples) {
  std::vector<std::vector<double>> seeds;
  for (const auto& s : per_seed)
    if (!s.empty()) seeds.push_back(s);
  IqmInterval out;
  std::vector<double> all;
  for (const auto& s : seeds) all.insert(all.end(), s.begin(), s.end());
  out.iqm = interquartile_mean(all);
  if (seeds.empty()) {
    out.note = "no per-episode returns (eval_episodes.csv)";
    return out;
  }
  if (seeds.size() < 2) {
    out.note = "none: 1 seed";
    return out;
  }
  const Interval ci = stratified_bootstrap({seeds}, [](const auto& pooled) { return interquartile_mean(pooled[0]); }, resamples);
  out.low = ci.low, out.high = ci.high;
  out.has_interval = true;
  out.note = "95% stratified bootstrap over " + std::to_string(seeds.size()) + " seeds";  // no comma: a CSV field
  return out;
}

}  // namespace sb::bench
