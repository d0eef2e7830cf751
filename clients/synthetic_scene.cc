#include "clients/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "base/check.h"

namespace tevir {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

double Smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

RgbImage FromMat(const cv::Mat& m) {
  RgbImage out(m.cols, m.rows);
  for (int r = 0; r < m.rows; ++r) {
    std::copy(m.ptr(r), m.ptr(r) + static_cast<size_t>(m.cols) * 3,
              out.pixels.begin() + static_cast<std::ptrdiff_t>(r) * m.cols * 3);
  }
  return out;
}

cv::Scalar Rgb(double r, double g, double b) { return cv::Scalar(r, g, b); }

}  // namespace

SyntheticScene::SyntheticScene(uint64_t seed, int size) : seed_(seed), size_(size) {
  TEVIR_THROW_UNLESS(size >= 16, "synthetic scene size must be >= 16, got ", size);
  std::mt19937_64 rng(seed * 7919 + 17);
  cabinet_x_ = Uniform(rng, 0.40, 0.60);
  cabinet_y_ = Uniform(rng, 0.25, 0.35);
  start_x_ = Uniform(rng, 0.15, 0.85);
  start_y_ = Uniform(rng, 0.75, 0.90);
  tint_ = Uniform(rng, -12.0, 12.0);
}

SceneState SyntheticScene::ExpertState(double p) const {
  p = std::clamp(p, 0.0, 1.0);
  const double handle_y = cabinet_y_ + 0.12;
  SceneState s;
  if (p < 0.5) {
    // Reach: from the start over the table to the handle, descending.
    const double a = Smooth(p / 0.5);
    s.gripper_x = start_x_ + (cabinet_x_ - start_x_) * a;
    s.gripper_y = start_y_ + (handle_y - start_y_) * a;
    s.gripper_z = 0.6 - 0.4 * a;
  } else {
    // Pull: the drawer comes out with the gripper.
    const double a = Smooth((p - 0.5) / 0.5);
    s.drawer_open = a;
    s.gripper_x = cabinet_x_;
    s.gripper_y = handle_y + 0.3 * a;
    s.gripper_z = 0.2;
  }
  return s;
}

SceneState SyntheticScene::RandomState(int step) const {
  // A smooth random walk: sum of a few seeded sinusoids; the drawer stays closed.
  std::mt19937_64 rng(seed_ * 104729 + 3);
  double phase[6];
  for (double& ph : phase) ph = Uniform(rng, 0.0, 6.283);
  const double t = step * 0.07;
  SceneState s;
  s.gripper_x = 0.5 + 0.35 * std::sin(t + phase[0]) * std::cos(0.5 * t + phase[1]);
  s.gripper_y = 0.65 + 0.25 * std::sin(0.8 * t + phase[2]);
  s.gripper_z = 0.5 + 0.3 * std::sin(1.3 * t + phase[3]);
  return s;
}

std::vector<RgbImage> SyntheticScene::Render(const SceneState& st) const {
  const double n = size_;
  const int thick = std::max(1, size_ / 32);
  std::vector<RgbImage> out;

  // top: looking down at the table.
  {
    cv::Mat m(size_, size_, CV_8UC3, Rgb(150 + tint_, 120 + tint_, 90));
    const cv::Point c0(static_cast<int>((cabinet_x_ - 0.18) * n),
                       static_cast<int>((cabinet_y_ - 0.1) * n));
    const cv::Point c1(static_cast<int>((cabinet_x_ + 0.18) * n),
                       static_cast<int>((cabinet_y_ + 0.1) * n));
    cv::rectangle(m, c0, c1, Rgb(90, 90, 100), cv::FILLED);
    // The drawer box slides towards +y.
    const double dy = 0.22 * st.drawer_open;
    cv::rectangle(m,
                  cv::Point(static_cast<int>((cabinet_x_ - 0.14) * n),
                            static_cast<int>((cabinet_y_ - 0.06 + dy) * n)),
                  cv::Point(static_cast<int>((cabinet_x_ + 0.14) * n),
                            static_cast<int>((cabinet_y_ + 0.1 + dy) * n)),
                  Rgb(200, 60 + tint_, 50), cv::FILLED);
    cv::circle(m, cv::Point(static_cast<int>(st.gripper_x * n), static_cast<int>(st.gripper_y * n)),
               std::max(2, static_cast<int>((0.05 + 0.05 * st.gripper_z) * n)), Rgb(30, 30, 40),
               cv::FILLED);
    out.push_back(FromMat(m));
  }
  // left: from the side; y is depth, z is up (image rows grow downwards).
  {
    cv::Mat m(size_, size_, CV_8UC3, Rgb(180, 190, 205));
    cv::rectangle(m, cv::Point(0, static_cast<int>(0.7 * n)), cv::Point(size_, size_),
                  Rgb(150 + tint_, 120 + tint_, 90), cv::FILLED);
    const double front = cabinet_y_ + 0.1;
    cv::rectangle(m,
                  cv::Point(static_cast<int>((cabinet_y_ - 0.1) * n), static_cast<int>(0.35 * n)),
                  cv::Point(static_cast<int>(front * n), static_cast<int>(0.7 * n)),
                  Rgb(90, 90, 100), cv::FILLED);
    const double dy = 0.22 * st.drawer_open;
    cv::rectangle(
        m, cv::Point(static_cast<int>((cabinet_y_ - 0.06 + dy) * n), static_cast<int>(0.5 * n)),
        cv::Point(static_cast<int>((front + dy) * n), static_cast<int>(0.62 * n)),
        Rgb(200, 60 + tint_, 50), cv::FILLED);
    const int gz = static_cast<int>((0.7 - 0.6 * st.gripper_z) * n);
    const int gy = static_cast<int>(st.gripper_y * n);
    cv::rectangle(m, cv::Point(gy - thick * 2, gz - static_cast<int>(0.25 * n)),
                  cv::Point(gy + thick * 2, gz), Rgb(30, 30, 40), cv::FILLED);
    out.push_back(FromMat(m));
  }
  // close: a zoomed top view centred on the drawer handle.
  {
    cv::Mat m(size_, size_, CV_8UC3, Rgb(90, 90, 100));
    const double zoom = 3.0;
    const double cx = cabinet_x_;
    const double cy = cabinet_y_ + 0.12;
    auto px = [&](double x) { return static_cast<int>((0.5 + (x - cx) * zoom) * n); };
    auto py = [&](double y) { return static_cast<int>((0.5 + (y - cy) * zoom) * n); };
    const double dy = 0.22 * st.drawer_open;
    cv::rectangle(m, cv::Point(px(cx - 0.14), py(cy - 0.18 + dy)),
                  cv::Point(px(cx + 0.14), py(cy - 0.02 + dy)), Rgb(200, 60 + tint_, 50),
                  cv::FILLED);
    cv::rectangle(m, cv::Point(px(cx - 0.05), py(cy - 0.02 + dy)),
                  cv::Point(px(cx + 0.05), py(cy + 0.01 + dy)), Rgb(230, 230, 60), cv::FILLED);
    cv::circle(m, cv::Point(px(st.gripper_x), py(st.gripper_y)),
               std::max(2, static_cast<int>((0.04 + 0.04 * st.gripper_z) * zoom * n)),
               Rgb(30, 30, 40), cv::FILLED);
    out.push_back(FromMat(m));
  }
  return out;
}

Demonstration SyntheticScene::ExpertDemo(int steps) const {
  TEVIR_THROW_UNLESS(steps >= 2, "a demonstration needs >= 2 steps, got ", steps);
  Demonstration demo;
  demo.views = views();
  demo.text = "Open a drawer.";
  for (int t = 0; t < steps; ++t) {
    demo.frames.push_back(Render(ExpertState(static_cast<double>(t) / (steps - 1))));
  }
  demo.success_step = steps - 1;
  return demo;
}

}  // namespace tevir
