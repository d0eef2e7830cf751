#include "clients/cell/camera_player.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "idl/ros2/ros2_topic.h"
#include "reward_server/model/rgb_image_cv.h"

namespace tevir::cell {
namespace {

using Clock = std::chrono::steady_clock;

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

}  // namespace

bool IsCompressedEncoding(const std::string& encoding) {
  return encoding == "jpeg" || encoding == "png";
}

ros2::Image RawFrame(const RgbImage& view, const PlayedCamera& cam) {
  const RgbImage frame = EmbedView(view, cam.width, cam.height);
  const cv::Mat rgb = RgbMatView(frame);
  cv::Mat out;
  int channels = 3;
  if (cam.encoding == "rgb8") {
    out = rgb;
  } else if (cam.encoding == "bgr8") {
    cv::cvtColor(rgb, out, cv::COLOR_RGB2BGR);
  } else if (cam.encoding == "rgba8") {
    cv::cvtColor(rgb, out, cv::COLOR_RGB2RGBA), channels = 4;
  } else if (cam.encoding == "bgra8") {
    cv::cvtColor(rgb, out, cv::COLOR_RGB2BGRA), channels = 4;
  } else if (cam.encoding == "mono8") {
    cv::cvtColor(rgb, out, cv::COLOR_RGB2GRAY), channels = 1;
  } else {
    TEVIR_THROW_UNLESS(false, "CameraPlayer: unknown encoding ", cam.encoding);
  }
  ros2::Image m;
  m.width = static_cast<uint32_t>(frame.width);
  m.height = static_cast<uint32_t>(frame.height);
  m.encoding = cam.encoding;
  m.step = static_cast<uint32_t>(frame.width * channels);
  m.data.assign(out.data, out.data + static_cast<size_t>(m.step) * m.height);
  return m;
}

ros2::CompressedImage CompressedFrame(const RgbImage& view, const PlayedCamera& cam) {
  TEVIR_THROW_UNLESS(IsCompressedEncoding(cam.encoding),
                     "not a compressed encoding: ", cam.encoding);
  const RgbImage frame = EmbedView(view, cam.width, cam.height);
  const cv::Mat bgr = ToBgr(frame);
  ros2::CompressedImage m;
  std::vector<int> params;
  if (cam.encoding == "jpeg") params = {cv::IMWRITE_JPEG_QUALITY, cam.jpeg_quality};
  TEVIR_DEMAND(cv::imencode(cam.encoding == "jpeg" ? ".jpg" : ".png", bgr, m.data, params));
  m.format = "bgr8; " + cam.encoding + " compressed bgr8";
  return m;
}

RgbImage EmbedView(const RgbImage& view, int width, int height) {
  if (view.width == width && view.height == height) return view;
  const double s =
      std::min(static_cast<double>(width) / view.width, static_cast<double>(height) / view.height);
  const int sw = static_cast<int>(std::lround(view.width * s));
  const int sh = static_cast<int>(std::lround(view.height * s));
  cv::Mat scaled;
  cv::resize(RgbMatView(view), scaled, cv::Size(sw, sh), 0, 0, cv::INTER_LINEAR);
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(128, 128, 128));
  scaled.copyTo(out(cv::Rect((width - sw) / 2, (height - sh) / 2, sw, sh)));
  return RgbFromMat(out);
}

struct CameraPlayer::Impl {
  std::vector<PlayedCamera> cameras;
  size_t steps = 0;
  double step_hz = 15.0;
  std::vector<std::unique_ptr<ros2::Publisher<ros2::Image>>> raw;
  std::vector<std::unique_ptr<ros2::Publisher<ros2::CompressedImage>>> packed;
  // Per camera, per step: the message, encoded once before playing.
  std::vector<std::vector<ros2::Image>> raw_frames;
  std::vector<std::vector<ros2::CompressedImage>> packed_frames;
};

CameraPlayer::CameraPlayer(const dds::Participant& participant, std::vector<PlayedCamera> cameras,
                           std::vector<std::vector<RgbImage>> steps, double step_hz)
    : impl_(std::make_unique<Impl>()) {
  TEVIR_THROW_UNLESS(!steps.empty() && step_hz > 0, "CameraPlayer needs steps and a step rate");
  impl_->cameras = std::move(cameras);
  impl_->steps = steps.size();
  impl_->step_hz = step_hz;
  for (const PlayedCamera& cam : impl_->cameras) {
    TEVIR_THROW_UNLESS(cam.rate_hz > 0 && cam.phase_s >= 0 && cam.view >= 0 &&
                           static_cast<size_t>(cam.view) < steps.front().size(),
                       "camera ", cam.topic, ": bad rate or view");
    std::vector<ros2::Image> raw_frames;
    std::vector<ros2::CompressedImage> packed_frames;
    for (const std::vector<RgbImage>& views : steps) {
      const RgbImage& view = views[static_cast<size_t>(cam.view)];
      if (IsCompressedEncoding(cam.encoding)) {
        packed_frames.push_back(CompressedFrame(view, cam));
      } else {
        raw_frames.push_back(RawFrame(view, cam));
      }
    }
    impl_->raw_frames.push_back(std::move(raw_frames));
    impl_->packed_frames.push_back(std::move(packed_frames));
    if (IsCompressedEncoding(cam.encoding)) {
      impl_->packed.push_back(std::make_unique<ros2::Publisher<ros2::CompressedImage>>(
          participant, cam.topic, ros2::Qos::kSensorData));
      impl_->raw.push_back(nullptr);
    } else {
      impl_->raw.push_back(std::make_unique<ros2::Publisher<ros2::Image>>(participant, cam.topic,
                                                                          ros2::Qos::kSensorData));
      impl_->packed.push_back(nullptr);
    }
  }
}

CameraPlayer::~CameraPlayer() = default;

bool CameraPlayer::WaitForSubscribers(int readers, std::chrono::milliseconds timeout) const {
  for (size_t i = 0; i < impl_->cameras.size(); ++i) {
    const bool ok = impl_->raw[i] ? impl_->raw[i]->WaitForSubscribers(readers, timeout)
                                  : impl_->packed[i]->WaitForSubscribers(readers, timeout);
    if (!ok) return false;
  }
  return true;
}

std::vector<PlayedFrame> CameraPlayer::Play(int64_t t0_ns, double seconds,
                                            const std::atomic<bool>* stop,
                                            const std::vector<bool>* muted) {
  const Impl& m = *impl_;
  const double end_s = seconds > 0 ? seconds : (m.steps - 0.5) / m.step_hz;
  std::vector<int64_t> next(m.cameras.size(), 0);  // frame index per camera
  std::vector<PlayedFrame> played;
  const int64_t start = SteadyNs();
  while (stop == nullptr || !stop->load()) {
    // The earliest due frame over all cameras.
    size_t cam = 0;
    double due = 1e300;
    for (size_t i = 0; i < m.cameras.size(); ++i) {
      const double t = m.cameras[i].phase_s + next[i] / m.cameras[i].rate_hz;
      if (t < due) due = t, cam = i;
    }
    if (due > end_s) break;
    const int64_t due_ns = start + static_cast<int64_t>(due * 1e9);
    const int64_t now = SteadyNs();
    if (due_ns > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due_ns - now));
    ++next[cam];
    if (muted && (*muted)[cam]) continue;
    const int step = static_cast<int>(std::lround(due * m.step_hz)) % static_cast<int>(m.steps);
    const ros2::Time stamp =
        ros2::Time::FromNs(t0_ns + static_cast<int64_t>(std::llround(due * 1e9)));
    if (m.raw[cam]) {
      ros2::Image msg = m.raw_frames[cam][static_cast<size_t>(step)];
      msg.header = {stamp, "camera_" + std::to_string(cam)};
      m.raw[cam]->Publish(msg);
    } else {
      ros2::CompressedImage msg = m.packed_frames[cam][static_cast<size_t>(step)];
      msg.header = {stamp, "camera_" + std::to_string(cam)};
      m.packed[cam]->Publish(msg);
    }
    played.push_back({static_cast<int>(cam), step, stamp.ToNs(), SteadyNs()});
  }
  return played;
}

}  // namespace tevir::cell
