#include "benchmarks/harness/user_input.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "benchmarks/harness/csv.hpp"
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

ViewSweep view_sweep(const std::string& vary, const std::vector<double>& values) {
  if (vary != "d" && vary != "a" && vary != "e") throw UsageError("--vary must be d, a or e (got '" + vary + "')");
  ViewSweep s;
  s.values = !values.empty() ? values : vary == "d" ? std::vector<double>{1, 2, 3, 4, 6, 8}
                                      : vary == "a" ? std::vector<double>{30, 60, 90, 120, 150}
                                                    : std::vector<double>{-10, -25, -45, -60, -80};
  s.axis_label = vary == "d" ? "camera distance d (expert 3)" : vary == "a" ? "camera azimuth a (expert 90)" : "camera elevation e (expert -45)";
  for (double value : s.values) {
    sim::Viewpoint view = sim::kExpertView;
    (vary == "d" ? view.d : vary == "a" ? view.a : view.e) = value;
    const sim::Viewpoint clipped = sim::clip_to_ranges(view);
    if (!std::isfinite(value) || clipped.d != view.d || clipped.a != view.a || clipped.e != view.e)
      throw UsageError("--values: " + vary + " = " + fmt(value) + " is outside the sensor range (d [0, 10], a [0, 180], e [-90, 0])");
    s.views.push_back(view);
  }
  return s;
}

std::string viewpoint_text(const sim::Viewpoint& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(d %.2f, a %.2f, e %.2f)", v.d, v.a, v.e);
  return buf;
}

}  // namespace sb::bench
