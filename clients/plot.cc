#include "clients/plot.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"

namespace tevir::clients {
namespace {

constexpr int kPanelW = 520;
constexpr int kPanelH = 320;

cv::Scalar ColourFor(const std::string& name, std::map<std::string, int>* index) {
  static const cv::Scalar kPalette[] = {
      {180, 119, 31}, {14, 127, 255},  {44, 160, 44},   {40, 39, 214},  {189, 103, 148},
      {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};
  auto [it, added] = index->emplace(name, static_cast<int>(index->size()));
  return kPalette[it->second % 10];
}

std::string Format(double v) {
  char buf[32];
  if (std::fabs(v) >= 10000) {
    std::snprintf(buf, sizeof(buf), "%.0fk", v / 1000.0);
  } else if (std::fabs(v) >= 10 || v == std::floor(v)) {
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  } else {
    std::snprintf(buf, sizeof(buf), "%.2g", v);
  }
  return buf;
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.4) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

void DrawPanel(cv::Mat& img, const PlotPanel& p, std::map<std::string, int>* colours) {
  const int left = 58, top = 30, right = 130, bottom = 42;
  const int pw = img.cols - left - right, ph = img.rows - top - bottom;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  bool any = false;
  for (const PlotSeries& s : p.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      const double lo = s.lo.empty() ? s.y[i] : s.lo[i];
      const double hi = s.hi.empty() ? s.y[i] : s.hi[i];
      if (!any) {
        x0 = x1 = s.x[i];
        y0 = lo;
        y1 = hi;
        any = true;
      }
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, lo);
      y1 = std::max(y1, hi);
    }
  }
  if (p.y_min) y0 = *p.y_min;
  if (p.y_max) y1 = *p.y_max;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  auto px = [&](double x) { return left + static_cast<int>((x - x0) / (x1 - x0) * pw); };
  auto py = [&](double y) { return top + ph - static_cast<int>((y - y0) / (y1 - y0) * ph); };
  cv::rectangle(img, {left, top}, {left + pw, top + ph}, cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 4; ++k) {
    const double y = y0 + (y1 - y0) * k / 4.0;
    cv::line(img, {left, py(y)}, {left + pw, py(y)}, cv::Scalar(225, 225, 225), 1);
    Text(img, Format(y), {6, py(y) + 4});
    const double x = x0 + (x1 - x0) * k / 4.0;
    Text(img, Format(x), {px(x) - 10, top + ph + 16});
  }
  Text(img, p.x_label, {left + pw / 2 - 30, img.rows - 8}, 0.45);
  Text(img, p.title, {left, 20}, 0.5);
  Text(img, p.y_label, {left + 4, top + 14}, 0.4);
  int legend_y = top + 14;
  for (const PlotSeries& s : p.series) {
    const cv::Scalar c = ColourFor(s.name, colours);
    if (!s.lo.empty() && s.x.size() >= 1) {
      std::vector<cv::Point> band;
      for (size_t i = 0; i < s.x.size(); ++i) band.emplace_back(px(s.x[i]), py(s.hi[i]));
      for (size_t i = s.x.size(); i-- > 0;) band.emplace_back(px(s.x[i]), py(s.lo[i]));
      cv::Mat overlay = img.clone();
      cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{band}, c);
      cv::addWeighted(overlay, 0.18, img, 0.82, 0, img);
    }
    for (size_t i = 1; i < s.x.size(); ++i) {
      cv::line(img, {px(s.x[i - 1]), py(s.y[i - 1])}, {px(s.x[i]), py(s.y[i])}, c, 2, cv::LINE_AA);
    }
    if (s.x.size() == 1) cv::circle(img, {px(s.x[0]), py(s.y[0])}, 3, c, -1);
    cv::line(img, {left + pw + 8, legend_y - 4}, {left + pw + 26, legend_y - 4}, c, 2);
    Text(img, s.name, {left + pw + 30, legend_y});
    legend_y += 16;
  }
}

}  // namespace

void WritePanels(const std::string& path, const std::vector<PlotPanel>& panels, int columns) {
  TEVIR_THROW_UNLESS(!panels.empty() && columns >= 1, "a plot needs at least one panel");
  columns = std::min<int>(columns, static_cast<int>(panels.size()));
  const int rows = (static_cast<int>(panels.size()) + columns - 1) / columns;
  cv::Mat img(rows * kPanelH, columns * kPanelW, CV_8UC3, cv::Scalar(255, 255, 255));
  std::map<std::string, int> colours;
  for (size_t i = 0; i < panels.size(); ++i) {
    const int r = static_cast<int>(i) / columns, c = static_cast<int>(i) % columns;
    cv::Mat panel = img(cv::Rect(c * kPanelW, r * kPanelH, kPanelW, kPanelH));
    DrawPanel(panel, panels[i], &colours);
  }
  TEVIR_THROW_UNLESS(cv::imwrite(path, img), "cannot write '", path, "'");
}

}  // namespace tevir::clients
