#pragma once

#include <vector>

#include "reward_server/core/multi_view.h"

namespace tevir {

/// Cosine similarity a·b / (|a| |b|) computed in double precision. Returns 0 when either
/// vector has zero norm (no direction to compare). Throws InvalidArgument on a size mismatch.
double Cosine(const Eigen::VectorXf& a, const Eigen::VectorXf& b);

/// Multi-view similarity σ(a, b) = Σ_v w_v cos(a^v, b^v) / Σ_v w_v (DESIGN.md §2).
/// `weights` is index-aligned with the views of `a` and `b`. Throws InvalidArgument when the
/// view counts or per-view sizes differ.
double ViewSimilarity(const MultiViewLatent& a, const MultiViewLatent& b,
                      const std::vector<double>& weights);

/// The per-view mean of `frames` (at least one; every frame with the same views and per-view
/// sizes as the first). Throws InvalidArgument otherwise.
MultiViewLatent MeanOfFrames(const std::vector<MultiViewLatent>& frames);

/// a − c, view by view. Throws InvalidArgument when the views or sizes differ.
MultiViewLatent Subtract(const MultiViewLatent& a, const MultiViewLatent& c);

}  // namespace tevir
