#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward_server/model/rgb_image.h"

namespace tevir {

/// What `tevir-train eval` does (docs/model.md, "Evaluation").
struct EvalOptions {
  std::string bundle_dir;
  std::string out_dir;
  /// An existing expert dataset of the held-out seeds; empty: collect one with the sim into
  /// out_dir/episodes (seeds first_seed .. first_seed + episodes − 1).
  std::string data_dir;
  std::string paraphrases = "models/text/paraphrases.json";
  std::vector<std::string> tasks;  ///< empty: every task the bundle knows
  int episodes = 10;
  uint64_t first_seed = 1000;
  /// Condition on the held-out paraphrases (episode i takes heldout[i mod n]); false: the
  /// paper's instruction.
  bool heldout_text = true;
  /// A `tevir-train calibrate` calibration.json whose θ replace the manifest's in the
  /// inside-episode metrics; empty: the manifest's.
  std::string calibration;
  /// With `calibration`: use its per-frame θ_h (theta_frames); false: its one θ per task.
  bool per_frame_theta = true;
  /// The sampler's DDIM steps; 0: the manifest's (the quality/time curve of docs/model.md).
  int ddim_steps = 0;
  /// Added to each episode's seed to draw the plan's noise: another offset gives other plans
  /// of the same episodes, which measures the metrics' sampling noise.
  uint64_t noise_seed_offset = 0;
  /// Encode the real frames (and so each plan's first frame) with the bundle's fast encoder
  /// (docs/model.md, "Fast encoder") instead of its autoencoder.
  bool fast_encoder = false;
};

/// Generates the plan of every held-out episode and compares it with the real expert key
/// frames, against two baselines (repeating the first frame; the task's mean expert key frames
/// from the training data): latent cosine per frame index and PSNR after decoding, averaged
/// over frames 1..H−1. Writes out_dir/metrics.json (the shape of issue 4) and a contact sheet
/// per task (out_dir/contact-<task>.png: real key frames above generated ones). Returns the
/// metrics. Throws InvalidArgument for a bad bundle, task or folder.
nlohmann::json EvaluateBundle(const EvalOptions& options, std::ostream& log);

/// Peak signal-to-noise ratio of two RGB images of one size, in dB (pixels scaled to [0, 1];
/// identical images give 100 dB).
double Psnr(const RgbImage& a, const RgbImage& b);

/// What BenchmarkPlan times.
struct PlanBenchOptions {
  std::string bundle_dir;
  int runs = 20;         ///< timed batches, after one warm-up
  int batch = 1;         ///< plans made together (episodes waiting at once)
  int ddim_steps = 0;    ///< 0: the bundle's
  double guidance = -1;  ///< < 0: the bundle's
};

/// Times plan generation: encoding the first observations, sampling a batch of plans with one
/// pass of the video model per DDIM step, decoding each plan's frames in one pass. Returns
/// per batch {"encode_ms", "sample_ms", "decode_ms", "batch_ms", "batch_ms_max"}, per plan
/// {"plan_ms"} and {"plans_per_s"}, with the settings.
nlohmann::json BenchmarkPlan(const PlanBenchOptions& options);

}  // namespace tevir
