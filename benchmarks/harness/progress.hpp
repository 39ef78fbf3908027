// Training progress: a one-line bar on a terminal, a plain log line every few seconds
// otherwise, nothing with --quiet.
#pragma once

#include <chrono>
#include <deque>
#include <utility>
#include <string>

namespace sb::bench {

class Progress {
 public:
  Progress(std::string label, long total, bool quiet);
  ~Progress();
  void update(long done, double last_eval_return, double updates);
  void finish();

 private:
  std::string label_;
  long total_;
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point start_, last_print_;
  long start_done_ = -1;
  // (time, done) at recent prints: the rate and ETA come from the last minute, not the average
  // since the start (which a prefill, a resumption or a change of phase skews for hours).
  std::deque<std::pair<std::chrono::steady_clock::time_point, long>> recent_;
  bool finished_ = false;
};

}  // namespace sb::bench
