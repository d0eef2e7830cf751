#pragma once

// tevir-load: N workers' episodes played against a running tevir-server over DDS, as a lab's
// RL workers would load it (docs/BENCHMARKS.md, "Reward service").

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "idl/dds.h"

namespace tevir::clients {

/// What the workers play and how.
struct LoadOptions {
  int workers = 8;          ///< each its own source, `source_prefix`/k
  double seconds = 10.0;    ///< how long the workers start new steps (each plays >= 1 episode)
  int episode_steps = 150;  ///< Meta-World's episode length
  /// A demonstration folder (docs/dataset.md, e.g. one episode of `tevir-sim collect`): its
  /// recorded frames, stretched over `episode_steps`, and its task and text. Empty: the drawn
  /// synthetic scene's expert (clients/synthetic_scene.h).
  std::string demo_dir;
  uint64_t scene_seed = 3;       ///< the synthetic scene drawn
  std::string encoding = "raw";  ///< views as raw RGB8, png or jpeg (encoded once, up front)
  /// 0: lockstep (send a step, wait for its answer, send the next; BUSY is retried after a
  /// backoff, as tevir-rl does). > 0: open loop, each worker sends a step every 1/rate_hz s
  /// whether or not the previous one was answered; BUSY is counted, not retried.
  double rate_hz = 0.0;
  /// Lockstep: how long a worker waits after each answer before it sends the next step, ms:
  /// the time a real worker spends on its own step (a sim step and a policy, on its machine).
  double think_ms = 0.0;
  std::string source_prefix = "load";
  std::string task = "drawer-open";     ///< the Task's task_name (a demo's episode.json wins)
  std::string text = "Open a drawer.";  ///< the instruction (a demo's episode.json wins)
  double timeout_s = 30.0;              ///< an observation unanswered this long counts as lost
  int busy_retries = 50;                ///< lockstep: resends of a step answered BUSY
  double server_wait_s = 20.0;          ///< how long to wait for a server's heartbeat
  bool progress = true;                 ///< a progress line on stderr every 5 s
  /// Read the Plans (for "plans" and "plan_ms"), as a viewer or recorder would. Off, the
  /// workers are like RL workers, which read only their Rewards, and the server makes no
  /// plan images (docs/operations.md, "Plans nobody reads").
  bool read_plans = false;
};

/// Plays the workers' episodes and returns the figures:
/// {"workers", "mode", "rate_hz", "think_ms", "encoding", "scene", "episode_steps",
///  "seconds" (until the last answer), "send_seconds" (while steps were sent), "sent"
///  (observations written, BUSY resends included), "steps" (answered OK), "steps_per_s",
///  "p50_ms", "p99_ms", "p999_ms", "max_ms" (observation to OK reward, every step but each
///  episode's first), "first_step_p50_ms", "first_step_p99_ms" (these wait for the plan),
///  "episodes", "read_plans", "plans", "plan_ms" (mean Plan.generation_s; 0 without
///  read_plans), "busy", "errors" (by status name), "lost" (never answered), "unmatched"
///  (answers to nothing outstanding: doubled or late), "server" {"server_id", "model_id",
///  "workers", "cpu_cores" (CPU seconds per second over the run, from its ServerStatus),
///  "rss_mb", "rss_mb_max"}, "load_cpu_cores" (this process)}.
/// Throws InvalidArgument for bad options or an unreadable demo, TimeoutError when no server is
/// heard within server_wait_s.
nlohmann::json RunLoad(const dds::Participant& participant, const LoadOptions& options);

/// A one-line summary of RunLoad's figures, for a person.
std::string LoadSummary(const nlohmann::json& figures);

}  // namespace tevir::clients
