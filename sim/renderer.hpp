// Headless OpenGL rendering of a planar-robot scene through OSMesa (software llvmpipe), in the
// DMC look (sim.md 4.4): gradient skybox, checkered floor strip with a faint reflection,
// orange capsules, a headlight and a spotlight above the robot.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sim/image.hpp"
#include "sim/robot_model.hpp"
#include "sim/viewpoint.hpp"

namespace sb::sim {

struct RenderOptions {
  int width = 64;
  int height = 64;
  // Anti-aliasing by supersampling: draw at (s*width) x (s*height), then average s x s blocks.
  // Off by default: s = 2 costs ~140 us a frame in llvmpipe, which breaks the 3,000 steps/s
  // budget (README, Speed).
  int supersample = 1;
  bool reflection = true;  // MuJoCo's floor reflectance 0.2
  double fovy_deg = 45.0;
};

struct Scene {
  std::vector<CapsuleGeom> capsules;  // world coordinates
  double floor_x_min = -2.0, floor_x_max = 498.0, floor_half_width = 0.8;
  Eigen::Vector3d spotlight{0, 0, 3};  // position; it points straight down
};

// One OSMesa context per renderer; many renderers may live in one process (each render call
// makes its own context current on the calling thread). Not thread-safe per instance.
class Renderer {
 public:
  explicit Renderer(const RenderOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderOptions& options() const { return options_; }
  void render(const Scene& scene, const CameraFrame& camera, Image& out);
  Image render(const Scene& scene, const CameraFrame& camera) {
    Image img;
    render(scene, camera, img);
    return img;
  }

 private:
  struct Impl;
  RenderOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sb::sim
