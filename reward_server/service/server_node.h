#pragma once

#include <atomic>
#include <memory>

#include "reward_server/service/server_config.h"

namespace tevir {

/// tevir-server's DDS peer: subscribes to Task and Observation, answers through a
/// RewardService, publishes Reward, Plan and a ServerStatus heartbeat. Run() serves on the
/// calling thread (a waitset loop) until Stop() is called.
class ServerNode {
 public:
  /// Builds the encoder, plan source, service and DDS entities from `config`.
  /// Throws InvalidArgument (bad config or model files) or dds::DdsError.
  explicit ServerNode(const ServerConfig& config);
  ~ServerNode();

  /// Serves until Stop(); then answers what is queued and returns.
  void Run();
  /// Asks Run() to return; callable from any thread (not from a signal handler: main.cc
  /// waits for signals on a thread of its own and calls this from there).
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir
