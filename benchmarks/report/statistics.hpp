// Issue 18's statistics for the report: the interquartile mean (IQM) over seeds x final-eval
// episodes and a 95% stratified-bootstrap confidence interval of it, as rliable reports (Agarwal
// et al. 2021): a row is one task, so the bootstrap resamples its runs (seeds) with replacement,
// each drawn seed bringing all of its episodes. The bootstrap's generator has a fixed seed, so a
// report regenerates byte-identically. With one seed there is no interval to have.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace sb::bench {

// scipy.stats.trim_mean(x, 0.25): drop floor(n / 4) values at each end of the sorted x, average
// the rest (the plain mean below 4 values). NaN for no values.
double interquartile_mean(std::vector<double> x);

struct IqmInterval {
  double iqm = 0, low = 0, high = 0;
  bool has_interval = false;  // at least 2 seeds
  std::string note;           // "95% stratified bootstrap over N seeds" or why there is none
};

// `per_seed`: each seed's final-eval episode returns. Seeds without episodes are left out.
IqmInterval iqm_interval(const std::vector<std::vector<double>>& per_seed, int resamples = 2000);

// The 95% percentile interval of `stat` under a stratified bootstrap: `groups[g][k]` holds seed
// k's values in group g (e.g. one task's runs); each resample draws every group's seeds with
// replacement, apart from the other groups, and hands `stat` each group's drawn values
// concatenated. The generator's seed is fixed, so the interval is the same on every call.
// Every group needs 1+ seeds.
struct Interval {
  double low = 0, high = 0;
};
using GroupStatistic = std::function<double(const std::vector<std::vector<double>>& pooled_groups)>;
Interval stratified_bootstrap(const std::vector<std::vector<std::vector<double>>>& groups, const GroupStatistic& stat, int resamples = 2000);

}  // namespace sb::bench
