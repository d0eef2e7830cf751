#include "clients/bag/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "base/check.h"
#include "idl/raw_topic.h"

namespace tevir::bag {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// The answer to one observation of an attempt, from a client's thread.
struct Event {
  size_t lane = 0;
  uint64_t attempt = 0;
  size_t index = 0;
  clients::RewardResult result;
  int64_t received_ns = 0;
};

class EventQueue {
 public:
  void Push(Event e) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      events_.push_back(std::move(e));
    }
    wake_.notify_one();
  }
  std::deque<Event> Wait(milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    wake_.wait_for(lock, timeout, [this] { return !events_.empty(); });
    std::deque<Event> out;
    out.swap(events_);
    return out;
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Event> events_;
};

// One episode on a lane: its observations and the current attempt.
struct Job {
  size_t index = 0;
  clients::EpisodeSpec spec;
  std::vector<msg::Observation> observations;
  uint64_t attempt = 0;  // unique over the run
  uint64_t episode = 0;  // the attempt's episode of the lane's source
  int window = 1;
  size_t next = 0;
  size_t in_flight = 0;
  std::vector<std::optional<msg::Reward>> answers;
  std::vector<bool> refused;  // BUSY, or a write that timed out: to send again
  std::vector<int64_t> sent_ns, received_ns;
  bool hold = false;  // send nothing until the window drains
  bool timed_out = false;
  int64_t lost_at_ns = 0;
  Clock::time_point resume_at{};
  milliseconds backoff{50};
  int plans = 0;
  Clock::time_point complete_since{};
  ScoredEpisode scored;
};

struct Lane {
  std::unique_ptr<clients::RewardClient> client;
  std::optional<Job> job;
};

}  // namespace

struct ClosedLoop::Impl {
  Impl(const dds::Participant& p, ClosedLoopOptions o, std::function<void()> w)
      : participant(p), options(std::move(o)), while_waiting(std::move(w)) {}

  const dds::Participant& participant;
  ClosedLoopOptions options;
  std::function<void()> while_waiting;
  EventQueue events;  // before the lanes: their clients' threads push into it until they end
  std::vector<Lane> lanes;
  std::optional<msg::ServerStatus> status;
  ClosedLoopStats stats;
  uint64_t attempts = 0;
  int64_t first_send_ns = 0, last_answer_ns = 0;
  int64_t done_answers = 0;

  void StartAttempt(Lane& lane, int window) {
    Job& job = *lane.job;
    job.attempt = ++attempts;
    job.episode = lane.client->StartEpisode(job.spec);
    job.window = window;
    job.next = 0;
    job.in_flight = 0;
    job.answers.assign(job.observations.size(), std::nullopt);
    job.refused.assign(job.observations.size(), false);
    job.sent_ns.assign(job.observations.size(), 0);
    job.received_ns.assign(job.observations.size(), 0);
    job.hold = false;
    job.timed_out = false;
    job.scored.plan.reset();
    job.plans = 0;
    job.complete_since = {};
    if (++job.scored.attempts > 1) ++stats.restarts;
  }

  void Restart(Lane& lane, int window) {
    lane.client->EndEpisode(lane.job->episode);
    StartAttempt(lane, window);
  }

  void Pump(size_t k, milliseconds timeout) {
    Lane& lane = lanes[k];
    Job& job = *lane.job;
    if (job.hold || Clock::now() < job.resume_at) return;
    while (job.in_flight < static_cast<size_t>(job.window) && job.next < job.observations.size()) {
      const size_t i = job.next++;
      msg::Observation& o = job.observations[i];
      o.episode = job.episode;
      job.sent_ns[i] = msg::SteadyNs();
      if (first_send_ns == 0) first_send_ns = job.sent_ns[i];
      const uint64_t attempt = job.attempt;
      try {
        lane.client->Send(o, timeout, [this, k, attempt, i](const clients::RewardResult& r) {
          events.Push(Event{k, attempt, i, r, msg::SteadyNs()});
        });
      } catch (const std::exception&) {
        // The write timed out: a lost server's reader stays matched (and full) until its lease
        // ends. Nothing was sent, so this observation goes again, in order, after a pause.
        job.refused[i] = true;
        job.hold = true;
        ++stats.write_retries;
        return;
      }
      ++job.in_flight;
    }
  }

  void Answer(Event& e) {
    Lane& lane = lanes[e.lane];
    if (!lane.job || lane.job->attempt != e.attempt) return;  // a superseded attempt
    Job& job = *lane.job;
    --job.in_flight;
    job.received_ns[e.index] = e.received_ns;
    last_answer_ns = std::max(last_answer_ns, e.received_ns);
    if (e.result.reward) {
      job.answers[e.index] = *e.result.reward;
      job.backoff = milliseconds(50);
      return;
    }
    try {
      std::rethrow_exception(e.result.error);
    } catch (const clients::StatusError& err) {
      if (err.status() == msg::Status::kBusy) {
        job.refused[e.index] = true;
        job.hold = true;
        ++job.scored.busy_retries;
        ++stats.busy_retries;
        return;
      }
      // A final answer other than OK, kept as the server gave it.
      msg::Reward r;
      r.source = lane.client->source();
      r.episode = job.episode;
      r.step = job.observations[e.index].step;
      r.status = err.status();
      r.message = err.peer_message();
      r.obs_stamp_ns = job.observations[e.index].stamp_ns;
      r.stamp_ns = msg::NowNs();
      job.answers[e.index] = r;
    } catch (const clients::TimeoutError&) {
      if (!job.timed_out) {
        job.timed_out = true;
        job.lost_at_ns = msg::NowNs();
      }
      job.hold = true;
    }
  }

  // A drained window after a BUSY or a timeout: send again, or start the episode again.
  void Decide(Lane& lane, const std::atomic<bool>* stop) {
    Job& job = *lane.job;
    if (job.timed_out) {
      ++job.scored.timeouts;
      Wait(job.lost_at_ns, stop);
      Restart(lane, job.window);
      return;
    }
    size_t first = job.refused.size();
    for (size_t i = 0; i < job.refused.size() && first == job.refused.size(); ++i)
      if (job.refused[i]) first = i;
    bool later_answered = false;
    for (size_t i = first + 1; i < job.answers.size(); ++i)
      later_answered = later_answered || job.answers[i].has_value();
    const milliseconds pause = job.backoff;
    job.backoff = std::min(job.backoff * 2, milliseconds(2000));
    if (!later_answered) {
      // Nothing after the first refused step was taken: send again from there, in order.
      std::fill(job.refused.begin(), job.refused.end(), false);
      job.next = first;
      job.hold = false;
    } else {
      // A later step was answered past a refused one: the server's progress state skipped a
      // step. Start again, one observation at a time (then a BUSY can only repeat).
      Restart(lane, 1);
    }
    job.resume_at = Clock::now() + pause;
  }

  msg::ServerStatus Wait(int64_t after_ns, const std::atomic<bool>* stop) {
    const auto deadline =
        Clock::now() + milliseconds(static_cast<int64_t>(options.server_wait_s * 1000));
    for (;;) {
      if (while_waiting) while_waiting();
      const auto s = lanes[0].client->LatestServerStatus();
      if (s && s->stamp_ns > after_ns) {
        status = *s;
        return *s;
      }
      if (stop != nullptr && stop->load())
        throw StoppedError("stopped while waiting for a reward server");
      if (Clock::now() > deadline) {
        const dds::DdsConfig& c = participant.config();
        throw std::runtime_error("no reward server heartbeat for " +
                                 std::to_string(options.server_wait_s) + " s on domain " +
                                 std::to_string(c.domain_id) + " (tag '" + c.tag + "')");
      }
      std::this_thread::sleep_for(milliseconds(50));
    }
  }

  void Update() {
    int64_t answered = done_answers;
    for (const Lane& l : lanes) {
      if (!l.job) continue;
      for (const auto& a : l.job->answers) answered += a.has_value() ? 1 : 0;
    }
    stats.answered = answered;
    stats.seconds =
        static_cast<double>(std::max<int64_t>(last_answer_ns - first_send_ns, 0)) * 1e-9;
    stats.observations_per_s =
        stats.seconds > 0 ? static_cast<double>(answered) / stats.seconds : 0.0;
  }
};

ClosedLoop::ClosedLoop(const dds::Participant& participant, ClosedLoopOptions options,
                       std::function<void()> while_waiting)
    : impl_(std::make_unique<Impl>(participant, std::move(options), std::move(while_waiting))) {
  const ClosedLoopOptions& o = impl_->options;
  TEVIR_THROW_UNLESS(o.window >= 1, "the window must be at least 1, got ", o.window);
  TEVIR_THROW_UNLESS(o.parallel >= 0, "parallel must be >= 0, got ", o.parallel);
  TEVIR_THROW_UNLESS(o.timeout_s > 0, "the timeout must be positive");
  TEVIR_THROW_UNLESS(!o.source_prefix.empty(), "the lanes need a source prefix");
  impl_->lanes.push_back(
      Lane{std::make_unique<clients::RewardClient>(participant, o.source_prefix + "-0"), {}});
}

ClosedLoop::~ClosedLoop() {
  impl_->lanes.clear();  // the clients stop before the queue they report to
}

msg::ServerStatus ClosedLoop::WaitForServer(int64_t after_ns, const std::atomic<bool>* stop) {
  return impl_->Wait(after_ns, stop);
}

const ClosedLoopStats& ClosedLoop::stats() const { return impl_->stats; }

bool ClosedLoop::Run(std::vector<ScoreEpisode> episodes,
                     const std::function<void(size_t, ScoredEpisode&&)>& done,
                     const std::function<void(const ClosedLoopStats&)>& progress,
                     const std::atomic<bool>* stop) {
  Impl& d = *impl_;
  TEVIR_THROW_UNLESS(d.status.has_value(), "ClosedLoop::Run needs a server heartbeat first");
  if (episodes.empty()) return true;
  int parallel = d.options.parallel > 0 ? d.options.parallel
                                        : std::max(1, static_cast<int>(d.status->workers));
  parallel = std::min<int>(parallel, static_cast<int>(episodes.size()));
  d.stats.parallel = parallel;
  while (static_cast<int>(d.lanes.size()) < parallel) {
    d.lanes.push_back(
        Lane{std::make_unique<clients::RewardClient>(
                 d.participant, d.options.source_prefix + "-" + std::to_string(d.lanes.size())),
             {}});
  }
  std::map<std::string, size_t> lane_of_source;
  for (size_t k = 0; k < d.lanes.size(); ++k) lane_of_source[d.lanes[k].client->source()] = k;
  dds::RawReader plans(d.participant, dds::TopicKind::kPlan,
                       d.participant.PartitionsMatching(d.options.source_prefix + "-*"));
  const dds::CdrCodec plan_codec(d.participant, dds::TopicKind::kPlan);
  const milliseconds timeout(static_cast<int64_t>(d.options.timeout_s * 1000));

  size_t next_episode = 0;
  auto assign = [&](size_t k) {
    Lane& lane = d.lanes[k];
    if (lane.job || next_episode >= episodes.size()) return;
    const size_t i = next_episode++;
    Job job;
    job.index = i;
    job.spec = episodes[i].spec;
    job.observations = episodes[i].load();
    TEVIR_THROW_UNLESS(!job.observations.empty(), "episode ", i, " has no observations");
    for (msg::Observation& o : job.observations) o.source = lane.client->source();
    lane.job = std::move(job);
    d.StartAttempt(lane, d.options.window);
  };
  auto finish = [&](size_t k) {
    Lane& lane = d.lanes[k];
    Job& job = *lane.job;
    ScoredEpisode scored = std::move(job.scored);
    for (auto& a : job.answers) scored.answers.push_back(std::move(*a));
    scored.sent_ns = std::move(job.sent_ns);
    scored.received_ns = std::move(job.received_ns);
    lane.client->EndEpisode(job.episode);
    const size_t index = job.index;
    d.done_answers += static_cast<int64_t>(scored.answers.size());
    ++d.stats.episodes_done;
    lane.job.reset();
    done(index, std::move(scored));
  };

  for (size_t k = 0; k < d.lanes.size(); ++k) {
    assign(k);
    if (d.lanes[k].job) d.Pump(k, timeout);
  }
  auto last_progress = Clock::now();
  bool finished = false;
  for (;;) {
    if (stop != nullptr && stop->load()) break;
    bool active = false;
    for (const Lane& l : d.lanes) active = active || l.job.has_value();
    if (!active) {
      finished = true;
      break;
    }
    for (Event& e : d.events.Wait(milliseconds(20))) d.Answer(e);

    // Plans: the first of an attempt is kept; a second means a server built a new one
    // mid-episode (a restart or a reshard), so the attempt's later rewards used another plan.
    std::vector<dds::RawSample> samples;
    plans.Take(&samples);
    for (const dds::RawSample& s : samples) {
      if (s.disposed) continue;
      const auto it = lane_of_source.find(s.source);
      if (it == lane_of_source.end()) continue;
      Lane& lane = d.lanes[it->second];
      if (!lane.job || lane.job->episode != s.episode) continue;
      Job& job = *lane.job;
      if (++job.plans == 1) {
        job.scored.plan = plan_codec.Decode<msg::Plan>(s.cdr);
        job.scored.plan_received_ns = msg::SteadyNs();
      } else {
        ++job.scored.plan_changes;
        d.Restart(lane, job.window);  // the attempt's answers still to come are ignored
      }
    }

    for (size_t k = 0; k < d.lanes.size(); ++k) {
      Lane& lane = d.lanes[k];
      if (!lane.job) continue;
      Job& job = *lane.job;
      if (job.hold && job.in_flight == 0) {
        try {
          d.Decide(lane, stop);
        } catch (const StoppedError&) {
          break;  // the stop flag ends the run below
        }
      }
      if (!job.hold && job.in_flight == 0 && job.next == job.observations.size()) {
        bool any_ok = false;
        for (const auto& a : job.answers) any_ok = any_ok || a->status == msg::Status::kOk;
        if (job.complete_since == Clock::time_point{}) job.complete_since = Clock::now();
        // An episode with OK answers had a plan: its sample gets the answer timeout to arrive.
        if (!any_ok || job.scored.plan || Clock::now() - job.complete_since > timeout) {
          finish(k);
          assign(k);
        }
      }
      if (lane.job) d.Pump(k, timeout);
    }

    if (progress && Clock::now() - last_progress > milliseconds(500)) {
      d.Update();
      progress(d.stats);
      last_progress = Clock::now();
    }
  }
  for (Lane& l : d.lanes) {
    if (l.job) l.client->EndEpisode(l.job->episode);
    l.job.reset();  // an interrupted attempt's answers are not reported
  }
  d.Update();
  return finished;
}

}  // namespace tevir::bag
