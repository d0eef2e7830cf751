#pragma once

#include <atomic>
#include <memory>

#include "reward_server/model/image_encoder.h"
#include "reward_server/model/plan_source.h"
#include "reward_server/service/exploration_source.h"
#include "reward_server/service/server_config.h"

namespace tevir {

/// tevir-server's DDS peer: subscribes to Task and Observation, answers through a
/// RewardService, publishes Reward, Plan and a ServerStatus heartbeat. Run() serves on the
/// calling thread (a waitset loop) until Stop() is called.
/// The encoder and plan source a server uses (built by MakeServerModels in
/// service/server_models.h, which also knows the learned ones).
struct ServerModels {
  std::unique_ptr<ImageEncoder> encoder;
  std::unique_ptr<PlanSource> plans;
  std::unique_ptr<ExplorationSource> exploration;  ///< may be null: then β must be 0
};

/// The non-learned models of `config` (encoder "pixels", plan source "demo"); throws
/// InvalidArgument for any other kind. Needs no libtorch.
ServerModels MakeBasicServerModels(const ServerConfig& config);

class ServerNode {
 public:
  /// Builds the service and DDS entities from `config` around `models`.
  /// Throws InvalidArgument (bad config or model files) or dds::DdsError.
  ServerNode(const ServerConfig& config, ServerModels models);
  /// With the non-learned models (MakeBasicServerModels).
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
