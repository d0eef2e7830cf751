#include "clients/cell/frame_convert.h"

#include <algorithm>
#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "reward_server/model/rgb_image_cv.h"

namespace tevir::cell {
namespace {

int CvInterpolation(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::kArea:
      return cv::INTER_AREA;
    case Interpolation::kLinear:
      return cv::INTER_LINEAR;
    case Interpolation::kNearest:
      return cv::INTER_NEAREST;
    case Interpolation::kCubic:
      return cv::INTER_CUBIC;
  }
  return cv::INTER_AREA;
}

}  // namespace

const char* ToString(FrameProblem problem) {
  switch (problem) {
    case FrameProblem::kEncoding:
      return "encoding";
    case FrameProblem::kLayout:
      return "layout";
    case FrameProblem::kUndecodable:
      return "undecodable";
  }
  return "?";
}

RgbImage ImageToRgb(const ros2::Image& image) {
  int channels = 0;
  int code = -1;  // cv::cvtColor code to RGB; -1: the bytes are RGB already
  const std::string& e = image.encoding;
  if (e == "rgb8") {
    channels = 3;
  } else if (e == "bgr8") {
    channels = 3, code = cv::COLOR_BGR2RGB;
  } else if (e == "rgba8") {
    channels = 4, code = cv::COLOR_RGBA2RGB;
  } else if (e == "bgra8") {
    channels = 4, code = cv::COLOR_BGRA2RGB;
  } else if (e == "mono8") {
    channels = 1, code = cv::COLOR_GRAY2RGB;
  } else {
    throw FrameError(FrameProblem::kEncoding,
                     "encoding '" + e + "' (tevir takes rgb8, bgr8, rgba8, bgra8, mono8)");
  }
  const uint64_t w = image.width, h = image.height;
  if (w == 0 || h == 0 || w > 16384 || h > 16384) {
    throw FrameError(FrameProblem::kLayout, internal::Concat("size ", w, "x", h));
  }
  if (image.step < w * channels) {
    throw FrameError(FrameProblem::kLayout, internal::Concat("step ", image.step, " < width ", w,
                                                             " x ", channels, " bytes"));
  }
  if (image.data.size() != static_cast<uint64_t>(image.step) * h) {
    throw FrameError(
        FrameProblem::kLayout,
        internal::Concat("data has ", image.data.size(), " bytes, step ", image.step, " x height ",
                         h, " = ", static_cast<uint64_t>(image.step) * h));
  }
  const cv::Mat in(static_cast<int>(h), static_cast<int>(w), CV_8UC(channels),
                   const_cast<uint8_t*>(image.data.data()), image.step);
  if (code < 0) return RgbFromMat(in);
  cv::Mat rgb;
  cv::cvtColor(in, rgb, code);
  return RgbFromMat(rgb);
}

int MaxReduction(int w, int h, int width, int height, ResizePolicy policy) {
  if (w <= 0 || h <= 0) return 1;
  // The region that is scaled to the model (width x height, or the letterbox's inner size).
  double rw = w, rh = h, tw = width, th = height;
  if (policy == ResizePolicy::kCenterCrop) {
    if (static_cast<int64_t>(w) * height > static_cast<int64_t>(h) * width) {
      rw = static_cast<double>(h) * width / height;
    } else {
      rh = static_cast<double>(w) * height / width;
    }
  } else if (policy == ResizePolicy::kLetterbox) {
    const double s = std::min(static_cast<double>(width) / w, static_cast<double>(height) / h);
    tw = w * s, th = h * s;
  }
  int r = 1;
  while (r < 8 && rw / (2 * r) >= tw && rh / (2 * r) >= th) r *= 2;
  return r;
}

RgbImage CompressedToRgb(const ros2::CompressedImage& image, int reduction) {
  return CompressedToRgb(image, [reduction](const ImageSize&) { return reduction; });
}

RgbImage CompressedToRgb(const ros2::CompressedImage& image,
                         const std::function<int(const ImageSize&)>& reduction_for) {
  if (image.data.empty()) throw FrameError(FrameProblem::kUndecodable, "no bytes");
  // Only PNG and JPEG with a readable header reach the decoder: OpenCV's imdecode tries every
  // format it knows on other bytes (a fuzzed input crashed inside its DICOM reader). The
  // header's size comes before decoding: a small file may declare a huge image.
  const std::optional<ImageSize> size = CompressedImageSize(image.data);
  if (!size) {
    throw FrameError(FrameProblem::kUndecodable,
                     internal::Concat(image.data.size(),
                                      " bytes that are not a PNG or JPEG with a "
                                      "readable header (format '",
                                      image.format, "')"));
  }
  if (size->width > 16384 || size->height > 16384) {
    throw FrameError(FrameProblem::kLayout, internal::Concat("the header says ", size->width, "x",
                                                             size->height, " (not decoded)"));
  }
  const int reduction = reduction_for(*size);
  int flags = cv::IMREAD_COLOR;
  if (reduction == 2) flags = cv::IMREAD_REDUCED_COLOR_2;
  if (reduction == 4) flags = cv::IMREAD_REDUCED_COLOR_4;
  if (reduction == 8) flags = cv::IMREAD_REDUCED_COLOR_8;
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(image.data, flags);
  } catch (const cv::Exception& ex) {
    throw FrameError(FrameProblem::kUndecodable,
                     std::string("format '") + image.format + "': " + ex.what());
  }
  if (bgr.empty()) {
    throw FrameError(FrameProblem::kUndecodable, "format '" + image.format +
                                                     "': " + std::to_string(image.data.size()) +
                                                     " bytes that are not a JPEG or PNG image");
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return RgbFromMat(rgb);
}

RgbImage FitImage(const RgbImage& image, int width, int height, ResizePolicy policy,
                  Interpolation interpolation) {
  TEVIR_THROW_UNLESS(width > 0 && height > 0 && !image.empty(), "FitImage: empty image or size");
  if (image.width == width && image.height == height) return image;
  const cv::Mat in = RgbMatView(image);
  const int interp = CvInterpolation(interpolation);
  cv::Mat out;
  switch (policy) {
    case ResizePolicy::kStretch:
      cv::resize(in, out, cv::Size(width, height), 0, 0, interp);
      break;
    case ResizePolicy::kCenterCrop: {
      // The largest centred region with the target's aspect ratio.
      int cw = image.width, ch = image.height;
      if (static_cast<int64_t>(image.width) * height > static_cast<int64_t>(image.height) * width) {
        cw = static_cast<int>(static_cast<int64_t>(image.height) * width / height);
      } else {
        ch = static_cast<int>(static_cast<int64_t>(image.width) * height / width);
      }
      cw = std::max(cw, 1), ch = std::max(ch, 1);
      const cv::Rect roi((image.width - cw) / 2, (image.height - ch) / 2, cw, ch);
      cv::resize(in(roi), out, cv::Size(width, height), 0, 0, interp);
      break;
    }
    case ResizePolicy::kLetterbox: {
      const double s = std::min(static_cast<double>(width) / image.width,
                                static_cast<double>(height) / image.height);
      const int sw = std::clamp(static_cast<int>(image.width * s + 0.5), 1, width);
      const int sh = std::clamp(static_cast<int>(image.height * s + 0.5), 1, height);
      out = cv::Mat::zeros(height, width, CV_8UC3);
      cv::Mat scaled;
      cv::resize(in, scaled, cv::Size(sw, sh), 0, 0, interp);
      scaled.copyTo(out(cv::Rect((width - sw) / 2, (height - sh) / 2, sw, sh)));
      break;
    }
  }
  return RgbFromMat(out);
}

}  // namespace tevir::cell
