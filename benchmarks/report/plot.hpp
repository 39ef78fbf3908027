// Minimal line plots drawn with OpenCV (axes, ticks, legend, shaded std bands, dashed
// reference lines): learning curves and camera trajectories for results/.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sb::bench {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> band;  // +- band around y (empty: none)
  bool dashed = false;
  cv::Scalar colour{0, 0, 0};  // BGR; black = pick from the palette
  std::vector<double> lo, hi;  // or an interval [lo, hi] at each x (both empty: none), drawn instead of band
};

struct Plot {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  // Draws into a BGR image of the given size.
  cv::Mat render(int width = 640, int height = 400) const;
};

cv::Scalar palette(int i);

}  // namespace sb::bench
