#include "benchmarks/harness/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace sb::bench {

using Clock = std::chrono::steady_clock;

Progress::Progress(std::string label, long total, bool quiet)
    : label_(std::move(label)), total_(total), quiet_(quiet), tty_(::isatty(STDERR_FILENO)), start_(Clock::now()), last_print_(start_) {}

Progress::~Progress() { finish(); }

namespace {
std::string duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  char buf[32];
  const long t = std::lround(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%02ld:%02ld", t / 60, t % 60);
  return buf;
}
}  // namespace

void Progress::update(long done, double last_eval_return, double updates) {
  if (quiet_) return;
  const auto now = Clock::now();
  if (start_done_ < 0) start_done_ = done;
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (since < (tty_ ? 0.25 : 10.0) && done < total_) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (recent_.empty()) recent_.emplace_back(start_, start_done_);
  while (recent_.size() > 1 && std::chrono::duration<double>(now - recent_[1].first).count() > 60.0) recent_.pop_front();
  const double window = std::chrono::duration<double>(now - recent_.front().first).count();
  const double rate = window > 0 ? (done - recent_.front().second) / window : 0.0;
  recent_.emplace_back(now, done);
  const double eta = rate > 0 ? (total_ - done) / rate : NAN;
  const double frac = total_ > 0 ? static_cast<double>(done) / total_ : 1.0;
  char ret[32];
  std::snprintf(ret, sizeof ret, std::isnan(last_eval_return) ? "-" : "%.1f", last_eval_return);
  if (tty_) {
    constexpr int kWidth = 24;
    const int fill = static_cast<int>(frac * kWidth);
    std::string bar(fill, '#');
    bar += std::string(kWidth - fill, '.');
    std::fprintf(stderr, "\r%s [%s] %ld/%ld env steps  %.0f steps/s  %.0f updates  eval %s  ETA %s   ", label_.c_str(), bar.c_str(), done, total_,
                 rate, updates, ret, duration(eta).c_str());
  } else {
    std::fprintf(stderr, "%s: %ld/%ld env steps (%.1f%%), %.0f steps/s, %.0f updates, last eval %s, elapsed %s, ETA %s\n", label_.c_str(), done,
                 total_, 100 * frac, rate, updates, ret, duration(elapsed).c_str(), duration(eta).c_str());
  }
  std::fflush(stderr);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!quiet_ && tty_) std::fprintf(stderr, "\n");
}

}  // namespace sb::bench
