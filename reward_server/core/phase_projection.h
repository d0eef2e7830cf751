#pragma once

#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/core/projection.h"

namespace tevir {

/// One expert episode for the phase fit: its task (any integer id) and its latents from the
/// first frame to the success, latents[t][v].
struct PhaseEpisode {
  int task = 0;
  std::vector<MultiViewLatent> latents;
};

/// Settings of FitPhaseProjection.
struct PhaseFitOptions {
  int bins = 8;   ///< phases per episode: frame t of T + 1 falls in bin ⌊bins · t / (T + 1)⌋
  int dims = 32;  ///< rows of each view's map (at most the latent size)
  double ridge = 0.1;  ///< S_w += ridge · trace(S_w) / d · I, so that a map exists for any data
  void Validate() const;
};

/// Fits, per view, the linear map whose outputs separate the phases of expert episodes and
/// shrink what varies within a phase (a within-task linear discriminant of phase, docs/model.md,
/// "Phase projection"). The classes are (task, phase bin). With S_w the scatter of frames about
/// their class mean and S_b the scatter of class means about their task's mean (weighted by
/// class size), each view's rows are the `dims` leading generalised eigenvectors of
/// S_b w = λ S_w w, scaled to wᵀ S_w w = λ: a direction counts in the cosine as much as it
/// tells phases apart. Episodes need at least `bins` frames each. Throws InvalidArgument for
/// bad options, views or episodes.
LatentProjection FitPhaseProjection(const std::vector<PhaseEpisode>& episodes,
                                    const std::vector<std::string>& views,
                                    const PhaseFitOptions& options);

}  // namespace tevir
