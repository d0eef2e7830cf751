#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "reward_server/core/multi_view.h"

namespace tevir {

/// How the progress pointer of one episode kept time with the expert (docs/reward-quality.md,
/// "Inside an episode").
///
/// u_h, the step at which key frame h unlocks: the first step t whose reward reports
/// M_t >= h + 1 (frame h may then be matched; M_t is the count before the step's update, so
/// frame 0 unlocks at step 0 and frame 1 at step 1 at the latest). A frame never unlocked
/// counts as the episode's last step. e_h, the step where the expert reaches key frame h: its
/// fraction h/(H−1) of the way to the first success T, e_h = round(h·T/(H−1)) (the key frames
/// the plan was trained on, KeyFrameIndices(T, H)).
///
/// Under the paper's rule frame h unlocks when the observation matches frame h − 1, so a
/// pointer that moves exactly when the expert reaches each frame has u_h = e_{h−1} + 1.
struct UnlockTiming {
  std::vector<int> unlock_steps;  ///< u_h, h = 0..H−1
  std::vector<int> expert_steps;  ///< e_h, h = 0..H−1
  int success_step = 0;           ///< T
  /// Mean over h = 1..H−1 of |u_h − e_h| / T.
  double error = 0.0;
  /// u_h / e_h for h = 2..H−1 (h >= 2: e_1 is a handful of steps, its ratio mostly noise).
  std::vector<double> ratios;
};

/// The unlock timing of an expert episode from the M_t of its rewards, `m[t]` for steps
/// t = 0.., given its first success at step `success_step` (T >= 1) and the plan's horizon H.
/// Throws InvalidArgument when m is empty, H < 2 or T < 1.
UnlockTiming MeasureUnlockTiming(const std::vector<uint32_t>& m, int horizon, int success_step);

/// The median of `values` (the mean of the middle two for an even count); NaN when empty.
double Median(std::vector<double> values);

/// A linear map from features to targets, ŷ = W x + b, fitted by ridge regression (the probe
/// of what a latent says about the hand: docs/reward-quality.md).
class LinearProbe {
 public:
  /// Fits on the rows of `x` (n × d features) and `y` (n × k targets), minimising
  /// Σ |W x_i + b − y_i|² + λ |W|² with λ = `ridge` · trace(XcᵀXc) / d (Xc: the centred
  /// features), so that `ridge` does not depend on the features' scale. Throws
  /// InvalidArgument for mismatched or empty inputs, a negative ridge or non-finite values.
  static LinearProbe Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double ridge);

  /// Predictions for the rows of `x` (n × d): n × k. Throws InvalidArgument for a wrong d.
  Eigen::MatrixXd Predict(const Eigen::MatrixXd& x) const;

  int features() const { return static_cast<int>(weights_.rows()); }
  int targets() const { return static_cast<int>(weights_.cols()); }

 private:
  Eigen::MatrixXd weights_;  ///< d × k
  Eigen::RowVectorXd bias_;  ///< 1 × k
};

/// The coefficient of determination of `predicted` for `y` (both n × k), pooled over the
/// columns: 1 − Σ (y − ŷ)² / Σ (y − ȳ)², with ȳ each column's mean over `y`'s rows. 1 is a
/// perfect fit, 0 no better than each column's mean, negative worse. NaN when y has fewer
/// than two rows or no variance. Throws InvalidArgument when the shapes differ.
double RSquared(const Eigen::MatrixXd& y, const Eigen::MatrixXd& predicted);

/// The range of the similarity inside one episode, per view: σ_v(z_0, z_T) between the first
/// frame and the success frame T, and the mean over t < T of σ_v(z_t, z_{t+1}) between
/// neighbouring frames (σ_v: the cosine of view v's latents). A reward that tracks progress
/// needs the first far below the second.
struct ViewRange {
  std::vector<double> first_to_success;  ///< per view
  std::vector<double> neighbours;        ///< per view
};

/// The range of `frames` (the latents of an episode's observations, in step order) up to
/// `success_step` T. Throws InvalidArgument unless 1 <= T < frames.size() and all frames have
/// the views and sizes of the first.
ViewRange MeasureViewRange(const std::vector<MultiViewLatent>& frames, int success_step);

/// The samples of a linear probe over a run: latents (the views' vectors concatenated) with the
/// N values each shows: the hand's position (N = 3, HandProbeSet) or how far the task's object
/// has moved (N = 1, ObjectProbeSet). Real frames are for fitting or held out; plan frames are
/// only scored.
template <size_t N>
class LatentProbeSet {
 public:
  using Target = std::array<double, N>;

  /// The outcome of Evaluate().
  struct Result {
    double r2_real = 0.0;  ///< R² on the held-out real frames (NaN without any)
    double r2_plan = 0.0;  ///< R² on the plan frames (NaN without any)
    double ridge = 0.0;    ///< the ridge chosen
    size_t fit_rows = 0, heldout_rows = 0, plan_rows = 0;
  };

  /// A real frame's latent and target. `group` names its episode: fitting rows of one group in
  /// four (group % 4 == 3) choose the ridge. Throws InvalidArgument when `z` does not have the
  /// size of the first sample.
  void AddReal(const MultiViewLatent& z, const Target& y, bool held_out, uint64_t group);
  /// A generated plan frame's latent and the expert's target at that time.
  void AddPlan(const MultiViewLatent& z, const Target& y);

  /// Chooses the ridge from {1e-4, 1e-3, ..., 100} on the validation groups, refits on
  /// every fitting row and scores the held-out real rows and the plan rows. Throws
  /// InvalidArgument with fewer than two fitting rows in each of the fit and validation parts.
  Result Evaluate() const;

  size_t size() const { return rows_.size(); }

 private:
  enum class Kind { kFit, kHeldOut, kPlan };
  struct Row {
    Eigen::VectorXd x;
    Target y;
    Kind kind;
    uint64_t group;
  };
  void Add(const MultiViewLatent& z, const Target& y, Kind kind, uint64_t group);
  std::vector<Row> rows_;
};

using HandProbeSet = LatentProbeSet<3>;
using ObjectProbeSet = LatentProbeSet<1>;

/// An object probe's target along one expert episode: the task joint's travel from the first
/// step, as a fraction of its travel by the success step T, (j_t − j_0) / (j_T − j_0), for
/// t = 0..joint.size() − 1. Empty when the joint moved less than 1e-6 by T. Throws
/// InvalidArgument unless 1 <= T < joint.size().
std::vector<std::array<double, 1>> ObjectProgress(const std::vector<double>& joint,
                                                  int success_step);

/// What one successful expert episode adds to the metrics inside an episode: its range
/// (MeasureViewRange up to `success_step` T) and the hand probe's samples, every second real
/// frame (t = 0, 2, .. <= T; fitting or held out, in `group`) and each generated plan frame
/// h = 1..H−1 against the expert's hand at its key frame step (KeyFrameIndices(T, H)).
/// `latents` and `hand` cover steps 0..T at least; `plan` holds the H plan latents (frame 0,
/// the observation, is not a sample) or is empty. Throws InvalidArgument as MeasureViewRange
/// does, or when `hand` is shorter than T + 1.
ViewRange AddExpertEpisode(const std::vector<MultiViewLatent>& latents,
                           const std::vector<std::array<double, 3>>& hand, int success_step,
                           const std::vector<MultiViewLatent>& plan, bool held_out, uint64_t group,
                           HandProbeSet* probe);

/// The object probe's samples of one successful expert episode, chosen as AddExpertEpisode
/// chooses the hand probe's (every second real frame up to T, each plan frame h = 1..H−1 at its
/// key frame step), with `progress` (ObjectProgress) as the target. Adds nothing when
/// `progress` is empty (the object did not move). Throws InvalidArgument when `latents` or
/// `progress` is shorter than T + 1.
void AddObjectSamples(const std::vector<MultiViewLatent>& latents,
                      const std::vector<std::array<double, 1>>& progress, int success_step,
                      const std::vector<MultiViewLatent>& plan, bool held_out, uint64_t group,
                      ObjectProbeSet* probe);

}  // namespace tevir
