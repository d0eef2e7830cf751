#pragma once

// Closed-loop scoring of recorded episodes by a reward server: the machinery of `tevir-bag
// relabel`, for any recording that can be turned into Tasks and Observations (a tevir bag
// today; a rosbag2 cell recording, synchronised, later). docs/bags.md describes the rules.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "clients/reward_client.h"
#include "idl/dds.h"
#include "idl/messages.h"

namespace tevir::bag {

/// Thrown when the stop flag is set while the loop waits for a server.
class StoppedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ClosedLoopOptions {
  int parallel = 0;         ///< episodes at once; 0: the server's reward workers
  int window = 4;           ///< unanswered observations per episode
  double timeout_s = 30.0;  ///< no answer this long: the server is lost, the episode starts again
  double server_wait_s = 60.0;  ///< how long to wait for a server heartbeat
  std::string source_prefix;    ///< lanes publish as `<prefix>-<k>` (unique on the domain)
};

/// One episode to score: its Task, and its observations, loaded when its turn comes (on the
/// thread that runs the loop; their source and episode are replaced).
struct ScoreEpisode {
  clients::EpisodeSpec spec;
  size_t observations = 0;
  std::function<std::vector<msg::Observation>()> load;
};

/// What one episode got: exactly one final answer per observation, in order (keyed by the
/// lane's source and the last attempt's episode), with the times of the last attempt.
struct ScoredEpisode {
  std::vector<msg::Reward> answers;
  std::vector<int64_t> sent_ns, received_ns;  ///< steady clock, per observation
  std::optional<msg::Plan> plan;              ///< the attempt's Plan, if one arrived
  int64_t plan_received_ns = 0;
  int attempts = 0;          ///< 1 unless the episode had to start again
  int64_t busy_retries = 0;  ///< BUSY answers, sent again
  int timeouts = 0;          ///< attempts ended by a lost server
  int plan_changes = 0;      ///< attempts ended by a second plan
};

struct ClosedLoopStats {
  int parallel = 0;
  int64_t answered = 0;  ///< final answers (episodes done and running attempts)
  int64_t episodes_done = 0;
  int64_t busy_retries = 0;
  int64_t restarts = 0;       ///< episode attempts started again
  int64_t write_retries = 0;  ///< observation writes that timed out, sent again
  double seconds = 0.0;       ///< first observation sent to last answer
  double observations_per_s = 0.0;
};

/// Scores episodes through a running reward server. Rules: each episode is a fresh episode of a
/// lane's source, from its first observation; at most `window` of its observations are
/// unanswered; a BUSY holds the episode until its window drains, then the refused steps are sent
/// again in order (or, if a later step was taken past a refused one, the episode starts again
/// one observation at a time); a timeout, or a second Plan for the attempt, starts the episode
/// again once a server heartbeat newer than the loss arrives. Not thread-safe: one thread
/// calls WaitForServer and Run.
class ClosedLoop {
 public:
  /// `while_waiting` is called while a server heartbeat is awaited (e.g. to restart a child
  /// server); it may throw to give up.
  ClosedLoop(const dds::Participant& participant, ClosedLoopOptions options,
             std::function<void()> while_waiting = {});
  ~ClosedLoop();
  ClosedLoop(const ClosedLoop&) = delete;
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  /// A heartbeat newer than `after_ns` (system clock), waiting up to server_wait_s. Throws
  /// std::runtime_error when none comes, StoppedError when `stop` is set.
  msg::ServerStatus WaitForServer(int64_t after_ns, const std::atomic<bool>* stop = nullptr);

  /// Scores `episodes`: `done(i, scored)` is called for each as it completes, on this thread,
  /// and `progress` about every 0.5 s. Returns false if `stop` ended it early (the episodes not
  /// reported are not done). Needs a heartbeat first (WaitForServer), for the worker count.
  bool Run(std::vector<ScoreEpisode> episodes,
           const std::function<void(size_t, ScoredEpisode&&)>& done,
           const std::function<void(const ClosedLoopStats&)>& progress = {},
           const std::atomic<bool>* stop = nullptr);

  const ClosedLoopStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::bag
