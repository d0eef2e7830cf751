#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "clients/client_errors.h"
#include "idl/dds.h"
#include "idl/messages.h"

namespace tevir::clients {

/// How to start a sim episode (docs/sim.md). `text` and `overrides` go into the Task the
/// bridge publishes for the reward server: an empty text keeps the task's own instruction.
struct SimResetSpec {
  std::string task_name;
  uint64_t seed = 0;
  uint32_t max_steps = 0;  ///< 0: the bridge's default
  std::string text;
  msg::RewardOverrides overrides;
};

/// Drives one environment of a tevir-sim bridge (source "<prefix>/<i>") over DDS: Reset()
/// starts an episode and returns its step-0 Observation, Step() sends an Action and returns
/// the next Observation. A command the bridge refuses (unknown task, a bad action, the wrong
/// step) throws StatusError with the bridge's SimStatus; no answer within the timeout throws
/// TimeoutError.
///
/// Thread-safe: calls are serialised (one command in flight per environment, as the bridge
/// steps it in order). The participant must outlive the client.
class SimClient {
 public:
  /// Episodes are numbered first_episode, first_episode + 1, ...; 0 (the default) takes the
  /// current time in microseconds, so that a restarted worker never reuses the key of an
  /// episode the reward server already ended.
  SimClient(const dds::Participant& participant, std::string source, uint64_t first_episode = 0);
  ~SimClient();
  SimClient(const SimClient&) = delete;
  SimClient& operator=(const SimClient&) = delete;

  const std::string& source() const;
  /// Waits until a bridge is matched both ways (it reads our Resets and Actions, we read its
  /// Observations and SimStatus); throws TimeoutError.
  void WaitForBridge(std::chrono::milliseconds timeout);

  /// Starts a new episode (see the constructor for its number) and returns its first
  /// Observation.
  msg::Observation Reset(const SimResetSpec& spec, std::chrono::milliseconds timeout);
  /// Applies `action` (Meta-World: dx, dy, dz, gripper in [-1, 1]) and returns the next
  /// Observation (`last` is set at the episode's final step).
  msg::Observation Step(const std::vector<double>& action, std::chrono::milliseconds timeout);

  uint64_t episode() const;  ///< the current episode (first_episode - 1 before any Reset)
  uint32_t step() const;     ///< the step of the latest Observation

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::clients
