#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/check.h"
#include "clients/rl/reward_mode.h"
#include "idl/messages.h"

namespace tevir::rl {

/// What the worker learns from one step: the state reached and what was published about it.
struct StepOutcome {
  std::vector<double> state;  ///< the environment's low-dimensional state (Observation.state)
  bool last = false;          ///< the episode's final step (time limit)
  bool success = false;       ///< the success test holds at this state
  /// The Reward arrived OK. When false, `status` says why (TIMEOUT is reported as INTERNAL
  /// with `lost` set) and the transition into this state must not be learned from.
  bool rewarded = false;
  msg::Status status = msg::Status::kOk;
  RewardParts parts;  ///< valid when `rewarded`
  /// The reward server stopped answering (no heartbeat): the rest of this episode cannot be
  /// rewarded consistently (a restarted server lost its pointer); end the episode.
  bool lost = false;
  int busy_retries = 0;  ///< BUSY answers retried for this step
  /// The scripted expert's action for this state, where the environment has one (tracing).
  std::vector<double> expert_action;
};

/// `expert_action` (a StepOutcome's) checked to hold `action_dim` values; throws
/// InvalidArgument naming `where` when the environment publishes none.
inline const std::vector<double>& CheckedExpertAction(const std::vector<double>& expert_action,
                                                      size_t action_dim, const char* where) {
  TEVIR_THROW_UNLESS(expert_action.size() == action_dim, where,
                     ": the environment publishes no expert action for this task");
  return expert_action;
}

/// One environment instance the worker drives: a sim episode whose every step is rewarded.
/// Implementations: DdsEnvironment (tevir-sim + tevir-server over DDS) and in-process test
/// environments. Used by one thread at a time.
class Environment {
 public:
  virtual ~Environment() = default;
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  /// Starts an episode; the outcome's reward fields are not used (there is no transition).
  virtual StepOutcome Reset(uint64_t seed) = 0;
  /// Applies `action` (each value in [-1, 1]) and returns the next state with its reward.
  virtual StepOutcome Step(const std::vector<double>& action) = 0;
  /// Seconds spent so far in the simulator and waiting for rewards (0 where not measured).
  virtual double sim_seconds() const { return 0.0; }
  virtual double reward_seconds() const { return 0.0; }
};

}  // namespace tevir::rl
