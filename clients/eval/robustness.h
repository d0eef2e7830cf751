#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/core/reward_params.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::eval {

/// Plan frames by key frame, then view: frames[h][v].
using PlanImages = std::vector<std::vector<RgbImage>>;

/// One setting of the paper's perturbation study (its Table: noise at an SNR, or a fraction
/// of the plan's generated frames replaced).
struct Perturbation {
  enum class Kind { kNone, kNoise, kIrrelevant, kShuffled };
  Kind kind = Kind::kNone;
  double snr_db = 0.0;    ///< kNoise
  double fraction = 0.0;  ///< kIrrelevant, kShuffled: share of the H frames replaced
  std::string name() const;
};

/// The settings of the study: clean, Gaussian noise at 30, 25, 20, 15, 10 dB, and 12.5% and
/// 25% of the frames replaced by task-irrelevant or by temporally shuffled frames.
std::vector<Perturbation> PaperPerturbations();

/// `plan` perturbed by `p`, reproducibly from `seed`. Only the generated frames h = 1..H-1 are
/// touched; frame 0 is the episode's own first observation.
///  - kNoise: every pixel value x in [0, 1] gets N(0, σ²) with σ² = mean(x²) / 10^(snr/10)
///    over the generated frames, then is clipped and rounded back to 8 bits.
///  - kIrrelevant: round(fraction · H) frames are replaced by `irrelevant` (the views of
///    another task's scene).
///  - kShuffled: round(fraction · H) frames are each replaced by another frame of the same
///    plan, so the order of the plan is broken.
/// Throws InvalidArgument for an empty plan or mismatched view counts.
PlanImages Perturb(const PlanImages& plan, const Perturbation& p,
                   const std::vector<RgbImage>& irrelevant, uint64_t seed);

/// Each observation's views `frames[t][v]` encoded by `encoder` (done once per episode).
std::vector<MultiViewLatent> EncodeFrames(const ImageEncoder& encoder,
                                          const std::vector<std::vector<RgbImage>>& frames);

/// The per-step TeViR rewards of an episode's observation latents against `plan` encoded by
/// `encoder`, with the server's view set and parameters (no exploration term). `sparse[t]` is
/// used when params.use_sparse.
std::vector<double> Rescore(const ImageEncoder& encoder, const ViewSet& views,
                            const RewardParams& params, const PlanImages& plan,
                            const std::vector<MultiViewLatent>& observations,
                            const std::vector<double>& sparse);

}  // namespace tevir::eval
