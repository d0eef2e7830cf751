#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reward_server/model/rgb_image.h"
#include "reward_server/model/vq_autoencoder.h"

namespace tevir {

/// Sizes of the fast encoder (docs/model.md, "Fast encoder"): `downsamples` 4×4 stride-2
/// convolutions from the RGB image straight down to the latent grid (the first one takes the
/// image itself, so nothing runs at full resolution), a 3×3 convolution at the grid, and a
/// 1×1 convolution to D channels.
struct FastEncoderConfig {
  int image_size = 64;
  int channels = 32;        ///< width of the convolutions
  int latent_channels = 8;  ///< D: the teacher's
  int downsamples = 3;      ///< the teacher's (64 -> 8)
  double learning_rate = 1e-3;

  int grid() const { return image_size >> downsamples; }
  int latent_dim() const { return grid() * grid() * latent_channels; }
  /// Floating-point operations (2 per multiply-add) of the convolutions on one image.
  double Flops() const;
  /// Throws InvalidArgument for sizes that do not fit together.
  void Validate() const;
  /// The sizes of a student for `teacher`: its image size, D and downsampling.
  static FastEncoderConfig For(const VqConfig& teacher, int channels);
};

/// A cheaper image encoder distilled from a trained VqAutoencoder (the teacher): trained to
/// reproduce the teacher's output before quantisation, z_e, and quantised with the teacher's
/// codebook, so its latents are codebook latents of the teacher's space and everything else
/// of the bundle (the video model, the statistics, θ) stays as it was. Encode is const and may
/// run concurrently; DistillStep must not overlap with anything else.
class FastEncoder {
 public:
  FastEncoder(const FastEncoderConfig& config, uint64_t seed);
  ~FastEncoder();
  FastEncoder(FastEncoder&&) noexcept;
  FastEncoder& operator=(FastEncoder&&) noexcept;

  /// z_e of each image, cell-major like VqAutoencoder's latents, before quantisation.
  std::vector<Eigen::VectorXf> EncodeContinuous(const std::vector<const RgbImage*>& images) const;
  /// The quantised latents: EncodeContinuous snapped to `teacher`'s codebook.
  std::vector<Eigen::VectorXf> Encode(const std::vector<const RgbImage*>& images,
                                      const VqAutoencoder& teacher) const;
  /// One Adam step on the mean squared error between this encoder's z_e and `teacher`'s on
  /// `batch`; returns it. Throws InvalidArgument when the teacher's sizes differ.
  double DistillStep(const std::vector<const RgbImage*>& batch, const VqAutoencoder& teacher);

  /// Weights and config; Load checks both and throws InvalidArgument naming what is wrong.
  void Save(const std::string& path) const;
  static FastEncoder Load(const std::string& path);
  void SaveOptimizer(const std::string& path) const;
  void LoadOptimizer(const std::string& path);

  const FastEncoderConfig& config() const { return config_; }
  int64_t parameter_count() const;

 private:
  struct Impl;
  FastEncoderConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir
