#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <random>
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
  /// Frames recorded after those, in successful episodes only, while the hand visits random
  /// waypoints instead of following the expert (docs/dataset.md, "Wander frames"): frames where
  /// the task's object is done and the hand is anywhere. 0: none.
  int wander = 0;
  /// Frames recorded after those, in successful episodes only, from the episode's own reset
  /// state again: the hand visits random waypoints around where the expert's hand was at the
  /// success, with the object not done (docs/dataset.md, "Undone frames"). 0: none.
  int undone = 0;
  /// Half the side of the undone frames' box around the expert's hand at the success, metres.
  double undone_spread = 0.15;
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

/// The wander phase's policy: the hand heads for a waypoint drawn uniformly from a box inside
/// the hand's reach, with the gripper open or closed (drawn with it), and draws the next one
/// when it is within 2 cm or after 25 steps. Deterministic for a seed.
class Wanderer {
 public:
  explicit Wanderer(uint64_t seed);
  /// Waypoints from the box [low, high] instead (each bound inside kLow .. kHigh, or clipped to
  /// it; the z floor is kUndoneLowZ, since the undone frames go down to the table).
  Wanderer(uint64_t seed, const std::array<double, 3>& low, const std::array<double, 3>& high);
  /// The action toward the current waypoint from the hand at `hand` (state[0..2]).
  std::array<double, 4> Action(const std::array<double, 3>& hand);
  const std::array<double, 3>& waypoint() const { return waypoint_; }

  static constexpr double kLow[3] = {-0.4, 0.45, 0.08};
  static constexpr double kHigh[3] = {0.4, 0.95, 0.45};
  static constexpr double kUndoneLowZ = 0.05;

 private:
  void Draw();
  std::mt19937_64 rng_;
  std::array<double, 3> low_{}, high_{};
  std::array<double, 3> waypoint_{};
  double gripper_ = -1.0;
  int steps_ = 0;
};

/// Runs the expert and writes the dataset; `progress(task, done, total)` is called after each
/// episode. Throws InvalidArgument for an unknown task or an unwritable folder.
std::vector<CollectSummary> CollectDataset(
    const CollectOptions& options,
    const std::function<void(const std::string&, int, int)>& progress = {});

}  // namespace tevir::sim
