#include "benchmarks/harness/user_input.hpp"

#include <cstdio>

#include <stdexcept>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t at = s.find(sep, start);
    parts.push_back(s.substr(start, at == std::string::npos ? std::string::npos : at - start));
    if (at == std::string::npos) return parts;
    start = at + 1;
  }
}

std::vector<std::string> split_lists(const std::vector<std::string>& items) {
  std::vector<std::string> out;
  for (const auto& item : items)
    for (const auto& part : split(item, ','))
      if (!part.empty()) out.push_back(part);
  return out;
}

std::string checked_env(const std::string& env) {
  try {
    sim::make_task(env);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return env;
}

sim::Viewpoint checked_view(const std::string& spec) {
  try {
    return sim::parse_viewpoint(spec);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

sim::Action random_motor_action(sim::Rng& rng) {
  sim::Action a;
  for (double& m : a.motor) m = rng.uniform(-1.0, 1.0);
  return a;
}

std::string viewpoint_text(const sim::Viewpoint& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(d %.2f, a %.2f, e %.2f)", v.d, v.a, v.e);
  return buf;
}

}  // namespace sb::bench
