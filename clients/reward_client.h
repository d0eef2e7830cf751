#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clients/client_errors.h"
#include "idl/dds.h"
#include "idl/messages.h"

namespace tevir::clients {

/// What an episode is about: the server's per-task defaults (`task_name`), the instruction the
/// plan is made from (`text`) and per-episode overrides (θ, α, β, weights, TeViR+, plan seed).
struct EpisodeSpec {
  std::string task_name;
  std::string text;
  msg::RewardOverrides overrides;
};

/// The outcome of one Observation: the Reward when its status is OK, otherwise the error.
struct RewardResult {
  std::optional<msg::Reward> reward;  ///< set when the server answered OK
  std::exception_ptr error;           ///< StatusError or TimeoutError otherwise
  /// The reward, or throws the error.
  const msg::Reward& get() const;
};

/// A client of tevir-server (docs/protocol.md) for one `source` (an environment instance or a
/// robot cell; unique among the peers of a domain).
///
/// Two ways to use it:
///  - the client publishes: StartEpisode() writes the Task, Send() writes an Observation and
///    returns the Reward by future or callback;
///  - someone else publishes (the sim bridge writes the Task and the Observations, as
///    SimClient drives it): Expect() waits for the Reward of a given step.
/// A request sent with Send() (or watched with Expect(obs)) that is still unanswered when a new
/// server appears (a restart of a known server id, or a server after none was heard for 3 s) is
/// sent again, once per new server. One still unanswered 10 s after it was sent, while a server
/// is heard, is sent again once (its publisher may have died before the server had it; see
/// SetResendAfter). The server answers each step once, so a resend never doubles an answer.
/// Every request ends in exactly one outcome: the Reward, a StatusError carrying the server's
/// status (BAD_IMAGE, PLAN_FAILED, BUSY, ...), or a TimeoutError when nothing arrived in time.
/// Rewards that arrive before Expect() is called are kept (up to 4096, for 60 s).
///
/// Thread-safe: any thread may call any method. A background thread takes Rewards, Plans and
/// ServerStatus from DDS and completes futures. Callbacks run on that thread (or, for a Reward
/// that had already arrived, on the thread that registers it), so they must be short and must
/// not wait on this client; an exception a callback throws is logged and dropped. If the write
/// of an Observation fails, Send throws and the request is withdrawn (no callback follows),
/// except a write that timed out (a reader that did not acknowledge, such as a server killed a
/// moment ago): that request stays registered and is sent again as above.
/// The participant must outlive the client.
class RewardClient {
 public:
  /// Episodes of StartEpisode() are numbered first_episode, first_episode + 1, ...; 0 (the
  /// default) takes the current time in microseconds, so that a restarted client never reuses
  /// the key of an episode the server already ended (it would answer EPISODE_ENDED).
  /// `watch`: patterns (fnmatch, e.g. "sim/*") of the other sources whose Rewards and Plans
  /// Expect and WaitForPlan wait for. Only needed with source partitions (DDS Security,
  /// docs/security.md), where a client reads its own source's partition and these; without
  /// them every source is read.
  /// `plans`: kRead reads the Plans (of this source and the watched ones) for WaitForPlan.
  /// A client that does not read them makes the server skip their images: the server
  /// decodes and publishes a plan's images only while some Plan reader is matched
  /// (docs/operations.md, "Plans nobody reads").
  enum class Plans { kIgnore, kRead };
  RewardClient(const dds::Participant& participant, std::string source, uint64_t first_episode = 0,
               const std::vector<std::string>& watch = {}, Plans plans = Plans::kIgnore);
  ~RewardClient();
  RewardClient(const RewardClient&) = delete;
  RewardClient& operator=(const RewardClient&) = delete;

  const std::string& source() const;

  /// How long a request with an observation waits for its Reward before it is sent again, once
  /// (default 10 s: longer than a loaded server's first step, which waits for its plan).
  void SetResendAfter(std::chrono::milliseconds delay);

  /// Waits until a server's heartbeat (ServerStatus) arrives and returns it. Wait for this
  /// rather than for matched readers: a killed server's readers stay matched until their lease
  /// ends (docs/operations.md). Throws TimeoutError.
  msg::ServerStatus WaitForServer(std::chrono::milliseconds timeout);
  /// The latest heartbeat of any server, if one arrived in the last 3 s.
  std::optional<msg::ServerStatus> LatestServerStatus() const;

  /// Publishes the Task of a new episode of this source and returns its number (see the
  /// constructor; the previous episode's Task is disposed). Throws InvalidArgument for an empty
  /// task name or text, DdsError when the write fails.
  uint64_t StartEpisode(const EpisodeSpec& spec);
  /// Disposes the Task of `episode` (the server forgets it after its last Observation).
  void EndEpisode(uint64_t episode);

  /// Publishes `obs` (its source must be this client's) and returns the future of its Reward.
  /// The future throws StatusError when the server answered an error and TimeoutError when no
  /// Reward arrived within `timeout`.
  std::future<msg::Reward> Send(const msg::Observation& obs, std::chrono::milliseconds timeout);
  /// The same, with `callback` called once with the outcome (on the client's thread).
  void Send(const msg::Observation& obs, std::chrono::milliseconds timeout,
            std::function<void(const RewardResult&)> callback);
  /// Sends and waits: the Reward, or throws StatusError / TimeoutError.
  msg::Reward Score(const msg::Observation& obs, std::chrono::milliseconds timeout);

  /// The future of the Reward of (`source`, `episode`, `step`), for Observations another peer
  /// publishes (any source may be watched).
  std::future<msg::Reward> Expect(const std::string& source, uint64_t episode, uint32_t step,
                                  std::chrono::milliseconds timeout);
  void Expect(const std::string& source, uint64_t episode, uint32_t step,
              std::chrono::milliseconds timeout, std::function<void(const RewardResult&)> callback);
  /// The same for an Observation another peer published (the sim bridge's, as SimClient returns
  /// it): a copy is kept, and sent again, like Send's, if a new server appears before the Reward
  /// arrives. The server answers each step once, so the resend never doubles an answer.
  void Expect(const msg::Observation& obs, std::chrono::milliseconds timeout,
              std::function<void(const RewardResult&)> callback);

  /// Waits for the Plan of (`source`, `episode`); the server publishes it once the plan is
  /// made (the first observation of the episode asks for it). Throws TimeoutError, and
  /// InvalidArgument for a client made without Plans::kRead.
  msg::Plan WaitForPlan(const std::string& source, uint64_t episode,
                        std::chrono::milliseconds timeout);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::clients
