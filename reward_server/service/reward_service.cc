#include "reward_server/service/reward_service.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <utility>
#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/service/observation_decoder.h"

namespace tevir {
namespace {

int64_t Seconds(double s) { return static_cast<int64_t>(s * 1e9); }

// A string for a log line: cut past `n` bytes, with its length said.
std::string Clip(const std::string& s, size_t n = 160) {
  return s.size() <= n ? s : s.substr(0, n) + "...(" + std::to_string(s.size()) + " bytes)";
}

// Task-only episodes (no observation yet) may exceed max_episodes up to this factor: a server
// that restarts receives every live Task again and must not refuse them.
constexpr int kTaskOnlyFactor = 4;

}  // namespace

struct RewardService::Episode {
  Episode(EpisodeKey k, int64_t now, int w)
      : key(std::move(k)), created_ns(now), worker(w), last_seen_ns(now) {}

  const EpisodeKey key;
  const int64_t created_ns;
  const int worker;  // the index of the worker thread that processes all of its jobs
  std::atomic<int64_t> last_seen_ns;

  // Guarded by RewardService::mutex_.
  bool has_task = false;
  bool has_observations = false;
  bool saved = false;  // the state folder holds it: it waits restart_task_wait_s for its Task
  bool evicting = false;
  std::string end_reason;   // set when the episode is in ended_
  std::deque<Job> pending;  // observations that arrived before the Task

  // Written once in OnTask, before any job of the episode is queued; read by its worker.
  msg::Task task;
  RewardParams params;
  ViewSet views;
  std::string task_error;  // non-empty: the Task is invalid; its observations get task_status
  msg::Status task_status = msg::Status::kBadValue;

  // Used only by the episode's worker thread.
  std::unique_ptr<EpisodeReward> reward;
  bool planning = false;        // a plan job is on the plan pool
  std::deque<Job> parked;       // jobs that came while planning, in order
  bool images_pending = false;  // the plan is in use; its images are still being decoded
  bool close_pending = false;   // ended meanwhile: close it once its Plan is published

  // Written by the plan thread before it queues the resume job (the worker queue's mutex
  // orders the two); read by the worker in Resume.
  std::optional<PlanFrames> plan_result;
  bool plan_unread = false;  // nobody read its Plans: its images are not made nor published
  std::string plan_error;
  double plan_s = 0.0;
  int64_t last_step = -1;
  bool ended = false;
  bool restore_tried = false;  // state.dir looked up once, at the first observation
};

RewardService::RewardService(ServerConfig config, const ImageEncoder& encoder,
                             const PlanSource& plans, Sinks sinks, Clock clock,
                             ExplorationSource* exploration)
    : config_(std::move(config)),
      encoder_(encoder),
      plans_(plans),
      exploration_(exploration),
      sinks_(std::move(sinks)),
      clock_(std::move(clock)) {
  config_.Validate();
  if (!config_.state_dir.empty()) store_ = std::make_unique<EpisodeStore>(config_.state_dir);
  start_ns_ = clock_();
  restarted_ = store_ != nullptr && store_->Any();
  if (exploration_ == nullptr) {
    // No silent zero: β > 0 needs the exploration term.
    TEVIR_THROW_UNLESS(config_.defaults.params.beta == 0.0, "beta ", config_.defaults.params.beta,
                       " > 0 needs the RND exploration term, which this server lacks");
    for (const auto& [name, task] : config_.tasks) {
      TEVIR_THROW_UNLESS(task.params.beta == 0.0, "task '", name, "': beta ", task.params.beta,
                         " > 0 needs the RND exploration term, which this server lacks");
    }
  }
  TEVIR_THROW_UNLESS(encoder.input_width() == config_.image_width &&
                         encoder.input_height() == config_.image_height,
                     "encoder takes ", encoder.input_width(), "x", encoder.input_height(),
                     " images, the config says ", config_.image_width, "x", config_.image_height);
  TEVIR_THROW_UNLESS(plans.horizon() == config_.horizon, "plan source horizon ", plans.horizon(),
                     " differs from the config's ", config_.horizon);
  last_stats_ns_ = msg::SteadyNs();
  for (int i = 0; i < config_.workers; ++i) workers_.push_back(std::make_unique<Worker>());
  for (auto& w : workers_) {
    Worker* raw = w.get();
    raw->thread = std::thread([this, raw] { WorkerLoop(raw); });
  }
  for (int i = 0; i < config_.plan_workers; ++i) plan_threads_.emplace_back([this] { PlanLoop(); });
}

RewardService::~RewardService() {
  // Plans still queued finish (their parked observations are answered), then the threads stop.
  Drain();
  {
    std::lock_guard<std::mutex> lock(plan_mutex_);
    plan_stop_ = true;
  }
  plan_wake_.notify_all();
  for (std::thread& t : plan_threads_) t.join();
  for (auto& w : workers_) {
    {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->stop = true;
    }
    w->wake.notify_all();
  }
  for (auto& w : workers_) w->thread.join();
}

RewardService::Worker& RewardService::WorkerFor(const Episode& episode) {
  return *workers_[static_cast<size_t>(episode.worker)];
}

std::vector<uint32_t> RewardService::EpisodesPerWorker() const {
  // Episodes are few (max_episodes, a few hundred), so counting them is cheaper than keeping
  // counts right on every path that forgets one.
  std::vector<uint32_t> count(workers_.size(), 0);
  for (const auto& [key, ep] : episodes_) ++count[static_cast<size_t>(ep->worker)];
  return count;
}

int RewardService::LeastLoadedWorker() const {
  // A hash of the key would not balance: 8 load generator sources split 6/2 over two workers.
  const std::vector<uint32_t> count = EpisodesPerWorker();
  return static_cast<int>(std::min_element(count.begin(), count.end()) - count.begin());
}

RewardService::Job RewardService::Refusal(std::shared_ptr<Episode> ep, msg::Observation obs,
                                          msg::Status status, std::string message) {
  // The images and state are dropped: a refusal holds only what its answer needs.
  obs.views.clear();
  obs.state.clear();
  return Job{std::move(ep), std::move(obs), status, std::move(message), false};
}

int RewardService::CountWithObservations() const {
  int n = 0;
  for (const auto& [key, ep] : episodes_) n += ep->has_observations ? 1 : 0;
  return n;
}

void RewardService::OnTask(const msg::Task& task) {
  const EpisodeKey key{task.source, task.episode};
  if (task.source.size() > config_.max_name_bytes) {
    // Its observations are refused TOO_LARGE by their source alone (OnObservation).
    spdlog::warn("Task for {} refused: source of {} bytes, the limit is {}", key.ToString(),
                 task.source.size(), config_.max_name_bytes);
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (ended_.count(key) > 0) {
    spdlog::debug("Task for ended episode {} ignored", key.ToString());
    return;
  }
  auto it = episodes_.find(key);
  if (it == episodes_.end()) {
    if (static_cast<int>(episodes_.size()) >= kTaskOnlyFactor * config_.max_episodes) {
      const std::string reason = "server at capacity: its Task was refused (" +
                                 std::to_string(episodes_.size()) +
                                 " episodes held); send the Task again later";
      if (refused_.emplace(key, reason).second) refused_order_.push_back(key);
      while (static_cast<int>(refused_order_.size()) > config_.ended_memory) {
        refused_.erase(refused_order_.front());
        refused_order_.pop_front();
      }
      spdlog::warn("Task for {} refused: {} episodes held", key.ToString(), episodes_.size());
      return;
    }
    refused_.erase(key);
    it =
        episodes_.emplace(key, std::make_shared<Episode>(key, clock_(), LeastLoadedWorker())).first;
  }
  Episode& ep = *it->second;
  if (ep.has_task) {
    if (ep.task.text != task.text || ep.task.task_name != task.task_name) {
      spdlog::warn("episode {}: a different Task arrived mid-episode; keeping the first",
                   key.ToString());
    }
    return;
  }
  // Resolve the reward parameters: per-task config, then the Task's overrides.
  ep.task = task;
  if (config_.tasks.count(task.task_name) == 0 && unknown_tasks_.size() < 1024 &&
      unknown_tasks_.insert(task.task_name).second) {
    spdlog::warn("task '{}' is not in the config: its episodes use the defaults",
                 Clip(task.task_name, 64));
  }
  ep.params = config_.ParamsFor(task.task_name);
  ep.views = ViewSet{config_.views, config_.WeightsFor(task.task_name)};
  const msg::RewardOverrides& o = task.overrides;
  if (o.has_theta) {  // one θ from the Task replaces the config's per-frame thresholds too
    ep.params.theta = o.theta;
    ep.params.theta_frames.clear();
  }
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
    TEVIR_THROW_UNLESS(ep.params.beta == 0.0 || exploration_ != nullptr, "beta ", ep.params.beta,
                       " > 0 needs the learned RND exploration term, which this server lacks");
  } catch (const InvalidArgument& e) {
    ep.task_error = std::string("invalid Task overrides: ") + e.what();
    spdlog::warn("episode {}: {}", key.ToString(), ep.task_error);
  }
  if (task.task_name.size() > config_.max_name_bytes || task.text.size() > config_.max_text_bytes) {
    ep.task_error = "Task too large: task_name " + std::to_string(task.task_name.size()) +
                    " bytes (limit " + std::to_string(config_.max_name_bytes) + "), text " +
                    std::to_string(task.text.size()) + " bytes (limit " +
                    std::to_string(config_.max_text_bytes) + ")";
    ep.task_status = msg::Status::kTooLarge;
    ep.task.text.clear();  // not kept
    ep.task.task_name.clear();
    spdlog::warn("episode {}: {}", key.ToString(), ep.task_error);
  }
  ep.has_task = true;
  ep.last_seen_ns = clock_();
  spdlog::info("episode {} started: task '{}' \"{}\" theta={} alpha={}", key.ToString(),
               Clip(ep.task.task_name, 64), Clip(ep.task.text), ep.params.theta, ep.params.alpha);
  // Held observations go to the worker now, under mutex_, so no later one can overtake them.
  std::deque<Job> release;
  release.swap(ep.pending);
  for (Job& job : release) Enqueue(std::move(job));
}

void RewardService::OnObservation(msg::Observation observation) {
  const EpisodeKey key{observation.source, observation.episode};
  if (observation.source.size() > config_.max_name_bytes) {
    Publish(Error(observation, msg::Status::kTooLarge,
                  "source of " + std::to_string(observation.source.size()) +
                      " bytes, the limit is " + std::to_string(config_.max_name_bytes)));
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto refused = refused_.find(key); refused != refused_.end()) {
    Publish(Error(observation, msg::Status::kBusy, refused->second));
    return;
  }
  if (auto ended = ended_.find(key); ended != ended_.end()) {
    // Through the episode's worker, so it is answered after the steps queued before it.
    std::shared_ptr<Episode> ep = ended->second;
    Enqueue(Refusal(ep, std::move(observation), msg::Status::kEpisodeEnded,
                    "episode " + key.ToString() + " " + ep->end_reason));
    return;
  }
  auto it = episodes_.find(key);
  if (it == episodes_.end() || !it->second->has_observations) {
    if (CountWithObservations() >= config_.max_episodes) {
      // A new episode at capacity: nothing of it is queued anywhere, so answer directly.
      Publish(Error(observation, msg::Status::kBusy,
                    "server at capacity: " + std::to_string(config_.max_episodes) +
                        " episodes active; retry later"));
      return;
    }
    if (it == episodes_.end()) {
      it = episodes_.emplace(key, std::make_shared<Episode>(key, clock_(), LeastLoadedWorker()))
               .first;
      it->second->saved = store_ != nullptr && store_->Has(key);
    }
  }
  std::shared_ptr<Episode> episode = it->second;
  episode->has_observations = true;
  episode->last_seen_ns = clock_();
  if (episode->has_task) {
    Enqueue(Job{episode, std::move(observation), msg::Status::kOk, {}, false});
    return;
  }
  // Hold it until the Task arrives (or task_wait_s passes, see Tick).
  if (static_cast<int>(episode->pending.size()) >= config_.max_pending_per_episode) {
    episode->pending.push_back(Refusal(episode, std::move(observation), msg::Status::kBusy,
                                       "too many observations (" +
                                           std::to_string(config_.max_pending_per_episode) +
                                           ") waiting for this episode's Task"));
  } else {
    episode->pending.push_back(Job{episode, std::move(observation), msg::Status::kOk, {}, false});
  }
}

void RewardService::Enqueue(Job job) {
  Worker& w = WorkerFor(*job.episode);
  {
    std::lock_guard<std::mutex> lock(w.mutex);
    if (static_cast<int>(w.queue.size()) >= config_.max_queue_per_worker &&
        job.pre_status == msg::Status::kOk && !job.evict && !job.resume) {
      // Backpressure: answer BUSY, in order, without holding the images.
      job = Refusal(std::move(job.episode), std::move(job.observation), msg::Status::kBusy,
                    "server busy: worker queue full (" +
                        std::to_string(config_.max_queue_per_worker) + "); retry later");
    }
    w.queue.push_back(std::move(job));
    ++activity_;
  }
  w.wake.notify_one();
}

void RewardService::WorkerLoop(Worker* w) {
  const size_t batch = static_cast<size_t>(config_.encode_batch);
  for (;;) {
    std::vector<Job> jobs;
    {
      std::unique_lock<std::mutex> lock(w->mutex);
      w->busy = false;
      if (w->queue.empty()) w->idle.notify_all();
      w->wake.wait(lock, [w] { return w->stop || !w->queue.empty(); });
      if (w->queue.empty()) return;  // stop requested and nothing left
      if (config_.encode_wait_us > 0 && w->queue.size() < batch && !w->stop) {
        // A bounded wait for more observations to encode together.
        w->wake.wait_for(lock, std::chrono::microseconds(config_.encode_wait_us),
                         [w, batch] { return w->stop || w->queue.size() >= batch; });
      }
      while (!w->queue.empty() && jobs.size() < batch) {
        jobs.push_back(std::move(w->queue.front()));
        w->queue.pop_front();
      }
      w->busy = true;
    }
    const int64_t start = msg::SteadyNs();
    if (jobs.size() > 1) EncodeAhead(jobs);
    for (Job& job : jobs) {
      try {
        Process(job);
      } catch (const std::exception& e) {
        // Exceptions never leave the worker (the answer itself was already published).
        spdlog::error("worker: episode {}: {}", job.episode->key.ToString(), e.what());
      } catch (...) {
        spdlog::error("worker: episode {}: unknown exception", job.episode->key.ToString());
      }
    }
    std::lock_guard<std::mutex> lock(w->mutex);
    w->busy_ns += msg::SteadyNs() - start;
  }
}

std::vector<RgbImage> RewardService::DecodeViews(const msg::Observation& obs) const {
  return DecodeObservation(
      obs, config_.views,
      ObservationLimits{config_.image_width, config_.image_height, config_.max_image_bytes});
}

void RewardService::EncodeAhead(std::vector<Job>& jobs) {
  std::vector<Job*> plain;
  std::vector<std::vector<const RgbImage*>> views;
  for (Job& job : jobs) {
    if (job.pre_status != msg::Status::kOk || job.evict || job.resume || job.plan_images ||
        job.episode->ended) {
      continue;
    }
    try {
      job.images = DecodeViews(job.observation);
    } catch (const ObservationError& e) {
      // Answered in its turn, after the checks that come before decoding.
      job.encoded = true;
      job.decode_status = e.status();
      job.decode_error = e.what();
      continue;
    }
    std::vector<const RgbImage*> ptrs;
    for (const RgbImage& im : job.images) ptrs.push_back(&im);
    views.push_back(std::move(ptrs));
    plain.push_back(&job);
  }
  if (plain.size() < 2) {
    for (Job* job : plain) job->images.clear();  // alone: encoded in its turn as before
    return;
  }
  std::vector<MultiViewLatent> latents;
  try {
    latents = encoder_.EncodeBatch(views);
  } catch (const std::exception& e) {
    // Each is then encoded alone in its turn, so the error goes to the observation it is of.
    for (Job* job : plain) job->images.clear();
    return;
  }
  for (size_t i = 0; i < plain.size(); ++i) {
    plain[i]->encoded = true;
    plain[i]->latent = std::move(latents[i]);
  }
}

void RewardService::Process(Job& job, bool from_parked) {
  Episode& ep = *job.episode;
  if (job.resume) {
    Resume(job.episode);
    return;
  }
  if (job.plan_images) {
    PublishPlan(ep, *job.plan_images, ep.plan_s);
    ep.images_pending = false;
    if (ep.close_pending && sinks_.episode_closed) sinks_.episode_closed(ep.key);
    ep.close_pending = false;
    return;
  }
  if (ep.planning) {
    // Everything of the episode waits for its plan, in order (evictions included).
    if (from_parked) {
      ep.parked.push_front(std::move(job));
      return;
    }
    if (static_cast<int>(ep.parked.size()) >= config_.max_pending_per_episode && !job.evict &&
        job.pre_status == msg::Status::kOk) {
      job = Refusal(std::move(job.episode), std::move(job.observation), msg::Status::kBusy,
                    "too many observations (" + std::to_string(config_.max_pending_per_episode) +
                        ") waiting for this episode's plan");
    }
    ep.parked.push_back(std::move(job));
    return;
  }
  if (job.evict) {
    if (!ep.ended) {
      EndEpisode(job.episode,
                 "was evicted after " + std::to_string(config_.idle_timeout_s) + " s idle");
    }
    return;
  }
  const msg::Observation& obs = job.observation;
  std::optional<msg::Reward> answer = job.pre_status != msg::Status::kOk
                                          ? Error(obs, job.pre_status, job.pre_message)
                                          : Answer(job.episode, job);
  if (!answer) {
    // It started the plan: it waits, first in line.
    if (from_parked) {
      ep.parked.push_front(std::move(job));
    } else {
      ep.parked.push_back(std::move(job));
    }
    return;
  }
  const msg::Status status = answer->status;
  Publish(std::move(*answer));
  // The last step ends the episode whatever its answer (unless it had already ended), except
  // BUSY: a refused observation was not taken, and the client may send it again.
  if (obs.last && !ep.ended && status != msg::Status::kEpisodeEnded &&
      status != msg::Status::kBusy) {
    EndEpisode(job.episode, "ended at step " + std::to_string(obs.step));
  }
}

void RewardService::Resume(const std::shared_ptr<Episode>& episode) {
  Episode& ep = *episode;
  ep.planning = false;
  if (ep.plan_result) {
    try {
      // The task's exploration term, over the whole observation's latent (all views).
      ExplorationTerm* exploration =
          ep.params.beta > 0.0 && exploration_ != nullptr
              ? exploration_->ForTask(ep.task.task_name, static_cast<int>(ep.views.names.size()) *
                                                             encoder_.latent_dim())
              : nullptr;
      ep.reward = std::make_unique<EpisodeReward>(ep.plan_result->latents, ep.views, ep.params,
                                                  exploration);
      if (store_)
        store_->Save(ep.key, SavedEpisode{ep.reward->plan(), ep.reward->m(), ep.last_step});
      ++plans_made_;
      if (ep.plan_unread) {
        ++plans_unread_;
      } else if (ep.plan_result->images.empty()) {
        ep.images_pending = true;  // the plan thread decodes them and queues the Plan
      } else {
        PublishPlan(ep, *ep.plan_result, ep.plan_s);
      }
    } catch (const std::exception& e) {
      ep.plan_error = e.what();
    }
    ep.plan_result.reset();
  }
  if (!ep.reward && !ep.parked.empty()) {
    // The plan failed: the observation that asked for it gets the error; the next one asks
    // again.
    Job first = std::move(ep.parked.front());
    ep.parked.pop_front();
    Publish(Error(first.observation, msg::Status::kPlanFailed, "no plan: " + ep.plan_error));
    if (first.observation.last && !ep.ended) {
      EndEpisode(episode, "ended at step " + std::to_string(first.observation.step));
    }
  }
  while (!ep.planning && !ep.parked.empty()) {
    Job job = std::move(ep.parked.front());
    ep.parked.pop_front();
    Process(job, /*from_parked=*/true);
  }
}

void RewardService::PlanLoop() {
  if (config_.plan_nice > 0) {
#ifdef __linux__
    // On Linux a thread's nice value is its own: PRIO_PROCESS with a thread id sets only it.
    // plan_nice is added to the process's, as `nice -n` would (19 at most).
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    errno = 0;
    const int base = getpriority(PRIO_PROCESS, tid);
    const int nice = std::min(19, (errno == 0 ? base : 0) + config_.plan_nice);
    if (setpriority(PRIO_PROCESS, tid, nice) != 0) {
      spdlog::warn("plan thread: could not set nice {} ({}); it runs at the default", nice,
                   std::strerror(errno));
    }
#else
    spdlog::warn("plan_nice is honoured only on Linux; the plan thread runs at the default");
#endif
  }
  for (;;) {
    std::vector<PlanJob> batch;
    PlanJob images;
    {
      std::unique_lock<std::mutex> lock(plan_mutex_);
      plan_wake_.wait(
          lock, [this] { return plan_stop_ || !plan_queue_.empty() || !image_queue_.empty(); });
      if (plan_queue_.empty() && image_queue_.empty()) return;
      // Plans first: an episode waits for its plan, nobody waits for the pictures.
      while (!plan_queue_.empty() && static_cast<int>(batch.size()) < config_.plan_batch) {
        batch.push_back(std::move(plan_queue_.front()));
        plan_queue_.pop_front();
      }
      if (batch.empty()) {
        images = std::move(image_queue_.front());
        image_queue_.pop_front();
      }
      ++plan_busy_;
    }
    if (!batch.empty()) {
      MakePlans(batch);
    } else {
      DecodeImages(images);
    }
    std::lock_guard<std::mutex> lock(plan_mutex_);
    --plan_busy_;
    if (plan_queue_.empty() && image_queue_.empty() && plan_busy_ == 0) plan_idle_.notify_all();
  }
}

void RewardService::MakePlans(std::vector<PlanJob>& batch) {
  std::vector<PlanRequest> requests;
  for (PlanJob& job : batch) {
    const Episode& ep = *job.episode;
    requests.push_back(PlanRequest{ep.task.task_name, ep.task.text, ep.task.overrides.seed,
                                   &job.images, &job.latent, /*with_images=*/false});
  }
  std::vector<std::optional<PlanFrames>> plans(batch.size());
  std::vector<std::string> errors(batch.size());
  std::vector<double> seconds(batch.size());
  const int64_t t0 = msg::SteadyNs();
  bool together = batch.size() > 1;
  if (together) {
    try {
      std::vector<PlanFrames> made = plans_.MakePlans(requests);
      const double s = static_cast<double>(msg::SteadyNs() - t0) * 1e-9;
      for (size_t i = 0; i < batch.size(); ++i) {
        plans[i] = std::move(made[i]);
        seconds[i] = s;  // each waited for the whole batch
      }
    } catch (...) {
      together = false;  // one at a time, so each failure goes to its own episode
    }
  }
  if (!together) {
    for (size_t i = 0; i < batch.size(); ++i) {
      const int64_t t = msg::SteadyNs();
      try {
        plans[i] = plans_.MakePlan(requests[i]);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      } catch (...) {
        errors[i] = "unknown exception";
      }
      seconds[i] = static_cast<double>(msg::SteadyNs() - t) * 1e-9;
    }
  }
  for (size_t i = 0; i < batch.size(); ++i) {
    PlanJob& job = batch[i];
    Episode& ep = *job.episode;
    ep.plan_s = seconds[i];
    std::shared_ptr<PlanFrames> for_images;
    ep.plan_unread = false;
    if (plans[i]) {
      ep.plan_unread = sinks_.plan_wanted && !sinks_.plan_wanted(ep.key.source);
      if (plans[i]->images.empty() && !ep.plan_unread) {
        for_images = std::make_shared<PlanFrames>(*plans[i]);
      }
      ep.plan_result = std::move(plans[i]);
    } else {
      ep.plan_result.reset();
      ep.plan_error = errors[i];
    }
    // The resume job is queued before this thread counts as idle, so Drain sees it, and
    // before the images' job, which the worker must take after it.
    Job resume;
    resume.episode = job.episode;
    resume.resume = true;
    Enqueue(std::move(resume));
    if (for_images) {
      job.plan = std::move(for_images);
      job.plan_s = seconds[i];
      std::lock_guard<std::mutex> lock(plan_mutex_);
      image_queue_.push_back(std::move(job));
      ++activity_;
    }
  }
  plan_wake_.notify_all();
}

void RewardService::DecodeImages(PlanJob& job) {
  const Episode& ep = *job.episode;
  const PlanRequest request{ep.task.task_name, ep.task.text, ep.task.overrides.seed,
                            &job.images,       &job.latent,  /*with_images=*/true};
  try {
    plans_.AddImages(request, job.plan.get());
  } catch (const std::exception& e) {
    // The reward does not need them: the Plan goes out with its latents' frames missing.
    spdlog::error("episode {}: plan images not decoded: {}", ep.key.ToString(), e.what());
    job.plan->images.clear();
  }
  Job publish;
  publish.episode = job.episode;
  publish.plan_images = std::move(job.plan);
  Enqueue(std::move(publish));
}

std::optional<msg::Reward> RewardService::Answer(const std::shared_ptr<Episode>& ep, Job& job) {
  const msg::Observation& obs = job.observation;
  try {
    return ComputeReward(ep, job);
  } catch (const std::exception& e) {
    return Error(obs, msg::Status::kInternal, e.what());
  } catch (...) {
    return Error(obs, msg::Status::kInternal, "unknown exception");
  }
}

std::optional<msg::Reward> RewardService::ComputeReward(const std::shared_ptr<Episode>& episode,
                                                        Job& job) {
  Episode& ep = *episode;
  const msg::Observation& obs = job.observation;
  if (ep.ended) {
    return Error(obs, msg::Status::kEpisodeEnded,
                 "episode " + ep.key.ToString() + " already ended");
  }
  if (!ep.task_error.empty()) return Error(obs, ep.task_status, ep.task_error);
  if (ep.last_step >= 0 && static_cast<int64_t>(obs.step) <= ep.last_step) {
    return Error(obs, msg::Status::kStepOutOfOrder,
                 "step " + std::to_string(obs.step) +
                     " is repeated or out of order: the last answered step was " +
                     std::to_string(ep.last_step));
  }

  // Decode and encode the views (done ahead when the worker took it in a micro-batch).
  std::vector<RgbImage> images;
  MultiViewLatent z;
  if (job.encoded) {
    if (job.decode_status != msg::Status::kOk) {
      return Error(obs, job.decode_status, job.decode_error);
    }
    // The latent stays with the job: the observation that starts the plan comes back here
    // once the plan is ready. Its images go to the plan.
    z = job.latent;
    images = std::move(job.images);
    job.images.clear();
  }
  if (!job.encoded || (images.empty() && !ep.reward)) {
    try {
      images = DecodeViews(obs);
    } catch (const ObservationError& e) {
      return Error(obs, e.status(), e.what());
    }
    if (!job.encoded) {
      std::vector<const RgbImage*> ptrs;
      for (const RgbImage& im : images) ptrs.push_back(&im);
      z = encoder_.EncodeViews(ptrs);
    }
  }

  // After a restart, the episode's saved plan and pointer (state.dir), if any.
  if (!ep.reward && store_ && !ep.restore_tried) {
    ep.restore_tried = true;
    if (std::optional<SavedEpisode> saved = store_->Load(ep.key)) {
      try {
        ExplorationTerm* exploration =
            ep.params.beta > 0.0 && exploration_ != nullptr
                ? exploration_->ForTask(ep.task.task_name, static_cast<int>(ep.views.names.size()) *
                                                               encoder_.latent_dim())
                : nullptr;
        ep.reward = std::make_unique<EpisodeReward>(std::move(saved->plan), ep.views, ep.params,
                                                    exploration);
        ep.reward->CheckLatent(z);
        ep.reward->RestorePointer(saved->m);
        spdlog::info("episode {} restored from {}: its plan, M = {} (set at step {})",
                     ep.key.ToString(), store_->dir(), ep.reward->m(), saved->last_step);
      } catch (const std::exception& e) {
        ep.reward.reset();
        spdlog::warn("episode {}: saved state not usable ({}); a new plan is made",
                     ep.key.ToString(), e.what());
      }
    }
  }
  // The first usable observation of the episode asks the plan pool for the plan and waits.
  if (!ep.reward) {
    ep.planning = true;
    ep.plan_error.clear();
    {
      std::lock_guard<std::mutex> lock(plan_mutex_);
      plan_queue_.push_back(PlanJob{episode, std::move(images), z});
      ++activity_;
    }
    plan_wake_.notify_one();
    return std::nullopt;
  }

  // The reward itself.
  std::optional<double> sparse;
  if (obs.has_sparse) sparse = obs.sparse_reward;
  RewardComponents r;
  try {
    const int m_before = ep.reward->m();
    r = ep.reward->Step(z, sparse);
    if (store_ && ep.reward->m() != m_before) {
      store_->Save(ep.key,
                   SavedEpisode{ep.reward->plan(), ep.reward->m(), static_cast<int64_t>(obs.step)});
    }
  } catch (const InvalidArgument& e) {
    return Error(obs, msg::Status::kBadValue, e.what());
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
  return out;
}

void RewardService::PublishPlan(const Episode& ep, const PlanFrames& plan, double generation_s) {
  if (!sinks_.plan) return;
  msg::Plan out;
  out.source = ep.key.source;
  out.episode = ep.key.episode;
  out.horizon = static_cast<uint32_t>(plan.latents.size());
  out.view_names = config_.views;
  for (const auto& frame : plan.images) {
    for (size_t v = 0; v < frame.size(); ++v) {
      out.frames.push_back(msg::Image{config_.views[v], static_cast<uint32_t>(frame[v].width),
                                      static_cast<uint32_t>(frame[v].height), msg::Encoding::kRgb8,
                                      frame[v].pixels});
    }
  }
  out.model_id = plan.model_id;
  out.generation_s = generation_s;
  out.stamp_ns = msg::NowNs();
  sinks_.plan(out);
}

msg::Reward RewardService::Error(const msg::Observation& obs, msg::Status status,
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
  return out;
}

void RewardService::Publish(msg::Reward reward) {
  if (reward.status == msg::Status::kOk) {
    ++rewards_ok_;
  } else {
    ++rewards_error_;
  }
  reward.stamp_ns = msg::NowNs();
  if (sinks_.reward) sinks_.reward(reward);
}

void RewardService::EndEpisode(const std::shared_ptr<Episode>& episode, const std::string& reason) {
  episode->ended = true;
  if (store_) store_->Remove(episode->key);
  episode->reward.reset();  // the plan is no longer needed
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = episodes_.find(episode->key);
    if (it != episodes_.end() && it->second == episode) episodes_.erase(it);
    episode->end_reason = reason;
    // Only the key and the reason are kept: a stub routed to the same worker.
    auto stub = std::make_shared<Episode>(episode->key, episode->created_ns, episode->worker);
    stub->ended = true;
    stub->end_reason = reason;
    if (ended_.emplace(episode->key, std::move(stub)).second) ended_order_.push_back(episode->key);
    while (static_cast<int>(ended_order_.size()) > config_.ended_memory) {
      ended_.erase(ended_order_.front());
      ended_order_.pop_front();
    }
  }
  spdlog::info("episode {} {}", episode->key.ToString(), reason);
  if (episode->images_pending) {
    episode->close_pending = true;  // closed after its Plan goes out (Process, plan_images)
  } else if (sinks_.episode_closed) {
    sinks_.episode_closed(episode->key);
  }
}

int64_t RewardService::TaskDeadline(const Episode& episode) const {
  const double wait = episode.saved ? std::max(config_.task_wait_s, config_.restart_task_wait_s)
                                    : config_.task_wait_s;
  const int64_t deadline = episode.created_ns + Seconds(wait);
  return restarted_ ? std::max(deadline, start_ns_ + Seconds(config_.restart_task_wait_s))
                    : deadline;
}

void RewardService::Tick() {
  const int64_t now = clock_();
  std::vector<Job> expired;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = episodes_.begin(); it != episodes_.end();) {
      Episode& ep = *it->second;
      if (!ep.has_task && now > TaskDeadline(ep)) {
        // No Task in time: answer what was held, forget the episode (a later Task restarts it).
        for (Job& job : ep.pending) expired.push_back(std::move(job));
        it = episodes_.erase(it);
        continue;
      }
      if (ep.has_task && !ep.evicting && now - ep.last_seen_ns > Seconds(config_.idle_timeout_s)) {
        // Idle: its worker ends it, after anything still queued for it.
        ep.evicting = true;
        Enqueue(Job{it->second, {}, msg::Status::kOk, {}, true});
      }
      ++it;
    }
  }
  for (Job& job : expired) {
    if (job.pre_status != msg::Status::kOk) {
      Publish(Error(job.observation, job.pre_status, job.pre_message));
      continue;
    }
    Publish(Error(
        job.observation, msg::Status::kUnknownEpisode,
        "unknown episode " + job.episode->key.ToString() + ": no Task arrived within " +
            std::to_string(
                static_cast<double>(TaskDeadline(*job.episode) - job.episode->created_ns) * 1e-9) +
            " s"));
  }
}

void RewardService::Drain() {
  // Workers and the plan pool feed each other (a plan's resume job goes back to a worker), so
  // wait until one pass finds both quiet and no job was handed out during the pass. (Checking
  // the two in turn is not enough: a worker can queue a plan and go idle between the checks.)
  for (;;) {
    const uint64_t before = activity_.load();
    for (auto& w : workers_) {
      std::unique_lock<std::mutex> lock(w->mutex);
      w->idle.wait(lock, [&w] { return w->queue.empty() && !w->busy; });
    }
    {
      std::unique_lock<std::mutex> lock(plan_mutex_);
      plan_idle_.wait(
          lock, [this] { return plan_queue_.empty() && image_queue_.empty() && plan_busy_ == 0; });
    }
    bool quiet = true;
    for (auto& w : workers_) {
      std::lock_guard<std::mutex> lock(w->mutex);
      quiet = quiet && w->queue.empty() && !w->busy;
    }
    if (quiet && activity_.load() == before) return;
  }
}

void RewardService::Shutdown() {
  std::vector<Job> held;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = episodes_.begin(); it != episodes_.end();) {
      if (!it->second->has_task) {
        for (Job& job : it->second->pending) held.push_back(std::move(job));
        it = episodes_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (Job& job : held) {
    Publish(Error(job.observation, msg::Status::kUnknownEpisode,
                  "server stopping: no Task arrived for episode " + job.episode->key.ToString()));
  }
  Drain();
}

ServiceStats RewardService::stats() {
  ServiceStats s;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s.worker_episodes = EpisodesPerWorker();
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
  const int64_t now = msg::SteadyNs();
  const int64_t span = now - last_stats_ns_;
  if (span > 0) {
    s.load = static_cast<double>(busy - last_busy_ns_) /
             (static_cast<double>(span) * static_cast<double>(workers_.size()));
  }
  last_stats_ns_ = now;
  last_busy_ns_ = busy;
  s.workers = static_cast<uint32_t>(workers_.size());
  {
    std::lock_guard<std::mutex> lock(plan_mutex_);
    s.plans_pending = static_cast<uint32_t>(plan_queue_.size()) + static_cast<uint32_t>(plan_busy_);
  }
  s.rewards_ok = rewards_ok_;
  s.rewards_error = rewards_error_;
  s.plans = plans_made_;
  s.plans_unread = plans_unread_;
  return s;
}

}  // namespace tevir
