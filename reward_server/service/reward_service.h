#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "idl/messages.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/model/plan_source.h"
#include "reward_server/model/rgb_image.h"
#include "reward_server/service/episode_key.h"
#include "reward_server/service/episode_store.h"
#include "reward_server/service/exploration_source.h"
#include "reward_server/service/server_config.h"

namespace tevir {

/// Counters and gauges of a RewardService, for ServerStatus and tests.
struct ServiceStats {
  uint32_t episodes_active = 0;
  uint32_t episodes_waiting = 0;  ///< episodes with observations but no Task yet
  uint32_t queue_depth = 0;       ///< observations queued for the workers
  uint32_t plans_pending = 0;     ///< plans queued or being generated
  uint32_t workers = 0;
  std::vector<uint32_t> worker_episodes;  ///< episodes held, per worker thread
  double load = 0.0;                      ///< busy fraction of the workers since the previous call
  uint64_t rewards_ok = 0;
  uint64_t rewards_error = 0;
  uint64_t plans = 0;
  uint64_t plans_unread = 0;  ///< plans nobody read (Sinks::plan_wanted): no images, no Plan
};

/// The reward server's logic, independent of DDS: takes Tasks and Observations, answers every
/// Observation with exactly one Reward (in step order per episode) through the reward sink,
/// and publishes each episode's Plan through the plan sink.
///
/// Each episode is pinned to one of `config.workers` threads, the one that held the fewest
/// episodes when it started, so one episode is processed in order by one thread while other
/// episodes proceed on the others. Plans are made on a separate pool of `config.plan_workers`
/// threads: while an episode's plan is being generated, its observations are parked (in
/// order, bounded by max_pending_per_episode) and its worker serves other episodes; once the
/// plan is ready they are answered in order. OnTask, OnObservation and Tick may be called from
/// any thread; sinks are called from the worker threads and from the caller of
/// OnObservation/Tick, so they must be thread-safe.
/// Time comes from the injected monotonic clock (ns), so tests control it.
class RewardService {
 public:
  struct Sinks {
    std::function<void(const msg::Reward&)> reward;
    std::function<void(const msg::Plan&)> plan;
    /// Called once when an episode ends or is evicted, after its last Reward (e.g. to dispose
    /// its DDS instances so that writers do not keep them forever). May be empty.
    std::function<void(const EpisodeKey&)> episode_closed;
    /// Whether anyone reads the Plans of `source` (e.g. a matched DDS reader). Asked once per
    /// plan, on the plan thread; when it answers false the plan's images are not decoded and
    /// no Plan is published (the reward never needs them). May be empty: always true.
    std::function<bool(const std::string& source)> plan_wanted;
  };
  using Clock = std::function<int64_t()>;

  /// `encoder`, `plans` and `exploration` must outlive the service. Without `exploration`,
  /// β > 0 is refused (in the config: InvalidArgument; in a Task: BAD_VALUE). Starts the
  /// worker threads.
  RewardService(ServerConfig config, const ImageEncoder& encoder, const PlanSource& plans,
                Sinks sinks, Clock clock, ExplorationSource* exploration = nullptr);
  /// Stops the workers after they finish the queued observations.
  ~RewardService();
  RewardService(const RewardService&) = delete;
  RewardService& operator=(const RewardService&) = delete;

  /// A Task starts (or restates) an episode. Observations held for it are queued in order.
  void OnTask(const msg::Task& task);
  /// Queues an observation for its episode's worker, holds it until its Task arrives, or
  /// answers at once (e.g. BUSY) when a limit is reached.
  void OnObservation(msg::Observation observation);
  /// Answers observations whose Task did not come within task_wait_s, and evicts episodes
  /// idle for idle_timeout_s. Call it periodically (the server does every 100 ms).
  void Tick();
  /// Blocks until every queued observation has been answered (for tests and shutdown).
  void Drain();
  /// For shutdown: answers every observation still waiting for its Task (UNKNOWN_EPISODE,
  /// "server stopping"), then drains the queues. Later observations are still answered.
  void Shutdown();

  ServiceStats stats();
  const ServerConfig& config() const { return config_; }

 private:
  struct Episode;
  struct Job {
    std::shared_ptr<Episode> episode;
    msg::Observation observation;
    msg::Status pre_status = msg::Status::kOk;  // answer with this without processing
    std::string pre_message;
    bool evict = false;   // not an observation: end the idle episode (on its worker, in order)
    bool resume = false;  // not an observation: the episode's plan is ready (or failed)
    // Not an observation: the plan's images are decoded; publish the Plan (on the worker, so
    // that it comes before the episode is closed).
    std::shared_ptr<PlanFrames> plan_images{};
    // Set when the worker decoded and encoded the observation ahead, in a micro-batch with
    // others (encoded true): its images and latent, or why its views did not decode.
    bool encoded = false;
    std::vector<RgbImage> images{};
    MultiViewLatent latent{};
    msg::Status decode_status = msg::Status::kOk;
    std::string decode_error{};
  };
  struct PlanJob {
    std::shared_ptr<Episode> episode;
    std::vector<RgbImage> images;
    MultiViewLatent latent;
    // For the image decoding that follows the plan (DecodeImages).
    std::shared_ptr<PlanFrames> plan{};
    double plan_s = 0.0;
  };
  struct Worker {
    std::thread thread;
    std::mutex mutex;
    std::condition_variable wake;
    std::condition_variable idle;
    std::deque<Job> queue;
    bool busy = false;
    bool stop = false;
    int64_t busy_ns = 0;
  };

  // Until when the observations of `episode` wait for its Task: task_wait_s after the first
  // arrived (restart_task_wait_s for an episode the state folder holds), and after a restart
  // at least until restart_task_wait_s after the start.
  int64_t TaskDeadline(const Episode& episode) const;
  void WorkerLoop(Worker* worker);
  // The observation's views checked against the config and decoded; throws ObservationError.
  std::vector<RgbImage> DecodeViews(const msg::Observation& obs) const;
  // Decodes and encodes the plain observations among `jobs` in one pass of the encoder.
  void EncodeAhead(std::vector<Job>& jobs);
  void PlanLoop();
  // Makes the plans of `batch` (one batch of the video model, latents only) and queues each
  // episode's resume job, then its image decoding.
  void MakePlans(std::vector<PlanJob>& batch);
  // Decodes a finished plan's images and queues its publication on the episode's worker.
  void DecodeImages(PlanJob& job);
  // Processes one job on the episode's worker; a job that must wait for the plan is parked
  // (at the front when it comes from the parked queue itself).
  void Process(Job& job, bool from_parked = false);
  // On the worker: installs the finished plan and answers the parked jobs in order.
  void Resume(const std::shared_ptr<Episode>& episode);
  // The answer to one observation of `ep` (never throws; a failure becomes INTERNAL), or none
  // when the observation started the episode's plan and must wait for it.
  std::optional<msg::Reward> Answer(const std::shared_ptr<Episode>& ep, Job& job);
  std::optional<msg::Reward> ComputeReward(const std::shared_ptr<Episode>& ep, Job& job);
  void Enqueue(Job job);
  Worker& WorkerFor(const Episode& episode);
  // Episodes held, per worker (requires mutex_).
  std::vector<uint32_t> EpisodesPerWorker() const;
  // The worker with the fewest episodes held, for a new one (requires mutex_).
  int LeastLoadedWorker() const;
  // An error answer for `obs` (logged once per episode and status).
  msg::Reward Error(const msg::Observation& obs, msg::Status status, const std::string& message);
  void Publish(msg::Reward reward);
  void PublishPlan(const Episode& ep, const PlanFrames& plan, double generation_s);
  // Ends the episode (on its worker thread): forget it, remember the key, tell the sink.
  void EndEpisode(const std::shared_ptr<Episode>& episode, const std::string& reason);
  // Jobs for an episode that carry no observation to process; they keep the answer order.
  static Job Refusal(std::shared_ptr<Episode> ep, msg::Observation obs, msg::Status status,
                     std::string message);
  int CountWithObservations() const;  // requires mutex_

  ServerConfig config_;
  const ImageEncoder& encoder_;
  const PlanSource& plans_;
  ExplorationSource* exploration_;
  std::unique_ptr<EpisodeStore> store_;  // null without state_dir
  Sinks sinks_;
  Clock clock_;
  int64_t start_ns_ = 0;
  bool restarted_ = false;  // the state folder held episodes at start

  std::mutex mutex_;  // guards episodes_, ended_, ended_order_, refused_, unknown_tasks_
  std::unordered_map<EpisodeKey, std::shared_ptr<Episode>, EpisodeKeyHash> episodes_;
  // Ended episodes (plan released), so late observations are answered in order on the
  // episode's worker. Bounded by config.ended_memory, oldest forgotten first.
  // Each is a stub holding only the key and why it ended, never the Task or the plan.
  std::unordered_map<EpisodeKey, std::shared_ptr<Episode>, EpisodeKeyHash> ended_;
  std::deque<EpisodeKey> ended_order_;
  // Tasks refused because the episode table was full, with the reason: their observations
  // are answered BUSY with it (not UNKNOWN_EPISODE). Bounded like ended_.
  std::unordered_map<EpisodeKey, std::string, EpisodeKeyHash> refused_;
  std::deque<EpisodeKey> refused_order_;
  std::unordered_set<std::string> unknown_tasks_;  // task names warned about (at most 1024)

  std::mutex log_mutex_;  // guards logged_
  std::unordered_set<std::string> logged_;

  std::vector<std::unique_ptr<Worker>> workers_;

  std::mutex plan_mutex_;  // guards plan_queue_, image_queue_, plan_busy_, plan_stop_
  std::condition_variable plan_wake_;
  std::condition_variable plan_idle_;
  std::deque<PlanJob> plan_queue_;
  // Plans whose images are still to be decoded: the plan threads take them when no plan
  // waits, so an episode never waits for another episode's pictures.
  std::deque<PlanJob> image_queue_;
  int plan_busy_ = 0;
  // Counts every job handed to a worker or to the plan pool, so that Drain can tell a quiet
  // moment from one between a worker queueing a plan and the plan pool taking it.
  std::atomic<uint64_t> activity_{0};
  bool plan_stop_ = false;
  std::vector<std::thread> plan_threads_;
  std::atomic<uint64_t> rewards_ok_{0};
  std::atomic<uint64_t> rewards_error_{0};
  std::atomic<uint64_t> plans_made_{0};
  std::atomic<uint64_t> plans_unread_{0};
  int64_t last_stats_ns_ = 0;
  int64_t last_busy_ns_ = 0;
};

}  // namespace tevir
