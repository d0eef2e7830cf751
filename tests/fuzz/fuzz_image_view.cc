// Fuzz target: an observation view as the server decodes it (rgb8, PNG, JPEG), and a camera
// frame as the cell decodes it (raw encodings with any size and step, JPEG/PNG), then resized.

#include <cstdint>
#include <cstring>
#include <exception>

#include "base/check.h"
#include "clients/cell/frame_convert.h"
#include "reward_server/service/observation_decoder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tevir;
  if (size < 9) return 0;
  const uint8_t mode = data[0];
  uint32_t w = 0, h = 0;
  std::memcpy(&w, data + 1, 4);
  std::memcpy(&h, data + 5, 4);
  const std::vector<uint8_t> bytes(data + 9, data + size);
  // The server's view decoder.
  msg::Image view;
  view.name = "left";
  view.width = w;
  view.height = h;
  view.encoding = mode % 3 == 0 ? msg::Encoding::kRgb8
                  : mode % 3 == 1 ? msg::Encoding::kPng
                                  : msg::Encoding::kJpeg;
  view.data = bytes;
  try {
    DecodeView(view, ObservationLimits{64, 64, 1 << 20});
  } catch (const ObservationError&) {
  }
  // The cell's frame decoders, with a size bound like the server's image budget.
  static const char* kEncodings[] = {"rgb8", "bgr8", "rgba8", "bgra8", "mono8", "16UC1"};
  try {
    cell::ResizePolicy policy = static_cast<cell::ResizePolicy>(mode % 3);
    if (mode & 0x80) {
      ros2::CompressedImage m;
      m.data = bytes;
      const RgbImage im = cell::CompressedToRgb(m, 1 << ((mode >> 3) & 3));
      cell::FitImage(im, 64, 64, policy, cell::Interpolation::kArea);
    } else if (static_cast<uint64_t>(w % 1024) * (h % 1024) * 4 <= (1u << 22)) {
      ros2::Image m;
      m.width = w % 1024;
      m.height = h % 1024;
      m.encoding = kEncodings[(mode >> 3) % 6];
      m.step = m.width * (1 + (mode >> 5) % 4) + (mode & 7);
      m.data = bytes;
      const RgbImage im = cell::ImageToRgb(m);
      cell::FitImage(im, 64, 64, policy, cell::Interpolation::kLinear);
    }
  } catch (const cell::FrameError&) {
  } catch (const InvalidArgument&) {
  }
  return 0;
}
