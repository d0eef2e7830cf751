#include "reward_server/model/train/loss_plot.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/check.h"

namespace tevir {

void WriteLossPlot(const std::string& path, const std::string& title,
                   const std::vector<double>& losses) {
  constexpr int kWidth = 640, kHeight = 360, kLeft = 70, kRight = 20, kTop = 40, kBottom = 40;
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(190, 190, 190), blue(200, 90, 20);
  cv::putText(image, title, {kLeft, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  const int w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  cv::rectangle(image, {kLeft, kTop}, {kLeft + w, kTop + h}, black, 1);
  std::vector<double> logs;
  for (double l : losses) logs.push_back(std::log10(std::max(l, 1e-12)));
  if (!logs.empty()) {
    double lo = *std::min_element(logs.begin(), logs.end());
    double hi = *std::max_element(logs.begin(), logs.end());
    if (hi - lo < 1e-6) hi = lo + 1.0;
    const auto px = [&](size_t i) {
      return kLeft + static_cast<int>(std::lround(static_cast<double>(i) * w /
                                                  std::max<size_t>(1, logs.size() - 1)));
    };
    const auto py = [&](double v) {
      return kTop + static_cast<int>(std::lround((hi - v) / (hi - lo) * h));
    };
    // Raw values, then the running mean over a window of 2% of the steps.
    for (size_t i = 1; i < logs.size(); ++i) {
      cv::line(image, {px(i - 1), py(logs[i - 1])}, {px(i), py(logs[i])}, grey, 1, cv::LINE_AA);
    }
    const size_t window = std::max<size_t>(1, logs.size() / 50);
    double sum = 0;
    std::vector<double> mean;
    for (size_t i = 0; i < logs.size(); ++i) {
      sum += logs[i];
      if (i >= window) sum -= logs[i - window];
      mean.push_back(sum / static_cast<double>(std::min(i + 1, window)));
    }
    for (size_t i = 1; i < mean.size(); ++i) {
      cv::line(image, {px(i - 1), py(mean[i - 1])}, {px(i), py(mean[i])}, blue, 2, cv::LINE_AA);
    }
    // Axis labels: loss at top and bottom, steps at the ends.
    char text[64];
    std::snprintf(text, sizeof(text), "%.3g", std::pow(10.0, hi));
    cv::putText(image, text, {5, kTop + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    std::snprintf(text, sizeof(text), "%.3g", std::pow(10.0, lo));
    cv::putText(image, text, {5, kTop + h}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    std::snprintf(text, sizeof(text), "step %zu", logs.size());
    cv::putText(image, text, {kLeft + w - 80, kTop + h + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black,
                1, cv::LINE_AA);
    cv::putText(image, "loss (log scale); blue: running mean", {kLeft, kTop + h + 25},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  TEVIR_THROW_UNLESS(cv::imwrite(path, image), "cannot write plot '", path, "'");
}

}  // namespace tevir
