#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "reward_server/core/projection.h"

namespace tevir {

/// The scalar parameters of the TeViR reward (DESIGN.md §2). Defaults are the paper's.
struct RewardParams {
  /// Similarity threshold θ that unlocks the next plan frame and gates the success bonus.
  double theta = 0.8;
  /// θ_h per plan frame h = 0..H−1 in place of θ (model v2, docs/reward.md): frame h + 1
  /// unlocks once σ(z_t, ẑ_h) ≥ θ_h, and the success term uses θ_{H−1}. Empty: θ for every
  /// frame (the paper's rule). When set it must hold H values.
  std::vector<double> theta_frames;
  /// Progress weight α per unlocked plan frame index.
  double alpha = 0.125;
  /// Exploration weight β on the normalised RND error (0 disables the term).
  double beta = 0.0;
  /// TeViR+: use the observation's sparse reward in place of the final-frame indicator.
  bool use_sparse = false;
  /// Compare latents centred on the plan (a departure, docs/reward.md): every σ(z, ẑ_h) is
  /// taken as σ(z − c, ẑ_h − c), c the per-view mean of the plan's H frames, so that what the
  /// frames share (the scene's background) no longer dominates the cosine.
  bool centred = false;
  /// Compare latents through a linear map per view (a departure, docs/reward.md, "Projected
  /// latents"): σ(z, ẑ_h) is taken on P_v z^v and P_v ẑ_h^v (after centring, when centred).
  /// Null: the latents themselves (the paper's rule). Shared, read-only, by every episode.
  std::shared_ptr<const LatentProjection> projection;
  /// Let the pointer jump (a departure, docs/reward.md, "Unlocking ahead"): besides the paper's
  /// rule, an observation that reaches a locked frame h (σ(z_t, ẑ_h) ≥ θ_h) unlocks every frame
  /// up to h + 1, so a policy that gets to a later key frame by another path is not held to
  /// the frames it went round. false: the paper's rule (one frame at a time, in order).
  bool unlock_ahead = false;
  /// Pay progress between key frames (a departure, docs/reward.md, "Progress between key
  /// frames"): r_prog gains α·f, f ∈ [0, 1] how far z has gone from ẑ_{h*} toward ẑ_{h*+1},
  /// f = clip((σ(z, ẑ_{h*+1}) − b) / (1 − b), 0, 1) with b = σ(ẑ_{h*}, ẑ_{h*+1}); 0 when h* is
  /// the last frame. false: the paper's α·h* (a staircase, flat between key frames).
  bool progress_between = false;
  /// Where progress_between's f starts and ends (docs/reward.md, "Progress between key
  /// frames"). kPlan: from b = σ(ẑ_{h*}, ẑ_{h*+1}) to 1. kReached: from the observation's own
  /// σ(z, ẑ_{h*+1}) at the first step of the episode with this h* (the anchor) to θ_{h*+1},
  /// the threshold at which an expert counts as having reached ẑ_{h*+1}.
  enum class BetweenFrom { kPlan, kReached };
  BetweenFrom between_from = BetweenFrom::kPlan;
  /// What r_prog's α counts (a departure, docs/reward.md, "Progress from the pointer"). kArgmax:
  /// the paper's α·h*, h* the unlocked frame most like z_t, so a pose that resembles an earlier
  /// frame than one already reached loses α per frame. kPointer: α·(M_{t+1} − 1), the frames
  /// reached so far with this step's unlock counted, which no pose can take back.
  enum class ProgressFrom { kArgmax, kPointer };
  ProgressFrom progress_from = ProgressFrom::kArgmax;
  /// What r_dist compares z_t with (a departure, docs/reward.md, "Distance to the farthest
  /// frame"). kArgmax: the paper's ẑ_{h*}, so a pose like a frame already passed is paid as much
  /// as one like the frame ahead. kFarthest: ẑ_{M_t−1}, the farthest unlocked frame, the one the
  /// unlock test looks at, so r_dist pulls toward the next key frame. h* is unchanged.
  enum class DistTo { kArgmax, kFarthest };
  DistTo dist_to = DistTo::kArgmax;
  /// Test the success term on the latents themselves (a departure, docs/reward.md, "The success
  /// term on the latents themselves"): when set, the indicator is 1[σ(z_t, ẑ_{H−1}) > this] with
  /// σ taken on z and ẑ_{H−1} before centring and projection, while h*, r_dist and the pointer
  /// still compare as centred / projected. Unset: the success term compares like every other σ,
  /// against θ_{H−1}. Its value comes from `tevir-train calibrate` without the projection.
  std::optional<double> success_theta;

  /// The threshold of plan frame h: theta_frames[h] when set, θ otherwise.
  double ThetaAt(int h) const {
    return theta_frames.empty() ? theta : theta_frames[static_cast<size_t>(h)];
  }

  /// The largest α and β accepted (an OK reward must stay finite).
  static constexpr double kMaxCoefficient = 1e3;

  /// Throws InvalidArgument unless θ, every θ_h and success_theta (when set) are finite, α, β
  /// are in [0, kMaxCoefficient], and progress_between is off under ProgressFrom::kPointer.
  void Validate() const;
};

/// "plan" or "reached" as RewardParams::BetweenFrom; throws InvalidArgument naming `where`.
RewardParams::BetweenFrom ParseBetweenFrom(const std::string& text, const std::string& where);

/// "argmax" or "pointer" as RewardParams::ProgressFrom; throws InvalidArgument naming `where`.
RewardParams::ProgressFrom ParseProgressFrom(const std::string& text, const std::string& where);

/// "argmax" or "farthest" as RewardParams::DistTo; throws InvalidArgument naming `where`.
RewardParams::DistTo ParseDistTo(const std::string& text, const std::string& where);

}  // namespace tevir
