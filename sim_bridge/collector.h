#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim_bridge/sim_env.h"

namespace tevir::sim {

/// What `tevir-sim collect` does: expert episodes per task, written as a dataset
/// (docs/dataset.md): DIR/<task>/<seed 6 digits>/{left,top,close}/NNNNNN.png + episode.json.
struct CollectOptions {
  std::vector<std::string> tasks;  ///< task names
  int episodes = 30;               ///< per task
  uint64_t first_seed = 0;         ///< seeds first_seed .. first_seed + episodes - 1
  int image_size = 64;
  /// Frames kept after the first success (the episode stops there); -1 keeps all steps.
  int after_success = 10;
  SimOptions sim;
  std::string out_dir;
};

/// Per-task outcome of a collection.
struct CollectSummary {
  std::string task;
  int episodes = 0;
  int successes = 0;
  double mean_success_step = 0.0;  ///< over successful episodes
  size_t frames = 0;
};

/// Runs the expert and writes the dataset; `progress(task, done, total)` is called after each
/// episode. Throws InvalidArgument for an unknown task or an unwritable folder.
std::vector<CollectSummary> CollectDataset(
    const CollectOptions& options,
    const std::function<void(const std::string&, int, int)>& progress = {});

}  // namespace tevir::sim
