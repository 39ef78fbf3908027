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

IqmInterval iqm_interval(const std::vector<std::vector<double>>& per_seed, int resamples) {
  std::vector<const std::vector<double>*> seeds;
  for (const auto& s : per_seed)
    if (!s.empty()) seeds.push_back(&s);
  IqmInterval out;
  std::vector<double> all;
  for (const auto* s : seeds) all.insert(all.end(), s->begin(), s->end());
  out.iqm = interquartile_mean(all);
  if (seeds.empty()) {
    out.note = "no per-episode returns (eval_episodes.csv)";
    return out;
  }
  if (seeds.size() < 2) {
    out.note = "none: 1 seed";
    return out;
  }
  sim::Rng rng(0x1A7E4B0071ull);  // fixed: the same interval on every regeneration
  std::vector<double> stats;
  stats.reserve(resamples);
  for (int b = 0; b < resamples; ++b) {
    std::vector<double> sample;
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      const auto* s = seeds[static_cast<std::size_t>(rng.uniform() * static_cast<double>(seeds.size()))];
      sample.insert(sample.end(), s->begin(), s->end());
    }
    stats.push_back(interquartile_mean(sample));
  }
  std::sort(stats.begin(), stats.end());
  out.low = percentile(stats, 2.5);
  out.high = percentile(stats, 97.5);
  out.has_interval = true;
  out.note = "95% stratified bootstrap over " + std::to_string(seeds.size()) + " seeds";  // no comma: a CSV field
  return out;
}

}  // namespace sb::bench
