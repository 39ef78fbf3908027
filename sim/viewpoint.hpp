// The movable camera's sensor state c = (d, a, e) and its MuJoCo free-camera geometry.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace sb::sim {

// Distance (m), azimuth (deg) and elevation (deg) of the camera around its look-at point.
struct Viewpoint {
  double d = 3.0;
  double a = 90.0;
  double e = -45.0;
  bool operator==(const Viewpoint&) const = default;
};

// The paper's sensor ranges: d in [0, 10], a in [0, 180], e in [-90, 0].
struct SensorRanges {
  double d_min = 0.0, d_max = 10.0;
  double a_min = 0.0, a_max = 180.0;
  double e_min = -90.0, e_max = 0.0;
};
inline constexpr SensorRanges kSensorRanges{};
// d = 0 puts the eye inside the robot; rendering uses at least this distance.
inline constexpr double kMinRenderDistance = 0.1;

inline constexpr Viewpoint kExpertView{3.0, 90.0, -45.0};

// Parses "d5a60e-20" (decimals allowed: "d2.5a90e-45") or a named view ("expert", "easy",
// "medium", "hard"). Throws std::invalid_argument naming the bad field, e.g.
// "bad viewpoint 'd11a60e-20': d=11 is outside [0, 10]".
Viewpoint parse_viewpoint(std::string_view spec);
// Shortest round-trip form: format_viewpoint(parse_viewpoint(s)) == s for canonical specs.
std::string format_viewpoint(const Viewpoint& v);

Viewpoint clip_to_ranges(const Viewpoint& v, const SensorRanges& r = kSensorRanges);

// The paper's seven named views (Expert, Easy, Medium, Hard and the three hard cases).
struct NamedView {
  std::string label;
  Viewpoint view;
};
const std::vector<NamedView>& paper_views();

// MuJoCo free-camera frame (mjv_cameraFrame): forward = (cos e cos a, cos e sin a, sin e),
// eye = lookat - d * forward, up = (-sin e cos a, -sin e sin a, cos e).
struct CameraFrame {
  Eigen::Vector3d eye, forward, up, right;
};
CameraFrame camera_frame(const Viewpoint& v, const Eigen::Vector3d& lookat);

// Pixel coordinates (column, row from the top, pixel centres at integers) of a world point, for
// a pinhole camera with vertical field of view `fovy_deg` (dm_control's Camera.matrices).
Eigen::Vector2d project_to_pixel(const CameraFrame& camera, const Eigen::Vector3d& point, int width, int height,
                                 double fovy_deg = 45.0);

// Normalised distance between two sensor states: each coordinate divided by its range width,
// then the Euclidean norm (0 = same pose, 1 = one full range apart).
double viewpoint_error(const Viewpoint& v, const Viewpoint& target = kExpertView,
                       const SensorRanges& r = kSensorRanges);

}  // namespace sb::sim
