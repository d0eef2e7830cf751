#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace tevir::rl {

/// One run of a study: a task, a reward mode (with the progress feature or reward
/// normalisation as variants), a seed and a budget.
struct StudyCell {
  std::string task;
  std::string mode;
  bool progress_feature = false;
  bool normalize_reward = false;
  double beta = -1.0;  ///< the server's β for the cell; < 0: the RL config's
  uint64_t seed = 1;
  int64_t env_steps = 100000;
  /// The name of the cell's variant in tables: the mode, plus "+M" (progress feature),
  /// "/norm" (normalised reward) or "/beta=B" (a β of its own).
  std::string Variant() const;
  /// Its folder under the study's: cells/TASK/VARIANT/seed-S.
  std::string Dir() const;
};

/// Reads a study plan (YAML):
///   steps: 100000                 # default budget of every cell
///   cells:
///     - {tasks: [drawer-open, door-open], mode: tevir, seeds: [1, 2, 3]}
///     - {tasks: [window-close], mode: tevir, seeds: [1, 2], progress_feature: true}
///     - {tasks: [window-close], mode: sparse, seeds: [1, 2], steps: 50000}
///     - {tasks: [window-close], mode: tevir, seeds: [1, 2], beta: 0.05}
/// Throws InvalidArgument naming the file and the bad entry.
std::vector<StudyCell> LoadStudyPlan(const std::string& path);

struct StudyOptions {
  std::string plan_path;
  std::string out_dir;
  int parallel = 1;          ///< cells run side by side (each with its own server and bridge)
  bool report_only = false;  ///< only redraw the table and the plots from what is there
  std::string rl_config;     ///< RL config every cell starts from
  std::string server_config;
  std::string bundle;
  std::string executable;  ///< tevir-rl
};

/// Runs every cell not yet finished (a cell goes on from its checkpoint, which is removed once
/// the cell finishes), `parallel` at a time, each as `tevir-rl train --resume` with its own
/// private server and bridge; then writes
/// OUT/study.md (the comparison table), OUT/summary.json ({"tasks": {TASK: {VARIANT:
/// {"env_steps": N, "final_success": [per seed]}}}}) and OUT/success.png, OUT/tevir-return.png
/// (mean and range over seeds against env steps, one panel per task). A stop request lets
/// the running cells checkpoint and returns 3. Returns 0 when every cell finished.
int RunStudy(const StudyOptions& options, const std::atomic<bool>* stop);

/// Writes the study's table and plots from the cells' metrics.jsonl files.
void WriteStudyReport(const std::string& out_dir, const std::vector<StudyCell>& cells);

}  // namespace tevir::rl
