#pragma once

// tevir-cell, the robot-cell adapter: a peer of a ROS 2 graph (camera topics in, tevir_msgs/Reward
// and std_msgs/Float32 out, diagnostics as JSON on a String topic) and a client of tevir-server
// (docs/robot-cell.md).

#include <atomic>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "clients/cell/cell_config.h"

namespace tevir::cell {

/// The live cell. Construction joins DDS and creates every topic (throws DdsError or
/// InvalidArgument); Run() serves until `stop` is set. Bad camera data is logged, counted in
/// the status and never stops the cell; a camera silent for camera_timeout_s is reported
/// stopped (log and status) at the next check, at least every 20 ms.
class Cell {
 public:
  explicit Cell(CellConfig config);
  ~Cell();
  Cell(const Cell&) = delete;
  Cell& operator=(const Cell&) = delete;

  /// Waits for a reward server (server_wait_s; throws TimeoutError), then serves until `stop`.
  void Run(const std::atomic<bool>& stop);

  /// The diagnostics as published on the status topic (thread-safe).
  nlohmann::json Status() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::cell
