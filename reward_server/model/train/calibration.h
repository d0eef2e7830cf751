#pragma once

#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tevir {

/// What `tevir-train calibrate` does (docs/model.md, "Calibrating θ").
struct CalibrationOptions {
  std::string bundle_dir;
  std::string out_dir;
  /// An expert dataset to calibrate on; empty: collect one with the sim into out_dir/episodes
  /// (seeds first_seed .. first_seed + episodes − 1; by default training seeds, so that the
  /// evaluation seeds stay unseen).
  std::string data_dir;
  std::vector<std::string> tasks;  ///< empty: every task of the bundle
  int episodes = 10;
  uint64_t first_seed = 0;
  /// Per-frame θ_h (model v2): the `key_quantile` over episodes of the similarity to ẑ_h
  /// reached by the key frame's step, capped at the `reach_quantile` of the frame's reach minus
  /// `reach_margin` (by default below every calibration episode's reach: an expert that stalls
  /// on one frame loses every later one, docs/model.md).
  double key_quantile = 0.5;
  double reach_quantile = 0.0;
  double reach_margin = 0.004;
  /// The success term's θ_{H−1}: this far up the gap from the first frame's similarity to the
  /// final plan frame (max over episodes) to the final frame's 10th-percentile reach; 0.5 is
  /// the middle. Higher is stricter: a pose that only looks somewhat like the end passes less.
  double success_gap = 0.5;
  /// The sampler's DDIM steps for the plans; 0: the manifest's. Calibrate with the steps the
  /// server samples with (its plan_source.ddim_steps), since θ_h sit close to what the plans
  /// reach.
  int ddim_steps = 0;
  /// Encode the expert's frames with the bundle's fast encoder (encoder.fast in the server),
  /// so that θ fit the latents that encoder gives.
  bool fast_encoder = false;
  /// Compare the autoencoder's latents before quantisation (encoder.continuous in the server).
  bool continuous = false;
  /// Compare latents centred on each plan's per-view mean, as the reward does with `centred`
  /// (docs/reward.md); tasks.yaml then sets `centred: true` for every task.
  bool centred = false;
  /// Compare latents through this projection file (.proj), as the reward does with
  /// `projection` (after centring when centred); tasks.yaml then names it for every task.
  std::string projection;
  /// View weights of σ by view name, as the reward's `weights` (docs/reward.md); empty: equal
  /// weights. Every view of the bundle must be named, with finite weights >= 0 and one > 0.
  /// tasks.yaml sets the weights used (equal ones too) for every task, since a task entry
  /// without `weights` would take the server's per-task defaults.
  std::map<std::string, double> weights;
};

/// Reads `--weights`: "view=weight" items separated by commas ("left=0,top=1,close=1"); an
/// empty text gives no weights (equal). Throws InvalidArgument naming the item that is not
/// of that form, has no number, or repeats a view.
std::map<std::string, double> ParseViewWeights(const std::string& text);

/// Suggests θ per task for the bundle's generated plans, from expert episodes. Per episode, with
/// the episode's plan (seeded by its seed) and the view weights (equal by default) over every
/// frame up to the success:
///   reach = min over h ≥ 1 of max_t σ(z_t, ẑ_h)   (how close the expert gets to every plan frame)
///   start = σ(z_0, ẑ_{H−1})                       (the success test at the first frame)
/// θ must be ≤ reach, so the expert unlocks every frame, and > start, so the success bonus is off
/// at the start: θ = (max start + 10th-percentile reach) / 2. If the two overlap, θ = the
/// 10th-percentile reach − 0.002 and the task is flagged. Writes out_dir/calibration.json (the
/// statistics and θ) and out_dir/tasks.yaml (a `tasks:` block for the server config); returns
/// the JSON.
nlohmann::json CalibrateTheta(const CalibrationOptions& options, std::ostream& log);

}  // namespace tevir
