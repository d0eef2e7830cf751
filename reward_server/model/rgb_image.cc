#include "reward_server/model/rgb_image.h"

#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"

namespace tevir {
namespace {

// OpenCV stores BGR; tevir stores RGB.
RgbImage FromBgr(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  RgbImage out(rgb.cols, rgb.rows);
  for (int r = 0; r < rgb.rows; ++r) {
    std::memcpy(out.pixels.data() + static_cast<size_t>(r) * rgb.cols * 3, rgb.ptr(r),
                static_cast<size_t>(rgb.cols) * 3);
  }
  return out;
}

cv::Mat ToBgr(const RgbImage& image) {
  TEVIR_THROW_UNLESS(image.pixels.size() == static_cast<size_t>(image.width) * image.height * 3,
                     "image buffer has ", image.pixels.size(), " bytes, expected ", image.width,
                     "x", image.height, "x3");
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

RgbImage DecodeCompressed(const std::vector<uint8_t>& bytes) {
  TEVIR_THROW_UNLESS(!bytes.empty(), "compressed image has no bytes");
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                       const_cast<uint8_t*>(bytes.data()));
  const cv::Mat bgr = cv::imdecode(buffer, cv::IMREAD_COLOR);
  TEVIR_THROW_UNLESS(!bgr.empty(), "bytes are not a decodable PNG or JPEG image (", bytes.size(),
                     " bytes)");
  return FromBgr(bgr);
}

RgbImage ReadImageFile(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  TEVIR_THROW_UNLESS(!bgr.empty(), "cannot read image file '", path, "'");
  return FromBgr(bgr);
}

void WriteImageFile(const std::string& path, const RgbImage& image) {
  TEVIR_THROW_UNLESS(cv::imwrite(path, ToBgr(image)), "cannot write image file '", path, "'");
}

std::vector<uint8_t> EncodePng(const RgbImage& image) {
  std::vector<uint8_t> out;
  TEVIR_THROW_UNLESS(cv::imencode(".png", ToBgr(image), out), "PNG encoding failed");
  return out;
}

RgbImage Resize(const RgbImage& image, int width, int height) {
  TEVIR_THROW_UNLESS(width > 0 && height > 0, "resize to ", width, "x", height);
  if (image.width == width && image.height == height) return image;
  const cv::Mat src(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat dst;
  const int interp = (width < image.width) ? cv::INTER_AREA : cv::INTER_LINEAR;
  cv::resize(src, dst, cv::Size(width, height), 0, 0, interp);
  RgbImage out(width, height);
  for (int r = 0; r < height; ++r) {
    std::memcpy(out.pixels.data() + static_cast<size_t>(r) * width * 3, dst.ptr(r),
                static_cast<size_t>(width) * 3);
  }
  return out;
}

}  // namespace tevir
