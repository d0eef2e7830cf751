#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "clients/rl/sac_agent.h"

namespace tevir::rl {

/// A ring buffer of transitions (s, a, r, s', discount), float32, uniform sampling. The
/// reward stored is the worker's composed reward before any scaling (scaling is applied when
/// sampling, so every row of a batch shares the scale of that moment). Not thread-safe.
class ReplayBuffer {
 public:
  ReplayBuffer(int64_t capacity, int state_dim, int action_dim);

  /// Appends one transition (overwriting the oldest when full). Throws InvalidArgument on
  /// wrong sizes or a non-finite value.
  void Add(const std::vector<double>& state, const std::vector<double>& action, double reward,
           const std::vector<double>& next_state, double discount);
  /// `batch` rows drawn uniformly with replacement; rewards multiplied by `reward_scale`.
  Batch Sample(int batch, double reward_scale, std::mt19937_64& rng) const;

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int state_dim() const { return state_dim_; }
  int action_dim() const { return action_dim_; }

  /// The whole buffer to `path` (binary, through a temporary file and a rename); Load throws
  /// InvalidArgument when the file is not a buffer of these dimensions.
  void Save(const std::string& path) const;
  void Load(const std::string& path);

 private:
  int64_t capacity_;
  int state_dim_;
  int action_dim_;
  int64_t size_ = 0;
  int64_t next_ = 0;
  std::vector<float> state_, action_, reward_, next_state_, discount_;
};

}  // namespace tevir::rl
