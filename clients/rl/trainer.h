#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/rl/environment.h"
#include "clients/rl/rl_config.h"

namespace tevir::rl {

/// Where a run's time went so far, in seconds: summed over the environment threads (the sim,
/// waiting for rewards, acting, waiting for the learner) and on the learner thread (updates).
struct TimeSplit {
  double sim = 0.0, reward = 0.0, act = 0.0, throttle = 0.0, learn = 0.0;
  double env_threads() const { return sim + reward + act + throttle; }
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TimeSplit, sim, reward, act, throttle, learn)

/// One deterministic evaluation (the actor's mean action) on the held-out seeds, as a row of
/// metrics.jsonl.
struct EvalRow {
  int64_t env_steps = 0;  ///< training env steps when it ran
  int64_t updates = 0;
  int episodes = 0;
  double success_rate = 0.0;   ///< Meta-World's rule: success at any step of the episode
  double tevir_return = 0.0;   ///< mean over episodes of the server's total, steps 1..T
  double shaped_return = 0.0;  ///< mean of the sim's shaped reward, steps 1..T
  double mode_return = 0.0;    ///< mean of the reward the run learns from (its mode)
  double final_m = 0.0;        ///< mean M of the episodes' last Reward
  /// Mean step at which M reached the plan's last frame (the episode's length + 1 if never).
  double full_unlock_step = 0.0;
  /// Mean per-step r_dist and r_prog of the evaluation episodes (which term pays).
  double dist_mean = 0.0, prog_mean = 0.0;
  double wall_s = 0.0;           ///< seconds of this run so far (over resumes)
  double env_steps_per_s = 0.0;  ///< training env steps per second of training time
  double updates_per_s = 0.0;
  double alpha = 0.0;
  double critic_loss = 0.0;
  double entropy = 0.0;
  int64_t dropped = 0;        ///< transitions dropped so far (no OK Reward)
  int64_t lost_episodes = 0;  ///< training episodes ended early because the server was gone
  TimeSplit time_s;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(EvalRow, env_steps, updates, episodes,
                                                success_rate, tevir_return, shaped_return,
                                                mode_return, final_m, full_unlock_step, dist_mean,
                                                prog_mean, wall_s, env_steps_per_s, updates_per_s,
                                                alpha, critic_loss, entropy, dropped,
                                                lost_episodes, time_s)

/// What a finished (or stopped) run reports.
struct RunSummary {
  bool finished = false;  ///< env_steps reached and the last evaluation done
  int64_t env_steps = 0;
  int64_t updates = 0;
  std::vector<EvalRow> evals;
  std::map<std::string, int64_t> dropped_by_status;  ///< status name → transitions dropped
  int64_t lost_episodes = 0;
  int64_t busy_retries = 0;
  double wall_s = 0.0;
};

/// Makes environment `index` (0 .. envs − 1) of a run; called once per environment.
using EnvFactory = std::function<std::unique_ptr<Environment>(int index)>;

/// The RL worker's loop (docs/rl.md): config.envs environments, each on its own thread,
/// step episodes with the latest policy (uniform-random for the first random_steps) and put
/// every transition whose Reward arrived OK into the replay buffer, with the reward of the
/// mode composed from the published components; the calling thread runs SAC updates, holding
/// updates ≈ utd × (env steps − random_steps). Every eval_every env steps (and at step 0)
/// training pauses at the episodes' ends and the deterministic actor runs eval_episodes
/// held-out seeds; each evaluation appends a row to OUT/metrics.jsonl, redraws OUT/*.png and
/// OUT/report.md, and, every checkpoint_every env steps, checkpoints OUT/checkpoint/ (actor,
/// critics, optimisers, α, counters, RNG states, the replay buffer).
///
/// A transition whose Reward is an error or never came is dropped and counted; an episode
/// whose server went away ends there (counted as lost) and the next Reset waits for a server.
/// A stop request (the atomic) ends the episodes in flight, checkpoints, and returns with
/// `finished` false; Run(resume = true) goes on from the checkpoint.
class Trainer {
 public:
  /// `log` receives progress lines (steps/s, ETA, the latest evaluation); may be empty.
  Trainer(RlConfig config, std::string out_dir, std::function<void(const std::string&)> log);
  ~Trainer();

  /// Throws InvalidArgument when `resume` finds a checkpoint of another configuration, and
  /// std::runtime_error when an environment fails for good (the sim bridge is gone, no reward
  /// server came back within server_wait_s); a checkpoint is written first when possible.
  RunSummary Run(const EnvFactory& make_env, bool resume, const std::atomic<bool>* stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads OUT/metrics.jsonl (rows in order); an absent file gives no rows.
std::vector<EvalRow> ReadMetrics(const std::string& path);

}  // namespace tevir::rl
