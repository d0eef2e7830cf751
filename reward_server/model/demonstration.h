#pragma once

#include <string>
#include <vector>

#include "reward_server/model/rgb_image.h"

namespace tevir {

/// A recorded multi-view demonstration, as stored on disk (docs/dataset.md):
///   DIR/<view>/000000.png, 000001.png, ...   one PNG per step and view
///   DIR/episode.json                        optional; {"success_step": N, "text": ..., ...}
struct Demonstration {
  std::vector<std::string> views;             ///< view names, in the order asked for
  std::vector<std::vector<RgbImage>> frames;  ///< frames[t][v]
  int success_step = -1;                      ///< first successful step, -1 if unknown
  std::string text;                           ///< instruction, if episode.json gives one
  int last_useful_step() const {
    return success_step >= 0 ? success_step : static_cast<int>(frames.size()) - 1;
  }
};

/// Loads the demonstration in `dir` for the given views. Every view folder must hold the
/// same number (>= 1) of consecutively numbered frames of one size. Throws InvalidArgument
/// naming the missing folder or frame otherwise.
Demonstration LoadDemonstration(const std::string& dir, const std::vector<std::string>& views);

/// Writes `demo` into `dir` in the same layout (creating folders), with episode.json holding
/// success_step and text. Throws InvalidArgument if the folder cannot be written.
void SaveDemonstration(const std::string& dir, const Demonstration& demo);

}  // namespace tevir
