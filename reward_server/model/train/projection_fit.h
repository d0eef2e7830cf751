#pragma once

#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward_server/core/phase_projection.h"

namespace tevir {

/// What `tevir-train project` does (docs/model.md, "Phase projection").
struct ProjectionFitOptions {
  std::string bundle_dir;
  std::string data_dir;            ///< a `tevir-sim collect` dataset (training seeds)
  std::string out_path;            ///< the .proj file to write
  std::vector<std::string> tasks;  ///< empty: every task of the dataset
  int episodes = 20;               ///< at most this many episodes per task
  bool fast_encoder = false;       ///< encode with the bundle's fast encoder
  PhaseFitOptions fit;
};

/// Encodes every frame up to the success of each expert episode with the bundle's encoder and
/// fits FitPhaseProjection on them; writes out_path and returns a summary (episodes, frames, the
/// leading eigen-ratios per view). Throws InvalidArgument for a bad bundle, dataset or option.
nlohmann::json FitProjectionFromData(const ProjectionFitOptions& options, std::ostream& log);

}  // namespace tevir
