#pragma once

#include <optional>
#include <vector>

#include "reward_server/core/exploration.h"
#include "reward_server/core/multi_view.h"
#include "reward_server/core/reward_params.h"

namespace tevir {

/// The reward of one step and the state it was computed in.
struct RewardComponents {
  double dist = 0.0;   ///< r_dist = σ(z_t, ẑ_{h*})
  double prog = 0.0;   ///< r_prog (or r_prog+ when the sparse reward was used)
  double expl = 0.0;   ///< r_expl = β · novelty
  double total = 0.0;  ///< dist + prog + expl
  int h_star = 0;      ///< argmax over the unlocked plan frames (lowest index on ties)
  int m = 1;           ///< M_t, the number of unlocked plan frames before this step's update
  /// σ(z_t, ẑ_{H-1}) as the success term tests it (on the latents themselves under
  /// RewardParams::success_theta, else as compared).
  double final_similarity = 0.0;
  bool used_sparse = false;  ///< true when r_prog+ replaced r_prog
};

/// The TeViR reward over one episode (DESIGN.md §2): holds the plan ẑ_0..ẑ_{H-1} and the
/// progress pointer M_t (M_0 = 1), and computes one RewardComponents per observation.
///
/// Per step: h* = argmax_{h < M_t} σ(z_t, ẑ_h); r_dist = σ(z_t, ẑ_{h*});
/// r_prog = α h* + 1[σ(z_t, ẑ_{H-1}) > θ], or α h* + r_spar under TeViR+;
/// r_expl = β · novelty; then, if σ(z_t, ẑ_{M_t-1}) >= θ and M_t < H, M_{t+1} = M_t + 1.
/// With per-frame thresholds (RewardParams::theta_frames) the unlock test uses θ_{M_t−1} and
/// the success term θ_{H−1}. With RewardParams::centred every σ compares z − c with ẑ_h − c,
/// c the per-view mean of the plan; with RewardParams::projection every σ compares P z with
/// P ẑ_h (P(z − c) with P(ẑ_h − c) when also centred). The exploration term still sees z itself.
/// With RewardParams::unlock_ahead, reaching a locked frame h (σ(z_t, ẑ_h) ≥ θ_h, h ≥ M_t) also
/// unlocks the frames up to h + 1: M_{t+1} = max(M_{t+1}, min(h + 2, H)). With
/// RewardParams::progress_between, r_prog also gains α·f, f the fraction of the way from ẑ_{h*}
/// to ẑ_{h*+1}, measured from the plan or from where this episode stood (reward_params.h).
/// With RewardParams::success_theta, the success term compares z with ẑ_{H−1} untransformed,
/// against that threshold.
/// With RewardParams::progress_from = kPointer, r_prog's α·h* becomes α·(M_{t+1} − 1), the
/// pointer after this step's update.
/// With RewardParams::dist_to = kFarthest, r_dist compares z with ẑ_{M_t−1} in place of ẑ_{h*}.
///
/// Not thread-safe: one episode is stepped by one thread at a time.
class EpisodeReward {
 public:
  /// `plan` holds H >= 1 frames, each with one latent per view of `views`; all frames share
  /// per-view sizes. `exploration` may be null (no exploration term) and must outlive this.
  /// Throws InvalidArgument when the plan, views or params are inconsistent.
  EpisodeReward(std::vector<MultiViewLatent> plan, ViewSet views, RewardParams params,
                ExplorationTerm* exploration = nullptr);

  /// Computes the reward for the observation latent `z` and advances M. `sparse` is the
  /// environment's sparse reward when the observation carries one. Throws InvalidArgument
  /// (leaving the state untouched) when `z` has the wrong views or sizes or is not finite.
  RewardComponents Step(const MultiViewLatent& z, std::optional<double> sparse = std::nullopt);

  /// Checks `z` against the plan's views and sizes; throws InvalidArgument if it does not fit.
  void CheckLatent(const MultiViewLatent& z) const;

  int horizon() const { return static_cast<int>(plan_.size()); }
  int m() const { return m_; }
  /// Sets M, e.g. to the value a server saved before a restart; clamped to [1, H].
  void RestorePointer(int m) { m_ = m < 1 ? 1 : (m > horizon() ? horizon() : m); }
  const ViewSet& views() const { return views_; }
  const RewardParams& params() const { return params_; }
  const std::vector<MultiViewLatent>& plan() const { return plan_; }

 private:
  std::vector<MultiViewLatent> plan_;
  /// What observations are compared with: plan_ centred and/or projected, else empty.
  std::vector<MultiViewLatent> compare_;
  MultiViewLatent centre_;  ///< the plan's per-view mean when centred, else empty
  /// σ(ẑ_h, ẑ_{h+1}) as compared, for h < H − 1 (progress_between), else empty.
  std::vector<double> neighbour_similarity_;
  /// σ(z_t, ẑ_h) as compared, for the step in progress: NaN until computed (one per frame).
  std::vector<double> step_similarity_;
  /// σ(z, ẑ_{h+1}) at the first step with h* = h (progress_between from kReached); NaN
  /// until that step. Not saved across a server restart: taken again after one.
  std::vector<double> between_anchor_;

  /// z as it is compared: centred and/or projected like compare_.
  MultiViewLatent Compared(const MultiViewLatent& z) const;
  bool transformed() const { return params_.centred || params_.projection != nullptr; }
  ViewSet views_;
  RewardParams params_;
  ExplorationTerm* exploration_;
  int m_ = 1;
};

}  // namespace tevir
