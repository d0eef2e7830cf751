#pragma once

#include <string>

namespace tevir {

/// The scalar parameters of the TeViR reward (DESIGN.md §2). Defaults are the paper's.
struct RewardParams {
  /// Similarity threshold θ that unlocks the next plan frame and gates the success bonus.
  double theta = 0.8;
  /// Progress weight α per unlocked plan frame index.
  double alpha = 0.125;
  /// Exploration weight β on the normalised RND error (0 disables the term).
  double beta = 0.0;
  /// TeViR+: use the observation's sparse reward in place of the final-frame indicator.
  bool use_sparse = false;

  /// Throws InvalidArgument unless every value is finite, alpha >= 0 and beta >= 0.
  void Validate() const;
};

}  // namespace tevir
