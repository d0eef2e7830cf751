#pragma once

#include "reward_server/core/multi_view.h"

namespace tevir {

/// The exploration term of TeViR: a novelty score for an observation's latent. The learned
/// implementation is Random Network Distillation (normalised prediction error); the reward
/// multiplies the score by β. Implementations may update internal state on each call (RND
/// trains its predictor online) and must document their own thread-safety.
class ExplorationTerm {
 public:
  virtual ~ExplorationTerm() = default;

  /// Returns a finite novelty score >= 0 for `z` (one latent per view).
  virtual double Novelty(const MultiViewLatent& z) = 0;
};

/// The exploration term that is always 0: what a server without a learned RND uses.
class NoExploration final : public ExplorationTerm {
 public:
  double Novelty(const MultiViewLatent&) override { return 0.0; }
};

}  // namespace tevir
