#include "benchmarks/report/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace sb::bench {

cv::Scalar palette(int i) {
  static const cv::Scalar colours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148},
                                       {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23},
                                       {0, 128, 128},  {128, 0, 128},   {0, 69, 139},    {139, 139, 0}};
  constexpr int n = sizeof(colours) / sizeof(colours[0]);  // as many as registered methods, so none shares a colour
  return colours[i % n];
}

namespace {

// "Nice" tick spacing covering [lo, hi] with about n ticks.
double tick_step(double lo, double hi, int n) {
  const double raw = (hi - lo) / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10 * mag;
}

std::string tick_label(double v) {
  char buf[32];
  if (std::abs(v) >= 1e6) std::snprintf(buf, sizeof buf, "%gM", v / 1e6);
  else if (std::abs(v) >= 1e4) std::snprintf(buf, sizeof buf, "%gk", v / 1e3);
  else std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

cv::Mat Plot::render(int width, int height) const {
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 70, right = 20, top = 44, bottom = 50;
  const cv::Rect area(left, top, width - left - right, height - top - bottom);
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      const double b = s.band.empty() || !std::isfinite(s.band[i]) ? 0.0 : s.band[i];
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i] - b), y1 = std::max(y1, s.y[i] + b);
      if (!s.lo.empty() && std::isfinite(s.lo[i]) && std::isfinite(s.hi[i])) y0 = std::min(y0, s.lo[i]), y1 = std::max(y1, s.hi[i]);
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad, y1 += pad;
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  int labelled = 0, legend_w = 150;  // as wide as the longest label needs (150 px at the least)
  for (const auto& s : series)
    if (!s.label.empty()) ++labelled, legend_w = std::max(legend_w, cv::getTextSize(s.label, font, 0.4, 1, nullptr).width + 36);
  // Headroom above the data for the legend, so that it hides no curve (an expert line at the
  // top among them).
  const int legend_h = labelled ? 8 + 16 * labelled : 0;
  if (legend_h > 0 && legend_h < area.height / 2) y1 = y0 + (y1 - y0) * area.height / (area.height - legend_h);
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround(area.x + (x - x0) / (x1 - x0) * area.width)),
                     static_cast<int>(std::lround(area.y + area.height - (y - y0) / (y1 - y0) * area.height)));
  };
  auto colour_of = [&](std::size_t k) {
    return series[k].colour == cv::Scalar(0, 0, 0) ? palette(static_cast<int>(k)) : series[k].colour;
  };
  // Grid and ticks.
  const double xs = tick_step(x0, x1, 6), ys = tick_step(y0, y1, 6);
  for (double v = std::ceil(x0 / xs) * xs; v <= x1 + 1e-9; v += xs) {
    const cv::Point p = px(v, y0);
    cv::line(img, {p.x, area.y}, {p.x, area.y + area.height}, cv::Scalar(230, 230, 230));
    cv::putText(img, tick_label(v), {p.x - 14, area.y + area.height + 16}, font, 0.4, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  for (double v = std::ceil(y0 / ys) * ys + 0.0; v <= y1 + 1e-9; v += ys) {  // + 0.0: a tick at -0 reads 0
    const cv::Point p = px(x0, v);
    cv::line(img, {area.x, p.y}, {area.x + area.width, p.y}, cv::Scalar(230, 230, 230));
    cv::putText(img, tick_label(v), {4, p.y + 4}, font, 0.4, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  cv::rectangle(img, area, cv::Scalar(80, 80, 80));
  // Bands first, then lines.
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const bool interval = !s.lo.empty() && s.lo.size() == s.x.size() && s.hi.size() == s.x.size();
    if ((s.band.empty() && !interval) || s.x.size() < 2) continue;
    const cv::Scalar c = colour_of(k);
    std::vector<cv::Point> poly;
    for (std::size_t i = 0; i < s.x.size(); ++i) poly.push_back(px(s.x[i], interval ? s.hi[i] : s.y[i] + s.band[i]));
    for (std::size_t i = s.x.size(); i-- > 0;) poly.push_back(px(s.x[i], interval ? s.lo[i] : s.y[i] - s.band[i]));
    cv::Mat overlay = img.clone();
    cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{poly}, c, cv::LINE_AA);
    cv::addWeighted(overlay, 0.2, img, 0.8, 0, img);
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const cv::Scalar c = colour_of(k);
    for (std::size_t i = 1; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.y[i - 1])) continue;
      const cv::Point a = px(s.x[i - 1], s.y[i - 1]), b = px(s.x[i], s.y[i]);
      if (!s.dashed) {
        cv::line(img, a, b, c, 2, cv::LINE_AA);
        continue;
      }
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      for (double t = 0; t < len; t += 12) {
        const double t2 = std::min(len, t + 6);
        cv::line(img, a + (b - a) * (t / len), a + (b - a) * (t2 / len), c, 2, cv::LINE_AA);
      }
    }
    if (s.x.size() == 1) cv::circle(img, px(s.x[0], s.y[0]), 3, c, cv::FILLED, cv::LINE_AA);
  }
  // The legend last, on a white box, so that nothing is drawn over it.
  if (labelled)
    cv::rectangle(img, {area.x + area.width - legend_w - 6, area.y + 2}, {area.x + area.width - 2, area.y + legend_h - 2}, cv::Scalar(255, 255, 255),
                  cv::FILLED);
  int legend_y = area.y + 14;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    if (s.label.empty()) continue;
    const cv::Scalar c = colour_of(k);
    cv::line(img, {area.x + area.width - legend_w, legend_y - 4}, {area.x + area.width - legend_w + 25, legend_y - 4}, c, 2, cv::LINE_AA);
    cv::putText(img, s.label, {area.x + area.width - legend_w + 30, legend_y}, font, 0.4, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    legend_y += 16;
  }
  cv::putText(img, title, {left, 20}, font, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, xlabel, {area.x + area.width / 2 - 40, height - 12}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, ylabel, {4, top - 6}, font, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

}  // namespace sb::bench
