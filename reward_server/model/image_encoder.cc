#include "reward_server/model/image_encoder.h"

#include <cmath>

#include "base/check.h"

namespace tevir {

MultiViewLatent ImageEncoder::EncodeViews(const std::vector<const RgbImage*>& views) const {
  MultiViewLatent out;
  out.reserve(views.size());
  for (const RgbImage* view : views) out.push_back(Encode(*view));
  return out;
}

std::vector<MultiViewLatent> ImageEncoder::EncodeBatch(
    const std::vector<std::vector<const RgbImage*>>& observations) const {
  std::vector<MultiViewLatent> out;
  out.reserve(observations.size());
  for (const auto& views : observations) out.push_back(EncodeViews(views));
  return out;
}

PixelEncoder::PixelEncoder(int input_width, int input_height, int side)
    : input_width_(input_width), input_height_(input_height), side_(side) {
  TEVIR_THROW_UNLESS(input_width > 0 && input_height > 0,
                     "encoder input size must be positive, got ", input_width, "x", input_height);
  TEVIR_THROW_UNLESS(side > 0 && side <= input_width && side <= input_height,
                     "pixel encoder side must be in [1, input size], got ", side);
}

std::string PixelEncoder::id() const {
  return "pixels-" + std::to_string(side_) + "x" + std::to_string(side_);
}

Eigen::VectorXf PixelEncoder::Encode(const RgbImage& image) const {
  TEVIR_THROW_UNLESS(image.width == input_width_ && image.height == input_height_, "image is ",
                     image.width, "x", image.height, ", the encoder takes ", input_width_, "x",
                     input_height_);
  TEVIR_THROW_UNLESS(image.pixels.size() == static_cast<size_t>(image.width) * image.height * 3,
                     "image buffer has ", image.pixels.size(), " bytes for ", image.width, "x",
                     image.height, " RGB");
  const RgbImage small = Resize(image, side_, side_);
  Eigen::VectorXf z(latent_dim());
  for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = static_cast<float>(small.pixels[i]) / 255.0f;
  // Standardise: remove brightness and contrast so the cosine compares structure.
  const float mean = z.mean();
  z.array() -= mean;
  const float norm = z.norm();
  const float std_dev = norm / std::sqrt(static_cast<float>(z.size()));
  if (std_dev < 1e-6f) return Eigen::VectorXf::Zero(z.size());
  z /= std_dev;
  return z;
}

}  // namespace tevir
