#pragma once

#include <cstdint>
#include <string>

#include "sim_bridge/sim_env.h"

namespace tevir::sim {

/// Success of a policy over seeded episodes (physics only, no rendering).
struct EvalResult {
  std::string task;
  std::string policy;
  int episodes = 0;
  int successes = 0;
  double success_rate = 0.0;
  double mean_success_step = 0.0;  ///< over successful episodes; 0 if none
};

/// Runs `episodes` episodes with seeds first_seed.. under `policy`: "expert" (the scripted
/// expert), "random" (uniform actions in [-1, 1], seeded per episode) or "noisy" (the expert
/// plus Gaussian noise of std 0.2 per dimension, clipped). Success is "ever succeeded".
EvalResult EvaluatePolicy(const std::string& task, const std::string& policy, int episodes,
                          uint64_t first_seed, const SimOptions& options = {});

}  // namespace tevir::sim
