#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "idl/dds_config.h"
#include "sim_bridge/sim_env.h"

namespace tevir::sim {

/// Settings of a tevir-sim serve process.
struct BridgeConfig {
  dds::DdsConfig dds;
  /// Environment instances in this process; their sources are "<prefix>/0" .. "<prefix>/N-1".
  int envs = 1;
  std::string prefix = "sim";
  /// Rendered view size (square), pixels.
  int image_size = 64;
  SimOptions sim;
};

/// The sim bridge's DDS peer: takes Reset and Action for its sources, steps the MuJoCo
/// environments, renders the three views and publishes Task (at reset) and Observation (every
/// step, with the sparse success, the state and timestamps). Commands it cannot carry out are
/// answered on the SimStatus topic, and the bridge keeps running. Run() serves on the calling
/// thread until Stop() (any thread).
class BridgeNode {
 public:
  explicit BridgeNode(const BridgeConfig& config);
  ~BridgeNode();

  void Run();
  void Stop();
  /// The sources this process serves.
  std::vector<std::string> sources() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::sim
