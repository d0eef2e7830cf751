#pragma once

// `tevir-cell bench`: the cell's latency from the last camera frame of a set to its reward,
// with synthetic cameras, a cell and a tevir-server of its own on a private domain
// (docs/BENCHMARKS.md, "Robot cell").

#include <string>

namespace tevir::cell {

struct BenchOptions {
  std::string server_config;  ///< default: the shipped reward_server/config/default.yaml
  int cameras = 3;
  double rate_hz = 30.0;
  int width = 640, height = 480;
  std::string encoding = "jpeg";
  double seconds = 20.0;
  double warmup_s = 3.0;  ///< rewards of sets before this are left out (the plan is made)
  double min_gap_s = 0.0;
  bool unsynchronised = true;  ///< camera k starts k / (rate * cameras) s late
  int domain = 97;
  std::string json_out;
};

/// Runs the benchmark, prints its figures; returns the exit status.
int RunBench(const BenchOptions& options);

}  // namespace tevir::cell
