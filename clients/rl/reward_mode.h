#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "idl/messages.h"

namespace tevir::rl {

/// Which reward the agent learns from (docs/rl.md). Every mode is composed by the worker from
/// what the Reward and the Observation of s_{t+1} publish, so the server needs no change.
enum class RewardMode {
  kTevir,      ///< the server's total r_dist + r_prog + r_expl: no environment reward at all
  kTevirPlus,  ///< the server's total with TeViR+ asked for in the Task (the sparse reward
               ///< replaces the final-frame indicator)
  kSparse,     ///< the environment's success signal only (Observation.sparse_reward)
  kShaped,     ///< the sim's dense hand-written reward (Observation.shaped_reward), the reference
  kNoDist,     ///< the paper's ablations: the total without r_dist,
  kNoProg,     ///<   without r_prog,
  kNoExpl,     ///<   without r_expl
  /// A diagnostic, not the paper's reward (docs/rl.md, "TeViR's equations on the simulator's
  /// state"): the TeViR equations with σ on the sim's state against the scripted expert's
  /// key-frame states (clients/rl/state_oracle.h), composed by StateOracleEnvironment.
  kStateOracle,
};

/// "tevir", "tevir+", "sparse", "shaped", "no-dist", "no-prog", "no-expl", "state-oracle".
const char* RewardModeName(RewardMode mode);
/// Throws InvalidArgument naming the known modes.
RewardMode ParseRewardMode(const std::string& name);
std::vector<RewardMode> AllRewardModes();
/// True for the modes that learn from the server's reward (all but sparse, shaped and
/// state-oracle).
bool UsesServerReward(RewardMode mode);

/// What one step published about the state it reached, as the worker composes it.
struct RewardParts {
  double total = 0.0;  ///< the server's r_t
  double dist = 0.0;
  double prog = 0.0;
  double expl = 0.0;
  uint32_t m = 0;       ///< the server's M_t (before this step's update)
  uint32_t h_star = 0;  ///< the plan frame that r_dist measured (argmax over the unlocked ones)
  double sparse = 0.0;  ///< the environment's success signal (0 or 1)
  double shaped = 0.0;  ///< the sim's dense reward, [0, 10]
  /// The state oracle's r_t and pointer (StateOracleEnvironment fills them; oracle_m 0: none):
  /// M before this step's update, and after it (the pointer the next step is scored with).
  double oracle = 0.0;
  uint32_t oracle_m = 0;
  uint32_t oracle_m_next = 0;
};

/// The pointer the progress feature shows the agent after a step: the state oracle's own after
/// its update where it rewards (mode state-oracle), else the server's M_t.
inline uint32_t FeaturePointer(const RewardParts& parts) {
  return parts.oracle_m_next > 0 ? parts.oracle_m_next : parts.m;
}

/// The parts of `reward` (which must be OK) and `obs` (its Observation).
RewardParts PartsOf(const msg::Reward& reward, const msg::Observation& obs);

/// The reward the agent learns from in `mode`.
double ComposeReward(RewardMode mode, const RewardParts& parts);

/// The per-episode overrides the worker's Task asks for in `mode`: use_sparse on for tevir+
/// and off for the others, and β = `beta` (the exploration weight; 0 turns RND off) in every
/// mode, so the TeViR return reported by evaluations means the same in every mode.
msg::RewardOverrides OverridesFor(RewardMode mode, double beta);

}  // namespace tevir::rl
