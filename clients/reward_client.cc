#include "clients/reward_client.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "idl/dds_error.h"

namespace tevir::clients {
namespace {

using Key = std::tuple<std::string, uint64_t, uint32_t>;  // source, episode, step
using Clock = std::chrono::steady_clock;

constexpr size_t kMaxEarlyRewards = 4096;
constexpr auto kEarlyRewardLife = std::chrono::seconds(60);
// A client made with Plans::kRead reads every source's Plans (WaitForPlan may watch any source),
// and a plan of 8 frames x 3 views of 64x64 is 288 KiB: 256 kept plans made each soak worker
// 90 MB.
constexpr size_t kMaxPlans = 32;
constexpr auto kStatusFresh = std::chrono::seconds(3);
constexpr int64_t kWakeToken = 1;
constexpr int64_t kDataToken = 2;

std::string Describe(const Key& k) {
  return "'" + std::get<0>(k) + "' episode " + std::to_string(std::get<1>(k)) + " step " +
         std::to_string(std::get<2>(k));
}

// A user callback must not take the client's thread down.
void Call(const std::function<void(const RewardResult&)>& callback, const RewardResult& result) {
  try {
    callback(result);
  } catch (const std::exception& e) {
    spdlog::error("RewardClient: a reward callback threw: {}", e.what());
  } catch (...) {
    spdlog::error("RewardClient: a reward callback threw");
  }
}

// The callback that completes `promise` with an outcome (the future side of Send and Expect).
std::function<void(const RewardResult&)> Fulfil(
    std::shared_ptr<std::promise<msg::Reward>> promise) {
  return [promise = std::move(promise)](const RewardResult& r) {
    if (r.error) {
      promise->set_exception(r.error);
    } else {
      promise->set_value(*r.reward);
    }
  };
}

RewardResult Outcome(const msg::Reward& r) {
  RewardResult out;
  if (r.status == msg::Status::kOk) {
    out.reward = r;
  } else {
    out.error = std::make_exception_ptr(
        StatusError(r.status, r.message,
                    std::string("tevir-server answered ") + msg::StatusName(r.status) + " for " +
                        Describe({r.source, r.episode, r.step}) + ": " + r.message));
  }
  return out;
}

}  // namespace

const msg::Reward& RewardResult::get() const {
  if (error) std::rethrow_exception(error);
  return *reward;
}

struct RewardClient::Impl {
  using Callback = std::function<void(const RewardResult&)>;
  struct Pending {
    Clock::time_point deadline;
    Callback callback;
    uint64_t id = 0;
    std::shared_ptr<const msg::Observation> observation;  // to resend; null for Expect by key
    int64_t sent_ns = 0;                                  // system clock
    Clock::time_point sent_at;                            // for the resend after a delay
    bool resent_late = false;                             // sent again after resend_after
  };

  Impl(const dds::Participant& p, std::string src, uint64_t first_episode,
       const std::vector<std::string>& watch, RewardClient::Plans plans)
      : source(CheckSource(std::move(src))),
        task_writer(p, dds::kTaskTopic, dds::QosProfile::kTask, p.PartitionsOf(source)),
        obs_writer(p, dds::kObservationTopic, dds::QosProfile::kObservation,
                   p.PartitionsOf(source)),
        reward_reader(p, dds::kRewardTopic, dds::QosProfile::kReward, ReadPartitions(p, watch)),
        status_reader(p, dds::kServerStatusTopic, dds::QosProfile::kStatus),
        wake(p),
        waitset(p) {
    episode = first_episode > 0 ? first_episode - 1 : static_cast<uint64_t>(msg::NowNs() / 1000);
    waitset.Attach(reward_reader.read_condition(), kDataToken);
    if (plans == RewardClient::Plans::kRead) {
      plan_reader.emplace(p, dds::kPlanTopic, dds::QosProfile::kPlan, ReadPartitions(p, watch));
      waitset.Attach(plan_reader->read_condition(), kDataToken);
    }
    waitset.Attach(status_reader.read_condition(), kDataToken);
    waitset.Attach(wake.handle(), kWakeToken);
    thread = std::thread([this] { Loop(); });
  }

  static std::string CheckSource(std::string s) {
    TEVIR_THROW_UNLESS(!s.empty(), "a RewardClient needs a non-empty source name");
    return s;
  }

  // The partitions of the Reward and Plan readers: this source's and the watched ones.
  std::vector<std::string> ReadPartitions(const dds::Participant& p,
                                          const std::vector<std::string>& watch) const {
    std::vector<std::string> out = p.PartitionsOf(source);
    for (const std::string& w : watch) {
      for (std::string& part : p.PartitionsMatching(w)) out.push_back(std::move(part));
    }
    return out;
  }

  ~Impl() {
    stop = true;
    wake.Trigger();
    thread.join();
    // Whatever is still pending ends now, with a timeout: no future is left without a value.
    std::multimap<Key, Pending> left;
    {
      std::lock_guard<std::mutex> lock(mutex);
      left.swap(pending);
    }
    for (auto& [key, p] : left) {
      RewardResult r;
      r.error = std::make_exception_ptr(TimeoutError(
          "the RewardClient was destroyed before the Reward of " + Describe(key) + " arrived"));
      Call(p.callback, r);
    }
  }

  // Registers a request; returns false when its Reward had already arrived (then `callback`
  // has been called). `id` identifies the request for Withdraw.
  bool Register(const Key& key, std::chrono::milliseconds timeout, Callback callback, uint64_t* id,
                std::shared_ptr<const msg::Observation> observation = nullptr) {
    std::optional<msg::Reward> early;
    {
      std::lock_guard<std::mutex> lock(mutex);
      auto it = early_rewards.find(key);
      if (it != early_rewards.end()) {
        early = it->second.first;
        early_rewards.erase(it);
      } else {
        *id = ++next_id;
        const Clock::time_point now = Clock::now();
        pending.emplace(key, Pending{now + timeout, std::move(callback), *id,
                                     std::move(observation), msg::NowNs(), now, false});
      }
    }
    if (early) {
      Call(callback, Outcome(*early));
      return false;
    }
    wake.Trigger();  // the loop's next deadline may now be sooner
    return true;
  }

  // Removes a request that is still pending (its Observation could not be written).
  void Withdraw(const Key& key, uint64_t id) {
    std::lock_guard<std::mutex> lock(mutex);
    auto [first, last] = pending.equal_range(key);
    for (auto it = first; it != last; ++it) {
      if (it->second.id == id) {
        pending.erase(it);
        return;
      }
    }
  }

  void Loop() {
    std::vector<msg::Reward> rewards;
    std::vector<msg::Plan> plans;
    std::vector<msg::ServerStatus> statuses;
    while (!stop) {
      rewards.clear();
      plans.clear();
      statuses.clear();
      try {
        waitset.Wait(std::chrono::milliseconds(20));
        wake.Reset();
        reward_reader.Take(&rewards, 1024);
        if (plan_reader) plan_reader->Take(&plans, 64);
        status_reader.Take(&statuses, 64);
      } catch (const std::exception& e) {
        // Deadlines are still kept below; DDS errors here are not expected to last.
        spdlog::error("RewardClient: taking from DDS failed: {}", e.what());
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      std::vector<std::pair<Callback, RewardResult>> due;
      const Clock::time_point now = Clock::now();
      long long late_after_ms = 0;
      {
        std::lock_guard<std::mutex> lock(mutex);
        for (const msg::Reward& r : rewards) {
          const Key key{r.source, r.episode, r.step};
          auto [first, last] = pending.equal_range(key);
          if (first == last) {
            // Not asked for yet (Expect may come after the Reward): keep it a while.
            if (early_rewards.emplace(key, std::make_pair(r, now)).second) {
              early_order.emplace_back(key, now);
            }
            continue;
          }
          // One Reward answers one request: a step sent twice gets its two answers in order.
          due.emplace_back(std::move(first->second.callback), Outcome(r));
          pending.erase(first);
        }
        // Unanswered for resend_after while a server is heard: the server may never have had
        // it (its publisher died before a lost packet was repeated). Sent once more; the
        // server answers each step once.
        const bool server_heard = status && now - status_seen <= kStatusFresh;
        late_after_ms = resend_after.count();
        for (auto& [key, p] : pending) {
          if (server_heard && p.observation && !p.resent_late && now - p.sent_at >= resend_after) {
            p.resent_late = true;
            late.push_back(p.observation);
          }
        }
        for (auto it = pending.begin(); it != pending.end();) {
          if (it->second.deadline <= now) {
            RewardResult r;
            r.error = std::make_exception_ptr(TimeoutError(
                "no Reward for " + Describe(it->first) +
                " within the timeout (is tevir-server running on this domain and tag?)"));
            due.emplace_back(std::move(it->second.callback), r);
            it = pending.erase(it);
          } else {
            ++it;
          }
        }
        while (!early_order.empty() && (early_order.size() > kMaxEarlyRewards ||
                                        now - early_order.front().second > kEarlyRewardLife)) {
          auto it = early_rewards.find(early_order.front().first);
          if (it != early_rewards.end() && it->second.second == early_order.front().second) {
            early_rewards.erase(it);
          }
          early_order.pop_front();
        }
        for (msg::Plan& p : plans) {
          const std::pair<std::string, uint64_t> key{p.source, p.episode};
          if (latest_plans.count(key) == 0) plan_order.push_back(key);
          latest_plans[key] = std::move(p);
          while (latest_plans.size() > kMaxPlans) {
            latest_plans.erase(plan_order.front());
            plan_order.pop_front();
          }
        }
        for (msg::ServerStatus& s : statuses) {
          // A server instance is known by its id and start time. A restarted one, or a new one
          // after none was heard for kStatusFresh, never saw what was sent before it started:
          // those observations are sent again (the server answers each step once).
          const int64_t start = s.stamp_ns - static_cast<int64_t>(s.uptime_s * 1e9);
          auto known = server_starts.find(s.server_id);
          const bool restarted =
              known != server_starts.end() && start - known->second > 500'000'000;
          const bool replaced =
              known == server_starts.end() && (!status || now - status_seen > kStatusFresh);
          if (known == server_starts.end() || restarted) server_starts[s.server_id] = start;
          if (restarted || replaced) {
            // Everything sent before its first heartbeat reached us: its readers may have
            // matched ours only now (a copy it did get is answered STEP_OUT_OF_ORDER, and the
            // request keeps the first answer).
            const int64_t cutoff = msg::NowNs();
            for (const auto& [key, p] : pending) {
              if (p.observation && p.sent_ns < cutoff) resend.push_back(p.observation);
            }
          }
          status = std::move(s);
          status_seen = now;
        }
      }
      if (!plans.empty() || !statuses.empty()) changed.notify_all();
      for (auto& [callback, result] : due) Call(callback, result);
      if (!late.empty()) {
        spdlog::info("RewardClient '{}': {} observations unanswered after {} ms; sent again",
                     source, late.size(), late_after_ms);
        WriteAll(&late);
      }
      if (!resend.empty()) {
        spdlog::info(
            "RewardClient '{}': a new server is up; sending {} unanswered observations "
            "again",
            source, resend.size());
        WriteAll(&resend);
      }
      RetryBlocked(now);
    }
  }

  // Writes one observation; false when a matched reader did not acknowledge it within the
  // max-blocking time (the caller keeps it in `blocked`). Any other error is thrown.
  bool TryWrite(const msg::Observation& o) {
    try {
      obs_writer.Write(o);
      return true;
    } catch (const dds::DdsError& e) {
      if (!e.timed_out()) throw;
      spdlog::debug("RewardClient '{}': step {} of episode {} not taken in time: {}", source,
                    o.step, o.episode, e.what());
      return false;
    }
  }

  // Writes the observations again and empties the list (Loop only).
  void WriteAll(std::vector<std::shared_ptr<const msg::Observation>>* observations) {
    for (const auto& o : *observations) {
      try {
        if (TryWrite(*o)) continue;
        spdlog::warn("RewardClient '{}': resend of step {} of episode {} timed out; kept", source,
                     o->step, o->episode);
        std::lock_guard<std::mutex> lock(mutex);
        blocked.push_back(o);
      } catch (const std::exception& e) {
        spdlog::warn("RewardClient '{}': resend failed: {}", source, e.what());
      }
    }
    observations->clear();
  }

  // Writes that timed out (a reader that did not acknowledge, such as a killed server's before
  // its lease ran out) are tried again once a second while their requests are pending, oldest
  // first; a round stops at the first that times out again, so the loop waits at most one
  // max-blocking time a round (Loop only).
  void RetryBlocked(Clock::time_point now) {
    if (now < blocked_retry_at) return;
    blocked_retry_at = now + std::chrono::seconds(1);
    std::vector<std::shared_ptr<const msg::Observation>> todo;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (auto& o : blocked) {
        if (pending.count(Key{o->source, o->episode, o->step}) > 0) todo.push_back(std::move(o));
      }
      blocked.clear();
    }
    for (size_t i = 0; i < todo.size(); ++i) {
      try {
        if (TryWrite(*todo[i])) continue;
        std::lock_guard<std::mutex> lock(mutex);
        blocked.insert(blocked.begin(), todo.begin() + static_cast<std::ptrdiff_t>(i), todo.end());
        return;
      } catch (const dds::DdsError& e) {
        spdlog::warn("RewardClient '{}': sending again failed: {}", source, e.what());
      }
    }
  }

  std::string source;
  dds::Writer<msg::Task> task_writer;
  dds::Writer<msg::Observation> obs_writer;
  dds::Reader<msg::Reward> reward_reader;
  std::optional<dds::Reader<msg::Plan>> plan_reader;  // with Plans::kRead only
  dds::Reader<msg::ServerStatus> status_reader;
  dds::GuardCondition wake;
  dds::WaitSet waitset;

  mutable std::mutex mutex;
  std::condition_variable changed;
  std::multimap<Key, Pending> pending;
  std::map<Key, std::pair<msg::Reward, Clock::time_point>> early_rewards;
  std::deque<std::pair<Key, Clock::time_point>> early_order;
  std::map<std::pair<std::string, uint64_t>, msg::Plan> latest_plans;
  std::deque<std::pair<std::string, uint64_t>> plan_order;
  std::optional<msg::ServerStatus> status;
  Clock::time_point status_seen;
  std::map<std::string, int64_t> server_starts;  // server id -> start (system ns); Loop only
  std::vector<std::shared_ptr<const msg::Observation>> resend;   // Loop only
  std::vector<std::shared_ptr<const msg::Observation>> late;     // Loop only
  std::vector<std::shared_ptr<const msg::Observation>> blocked;  // under mutex: writes timed out
  Clock::time_point blocked_retry_at;                            // Loop only
  std::chrono::milliseconds resend_after{10000};                 // under mutex
  std::mutex task_mutex;  // serialises episode numbering and Task writes
  uint64_t episode = 0;   // the last episode started (first_episode - 1 before any)
  uint64_t next_id = 0;
  std::optional<msg::Task> task;
  std::atomic<bool> stop{false};
  std::thread thread;
};

RewardClient::RewardClient(const dds::Participant& participant, std::string source,
                           uint64_t first_episode, const std::vector<std::string>& watch,
                           Plans plans)
    : impl_(std::make_unique<Impl>(participant, std::move(source), first_episode, watch, plans)) {}

RewardClient::~RewardClient() = default;

const std::string& RewardClient::source() const { return impl_->source; }

msg::ServerStatus RewardClient::WaitForServer(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  const Clock::time_point asked = Clock::now();
  const bool seen = impl_->changed.wait_for(
      lock, timeout, [&] { return impl_->status && impl_->status_seen >= asked - kStatusFresh; });
  if (!seen) {
    throw TimeoutError("no tevir-server heartbeat within " + std::to_string(timeout.count()) +
                       " ms (is a server running on this domain and tag?)");
  }
  return *impl_->status;
}

std::optional<msg::ServerStatus> RewardClient::LatestServerStatus() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->status || Clock::now() - impl_->status_seen > kStatusFresh) return std::nullopt;
  return impl_->status;
}

uint64_t RewardClient::StartEpisode(const EpisodeSpec& spec) {
  TEVIR_THROW_UNLESS(!spec.task_name.empty(), "an episode needs a task name");
  TEVIR_THROW_UNLESS(!spec.text.empty(), "an episode needs an instruction text");
  std::lock_guard<std::mutex> lock(impl_->task_mutex);
  if (impl_->task) impl_->task_writer.Dispose(*impl_->task);
  msg::Task task;
  task.source = impl_->source;
  task.episode = ++impl_->episode;
  task.task_name = spec.task_name;
  task.text = spec.text;
  task.overrides = spec.overrides;
  task.stamp_ns = msg::NowNs();
  impl_->task_writer.Write(task);
  impl_->task = task;
  return task.episode;
}

void RewardClient::SetResendAfter(std::chrono::milliseconds delay) {
  TEVIR_THROW_UNLESS(delay.count() > 0, "the resend delay must be > 0 ms");
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->resend_after = delay;
}

void RewardClient::EndEpisode(uint64_t episode) {
  std::lock_guard<std::mutex> lock(impl_->task_mutex);
  if (impl_->task && impl_->task->episode == episode) {
    impl_->task_writer.Dispose(*impl_->task);
    impl_->task.reset();
  }
}

void RewardClient::Send(const msg::Observation& obs, std::chrono::milliseconds timeout,
                        std::function<void(const RewardResult&)> callback) {
  TEVIR_THROW_UNLESS(obs.source == impl_->source, "observation of source '", obs.source,
                     "' sent by the client of '", impl_->source, "'");
  const Key key{obs.source, obs.episode, obs.step};
  uint64_t id = 0;
  auto copy = std::make_shared<const msg::Observation>(obs);  // kept to resend to a new server
  if (!impl_->Register(key, timeout, std::move(callback), &id, copy)) return;  // answered already
  try {
    if (!impl_->TryWrite(obs)) {
      // A matched reader did not acknowledge within the max-blocking time: most often a server
      // killed a moment ago, whose reader stays matched until its lease runs out. The request
      // stays registered, so it is sent again when a new server appears or after resend_after,
      // and ends in a TimeoutError if nothing answers in time.
      spdlog::warn(
          "RewardClient '{}': step {} of episode {} not taken by the readers in time; kept to "
          "send again",
          impl_->source, obs.step, obs.episode);
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->blocked.push_back(copy);
    }
  } catch (...) {
    impl_->Withdraw(key, id);  // one outcome: the exception
    throw;
  }
}

std::future<msg::Reward> RewardClient::Send(const msg::Observation& obs,
                                            std::chrono::milliseconds timeout) {
  auto promise = std::make_shared<std::promise<msg::Reward>>();
  Send(obs, timeout, Fulfil(promise));
  return promise->get_future();
}

msg::Reward RewardClient::Score(const msg::Observation& obs, std::chrono::milliseconds timeout) {
  return Send(obs, timeout).get();
}

void RewardClient::Expect(const std::string& source, uint64_t episode, uint32_t step,
                          std::chrono::milliseconds timeout,
                          std::function<void(const RewardResult&)> callback) {
  uint64_t id = 0;
  impl_->Register({source, episode, step}, timeout, std::move(callback), &id);
}

void RewardClient::Expect(const msg::Observation& obs, std::chrono::milliseconds timeout,
                          std::function<void(const RewardResult&)> callback) {
  uint64_t id = 0;
  impl_->Register({obs.source, obs.episode, obs.step}, timeout, std::move(callback), &id,
                  std::make_shared<const msg::Observation>(obs));
}

std::future<msg::Reward> RewardClient::Expect(const std::string& source, uint64_t episode,
                                              uint32_t step, std::chrono::milliseconds timeout) {
  auto promise = std::make_shared<std::promise<msg::Reward>>();
  Expect(source, episode, step, timeout, Fulfil(promise));
  return promise->get_future();
}

msg::Plan RewardClient::WaitForPlan(const std::string& source, uint64_t episode,
                                    std::chrono::milliseconds timeout) {
  TEVIR_THROW_UNLESS(impl_->plan_reader.has_value(), "RewardClient '", impl_->source,
                     "' does not read Plans: make it with Plans::kRead to wait for one");
  std::unique_lock<std::mutex> lock(impl_->mutex);
  const std::pair<std::string, uint64_t> key{source, episode};
  if (!impl_->changed.wait_for(lock, timeout, [&] { return impl_->latest_plans.count(key) > 0; })) {
    throw TimeoutError("no Plan for '" + source + "' episode " + std::to_string(episode) +
                       " within " + std::to_string(timeout.count()) + " ms");
  }
  return impl_->latest_plans.at(key);
}

}  // namespace tevir::clients
