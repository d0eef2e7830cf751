#pragma once

// Plays an episode's views as ROS 2 cameras, each at its own rate, resolution and encoding, in
// real time: what a robot cell's cameras would publish. For the whole-cell test and
// `tevir-cell bench`; not a camera driver.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "idl/dds.h"
#include "idl/ros2/ros2_messages.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::cell {

struct PlayedCamera {
  std::string topic;  ///< ROS topic; a compressed encoding publishes CompressedImage
  int view = 0;       ///< which of the episode's views it shows
  double rate_hz = 30.0;
  int width = 640, height = 480;
  std::string encoding = "bgr8";  ///< rgb8, bgr8, rgba8, bgra8, mono8, jpeg, png
  int jpeg_quality = 90;
  double phase_s = 0.0;  ///< first frame at this offset (cameras are not in step)
};

/// A frame of the camera's size showing `view`: scaled to the frame's height (or width) and
/// centred, with grey bars, so that a centre crop of the model's aspect gives the view back.
RgbImage EmbedView(const RgbImage& view, int width, int height);

/// Whether `encoding` is published as a CompressedImage (jpeg, png).
bool IsCompressedEncoding(const std::string& encoding);
/// The frame `camera` publishes for `view` (EmbedView, then its raw encoding); no header.
ros2::Image RawFrame(const RgbImage& view, const PlayedCamera& camera);
/// The same for a compressed encoding, with compressed_image_transport's format string.
ros2::CompressedImage CompressedFrame(const RgbImage& view, const PlayedCamera& camera);

/// One published frame.
struct PlayedFrame {
  int camera = 0;
  int step = 0;           ///< the episode step shown
  int64_t stamp_ns = 0;   ///< header stamp
  int64_t steady_ns = 0;  ///< when it was written (steady clock)
};

class CameraPlayer {
 public:
  /// `steps[s][v]` is view v of step s; step s is shown over [s, s + 1) / step_hz.
  CameraPlayer(const dds::Participant& participant, std::vector<PlayedCamera> cameras,
               std::vector<std::vector<RgbImage>> steps, double step_hz);
  ~CameraPlayer();
  CameraPlayer(const CameraPlayer&) = delete;
  CameraPlayer& operator=(const CameraPlayer&) = delete;

  /// Waits until every camera topic has `readers` matched subscriptions.
  bool WaitForSubscribers(int readers, std::chrono::milliseconds timeout) const;

  /// Publishes in real time from stamp `t0_ns` until the last step has been shown (or for
  /// `seconds` if > 0, the steps cycling), or `stop` is set. A frame at time t shows the step
  /// round(t * step_hz), the step whose time is nearest. Returns what was published.
  std::vector<PlayedFrame> Play(int64_t t0_ns, double seconds = 0.0,
                                const std::atomic<bool>* stop = nullptr,
                                const std::vector<bool>* muted = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::cell
