#pragma once

#include <cstdint>
#include <string>

#include "clients/rl/reward_mode.h"
#include "clients/rl/sac_agent.h"

namespace tevir::rl {

/// Everything one tevir-rl training run is set by. Every key is read from YAML (the sections
/// `run:` and `sac:` of clients/rl/config/default.yaml), and every default's reason is in
/// docs/rl.md. Validate() checks it once.
struct RlConfig {
  std::string task = "drawer-open";
  RewardMode mode = RewardMode::kTevir;
  /// Append M_t / horizon (the server's progress pointer, from the Reward) to the agent's state.
  bool progress_feature = false;
  int horizon = 8;    ///< H of the served plans, for the progress feature
  std::string text;   ///< instruction for the server ("" for the task's own)
  double beta = 0.0;  ///< the server's exploration weight β for this run's episodes
  /// The state-oracle mode's reward (clients/rl/state_oracle.h): σ = exp(−d / length), d the
  /// hand's distance plus (with oracle_object) the object's, in metres; a frame is reached at
  /// σ ≥ exp(−reach / length); α as the server's default.
  double oracle_length_m = 0.1;
  double oracle_reach_m = 0.05;
  double oracle_alpha = 0.125;
  bool oracle_object = true;
  std::string oracle_dist_to = "argmax";  ///< or "farthest": r_dist at ŝ_{M−1}
  bool oracle_dist = true;                ///< false: the oracle's r_prog alone (no-dist)
  std::string oracle_final = "state";     ///< or "object": the final-frame test on the object
  double oracle_final_weight = 1.0;       ///< W of r_prog = α·h* + W·1[final] (the paper: 1)
  /// With oracle_final object: the test's tolerance as this fraction of the object's travel in
  /// the plan (0: oracle_reach_m).
  double oracle_final_fraction = 0.0;
  int oracle_skip = 0;  ///< frames the pointer may pass (0: the paper's rule)
  std::string oracle_progress_from = "argmax";  ///< or "pointer": r_prog's α·(M_{t+1} − 1)
  /// Which server the rewards came from, for report.md (set by tevir-rl, not read from YAML):
  /// its server_id and model_id, and its config when tevir-rl started it. "" : not named.
  std::string reward_source;

  int64_t env_steps = 100000;   ///< agent steps of training in all (every environment's)
  int envs = 4;                 ///< parallel environments (bridge sources rl/0 .. rl/N-1)
  int max_episode_steps = 150;  ///< Meta-World's episode length
  int64_t random_steps = 4000;  ///< uniform-random actions before the policy acts and learns
  /// A diagnostic, not the paper's agent (docs/rl.md, "Expert episodes in the replay buffer"):
  /// training episodes that start before this many env steps act with the environment's
  /// scripted expert (Observation.expert_action) in place of random or policy actions, and are
  /// rewarded and stored like any other. 0 (the default): no expert actions.
  int64_t expert_steps = 0;
  double utd = 0.5;  ///< gradient updates per env step (update-to-data ratio)
  int batch_size = 128;
  int64_t replay_capacity = 0;  ///< 0: env_steps (nothing is ever overwritten)
  /// The learner may run this many env steps behind the UTD ratio before the environments
  /// wait for it (so sim, server and learner overlap, but the ratio holds).
  int64_t learner_slack_steps = 64;
  int sync_every_updates = 1;  ///< the acting policy is refreshed after this many updates

  /// Reward scale: the composed reward is multiplied by reward_scale, and, with
  /// normalize_reward, divided by the running standard deviation of the composed rewards
  /// (applied when a batch is drawn, so one batch shares one scale).
  double reward_scale = 1.0;
  bool normalize_reward = false;

  int64_t eval_every = 10000;  ///< env steps between deterministic evaluations
  int eval_episodes = 10;
  uint64_t eval_first_seed = 5000;  ///< evaluation seeds: eval_first_seed + i (held out)
  /// Write every evaluation step (state, action, the Reward's components, M, h*) to
  /// OUT/traces/eval-<env steps>.jsonl, one line per episode, for diagnosis (docs/rl.md).
  bool eval_trace = false;
  uint64_t seed = 1;  ///< training seeds, exploration noise, networks, sampling
  /// Checkpoint at the first evaluation at or after every checkpoint_every env steps (and
  /// at a stop); the replay buffer too with checkpoint_replay.
  int64_t checkpoint_every = 10000;
  bool checkpoint_replay = true;

  /// Waiting: a sim command, a Reward, a server that is gone (Reset waits this long for it).
  double sim_timeout_s = 30.0;
  double reward_timeout_s = 30.0;
  double server_wait_s = 120.0;
  int busy_retries = 20;

  SacConfig sac;

  /// Throws InvalidArgument naming the bad key and value.
  void Validate() const;
  /// The agent's input size for an environment state of `state_dim` values.
  int AgentStateDim(int state_dim) const { return state_dim + (progress_feature ? 1 : 0); }
};

/// Reads `path` (keys under `run:` and `sac:`) over the defaults above; throws InvalidArgument
/// naming the file and key for an unknown key or a bad value.
RlConfig LoadRlConfig(const std::string& path);

}  // namespace tevir::rl
