#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/rl/environment.h"
#include "clients/rl/policy.h"
#include "clients/rl/sac_agent.h"

namespace tevir::rl {

/// One step of a trace (docs/rl.md, "Traces"): `t`, the `action` that led here (absent at the
/// reset, t = 0), the `state` reached, `success`, `rewarded`, and either the Reward's
/// components (`total`, `dist`, `prog`, `expl`, `m`, `h_star`, `shaped`) or the `status` that
/// replaced it.
nlohmann::json TraceStep(int t, const std::vector<double>* action, const StepOutcome& out);

/// What acts in a traced episode: the scripted expert (the Observation's expert_action), a
/// uniform-random policy, or a trained actor (deterministic, with the progress feature when
/// its run had it).
struct TracePolicy {
  enum Kind { kExpert, kRandom, kActor, kHold } kind = kExpert;
  std::shared_ptr<const PolicySnapshot> actor;
  std::vector<double> hold;  ///< kHold: the target of state[0 .. hold.size()) (the hand)
  /// kHold: action per unit of distance, saturated at ±1. 50 suits Meta-World, whose action 1
  /// moves the hand 1 cm: the hand closes half the distance a step, full speed beyond 2 cm.
  double hold_gain = 50.0;
  bool progress_feature = false;
  int horizon = 8;
  std::string name;  ///< "expert", "random" or the run folder
};

/// "hold:X,Y,Z": drive the hand (state[0..2], moved by action[0..2]) to (X, Y, Z) and keep it
/// there, the other action entries at -1 (Meta-World's gripper open), whatever the reward: to
/// score the pose where a trained agent parked. Any count k >= 1 of numbers drives state[0..k).
/// Throws InvalidArgument for anything but finite numbers.
TracePolicy ParseHoldPolicy(const std::string& arg);

/// The actor of a run folder's checkpoint (RUN/checkpoint/state.json and agent.pt), with the
/// network sizes and the progress feature of the run's identity over `sac`'s. Throws
/// InvalidArgument when the folder holds no checkpoint or it is not one of tevir-rl's.
TracePolicy LoadActorPolicy(const std::string& run_dir, SacConfig sac);

/// Runs one episode of `env` from `seed` with `policy` and returns its trace line: `seed`,
/// `policy`, `success` (at any step), `steps` (TraceStep rows). An episode whose server went
/// away ends there, with `lost` true.
nlohmann::json TraceEpisode(Environment* env, const TracePolicy& policy, uint64_t seed);

}  // namespace tevir::rl
