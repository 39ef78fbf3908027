#include "benchmarks/harness/version.hpp"

#include <GL/osmesa.h>
#include <H5public.h>
#include <LinearMath/btScalar.h>
#include <torch/version.h>

#include <Eigen/Core>
#include <nlopt.hpp>
#include <opencv2/core/version.hpp>

#include "build_info.hpp"  // generated at build time (cmake/build_info.cmake)

namespace sb::bench {

std::string build_commit() { return SB_BUILD_COMMIT; }

std::string version_text() {
  int major = 0, minor = 0, bugfix = 0;
  nlopt::version(major, minor, bugfix);
  const auto n = [](auto v) { return std::to_string(v); };
  return "sensorbench " + build_commit() + "\n" + "LibTorch " + TORCH_VERSION + ", Bullet " + n(BT_BULLET_VERSION / 100) + "." +
         n(BT_BULLET_VERSION % 100) + " (double), OpenCV " + CV_VERSION + ", HDF5 " + n(H5_VERS_MAJOR) + "." + n(H5_VERS_MINOR) + "." +
         n(H5_VERS_RELEASE) + ", NLopt " + n(major) + "." + n(minor) + "." + n(bugfix) + ", Eigen " + n(EIGEN_WORLD_VERSION) + "." +
         n(EIGEN_MAJOR_VERSION) + "." + n(EIGEN_MINOR_VERSION) + ", OSMesa " + n(OSMESA_MAJOR_VERSION) + "." + n(OSMESA_MINOR_VERSION);
}

}  // namespace sb::bench
