#pragma once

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

/// `data_dir` if it is given; otherwise collects `episodes` expert episodes per task (seeds
/// first_seed ..) with the sim into out_dir/episodes and returns that folder. `who` prefixes
/// the progress line (e.g. "eval").
std::string ExpertDataOrCollect(const std::string& data_dir, const std::string& out_dir,
                                const std::vector<std::string>& tasks, int episodes,
                                uint64_t first_seed, int image_size, const std::string& who,
                                std::ostream& log);

/// The H key frames of an episode, taken uniformly from frame 0 to the success
/// (KeyFrameIndices): result[h][v]. Throws InvalidArgument if a frame is missing.
std::vector<std::vector<RgbImage>> LoadKeyFrames(const ExpertEpisode& episode,
                                                 const std::vector<std::string>& views,
                                                 int horizon);

/// Every `stride`-th frame of every view (for the image autoencoder).
std::vector<RgbImage> LoadFrames(const ExpertEpisode& episode,
                                 const std::vector<std::string>& views, int stride);

}  // namespace tevir
