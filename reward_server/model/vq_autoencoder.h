#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// Sizes of the VQ-GAN-style image autoencoder (DESIGN.md §3): a convolutional encoder that
/// halves the resolution `downsamples` times, a codebook of `codebook_size` vectors of
/// `latent_channels`, and a mirrored decoder.
struct VqConfig {
  int image_size = 64;       ///< square RGB input, pixels
  int channels = 64;         ///< width of the convolutions
  int latent_channels = 16;  ///< D, per latent grid cell
  int codebook_size = 256;   ///< K
  int downsamples = 3;       ///< 64 -> 8
  double commitment = 0.25;  ///< β of the commitment loss
  double learning_rate = 1e-3;

  int grid() const { return image_size >> downsamples; }
  /// Length of one image's latent: grid² · D.
  int latent_dim() const { return grid() * grid() * latent_channels; }
  /// Floating-point operations (2 per multiply-add) of the encoder's convolutions on one
  /// image, and of the decoder's on one latent: the compute a step and a plan frame need.
  double EncoderFlops() const;
  double DecoderFlops() const;
  /// Throws InvalidArgument for sizes that do not fit together.
  void Validate() const;
};

/// Losses of one training step (mean squared errors).
struct VqLosses {
  double reconstruction = 0.0;  ///< pixels in [0, 1]
  double codebook = 0.0;        ///< ||sg[z_e] − e||²
  double commitment = 0.0;      ///< ||z_e − sg[e]||²
  double pair = 0.0;            ///< the state-metric term's mean squared cosine error (0 if off)
  double total = 0.0;
};

/// Two images of a training batch, by index, whose latents should have the cosine `target`:
/// the state-metric term of model v3 (docs/model.md, "Model v3"). The cosine is the reward's:
/// of the quantised latents standardised per channel (here with the batch's own statistics).
struct LatentPair {
  int a = 0;
  int b = 0;
  double target = 1.0;
};

/// The image autoencoder, in libtorch behind a torch-free interface (torch headers stay in its
/// .cc). Quantisation uses the straight-through estimator. Encode/Decode are const and may run
/// concurrently; TrainStep must not overlap with anything else. Runs on the CPU (or CUDA when
/// built against a CUDA libtorch and `cuda` is requested).
class VqAutoencoder {
 public:
  /// A freshly initialised model; `seed` makes the initialisation reproducible.
  VqAutoencoder(const VqConfig& config, uint64_t seed);
  ~VqAutoencoder();
  VqAutoencoder(VqAutoencoder&&) noexcept;
  VqAutoencoder& operator=(VqAutoencoder&&) noexcept;

  /// Quantised latents, one per image (grid² · D floats, cell-major: cell (y, x), then channel).
  /// Images must be image_size square; throws InvalidArgument otherwise.
  std::vector<Eigen::VectorXf> Encode(const std::vector<const RgbImage*>& images) const;
  /// The encoder's output before quantisation, z_e, one per image (cell-major, like Encode):
  /// what a distilled encoder learns to reproduce (FastEncoder).
  std::vector<Eigen::VectorXf> EncodeContinuous(const std::vector<const RgbImage*>& images) const;
  /// Images decoded from latents of latent_dim().
  std::vector<RgbImage> Decode(const std::vector<Eigen::VectorXf>& latents) const;
  /// One Adam step on `batch`; returns its losses. With `moving_weight` > 0 and one `reference`
  /// image per batch image (the first frame of the same episode and view), the reconstruction
  /// loss weights each pixel by 1 + moving_weight where the image differs from its reference by
  /// more than kMovingThreshold in some channel (the hand and what it moves), and by 1
  /// elsewhere (docs/model.md, "Model v2"). The returned `reconstruction` is always the plain
  /// pixel MSE, so runs with and without weighting compare. With `pair_weight` > 0, the loss
  /// adds pair_weight times the mean of (cos − target)² over `pairs` (LatentPair), whose
  /// indices must lie in the batch.
  VqLosses TrainStep(const std::vector<const RgbImage*>& batch,
                     const std::vector<const RgbImage*>& reference = {}, double moving_weight = 0.0,
                     const std::vector<LatentPair>& pairs = {}, double pair_weight = 0.0);
  /// A pixel "moves" when some channel differs from the reference by more than this (in [0, 1]).
  static constexpr double kMovingThreshold = 0.08;

  /// Writes the weights and the config; Load checks both and throws InvalidArgument with what
  /// is wrong (missing file, not a checkpoint, other sizes).
  void Save(const std::string& path) const;
  static VqAutoencoder Load(const std::string& path);
  /// The optimizer state, for resuming training (its own file next to the weights).
  void SaveOptimizer(const std::string& path) const;
  void LoadOptimizer(const std::string& path);

  /// Each latent's cells replaced by their nearest codebook vectors (for generated latents).
  std::vector<Eigen::VectorXf> Snap(const std::vector<Eigen::VectorXf>& latents) const;

  const VqConfig& config() const { return config_; }
  int64_t parameter_count() const;

 private:
  struct Impl;
  VqConfig config_;
  std::unique_ptr<Impl> impl_;
};

/// The learned ImageEncoder: the autoencoder's quantised latent of each view.
class VqImageEncoder final : public ImageEncoder {
 public:
  explicit VqImageEncoder(std::shared_ptr<const VqAutoencoder> model);
  std::string id() const override;
  int input_width() const override { return model_->config().image_size; }
  int input_height() const override { return model_->config().image_size; }
  int latent_dim() const override { return model_->config().latent_dim(); }
  Eigen::VectorXf Encode(const RgbImage& image) const override;
  MultiViewLatent EncodeViews(const std::vector<const RgbImage*>& views) const override;

 private:
  std::shared_ptr<const VqAutoencoder> model_;
};

}  // namespace tevir
