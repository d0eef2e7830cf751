#pragma once

#include <cstdint>
#include <random>
#include <vector>

namespace tevir::rl {

/// A frozen copy of SAC's actor, for acting without libtorch and without locking the learner:
/// an MLP (ReLU hidden layers) whose output is the mean and log σ of a Gaussian per action
/// dimension, squashed by tanh. Weights are row-major [out × in]. Immutable once built, so any
/// number of threads may share one.
class PolicySnapshot {
 public:
  struct Layer {
    int in = 0;
    int out = 0;
    std::vector<float> weight;  ///< out × in, row-major
    std::vector<float> bias;    ///< out
  };

  /// `layers.back().out` must be 2 × action_dim (means, then log σ before clamping).
  PolicySnapshot(std::vector<Layer> layers, int action_dim, double log_std_min, double log_std_max);

  int state_dim() const { return layers_.front().in; }
  int action_dim() const { return action_dim_; }

  /// tanh(mean) when `deterministic`, else tanh(mean + σ·ε) with ε ~ N(0, I) from `rng`.
  /// Each value is in (-1, 1). Throws InvalidArgument if `state` has the wrong size.
  std::vector<double> Act(const std::vector<double>& state, bool deterministic,
                          std::mt19937_64& rng) const;

 private:
  std::vector<Layer> layers_;
  int action_dim_;
  double log_std_min_;
  double log_std_max_;
};

}  // namespace tevir::rl
