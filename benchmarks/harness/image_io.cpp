#include "benchmarks/harness/image_io.hpp"

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

namespace fs = std::filesystem;

namespace {
fs::path temp_sibling(const fs::path& path) {
  // Keep the extension: OpenCV picks the encoder from it.
  std::string name = ".";
  name.append(path.stem().string()).append(".tmp").append(std::to_string(::getpid())).append(path.extension().string());
  return path.parent_path() / name;
}
}  // namespace

void check_writable(const fs::path& path) {
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(dir)) throw UsageError("cannot write '" + path.string() + "': directory '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw UsageError("cannot write '" + path.string() + "': directory is not writable");
  if (fs::is_directory(path)) throw UsageError("cannot write '" + path.string() + "': it is a directory");
}

cv::Mat to_bgr(const sim::Image& img, int scale) {
  cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  if (scale > 1) cv::resize(bgr, bgr, cv::Size(), scale, scale, cv::INTER_NEAREST);
  return bgr;
}

cv::Mat labelled(const cv::Mat& tile, const std::string& caption) {
  const int strip = 22;
  cv::Mat out(tile.rows + strip, tile.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  tile.copyTo(out(cv::Rect(0, 0, tile.cols, tile.rows)));
  const double scale = std::min(0.45, 0.45 * tile.cols / 200.0 + 0.1);
  int baseline = 0;
  const cv::Size text = cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  cv::putText(out, caption, cv::Point(std::max(2, (tile.cols - text.width) / 2), tile.rows + strip - 7), cv::FONT_HERSHEY_SIMPLEX,
              scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return out;
}

cv::Mat grid(const std::vector<cv::Mat>& tiles, int columns) {
  if (tiles.empty()) return {};
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  const int w = tiles[0].cols, h = tiles[0].rows, gap = 4;
  cv::Mat out(rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const int r = static_cast<int>(i) / columns, c = static_cast<int>(i) % columns;
    tiles[i].copyTo(out(cv::Rect(c * (w + gap), r * (h + gap), w, h)));
  }
  return out;
}

void write_image(const fs::path& path, const cv::Mat& bgr) {
  check_writable(path);
  const fs::path tmp = temp_sibling(path);
  bool ok = false;
  try {
    ok = cv::imwrite(tmp.string(), bgr);
  } catch (const cv::Exception& e) {
    fs::remove(tmp);
    throw UsageError("cannot write '" + path.string() + "': " + e.err);
  }
  if (!ok) {
    fs::remove(tmp);
    throw UsageError("cannot write '" + path.string() + "' (unsupported image extension?)");
  }
  fs::rename(tmp, path);
}

struct VideoFile::Impl {
  fs::path path, tmp;
  cv::VideoWriter writer;
};

VideoFile::VideoFile(fs::path path, cv::Size size, double fps) : impl_(std::make_unique<Impl>()) {
  check_writable(path);
  impl_->path = path;
  impl_->tmp = temp_sibling(path);
  const std::string ext = path.extension().string();
  const int fourcc = ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  if (ext != ".mp4" && ext != ".avi")
    throw UsageError("cannot write video '" + path.string() + "': use a .mp4 or .avi file name");
  if (!impl_->writer.open(impl_->tmp.string(), cv::CAP_FFMPEG, fourcc, fps, size))
    throw UsageError("cannot write video '" + path.string() + "': the FFMPEG writer did not open");
}

VideoFile::~VideoFile() {
  if (impl_->writer.isOpened()) {
    impl_->writer.release();
    fs::remove(impl_->tmp);
  }
}

void VideoFile::add(const cv::Mat& bgr) { impl_->writer.write(bgr); }

void VideoFile::close() {
  impl_->writer.release();
  fs::rename(impl_->tmp, impl_->path);
}

}  // namespace sb::bench
