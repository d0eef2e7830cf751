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

/// Times plan generation with the bundle's default sampler: encoding the first observation,
/// sampling, decoding the plan frames; `runs` plans after one warm-up. Returns
/// {"encode_ms", "sample_ms", "decode_ms", "plan_ms", "plan_ms_max", ...}.
nlohmann::json BenchmarkPlan(const std::string& bundle_dir, int runs);

}  // namespace tevir
