#pragma once

#include <cstdint>
#include <string>

namespace tevir::bag {

struct ExportResult {
  int64_t frames = 0;   ///< observations written (one PNG per view each)
  int64_t rewards = 0;  ///< rows of rewards.csv
};

/// Writes one episode of a bag for people to look at: DIR/<view>/<step 6 digits>.png for each
/// recorded Observation, and DIR/rewards.csv (step, status, total, dist, prog, expl, h_star, m,
/// latency_ms, message) for each Reward. Throws BagError or InvalidArgument (e.g. no such
/// episode).
ExportResult ExportEpisode(const std::string& file, const std::string& source, uint64_t episode,
                           const std::string& out_dir);

}  // namespace tevir::bag
