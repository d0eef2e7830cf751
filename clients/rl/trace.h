#pragma once

#include <cstdint>
#include <map>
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
/// uniform-random policy, a trained actor (deterministic, with the progress feature when its run
/// had it), a held hand pose, or the actions of an earlier trace replayed.
struct TracePolicy {
  enum Kind { kExpert, kRandom, kActor, kHold, kReplay } kind = kExpert;
  std::shared_ptr<const PolicySnapshot> actor;
  /// kReplay: per seed, the actions of that seed's episode in the replayed trace, in order.
  std::map<uint64_t, std::vector<std::vector<double>>> replay;
  std::vector<double> hold;  ///< kHold: the target of state[0 .. hold.size()) (the hand)
  /// kHold: waypoints visited in order before `hold`, each as long as `hold`; the next one is
  /// taken once every entry is within kWaypointReached of the current one.
  std::vector<std::vector<double>> via;
  /// kHold: action per unit of distance, saturated at ±1. 50 suits Meta-World, whose action 1
  /// moves the hand 1 cm: the hand closes half the distance a step, full speed beyond 2 cm.
  double hold_gain = 50.0;
  bool progress_feature = false;
  int horizon = 8;
  std::string name;  ///< "expert", "random" or the run folder
};

/// How near (in every entry) the state must come to a waypoint of a hold policy before the
/// next is taken: 1 cm of Meta-World's hand.
inline constexpr double kWaypointReached = 0.01;

/// "hold:X,Y,Z": drive the hand (state[0..2], moved by action[0..2]) to (X, Y, Z) and keep it
/// there, the other action entries at -1 (Meta-World's gripper open), whatever the reward: to
/// score the pose where a trained agent parked. Any count k >= 1 of numbers drives state[0..k).
/// "hold:A/B/C" goes through the waypoints A, then B, and holds C: the route matters, since the
/// pointer unlocks only the plan frames the hand passes (scripts/rl-landscape). Throws
/// InvalidArgument for anything but finite numbers, or points of different lengths.
TracePolicy ParseHoldPolicy(const std::string& arg);

/// "replay:FILE": the actions of the episodes in the trace FILE (JSONL, as TraceEpisode writes),
/// keyed by their seed, to score a recorded path again under another reward (another plan, other
/// weights). An episode replays the line with its own seed, one recorded action a step; the
/// simulator is deterministic for a seed and actions, so the path repeats (the trace's states
/// show whether it did). Throws InvalidArgument when FILE cannot be read, a line is not a trace
/// episode, or two lines share a seed.
TracePolicy ParseReplayPolicy(const std::string& arg);

/// The actor of a run folder's checkpoint (RUN/checkpoint/state.json and agent.pt), with the
/// network sizes and the progress feature of the run's identity over `sac`'s. Throws
/// InvalidArgument when the folder holds no checkpoint or it is not one of tevir-rl's.
TracePolicy LoadActorPolicy(const std::string& run_dir, SacConfig sac);

/// Runs one episode of `env` from `seed` with `policy` and returns its trace line: `seed`,
/// `policy`, `success` (at any step), `steps` (TraceStep rows). An episode whose server went
/// away ends there, with `lost` true. A replay policy throws InvalidArgument when its trace has
/// no episode for `seed` or runs out of actions before the episode ends.
nlohmann::json TraceEpisode(Environment* env, const TracePolicy& policy, uint64_t seed);

}  // namespace tevir::rl
