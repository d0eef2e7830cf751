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

}  // namespace tevir
