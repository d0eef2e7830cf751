#include "reward_server/model/rgb_image.h"

#include <algorithm>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "reward_server/model/rgb_image_cv.h"

namespace tevir {

cv::Mat RgbMatView(const RgbImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
}

RgbImage RgbFromMat(const cv::Mat& rgb) {
  RgbImage out(rgb.cols, rgb.rows);
  for (int r = 0; r < rgb.rows; ++r) {
    std::memcpy(out.pixels.data() + static_cast<size_t>(r) * rgb.cols * 3, rgb.ptr(r),
                static_cast<size_t>(rgb.cols) * 3);
  }
  return out;
}

// OpenCV stores BGR; tevir stores RGB.
RgbImage FromBgr(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return RgbFromMat(rgb);
}

cv::Mat ToBgr(const RgbImage& image) {
  TEVIR_THROW_UNLESS(image.pixels.size() == static_cast<size_t>(image.width) * image.height * 3,
                     "image buffer has ", image.pixels.size(), " bytes, expected ", image.width,
                     "x", image.height, "x3");
  cv::Mat bgr;
  cv::cvtColor(RgbMatView(image), bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

std::optional<ImageSize> CompressedImageSize(const std::vector<uint8_t>& b) {
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto be32 = [&b](size_t i) {
    return (static_cast<uint32_t>(b[i]) << 24) | (static_cast<uint32_t>(b[i + 1]) << 16) |
           (static_cast<uint32_t>(b[i + 2]) << 8) | b[i + 3];
  };
  if (b.size() >= 24 && std::equal(kPng, kPng + 8, b.begin())) {
    // Signature, then the IHDR chunk: length, "IHDR", width, height (big-endian).
    if (b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') return std::nullopt;
    const uint32_t w = be32(16), h = be32(20);
    if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) return std::nullopt;
    return ImageSize{static_cast<int>(w), static_cast<int>(h)};
  }
  if (b.size() < 4 || b[0] != 0xff || b[1] != 0xd8) return std::nullopt;
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (b[i] != 0xff) return std::nullopt;
    const uint8_t marker = b[i + 1];
    if (marker == 0xff) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0xd8 || marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {
      i += 2;  // markers without a length
      continue;
    }
    const size_t len = (static_cast<size_t>(b[i + 2]) << 8) | b[i + 3];
    if (len < 2) return std::nullopt;
    // SOF0..SOF15 but DHT (c4), JPG (c8), DAC (cc): length, precision, height, width.
    if (marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc) {
      if (i + 9 > b.size()) return std::nullopt;
      const int h = (b[i + 5] << 8) | b[i + 6];
      const int w = (b[i + 7] << 8) | b[i + 8];
      if (w == 0 || h == 0) return std::nullopt;
      return ImageSize{w, h};
    }
    if (marker == 0xda || marker == 0xd9) return std::nullopt;  // scan or end before a frame
    i += 2 + len;
  }
  return std::nullopt;
}

RgbImage DecodeCompressed(const std::vector<uint8_t>& bytes) {
  TEVIR_THROW_UNLESS(!bytes.empty(), "compressed image has no bytes");
  // OpenCV's imdecode picks a decoder by signature, trying every format it has (DICOM, TIFF,
  // ...) on bytes that are not PNG or JPEG; only those two are let through.
  TEVIR_THROW_UNLESS(CompressedImageSize(bytes).has_value(), "bytes are not a PNG or JPEG image (",
                     bytes.size(), " bytes)");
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
  cv::Mat dst;
  const int interp = (width < image.width) ? cv::INTER_AREA : cv::INTER_LINEAR;
  cv::resize(RgbMatView(image), dst, cv::Size(width, height), 0, 0, interp);
  return RgbFromMat(dst);
}

}  // namespace tevir
