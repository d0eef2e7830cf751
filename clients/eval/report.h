#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/eval/episode.h"
#include "clients/eval/robustness.h"

namespace tevir::eval {

/// What the report keeps of one episode.
struct EpisodeSummary {
  std::string task;
  uint64_t seed = 0;
  Behaviour behaviour = Behaviour::kExpert;
  std::string text;
  bool success = false;
  double ret = 0.0;
  std::vector<double> rewards;  ///< per step, from the server
  std::string error;            ///< non-empty: left out of the metrics
  /// Robustness mode: the return and the value-order correlation per perturbation setting
  /// (index-aligned with the settings), from the episode rescored offline.
  std::vector<double> setting_returns;
  std::vector<double> setting_voc;
  /// Inside the episode (docs/reward-quality.md): M_t per step from the server, the plan's
  /// horizon H (0 when no plan arrived) and the first successful step (−1: none).
  std::vector<uint32_t> m;
  int horizon = 0;
  int success_step = -1;
  /// Successful expert episodes, with an encoder: σ per view from the first to the success
  /// frame and between neighbouring frames (MeasureViewRange); empty otherwise.
  std::vector<double> range_first_to_success;
  std::vector<double> range_neighbours;
};

/// The picture of a task: the plan's key frames and the real frames at the steps where the
/// expert unlocked each of them (an empty entry where it never did).
struct TaskFigure {
  std::string task;
  PlanImages plan;
  std::vector<std::vector<RgbImage>> real;
  std::vector<int> real_steps;  ///< -1 where not reached
};

EpisodeSummary Summarise(const EpisodeRecord& record);
/// The figure of an expert episode kept with its frames (keep_frames).
TaskFigure MakeFigure(const EpisodeRecord& record);
/// The plan of a Plan message as images, frames[h][v] (empty if the message has no frames).
PlanImages PlanFrames(const msg::Plan& plan);

/// The metrics of the shape over `episodes`:
/// {"tasks": {"<task>": {"auroc", "voc", "returns": {"expert", "noisy", "random",
/// "mismatched"}, ...}}, "overall": {...}}. AUROC: the return separating successful from
/// failed episodes among the expert, noisy and random ones (null when one class is empty);
/// overall it pools every task's episodes. VOC: the mean over expert episodes of the Spearman
/// correlation of per-step reward with time. `setting` -1 takes the server's rewards, i >= 0
/// the rescored ones of robustness setting i. Extra keys: success rates, episode counts,
/// errors and the mean of the per-task AUROCs. Inside the episode (server rewards only): per
/// task and overall `unlock_time_error` (mean over successful expert episodes of
/// MeasureUnlockTiming's error), `unlock_ratio_median` (median of the u_h / e_h, h >= 2),
/// `final_m` per behaviour (the mean M of each episode's last reward) and `range` per view;
/// overall also `random_final_m` and `noisy_final_m`.
nlohmann::json Metrics(const std::vector<EpisodeSummary>& episodes, int setting = -1);

/// The instruction metrics of the shared scenes (docs/reward-quality.md, "Instructions"): for
/// each task of `scene_tasks`, its expert episodes are the matched instruction and its
/// mismatched episodes (one per other instruction of the scene, told apart by their text) the
/// same expert trajectory scored under another instruction. Per task: `matched_return` (mean),
/// `mismatched_returns` {text: mean}, `return_ratio` (the largest mismatched mean over the
/// matched mean) and `accuracy` (over the task's seeds: the share where the matched return
/// beats every mismatched one of the same seed). Overall: `instruction_return_ratio` (the
/// largest ratio over the tasks) and `instruction_accuracy` (pooled over every task's seeds);
/// null where a task has no matched or mismatched episode. Episodes with errors are left out.
nlohmann::json InstructionMetrics(const std::vector<EpisodeSummary>& episodes,
                                  const std::vector<std::string>& scene_tasks);

/// Everything the report needs.
struct ReportInput {
  nlohmann::json run;  ///< the command's settings, written into the report
  std::vector<EpisodeSummary> episodes;
  std::vector<TaskFigure> figures;
  std::vector<Perturbation> settings;  ///< empty without robustness mode
  /// The hand probe (HandProbeSet::Evaluate), written into metrics' overall as
  /// hand_probe_r2_real and hand_probe_r2_plan; null when it was not run.
  nlohmann::json hand_probe;
  std::vector<std::string> view_names;  ///< the server's views, for the range columns
  /// The shared-scene tasks of the run: InstructionMetrics over them goes into metrics'
  /// overall (instruction_return_ratio, instruction_accuracy) and "instruction".
  std::vector<std::string> scene_tasks;
};

/// Writes DIR/metrics.json, DIR/report.md, DIR/report.html and the PNGs
/// (rewards-<task>.png: mean per-step reward of each behaviour; plan-<task>.png: plan frames
/// above real frames). Returns the metrics. Throws InvalidArgument if a file cannot be written.
nlohmann::json WriteReport(const std::string& dir, const ReportInput& input);

}  // namespace tevir::eval
