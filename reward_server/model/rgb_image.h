#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tevir {

/// An 8-bit RGB image: height rows of width pixels, R,G,B interleaved, top row first.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  ///< width * height * 3 bytes

  RgbImage() = default;
  RgbImage(int w, int h) : width(w), height(h), pixels(static_cast<size_t>(w) * h * 3, 0) {}
  bool empty() const { return pixels.empty(); }
};

/// An image's size as its header declares it.
struct ImageSize {
  int width = 0;
  int height = 0;
};

/// The size a PNG (IHDR) or JPEG (first SOF marker) header declares, without decoding; nullopt
/// when `bytes` starts with neither or the header is cut. Reads at most the header segments.
std::optional<ImageSize> CompressedImageSize(const std::vector<uint8_t>& bytes);

/// Decodes PNG or JPEG bytes to RGB; other formats are refused before any decoder sees them. Throws InvalidArgument if the bytes are not an image.
RgbImage DecodeCompressed(const std::vector<uint8_t>& bytes);

/// Reads an image file (PNG, JPEG, ...) as RGB. Throws InvalidArgument if it cannot be read.
RgbImage ReadImageFile(const std::string& path);

/// Writes `image` to `path`; the format follows the extension (.png, .jpg). Throws
/// InvalidArgument if it cannot be written.
void WriteImageFile(const std::string& path, const RgbImage& image);

/// Encodes `image` as PNG bytes.
std::vector<uint8_t> EncodePng(const RgbImage& image);

/// Resizes with area averaging (downscaling) or bilinear interpolation (upscaling).
RgbImage Resize(const RgbImage& image, int width, int height);

}  // namespace tevir
