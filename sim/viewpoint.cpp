#include "sim/viewpoint.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace sb::sim {

namespace {

std::string format_number(double x) {
  if (x == 0.0) x = 0.0;  // no "-0"
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

// Reads an optionally signed decimal number ("-20", "2.5") at the front of `s`.
bool read_number(std::string_view& s, double& out) {
  std::size_t n = 0;
  if (n < s.size() && s[n] == '-') ++n;
  const std::size_t digits_start = n;
  while (n < s.size() && std::isdigit(static_cast<unsigned char>(s[n]))) ++n;
  if (n == digits_start) return false;
  if (n < s.size() && s[n] == '.') {
    ++n;
    const std::size_t frac_start = n;
    while (n < s.size() && std::isdigit(static_cast<unsigned char>(s[n]))) ++n;
    if (n == frac_start) return false;
  }
  const auto res = std::from_chars(s.data(), s.data() + n, out);
  if (res.ec != std::errc()) return false;
  s.remove_prefix(n);
  return true;
}

[[noreturn]] void fail(std::string_view spec, const std::string& why) {
  throw std::invalid_argument("bad viewpoint '" + std::string(spec) + "': " + why);
}

}  // namespace

Viewpoint parse_viewpoint(std::string_view spec) {
  for (const char* name : {"expert", "easy", "medium", "hard"}) {
    if (spec == name) {
      for (const auto& nv : paper_views()) {
        std::string lower = nv.label;
        std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
        if (lower == name) return nv.view;
      }
    }
  }
  std::string_view rest = spec;
  double values[3];
  const char fields[3] = {'d', 'a', 'e'};
  for (int i = 0; i < 3; ++i) {
    if (rest.empty() || rest.front() != fields[i])
      fail(spec, std::string("expected '") + fields[i] + "' followed by a number (form d<dist>a<azimuth>e<elevation>, e.g. d5a60e-20)");
    rest.remove_prefix(1);
    if (!read_number(rest, values[i])) fail(spec, std::string("field ") + fields[i] + " is not a number");
  }
  if (!rest.empty()) fail(spec, "unexpected trailing text '" + std::string(rest) + "'");
  const SensorRanges& r = kSensorRanges;
  const double lo[3] = {r.d_min, r.a_min, r.e_min}, hi[3] = {r.d_max, r.a_max, r.e_max};
  for (int i = 0; i < 3; ++i)
    if (values[i] < lo[i] || values[i] > hi[i])
      fail(spec, std::string(1, fields[i]) + "=" + format_number(values[i]) + " is outside [" + format_number(lo[i]) + ", " +
                     format_number(hi[i]) + "]");
  return {values[0], values[1], values[2]};
}

std::string format_viewpoint(const Viewpoint& v) {
  // Appending (rather than "d" + ...) avoids GCC 12's false -Wrestrict on operator+.
  std::string out = "d";
  out.append(format_number(v.d)).append("a").append(format_number(v.a)).append("e").append(format_number(v.e));
  return out;
}

Viewpoint clip_to_ranges(const Viewpoint& v, const SensorRanges& r) {
  return {std::clamp(v.d, r.d_min, r.d_max), std::clamp(v.a, r.a_min, r.a_max), std::clamp(v.e, r.e_min, r.e_max)};
}

const std::vector<NamedView>& paper_views() {
  static const std::vector<NamedView> views = {
      {"Expert", {3, 90, -45}}, {"Easy", {3, 80, -30}},     {"Medium", {4, 80, -30}},     {"Hard", {5, 60, -20}},
      {"Hard case", {1, 120, -30}}, {"Hard case", {6, 50, -60}}, {"Hard case", {2, 120, -60}},
  };
  return views;
}

CameraFrame camera_frame(const Viewpoint& v, const Eigen::Vector3d& lookat) {
  const double a = v.a * std::numbers::pi / 180.0, e = v.e * std::numbers::pi / 180.0;
  const double d = std::max(v.d, kMinRenderDistance);
  CameraFrame f;
  f.forward = {std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)};
  f.up = {-std::sin(e) * std::cos(a), -std::sin(e) * std::sin(a), std::cos(e)};
  f.right = {std::sin(a), -std::cos(a), 0.0};
  f.eye = lookat - d * f.forward;
  return f;
}

Eigen::Vector2d project_to_pixel(const CameraFrame& c, const Eigen::Vector3d& p, int width, int height, double fovy_deg) {
  const double focal = 0.5 * height / std::tan(fovy_deg * std::numbers::pi / 360.0);
  const Eigen::Vector3d rel = p - c.eye;
  const double depth = rel.dot(c.forward);
  return {(width - 1) / 2.0 + focal * rel.dot(c.right) / depth, (height - 1) / 2.0 - focal * rel.dot(c.up) / depth};
}

double viewpoint_error(const Viewpoint& v, const Viewpoint& t, const SensorRanges& r) {
  const double dd = (v.d - t.d) / (r.d_max - r.d_min);
  const double da = (v.a - t.a) / (r.a_max - r.a_min);
  const double de = (v.e - t.e) / (r.e_max - r.e_min);
  return std::sqrt(dd * dd + da * da + de * de);
}

}  // namespace sb::sim
