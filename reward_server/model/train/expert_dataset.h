#pragma once

#include <array>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "reward_server/model/rgb_image.h"

namespace tevir {

/// One expert episode of a `tevir-sim collect` dataset (docs/dataset.md).
struct ExpertEpisode {
  std::string task;
  std::string dir;  ///< DATA/<task>/<seed>
  uint64_t seed = 0;
  std::string text;
  int steps = 0;          ///< frames on disk
  int success_step = -1;  ///< first successful frame, −1 if none
  /// Frames that matter: up to the success, or all when it never succeeded.
  int last_useful_step() const { return success_step >= 0 ? success_step : steps - 1; }
};

/// The episodes of `tasks` in the dataset at `dir`, ordered by task (in the given order), then
/// seed. Throws InvalidArgument if a task has no folder or an episode.json is malformed.
std::vector<ExpertEpisode> ListExpertDataset(const std::string& dir,
                                             const std::vector<std::string>& tasks);

/// The tasks of the dataset at `dir`, in the order of its dataset.json (the order they were
/// collected in); for a dataset without one, its task folders in name order. Throws
/// InvalidArgument if `dir` is not a folder or holds no task.
std::vector<std::string> DatasetTasks(const std::string& dir);

/// The tevir-sim program that collects datasets: $TEVIR_SIM_BIN if set, else `tevir-sim` in
/// the running program's folder. Throws InvalidArgument if it is not an executable file.
std::string SimProgram();

/// Runs `tevir-sim collect` (SimProgram()) as a child process: `episodes` expert episodes per
/// task of `tasks` (empty: every task the sim knows), seeds first_seed .., views of
/// image_size pixels, into `out_dir` (docs/dataset.md). The training code reads the files it
/// writes and does not link the sim. Throws InvalidArgument with the exit status if it fails
/// (its own message, on stderr, names the cause, e.g. an unknown task).
/// `wander` > 0 adds that many wander frames to each successful episode (`--wander`), and
/// `undone` > 0 that many undone frames (`--undone`) in a box of half-side `undone_spread`
/// metres (`--undone-spread`).
void CollectWithSim(const std::vector<std::string>& tasks, int episodes, uint64_t first_seed,
                    int image_size, const std::string& out_dir, int wander = 0, int undone = 0,
                    double undone_spread = 0.15);

/// `data_dir` if it is given; otherwise collects `episodes` expert episodes per task (seeds
/// first_seed ..) with CollectWithSim into out_dir/episodes and returns that folder. `who`
/// prefixes the progress line (e.g. "eval").
std::string ExpertDataOrCollect(const std::string& data_dir, const std::string& out_dir,
                                const std::vector<std::string>& tasks, int episodes,
                                uint64_t first_seed, int image_size, const std::string& who,
                                std::ostream& log);

/// The H key frames of an episode, taken uniformly from frame 0 to the success
/// (KeyFrameIndices): result[h][v]. Throws InvalidArgument if a frame is missing.
std::vector<std::vector<RgbImage>> LoadKeyFrames(const ExpertEpisode& episode,
                                                 const std::vector<std::string>& views,
                                                 int horizon);

/// Frames 0..`last` of the episode, result[t][v]. Throws InvalidArgument if a frame is missing.
std::vector<std::vector<RgbImage>> LoadEpisodeFrames(const ExpertEpisode& episode,
                                                     const std::vector<std::string>& views,
                                                     int last);

/// The hand's position (state[0..2], docs/sim.md) at every frame, from the episode.json
/// trajectory. Throws InvalidArgument if the trajectory is missing, short or malformed.
std::vector<std::array<double, 3>> LoadHandTrajectory(const ExpertEpisode& episode);

/// The task joint's position (state[7], docs/sim.md) at every frame, from the same trajectory;
/// empty when the states are too short to hold it. Throws as LoadHandTrajectory does.
std::vector<double> LoadJointTrajectory(const ExpertEpisode& episode);

/// What the encoder's state-metric term knows of one frame (TrainConfig::vq_pair_weight).
struct FrameState {
  std::array<double, 3> hand{};  ///< state[0..2], metres
  /// The task joint's travel from frame 0 as a fraction of its travel by the success step
  /// (ObjectProgress), clipped to [0, 1]; 0 at every frame when the episode never succeeded or
  /// its joint did not move.
  double progress = 0.0;
};

/// Every frame's FrameState, from one read of the episode.json trajectory. Throws as
/// LoadHandTrajectory does.
std::vector<FrameState> EpisodeStates(const ExpertEpisode& episode);

/// The cosine the pair term asks of two frames' latents:
/// 1 − progress_scale·|p_a − p_b| − hand_scale·‖hand_a − hand_b‖, at least −1.
double PairTarget(const FrameState& a, const FrameState& b, double progress_scale,
                  double hand_scale);

/// Every `stride`-th frame of every view (for the image autoencoder).
std::vector<RgbImage> LoadFrames(const ExpertEpisode& episode,
                                 const std::vector<std::string>& views, int stride);

}  // namespace tevir
