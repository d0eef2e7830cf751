#pragma once

#include <string>

namespace tevir::sim {

/// Throughput of one bridge process on one environment.
struct BenchResult {
  std::string task;
  int image_size = 64;
  double seconds = 0.0;
  double obs_per_s = 0.0;      ///< physics step + three-view render
  double obs_per_s_dds = 0.0;  ///< the same plus publishing each Observation over DDS (loopback)
  int64_t dds_received = 0;    ///< observations a local reader took during the DDS run
  std::string gl_renderer;
};

/// Steps `task` with its expert (resetting when an episode ends) for `seconds` each, first
/// without DDS and then publishing every observation to a reader in the same process.
BenchResult RunBench(const std::string& task, int image_size, double seconds, uint32_t domain);

}  // namespace tevir::sim
