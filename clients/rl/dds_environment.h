#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "clients/reward_client.h"
#include "clients/rl/environment.h"
#include "clients/sim_client.h"
#include "idl/dds.h"

namespace tevir::rl {

/// How a DdsEnvironment waits and retries (docs/rl.md, "A worker that a network cannot break").
struct DdsEnvironmentOptions {
  std::string task_name;
  std::string text;  ///< the instruction for the server ("" for the task's own)
  msg::RewardOverrides overrides;
  uint32_t max_steps = 0;  ///< 0: the bridge's default
  /// One sim command (Reset or Step) may take this long before it fails.
  std::chrono::milliseconds sim_timeout{30000};
  /// A Reward may take this long (the first one of an episode waits for its plan).
  std::chrono::milliseconds reward_timeout{30000};
  /// BUSY answers are retried (the observation is sent again) up to this many times, with an
  /// exponential backoff from busy_backoff, capped at 0.5 s.
  int busy_retries = 20;
  std::chrono::milliseconds busy_backoff{5};
};

/// Peers an environment shares with the others of its worker: the DDS participant, one
/// RewardClient that watches the Rewards of every environment of the bridge's `prefix`, and
/// one Observation writer for resending an observation the server answered BUSY (null with
/// source partitions, where each environment has its own, in its source's partition).
struct DdsPeers {
  DdsPeers(const dds::Participant& participant, const std::string& prefix);
  const dds::Participant& participant;
  clients::RewardClient rewards;
  std::unique_ptr<dds::Writer<msg::Observation>> resend;
  /// True if a reward server's heartbeat arrived in the last 3 s (RewardClient's freshness).
  bool ServerAlive() const;
};

/// One environment of a tevir-sim bridge (source `source`), every step rewarded by the
/// tevir-server of the same domain, through the bridge's own Task and Observations. Step()
/// waits for the Reward of the state it reached, so an observation answered BUSY can be sent
/// again before the next step is published (the server takes steps in order). A server that
/// stops sending heartbeats makes the outcome `lost`; the next Reset() waits for one to
/// come back. Sim failures throw (clients::StatusError / TimeoutError). One thread at a time.
class DdsEnvironment final : public Environment {
 public:
  DdsEnvironment(DdsPeers& peers, std::string source, DdsEnvironmentOptions options);

  int state_dim() const override { return 11; }
  int action_dim() const override { return 4; }
  /// Waits (up to `server_wait`) for a server heartbeat, then resets the sim. Throws
  /// clients::TimeoutError when no server appears.
  StepOutcome Reset(uint64_t seed) override;
  StepOutcome Step(const std::vector<double>& action) override;

  /// Waits until the bridge serves this source both ways; throws clients::TimeoutError.
  void WaitForBridge(std::chrono::milliseconds timeout) { sim_.WaitForBridge(timeout); }
  /// How long Reset waits for a server that is gone.
  void set_server_wait(std::chrono::milliseconds wait) { server_wait_ = wait; }
  const std::string& source() const { return sim_.source(); }
  /// Seconds spent in the sim (commands and their Observations) and waiting for Rewards.
  double sim_seconds() const override { return sim_s_; }
  double reward_seconds() const override { return reward_s_; }

 private:
  StepOutcome Outcome(const msg::Observation& obs, bool score);

  DdsPeers& peers_;
  DdsEnvironmentOptions options_;
  std::unique_ptr<dds::Writer<msg::Observation>> own_resend_;  // with source partitions
  clients::SimClient sim_;
  std::chrono::milliseconds server_wait_{120000};
  double sim_s_ = 0.0;
  double reward_s_ = 0.0;
};

}  // namespace tevir::rl
