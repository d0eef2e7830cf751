#pragma once

// Camera frames to model views: a ROS 2 Image (rgb8, bgr8, rgba8, bgra8, mono8, any size and
// row step) or CompressedImage (JPEG, PNG) to RGB, then to the model's size by the cell's
// resize policy (docs/robot-cell.md, "Frames").

#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "clients/cell/cell_config.h"
#include "idl/ros2/ros2_messages.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::cell {

/// What is wrong with a frame that cannot be used.
enum class FrameProblem {
  kEncoding,     ///< an encoding tevir does not take (e.g. 16UC1, bayer_rggb8)
  kLayout,       ///< size, step and data length disagree (e.g. a wrong step)
  kUndecodable,  ///< compressed bytes that do not decode
};
const char* ToString(FrameProblem problem);

class FrameError : public std::runtime_error {
 public:
  FrameError(FrameProblem problem, const std::string& what)
      : std::runtime_error(what), problem_(problem) {}
  FrameProblem problem() const { return problem_; }

 private:
  FrameProblem problem_;
};

/// The pixels of a raw Image as RGB (rows of `step` bytes; padding after each row is allowed).
/// Throws FrameError.
RgbImage ImageToRgb(const ros2::Image& image);
/// Decodes a CompressedImage (JPEG or PNG; the `format` string is not trusted, the bytes
/// decide). A JPEG may be decoded at 1/`reduction` scale (2, 4 or 8: libjpeg's DCT scaling,
/// much cheaper than a full decode). Throws FrameError.
RgbImage CompressedToRgb(const ros2::CompressedImage& image, int reduction = 1);
/// The same, with the reduction chosen from the size the header declares (read once).
RgbImage CompressedToRgb(const ros2::CompressedImage& image,
                         const std::function<int(const ImageSize&)>& reduction_for);

/// The largest JPEG reduction (1, 2, 4 or 8) that leaves at least width x height pixels in the
/// region of a w x h frame that `policy` scales to the model's size.
int MaxReduction(int w, int h, int width, int height, ResizePolicy policy);

/// Brings `image` to width x height by `policy` with `interpolation`; an image of that size
/// already is returned unchanged.
RgbImage FitImage(const RgbImage& image, int width, int height, ResizePolicy policy,
                  Interpolation interpolation);

}  // namespace tevir::cell
