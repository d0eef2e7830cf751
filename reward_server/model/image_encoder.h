#pragma once

#include <memory>
#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// Maps one camera image to a latent vector z^v (DESIGN.md §2). One encoder serves every
/// view. Implementations are immutable after construction, so Encode may be called from
/// several threads at once.
class ImageEncoder {
 public:
  virtual ~ImageEncoder() = default;

  /// Identifies the encoder and its settings, e.g. "pixels-16x16"; goes into Plan.model_id.
  virtual std::string id() const = 0;
  /// Size of the input images it accepts, in pixels.
  virtual int input_width() const = 0;
  virtual int input_height() const = 0;
  /// Length of the latent vector of one image.
  virtual int latent_dim() const = 0;

  /// Encodes one image of input_width() x input_height(). Throws InvalidArgument otherwise.
  virtual Eigen::VectorXf Encode(const RgbImage& image) const = 0;

  /// Encodes the views of one observation, in order. The default encodes them one by one;
  /// a batched model overrides it.
  virtual MultiViewLatent EncodeViews(const std::vector<const RgbImage*>& views) const;
  /// EncodeViews of several observations (micro-batching across episodes). The default
  /// encodes them one by one; a batched model runs all their views in one pass.
  virtual std::vector<MultiViewLatent> EncodeBatch(
      const std::vector<std::vector<const RgbImage*>>& observations) const;
};

/// The non-learned encoder: the image resized (area averaging) to side x side pixels, scaled
/// to [0, 1], then standardised per image (zero mean, unit variance over all pixels and
/// channels), so the cosine of two latents is the correlation of the two small images.
/// A uniform image has no contrast and maps to the zero vector (similarity 0 to anything).
class PixelEncoder final : public ImageEncoder {
 public:
  /// Accepts input_width x input_height images; `side` is the latent image size (e.g. 16).
  PixelEncoder(int input_width, int input_height, int side);

  std::string id() const override;
  int input_width() const override { return input_width_; }
  int input_height() const override { return input_height_; }
  int latent_dim() const override { return side_ * side_ * 3; }
  Eigen::VectorXf Encode(const RgbImage& image) const override;

 private:
  int input_width_;
  int input_height_;
  int side_;
};

}  // namespace tevir
