#include "clients/rl/policy.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"

namespace tevir::rl {

PolicySnapshot::PolicySnapshot(std::vector<Layer> layers, int action_dim, double log_std_min,
                               double log_std_max)
    : layers_(std::move(layers)),
      action_dim_(action_dim),
      log_std_min_(log_std_min),
      log_std_max_(log_std_max) {
  TEVIR_THROW_UNLESS(!layers_.empty(), "a policy needs at least one layer");
  TEVIR_THROW_UNLESS(layers_.back().out == 2 * action_dim_, "the policy's output has ",
                     layers_.back().out, " values, not 2 × ", action_dim_);
  for (size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    TEVIR_THROW_UNLESS(l.weight.size() == static_cast<size_t>(l.in) * l.out &&
                           l.bias.size() == static_cast<size_t>(l.out),
                       "policy layer ", i, " has the wrong weight sizes");
    TEVIR_THROW_UNLESS(i == 0 || layers_[i - 1].out == l.in, "policy layer ", i, " takes ", l.in,
                       " inputs, the layer before gives ", layers_[i - 1].out);
  }
}

std::vector<double> PolicySnapshot::Act(const std::vector<double>& state, bool deterministic,
                                        std::mt19937_64& rng) const {
  TEVIR_THROW_UNLESS(static_cast<int>(state.size()) == state_dim(), "the policy takes ",
                     state_dim(), " state values, got ", state.size());
  std::vector<float> x(state.begin(), state.end());
  std::vector<float> y;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    y.assign(l.bias.begin(), l.bias.end());
    for (int o = 0; o < l.out; ++o) {
      const float* w = l.weight.data() + static_cast<size_t>(o) * l.in;
      float sum = 0.0f;
      for (int k = 0; k < l.in; ++k) sum += w[k] * x[k];
      y[o] += sum;
    }
    if (i + 1 < layers_.size()) {
      for (float& v : y) v = std::max(v, 0.0f);
    }
    x.swap(y);
  }
  std::vector<double> action(action_dim_);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int a = 0; a < action_dim_; ++a) {
    double u = x[a];
    if (!deterministic) {
      // The same squashing of log σ as the learner (SacAgent): tanh into [min, max].
      const double t = std::tanh(static_cast<double>(x[action_dim_ + a]));
      const double log_std = log_std_min_ + 0.5 * (log_std_max_ - log_std_min_) * (t + 1.0);
      u += std::exp(log_std) * normal(rng);
    }
    action[a] = std::tanh(u);
  }
  return action;
}

}  // namespace tevir::rl
