// Turning sim images into files: PNG strips and grids with labels, and videos. Every file is
// written under a temporary name and renamed, so a failed write never leaves a broken file.
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/image.hpp"

namespace sb::bench {

cv::Mat to_bgr(const sim::Image& img, int scale = 1);  // nearest-neighbour upscaling
// A tile with a caption strip underneath.
cv::Mat labelled(const cv::Mat& tile, const std::string& caption);
// Tiles (all the same size) laid out in rows of `columns`, padded with black.
cv::Mat grid(const std::vector<cv::Mat>& tiles, int columns);

// Throws UsageError when the directory is missing or the file cannot be written.
void write_image(const std::filesystem::path& path, const cv::Mat& bgr);

class VideoFile {
 public:
  VideoFile(std::filesystem::path path, cv::Size size, double fps);
  ~VideoFile();
  void add(const cv::Mat& bgr);
  void close();  // renames the finished file into place

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Checks that `path` can be created (its directory exists and is writable) before a long job.
void check_writable(const std::filesystem::path& path);

}  // namespace sb::bench
