#include "sim_bridge/contact_sheet.h"

#include <cstring>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "sim_bridge/renderer.h"
#include "sim_bridge/sim_env.h"

namespace tevir::sim {

RgbImage MakeContactSheet(const std::vector<std::string>& tasks, uint64_t seed, int image_size,
                          int scale, const std::string& path) {
  const int cell = image_size * scale;
  const int label_w = 200;
  const int header_h = 28;
  const int gap = 8;
  const int width = label_w + 6 * cell + gap;
  const int height = header_h + static_cast<int>(tasks.size()) * (cell + 4);
  cv::Mat sheet(height, width, CV_8UC3, cv::Scalar(255, 255, 255));  // RGB order throughout
  const char* headers[] = {"left", "top", "close", "left", "top", "close"};
  cv::putText(sheet, "reset", cv::Point(label_w + cell, 12), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0));
  cv::putText(sheet, "first success (expert)", cv::Point(label_w + 3 * cell + gap + 10, 12),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  for (int c = 0; c < 6; ++c) {
    const int x = label_w + c * cell + (c >= 3 ? gap : 0);
    cv::putText(sheet, headers[c], cv::Point(x + 4, 25), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(80, 80, 80));
  }
  for (size_t t = 0; t < tasks.size(); ++t) {
    SimEnv env(tasks[t]);
    Renderer renderer(env.model(), image_size, image_size, {"left", "top", "close"});
    env.Reset(seed);
    const std::vector<RgbImage> start = renderer.Render(env.model(), env.data());
    while (!env.done() && !env.success()) env.Step(env.ExpertAction());
    TEVIR_THROW_UNLESS(env.success(), "expert of '", tasks[t], "' did not succeed for seed ", seed);
    const std::vector<RgbImage> end = renderer.Render(env.model(), env.data());
    const int y = header_h + static_cast<int>(t) * (cell + 4);
    cv::putText(sheet, tasks[t], cv::Point(6, y + cell / 2), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0));
    cv::putText(sheet, "step " + std::to_string(env.step()), cv::Point(6, y + cell / 2 + 18),
                cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(90, 90, 90));
    for (int c = 0; c < 6; ++c) {
      const RgbImage& im = c < 3 ? start[static_cast<size_t>(c)] : end[static_cast<size_t>(c - 3)];
      const cv::Mat src(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.pixels.data()));
      cv::Mat big;
      cv::resize(src, big, cv::Size(cell, cell), 0, 0, cv::INTER_NEAREST);
      const int x = label_w + c * cell + (c >= 3 ? gap : 0);
      big.copyTo(sheet(cv::Rect(x, y, cell, cell)));
    }
  }
  RgbImage out(width, height);
  for (int r = 0; r < height; ++r) {
    std::memcpy(out.pixels.data() + static_cast<size_t>(r) * width * 3, sheet.ptr(r),
                static_cast<size_t>(width) * 3);
  }
  if (!path.empty()) WriteImageFile(path, out);
  return out;
}

}  // namespace tevir::sim
