#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward_server/core/multi_view.h"
#include "reward_server/model/fast_encoder.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/model/plan_source.h"
#include "reward_server/model/rgb_image.h"
#include "reward_server/model/text_encoder.h"
#include "reward_server/model/video_diffusion.h"
#include "reward_server/model/vq_autoencoder.h"

namespace tevir {

/// The bundle format version this code writes and reads (docs/model.md).
inline constexpr int kBundleVersion = 1;

/// A trained TeViR model on disk (docs/model.md, "Bundle"): a folder with manifest.json and the
/// weight files it names (encoder.pt, text.pt, video.pt, mean_expert.f32).
///
/// The latent space everything shares is the autoencoder's quantised grid, standardised per
/// channel with the training set's mean and std (manifest "latent"): the server's encoder
/// returns it, the video model generates in it, and the reward compares in it. A frame's
/// latent per view is grid²·D floats, cell-major.
///
/// Immutable after Load; every method may be called from several threads at once.
class ModelBundle {
 public:
  /// Reads and checks `dir`: the manifest's format and version, that every file exists, and
  /// that every weight file's sizes agree with the manifest and with each other. Throws
  /// InvalidArgument naming the file and what is wrong.
  static std::shared_ptr<const ModelBundle> Load(const std::string& dir);

  /// Assembles a bundle from trained parts (for tevir-train); `manifest` supplies the "tasks",
  /// "training" and "sampler" sections, the rest is filled from the parts.
  ModelBundle(nlohmann::json manifest, std::vector<std::string> views,
              std::shared_ptr<const VqAutoencoder> encoder, std::vector<float> latent_mean,
              std::vector<float> latent_std, std::shared_ptr<const LearnedTextEncoder> text,
              std::vector<std::string> text_classes, std::shared_ptr<const VideoDiffusion> video,
              std::map<std::string, std::vector<MultiViewLatent>> mean_expert);
  /// Writes the folder (created if needed) and returns the manifest it wrote.
  nlohmann::json Save(const std::string& dir) const;

  const nlohmann::json& manifest() const { return manifest_; }
  const std::vector<std::string>& views() const { return views_; }
  int image_size() const { return encoder_->config().image_size; }
  int horizon() const { return video_->unet_config().frames + 1; }
  /// Floats of one view's latent.
  int latent_dim() const { return encoder_->config().latent_dim(); }
  std::string id() const;

  /// Which image encoder maps observations to latents: the autoencoder's own, or the fast
  /// encoder distilled from it (manifest "fast_encoder", docs/model.md, "Fast encoder"),
  /// whose output is quantised with the same codebook; or the autoencoder's output before
  /// quantisation, z_e, standardised like the codes and not snapped to them (kContinuous,
  /// docs/model.md, "Unquantised latents").
  enum class Encoder { kFull, kFast, kContinuous };
  /// Standardised latents of one observation's views (view order; image_size square). kFast
  /// throws InvalidArgument when the bundle has no fast encoder.
  MultiViewLatent EncodeViews(const std::vector<const RgbImage*>& views,
                              Encoder which = Encoder::kFull) const;
  /// True when the bundle carries a fast encoder (its manifest's "fast_encoder" section).
  bool has_fast_encoder() const { return fast_encoder_ != nullptr; }
  /// `which`, checked: throws InvalidArgument naming the bundle for kFast when it has no fast
  /// encoder.
  Encoder Checked(Encoder which) const;
  /// kFast when `fast`, else kContinuous when `continuous`, else kFull, checked.
  Encoder EncoderFor(bool fast, bool continuous = false) const {
    return Checked(fast ? Encoder::kFast : continuous ? Encoder::kContinuous : Encoder::kFull);
  }
  const FastEncoder* fast_encoder() const { return fast_encoder_.get(); }
  /// Images of one frame's latents (per view), snapped to the codebook first.
  std::vector<RgbImage> DecodeViews(const MultiViewLatent& latent) const;
  /// DecodeViews of several frames in one pass of the decoder: images[f][v].
  std::vector<std::vector<RgbImage>> DecodeFrames(const std::vector<MultiViewLatent>& frames) const;
  /// The text embedding of an instruction. Embeddings are kept per instruction (at most
  /// kTextCacheSize of them), since an instruction comes back with every episode of its task.
  std::vector<float> EmbedText(const std::string& text) const;
  static constexpr size_t kTextCacheSize = 4096;
  /// H frames: the first frame's latent, then H−1 generated ones, each cell snapped to its
  /// nearest codebook vector (so plan frames are latents an observation can have). Throws
  /// InvalidArgument for a first latent of the wrong shape.
  std::vector<MultiViewLatent> GeneratePlan(const MultiViewLatent& first, const std::string& text,
                                            const SampleOptions& options) const;
  /// GeneratePlan for several episodes at once: one pass of the video model per DDIM step for
  /// the whole batch. Plan i is GeneratePlan(*firsts[i], texts[i], options with seeds[i]), up
  /// to floating-point rounding before the codebook snap.
  std::vector<std::vector<MultiViewLatent>> GeneratePlans(
      const std::vector<const MultiViewLatent*>& firsts, const std::vector<std::string>& texts,
      const std::vector<uint64_t>& seeds, const SampleOptions& options) const;
  /// Each cell of each view replaced by its nearest codebook vector, in the standardised space:
  /// a kContinuous latent becomes the kFull latent of the same images (up to rounding).
  MultiViewLatent SnapViews(const MultiViewLatent& latent) const;
  /// The sampler settings the manifest recommends (its "sampler" section).
  SampleOptions default_sampling() const;
  /// The task's mean expert key frames over the training data (a baseline), or nullptr.
  const std::vector<MultiViewLatent>* mean_expert(const std::string& task) const;
  /// The text encoder's classes, in class order: the skills it was trained on (a shared-scene
  /// task shares its skill's class, docs/model.md).
  const std::vector<std::string>& text_classes() const { return text_classes_; }
  /// The tasks the bundle was trained on (the manifest's mean_expert.tasks), in training order.
  std::vector<std::string> task_names() const;
  const LearnedTextEncoder& text_encoder() const { return *text_; }
  const VideoDiffusion& video() const { return *video_; }
  const VqAutoencoder& autoencoder() const { return *encoder_; }
  /// Raw codebook latent → the standardised space the reward compares, in place (per
  /// channel, cell-major; the manifest's "latent" mean and std).
  void Standardise(Eigen::VectorXf& v) const;

 private:
  ModelBundle() = default;
  // The standardised space → raw codebook latent, in place.
  void Destandardise(Eigen::VectorXf& v) const;
  nlohmann::json manifest_;
  std::vector<std::string> views_;
  std::shared_ptr<const VqAutoencoder> encoder_;
  std::shared_ptr<const FastEncoder> fast_encoder_;  // optional (Load only; Save leaves it out)
  std::vector<float> latent_mean_;
  std::vector<float> latent_std_;
  std::shared_ptr<const LearnedTextEncoder> text_;
  std::vector<std::string> text_classes_;
  std::shared_ptr<const VideoDiffusion> video_;
  std::map<std::string, std::vector<MultiViewLatent>> mean_expert_;
  // Text embeddings by instruction (EmbedText); behind a pointer so the bundle stays movable.
  struct TextCache {
    std::mutex mutex;
    std::unordered_map<std::string, std::vector<float>> embeddings;
  };
  std::unique_ptr<TextCache> text_cache_ = std::make_unique<TextCache>();
};

/// The server's "vq" encoder: the bundle's standardised latents, from the autoencoder or, with
/// ModelBundle::Encoder::kFast, from its fast encoder (then the id ends in "+fast"), or with
/// kContinuous, before quantisation (then it ends in "+ze").
class BundleImageEncoder final : public ImageEncoder {
 public:
  explicit BundleImageEncoder(std::shared_ptr<const ModelBundle> bundle,
                              ModelBundle::Encoder which = ModelBundle::Encoder::kFull);
  std::string id() const override {
    return bundle_->id() + (which_ == ModelBundle::Encoder::kFast         ? "+fast"
                            : which_ == ModelBundle::Encoder::kContinuous ? "+ze"
                                                                          : "");
  }
  int input_width() const override { return bundle_->image_size(); }
  int input_height() const override { return bundle_->image_size(); }
  int latent_dim() const override { return bundle_->latent_dim(); }
  Eigen::VectorXf Encode(const RgbImage& image) const override;
  MultiViewLatent EncodeViews(const std::vector<const RgbImage*>& views) const override;
  /// Every view of every observation in passes of at most kMaxImagesPerPass images.
  static constexpr size_t kMaxImagesPerPass = 12;
  std::vector<MultiViewLatent> EncodeBatch(
      const std::vector<std::vector<const RgbImage*>>& observations) const override;

 private:
  std::shared_ptr<const ModelBundle> bundle_;
  ModelBundle::Encoder which_;
};

/// The server's "diffusion" plan source: the bundle's video model, seeded per episode, with
/// the plan frames decoded to images.
class DiffusionPlanSource final : public PlanSource {
 public:
  /// `snap_first`: snap each request's first latent to the codebook (ModelBundle::SnapViews)
  /// before it conditions the plan and becomes frame 0, so that every plan frame is a codebook
  /// latent; for observations encoded with ModelBundle::Encoder::kContinuous.
  DiffusionPlanSource(std::shared_ptr<const ModelBundle> bundle, SampleOptions options,
                      bool snap_first = false);
  int horizon() const override { return bundle_->horizon(); }
  /// Needs request.first_latent (from a BundleImageEncoder); the request's seed replaces
  /// options.seed.
  PlanFrames MakePlan(const PlanRequest& request) const override;
  /// The plans of several requests in one batch of the video model, and their frames decoded
  /// in one pass of the decoder per plan.
  std::vector<PlanFrames> MakePlans(const std::vector<PlanRequest>& requests) const override;
  /// Decodes the plan's frames (with_images false leaves them to this; decoding costs about
  /// as much as sampling, and the reward needs only the latents).
  void AddImages(const PlanRequest& request, PlanFrames* plan) const override;

 private:
  std::shared_ptr<const ModelBundle> bundle_;
  SampleOptions options_;
  bool snap_first_ = false;
};

}  // namespace tevir
