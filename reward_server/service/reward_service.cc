#include "reward_server/service/reward_service.h"

#include <chrono>
#include <cmath>
#include <set>
#include <utility>

#include <spdlog/spdlog.h>

#include "reward_server/core/check.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/service/observation_decoder.h"

namespace tevir {
namespace {

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t Seconds(double s) { return static_cast<int64_t>(s * 1e9); }

}  // namespace

struct RewardService::Episode {
  explicit Episode(EpisodeKey k, int64_t now) : key(std::move(k)), created_ns(now) {}

  const EpisodeKey key;
  const int64_t created_ns;
  std::atomic<int64_t> last_seen_ns{0};

  // Guarded by RewardService::mutex_.
  bool has_task = false;
  std::deque<Job> pending;  // observations that arrived before the Task

  // Written once in OnTask before any job is queued; read by the worker afterwards.
  msg::Task task;
  RewardParams params;
  ViewSet views;
  std::string task_error;  // non-empty: the Task's overrides are invalid

  // Used only by the episode's worker thread.
  std::unique_ptr<EpisodeReward> reward;
  int64_t last_step = -1;
  bool ended = false;
};

RewardService::RewardService(ServerConfig config, const ImageEncoder& encoder,
                             const PlanSource& plans, Sinks sinks, Clock clock)
    : config_(std::move(config)),
      encoder_(encoder),
      plans_(plans),
      sinks_(std::move(sinks)),
      clock_(std::move(clock)) {
  config_.Validate();
  TEVIR_THROW_UNLESS(encoder.input_width() == config_.image_width &&
                         encoder.input_height() == config_.image_height,
                     "encoder takes ", encoder.input_width(), "x", encoder.input_height(),
                     " images, the config says ", config_.image_width, "x",
                     config_.image_height);
  TEVIR_THROW_UNLESS(plans.horizon() == config_.horizon, "plan source horizon ", plans.horizon(),
                     " differs from the config's ", config_.horizon);
  last_stats_ns_ = SteadyNs();
  for (int i = 0; i < config_.workers; ++i) {
    workers_.push_back(std::make_unique<Worker>());
  }
  for (auto& w : workers_) {
    Worker* raw = w.get();
    raw->thread = std::thread([this, raw] { WorkerLoop(raw); });
  }
}

RewardService::~RewardService() {
  for (auto& w : workers_) {
    {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->stop = true;
    }
    w->wake.notify_all();
  }
  for (auto& w : workers_) w->thread.join();
}

RewardService::Worker& RewardService::WorkerFor(const EpisodeKey& key) {
  return *workers_[EpisodeKeyHash()(key) % workers_.size()];
}

void RewardService::OnTask(const msg::Task& task) {
  const EpisodeKey key{task.source, task.episode};
  std::deque<Job> release;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (ended_.count(key) > 0) {
      spdlog::debug("Task for ended episode {} ignored", key.ToString());
      return;
    }
    auto& slot = episodes_[key];
    if (!slot) {
      if (static_cast<int>(episodes_.size()) > config_.max_episodes) {
        episodes_.erase(key);
        spdlog::warn("Task for {} refused: {} episodes active (max_episodes)", key.ToString(),
                     config_.max_episodes);
        return;
      }
      slot = std::make_shared<Episode>(key, clock_());
      slot->last_seen_ns = clock_();
    }
    Episode& ep = *slot;
    if (ep.has_task) {
      if (ep.task.text != task.text || ep.task.task_name != task.task_name) {
        spdlog::warn("episode {}: a different Task arrived mid-episode; keeping the first",
                     key.ToString());
      }
      return;
    }
    // Resolve the reward parameters: per-task config, then the Task's overrides.
    ep.task = task;
    ep.params = config_.ParamsFor(task.task_name);
    ep.views = ViewSet{config_.views, config_.WeightsFor(task.task_name)};
    const msg::RewardOverrides& o = task.overrides;
    if (o.has_theta) ep.params.theta = o.theta;
    if (o.has_alpha) ep.params.alpha = o.alpha;
    if (o.has_beta) ep.params.beta = o.beta;
    if (o.has_use_sparse) ep.params.use_sparse = o.use_sparse;
    try {
      for (const msg::ViewWeight& w : o.weights) {
        const int v = ep.views.IndexOf(w.view);
        TEVIR_THROW_UNLESS(v >= 0, "override for unknown view '", w.view, "'");
        ep.views.weights[v] = w.weight;
      }
      ep.params.Validate();
      ep.views.Validate();
    } catch (const InvalidArgument& e) {
      ep.task_error = std::string("invalid Task overrides: ") + e.what();
      spdlog::warn("episode {}: {}", key.ToString(), ep.task_error);
    }
    ep.has_task = true;
    release.swap(ep.pending);
    spdlog::info("episode {} started: task '{}' \"{}\" theta={} alpha={}", key.ToString(),
                 task.task_name, task.text, ep.params.theta, ep.params.alpha);
  }
  for (Job& job : release) Enqueue(std::move(job));
}

void RewardService::OnObservation(msg::Observation observation) {
  const EpisodeKey key{observation.source, observation.episode};
  std::shared_ptr<Episode> episode;
  msg::Status refuse = msg::Status::kOk;
  std::string refuse_message;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = episodes_.find(key);
    if (auto ended = ended_.find(key); ended != ended_.end()) {
      refuse = msg::Status::kEpisodeEnded;
      refuse_message = "episode " + key.ToString() + " " + ended->second;
    } else if (it == episodes_.end() &&
               static_cast<int>(episodes_.size()) >= config_.max_episodes) {
      refuse = msg::Status::kBusy;
      refuse_message = "server at capacity: " + std::to_string(config_.max_episodes) +
                       " episodes active; retry later";
    } else {
      if (it == episodes_.end()) {
        it = episodes_.emplace(key, std::make_shared<Episode>(key, clock_())).first;
      }
      episode = it->second;
      episode->last_seen_ns = clock_();
      if (!episode->has_task) {
        // Hold it until the Task arrives (or task_wait_s passes, see Tick).
        Job job{episode, std::move(observation), msg::Status::kOk, {}};
        if (static_cast<int>(episode->pending.size()) >= config_.max_pending_per_episode) {
          // Keep the order of answers: hold a marker without the images.
          job.observation.views.clear();
          job.pre_status = msg::Status::kBusy;
          job.pre_message = "too many observations (" +
                            std::to_string(config_.max_pending_per_episode) +
                            ") waiting for this episode's Task";
        }
        episode->pending.push_back(std::move(job));
        return;
      }
    }
  }
  if (refuse != msg::Status::kOk) {
    AnswerError(observation, refuse, refuse_message);
    return;
  }
  Enqueue(Job{episode, std::move(observation), msg::Status::kOk, {}});
}

void RewardService::Enqueue(Job job) {
  Worker& w = WorkerFor(job.episode->key);
  {
    std::lock_guard<std::mutex> lock(w.mutex);
    if (static_cast<int>(w.queue.size()) >= config_.max_queue_per_worker &&
        job.pre_status == msg::Status::kOk) {
      // Backpressure: answer BUSY, in order, without holding the images.
      job.observation.views.clear();
      job.pre_status = msg::Status::kBusy;
      job.pre_message = "server busy: worker queue full (" +
                        std::to_string(config_.max_queue_per_worker) + "); retry later";
    }
    w.queue.push_back(std::move(job));
  }
  w.wake.notify_one();
}

void RewardService::WorkerLoop(Worker* w) {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(w->mutex);
      w->busy = false;
      if (w->queue.empty()) w->idle.notify_all();
      w->wake.wait(lock, [w] { return w->stop || !w->queue.empty(); });
      if (w->queue.empty()) return;  // stop requested and nothing left
      job = std::move(w->queue.front());
      w->queue.pop_front();
      w->busy = true;
    }
    const int64_t start = SteadyNs();
    try {
      Process(job);
    } catch (const std::exception& e) {
      // Exceptions never cross the thread: the observation is answered with INTERNAL.
      AnswerError(job.observation, msg::Status::kInternal, e.what());
    }
    std::lock_guard<std::mutex> lock(w->mutex);
    w->busy_ns += SteadyNs() - start;
  }
}

void RewardService::Process(Job& job) {
  Episode& ep = *job.episode;
  const msg::Observation& obs = job.observation;
  if (job.pre_status != msg::Status::kOk) {
    AnswerError(obs, job.pre_status, job.pre_message);
    return;
  }
  if (ep.ended) {
    AnswerError(obs, msg::Status::kEpisodeEnded,
                "episode " + ep.key.ToString() + " already ended");
    return;
  }
  if (!ep.task_error.empty()) {
    AnswerError(obs, msg::Status::kBadValue, ep.task_error);
    return;
  }
  if (ep.last_step >= 0 && static_cast<int64_t>(obs.step) <= ep.last_step) {
    AnswerError(obs, msg::Status::kStepOutOfOrder,
                "step " + std::to_string(obs.step) +
                    " is repeated or out of order: the last answered step was " +
                    std::to_string(ep.last_step));
    return;
  }

  // Decode and encode the views.
  std::vector<RgbImage> images;
  try {
    images = DecodeObservation(
        obs, config_.views,
        ObservationLimits{config_.image_width, config_.image_height, config_.max_image_bytes});
  } catch (const ObservationError& e) {
    AnswerError(obs, e.status(), e.what());
    return;
  }
  std::vector<const RgbImage*> ptrs;
  for (const RgbImage& im : images) ptrs.push_back(&im);
  const MultiViewLatent z = encoder_.EncodeViews(ptrs);

  // The first usable observation of the episode builds the plan.
  if (!ep.reward) {
    const int64_t t0 = SteadyNs();
    PlanFrames plan;
    try {
      PlanRequest request{ep.task.task_name, ep.task.text, ep.task.overrides.seed, &images, &z};
      plan = plans_.MakePlan(request);
      ep.reward = std::make_unique<EpisodeReward>(plan.latents, ep.views, ep.params);
    } catch (const std::exception& e) {
      AnswerError(obs, msg::Status::kPlanFailed, std::string("no plan: ") + e.what());
      return;
    }
    const double generation_s = static_cast<double>(SteadyNs() - t0) * 1e-9;
    ++plans_made_;
    if (sinks_.plan) {
      msg::Plan out;
      out.source = ep.key.source;
      out.episode = ep.key.episode;
      out.horizon = static_cast<uint32_t>(plan.latents.size());
      out.view_names = config_.views;
      for (const auto& frame : plan.images) {
        for (size_t v = 0; v < frame.size(); ++v) {
          msg::Image im;
          im.name = config_.views[v];
          im.width = static_cast<uint32_t>(frame[v].width);
          im.height = static_cast<uint32_t>(frame[v].height);
          im.encoding = msg::Encoding::kRgb8;
          im.data = frame[v].pixels;
          out.frames.push_back(std::move(im));
        }
      }
      out.model_id = plan.model_id;
      out.generation_s = generation_s;
      out.stamp_ns = msg::NowNs();
      sinks_.plan(out);
    }
  }

  // The reward itself.
  std::optional<double> sparse;
  if (obs.has_sparse) sparse = obs.sparse_reward;
  RewardComponents r;
  try {
    r = ep.reward->Step(z, sparse);
  } catch (const InvalidArgument& e) {
    AnswerError(obs, msg::Status::kBadValue, e.what());
    return;
  }
  ep.last_step = obs.step;
  msg::Reward out;
  out.source = ep.key.source;
  out.episode = ep.key.episode;
  out.step = obs.step;
  out.status = msg::Status::kOk;
  out.total = r.total;
  out.dist = r.dist;
  out.prog = r.prog;
  out.expl = r.expl;
  out.h_star = static_cast<uint32_t>(r.h_star);
  out.m = static_cast<uint32_t>(r.m);
  out.used_sparse = r.used_sparse;
  out.obs_stamp_ns = obs.stamp_ns;
  ++rewards_ok_;
  PublishReward(std::move(out));

  if (obs.last) EndEpisode(job.episode, "ended at step " + std::to_string(obs.step));
}

void RewardService::AnswerError(const msg::Observation& obs, msg::Status status,
                                const std::string& message) {
  const EpisodeKey key{obs.source, obs.episode};
  // Logged once per episode and status (the set is bounded); the Reward always carries it.
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(log_mutex_);
    if (logged_.size() > 16384) logged_.clear();
    first = logged_.insert(key.ToString() + "/" + msg::StatusName(status)).second;
  }
  if (first) {
    spdlog::warn("episode {} step {}: {}: {}", key.ToString(), obs.step, msg::StatusName(status),
                 message);
  }
  msg::Reward out;
  out.source = obs.source;
  out.episode = obs.episode;
  out.step = obs.step;
  out.status = status;
  out.message = message;
  out.obs_stamp_ns = obs.stamp_ns;
  ++rewards_error_;
  PublishReward(std::move(out));
}

void RewardService::PublishReward(msg::Reward reward) {
  reward.stamp_ns = msg::NowNs();
  if (sinks_.reward) sinks_.reward(reward);
}

void RewardService::EndEpisode(const std::shared_ptr<Episode>& episode,
                               const std::string& reason) {
  episode->ended = true;
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = episodes_.find(episode->key);
  if (it != episodes_.end() && it->second == episode) episodes_.erase(it);
  RememberEnded(episode->key, reason);
  spdlog::info("episode {} {}", episode->key.ToString(), reason);
}

void RewardService::RememberEnded(const EpisodeKey& key, const std::string& reason) {
  if (ended_.emplace(key, reason).second) ended_order_.push_back(key);
  while (static_cast<int>(ended_order_.size()) > config_.ended_memory) {
    ended_.erase(ended_order_.front());
    ended_order_.pop_front();
  }
}

void RewardService::Tick() {
  const int64_t now = clock_();
  std::vector<Job> expired;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = episodes_.begin(); it != episodes_.end();) {
      Episode& ep = *it->second;
      if (!ep.has_task && now - ep.created_ns > Seconds(config_.task_wait_s)) {
        // No Task in time: answer what was held, forget the episode (a later Task restarts it).
        for (Job& job : ep.pending) expired.push_back(std::move(job));
        it = episodes_.erase(it);
      } else if (ep.has_task && now - ep.last_seen_ns > Seconds(config_.idle_timeout_s)) {
        spdlog::info("episode {} evicted after {} s idle", ep.key.ToString(),
                     config_.idle_timeout_s);
        RememberEnded(ep.key, "was evicted after " + std::to_string(config_.idle_timeout_s) +
                                  " s idle");
        it = episodes_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (Job& job : expired) {
    if (job.pre_status != msg::Status::kOk) {
      AnswerError(job.observation, job.pre_status, job.pre_message);
      continue;
    }
    AnswerError(job.observation, msg::Status::kUnknownEpisode,
                "unknown episode " + job.episode->key.ToString() + ": no Task arrived within " +
                    std::to_string(config_.task_wait_s) + " s");
  }
}

void RewardService::Drain() {
  for (auto& w : workers_) {
    std::unique_lock<std::mutex> lock(w->mutex);
    w->idle.wait(lock, [&w] { return w->queue.empty() && !w->busy; });
  }
}

ServiceStats RewardService::stats() {
  ServiceStats s;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [key, ep] : episodes_) {
      if (ep->has_task) {
        ++s.episodes_active;
      } else {
        ++s.episodes_waiting;
      }
    }
  }
  int64_t busy = 0;
  for (auto& w : workers_) {
    std::lock_guard<std::mutex> lock(w->mutex);
    s.queue_depth += static_cast<uint32_t>(w->queue.size());
    busy += w->busy_ns;
  }
  const int64_t now = SteadyNs();
  const int64_t span = now - last_stats_ns_;
  if (span > 0) {
    s.load = static_cast<double>(busy - last_busy_ns_) /
             (static_cast<double>(span) * static_cast<double>(workers_.size()));
  }
  last_stats_ns_ = now;
  last_busy_ns_ = busy;
  s.workers = static_cast<uint32_t>(workers_.size());
  s.rewards_ok = rewards_ok_;
  s.rewards_error = rewards_error_;
  s.plans = plans_made_;
  return s;
}

}  // namespace tevir
