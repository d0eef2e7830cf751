#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace tevir {

/// Sizes of the video U-Net (DESIGN.md §3, docs/model.md). The video is `frames` future key
/// frames; each frame stacks the V views' latent grids on channels (V·D channels of grid×grid).
/// Two resolutions: grid and grid/2; spatial self-attention at grid/2 and in the middle.
struct VideoUnetConfig {
  int views = 3;
  int latent_channels = 8;  ///< D per view
  int grid = 8;             ///< latent grid side
  int frames = 7;           ///< generated frames (H − 1: frame 0 is the clean first frame)
  int base_channels = 64;   ///< C; the low resolution has 2C
  int text_dim = 64;        ///< length of the text embedding added to the timestep embedding
  int heads = 4;            ///< attention heads

  int frame_channels() const { return views * latent_channels; }
  /// Floats in one frame's latent: V · grid² · D.
  int frame_size() const { return views * grid * grid * latent_channels; }
  /// Throws InvalidArgument for sizes that do not fit together.
  void Validate() const;
};

/// The diffusion process and its training settings.
struct DiffusionConfig {
  int train_timesteps = 1000;  ///< discrete steps of the cosine schedule
  double cond_dropout = 0.1;   ///< probability of training with the null text (for guidance)
  double learning_rate = 2e-4;
  double ema_decay = 0.999;  ///< the weights used for sampling are an exponential average
  void Validate() const;
};

/// How a video is sampled.
struct SampleOptions {
  int ddim_steps = 20;    ///< deterministic DDIM (η = 0) steps
  double guidance = 1.0;  ///< classifier-free guidance weight; 1 = conditional model only
  uint64_t seed = 0;      ///< the initial noise; the same seed gives the same video
};

/// One training batch, torch-free. Layouts are row-major float arrays:
///   first:  B × frame_size            the clean first frame (standardised latents)
///   target: B × frames × frame_size   the future key frames
///   text:   B × text_dim              text embeddings
/// A frame's floats are ordered view, then cell (y, x), then channel, i.e. the views'
/// cell-major latents one after another.
struct VideoBatch {
  int batch = 0;
  std::vector<float> first;
  std::vector<float> target;
  std::vector<float> text;
};

/// The text-conditioned video diffusion model: a factorised space-time U-Net trained with
/// v-prediction (docs/model.md says why) and sampled with DDIM, optionally with
/// classifier-free guidance. It diffuses the change of each future frame from the first frame
/// (the first frame is also concatenated on channels), so the static scene is free. libtorch stays
/// inside the .cc. Sample and the const methods may run concurrently (each call has its own
/// generator); TrainStep must not overlap anything.
class VideoDiffusion {
 public:
  /// A freshly initialised model; `seed` makes the initialisation reproducible.
  VideoDiffusion(const VideoUnetConfig& unet, const DiffusionConfig& diffusion, uint64_t seed);
  ~VideoDiffusion();
  VideoDiffusion(VideoDiffusion&&) noexcept;
  VideoDiffusion& operator=(VideoDiffusion&&) noexcept;

  /// One Adam step on the v-prediction MSE of `batch`, with timesteps, noise and text dropout
  /// drawn from `seed`; updates the averaged weights; returns the loss.
  double TrainStep(const VideoBatch& batch, uint64_t seed);
  /// The same with this step's EMA decay in place of the config's (a warm-up schedule);
  /// `ema_decay` must be in [0, 1).
  double TrainStep(const VideoBatch& batch, uint64_t seed, double ema_decay);
  /// The loss of `batch` under the averaged weights, without training (same draws for a seed).
  double Loss(const VideoBatch& batch, uint64_t seed) const;

  /// Samples `frames` future frames (frames × frame_size floats) for one first frame
  /// (frame_size floats) and one text embedding (text_dim floats) with the averaged weights.
  /// Throws InvalidArgument for wrong sizes or options.
  std::vector<float> Sample(const std::vector<float>& first, const std::vector<float>& text,
                            const SampleOptions& options) const;
  /// Samples one video per first frame in one network pass per DDIM step (plans of several
  /// episodes at once). firsts[i], texts[i] and seeds[i] make video i; every video takes
  /// `options`' steps and guidance (its seed is not used). Video i is Sample of the same
  /// inputs with seeds[i], up to floating-point rounding. Throws InvalidArgument for an empty
  /// batch, unequal lengths, wrong sizes or options.
  std::vector<std::vector<float>> SampleBatch(const std::vector<const std::vector<float>*>& firsts,
                                              const std::vector<const std::vector<float>*>& texts,
                                              const std::vector<uint64_t>& seeds,
                                              const SampleOptions& options) const;

  /// Weights and sizes; Load checks both and throws InvalidArgument saying what is wrong.
  /// `training` also keeps the trained (not averaged) weights, for resuming; without them a
  /// loaded model samples the same but continues training from the averaged weights. The
  /// optimizer state goes to its own file.
  void Save(const std::string& path, bool training = true) const;
  static VideoDiffusion Load(const std::string& path);
  void SaveOptimizer(const std::string& path) const;
  void LoadOptimizer(const std::string& path);

  const VideoUnetConfig& unet_config() const { return unet_; }
  const DiffusionConfig& diffusion_config() const { return diffusion_; }
  int64_t parameter_count() const;

 private:
  struct Impl;
  VideoUnetConfig unet_;
  DiffusionConfig diffusion_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir
