#pragma once

// Relabel: a recorded bag scored again by a reward server (a new model or new parameters),
// closed-loop so that every recorded observation gets exactly one final answer
// (docs/bags.md, "Scoring an old recording with a new model").

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "idl/dds_config.h"

namespace tevir::bag {

struct RelabelOptions {
  std::string in;   ///< the recorded bag
  std::string out;  ///< folder to create: relabelled.db3, report.{md,json}, rewards.csv, curves.png
  /// The server. With `connect` false, a tevir-server is started with `config` (and `bundle`,
  /// if set) on a private loopback domain and stopped at the end; with `connect`, the running
  /// server on `dds` is used.
  std::string config;
  std::string bundle;
  bool connect = false;
  dds::DdsConfig dds;
  std::string server_bin;  ///< tevir-server to start; empty: the one beside this executable
  int parallel = 0;        ///< episodes relabelled at once; 0: the server's reward workers
  int window = 4;          ///< unanswered observations per episode
  /// An observation unanswered this long means the server is gone (killed, restarted): the
  /// episode starts again from its first observation once a server's heartbeat is back.
  double timeout_s = 30.0;
  double server_wait_s = 60.0;  ///< how long to wait for a server, at the start or after a loss
  int curves = 4;               ///< episodes drawn in curves.png
  std::vector<std::string> episodes;  ///< "SOURCE/EPISODE" to relabel; empty: every episode
};

/// One recorded episode, relabelled (or skipped, with the reason).
struct RelabelEpisode {
  std::string source;
  uint64_t episode = 0;
  std::string task_name;
  std::string text;
  int64_t steps = 0;                          ///< recorded observations
  double old_return = 0.0;                    ///< sum of the recorded OK totals (one per step)
  double new_return = 0.0;                    ///< sum of the new OK totals
  double max_abs_delta = 0.0;                 ///< max |new − old| total over the steps OK in both
  int64_t old_rewards = 0;                    ///< steps with a recorded Reward
  std::map<std::string, int64_t> old_status;  ///< recorded answers by status
  std::map<std::string, int64_t> new_status;  ///< final answers by status (sum = steps)
  int attempts = 0;                           ///< 1 unless the episode had to start again
  int64_t busy_retries = 0;                   ///< BUSY answers, retried
  int timeouts = 0;                           ///< attempts ended by a timeout (a server lost)
  int plan_changes = 0;  ///< attempts ended because a second plan was built mid-episode
  bool plan = false;     ///< the new Plan was received and stored
  std::string skipped;   ///< why it was not relabelled (empty: relabelled)
};

struct RelabelSummary {
  std::string bag;       ///< the new bag
  std::string model_id;  ///< the server's, from its heartbeat
  std::string server_id;
  int parallel = 0;
  int window = 0;
  int64_t observations = 0;  ///< to relabel
  int64_t answered = 0;      ///< final answers so far
  int64_t episodes = 0;
  int64_t episodes_done = 0;
  int64_t busy_retries = 0;
  int64_t restarts = 0;       ///< episode attempts started again
  int64_t write_retries = 0;  ///< observation writes that timed out (a lost server), sent again
  double seconds = 0.0;       ///< from the first observation sent to the last answer
  double observations_per_s = 0.0;
  bool interrupted = false;  ///< stopped before the end (what is done is written)
  std::map<std::string, int64_t> new_status;
  std::vector<RelabelEpisode> results;  ///< in recording order, once done
};

/// Relabels `options.in` into `options.out` (which must not exist yet). `progress` is called
/// about every 0.5 s with the running summary; `stop` (may be null) ends the run early, and what
/// is done is written. Throws InvalidArgument for bad options or a bag without tasks or
/// observations, BagError for an unreadable bag, std::runtime_error when no server answers.
RelabelSummary Relabel(const RelabelOptions& options,
                       const std::function<void(const RelabelSummary&)>& progress = {},
                       const std::atomic<bool>* stop = nullptr);

}  // namespace tevir::bag
