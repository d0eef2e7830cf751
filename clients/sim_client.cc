#include "clients/sim_client.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "base/check.h"

namespace tevir::clients {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int64_t kWakeToken = 1;
constexpr int64_t kDataToken = 2;
constexpr size_t kMaxQueued = 256;

}  // namespace

struct SimClient::Impl {
  Impl(const dds::Participant& p, std::string src, uint64_t first_episode)
      : source(std::move(src)),
        reset_writer(p, dds::kResetTopic, dds::QosProfile::kCommand),
        action_writer(p, dds::kActionTopic, dds::QosProfile::kCommand),
        obs_reader(p, dds::kObservationTopic, dds::QosProfile::kObservation,
                   p.PartitionsOf(source)),
        status_reader(p, dds::kSimStatusTopic, dds::QosProfile::kCommand),
        wake(p),
        waitset(p) {
    TEVIR_THROW_UNLESS(!source.empty(), "a SimClient needs a non-empty source name");
    episode = first_episode > 0 ? first_episode - 1 : static_cast<uint64_t>(msg::NowNs() / 1000);
    waitset.Attach(obs_reader.read_condition(), kDataToken);
    waitset.Attach(status_reader.read_condition(), kDataToken);
    waitset.Attach(wake.handle(), kWakeToken);
    // Observations of every source arrive at this reader; a background thread keeps taking
    // them so that a reliable bridge never waits on this client between calls.
    thread = std::thread([this] { Loop(); });
  }

  ~Impl() {
    stop = true;
    wake.Trigger();
    thread.join();
  }

  void Loop() {
    std::vector<msg::Observation> observations;
    std::vector<msg::SimStatus> statuses;
    while (!stop) {
      observations.clear();
      statuses.clear();
      try {
        waitset.Wait(std::chrono::milliseconds(50));
        wake.Reset();
        obs_reader.Take(&observations, 256);
        status_reader.Take(&statuses, 256);
      } catch (const std::exception& e) {
        spdlog::error("SimClient: taking from DDS failed: {}", e.what());
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      bool any = false;
      std::lock_guard<std::mutex> lock(mutex);
      for (msg::Observation& o : observations) {
        if (o.source != source || o.episode != episode) continue;
        if (obs_queue.size() >= kMaxQueued) obs_queue.pop_front();
        obs_queue.push_back(std::move(o));
        any = true;
      }
      for (msg::SimStatus& s : statuses) {
        if (s.source != source || s.episode != episode) continue;
        if (status_queue.size() >= kMaxQueued) status_queue.pop_front();
        status_queue.push_back(std::move(s));
        any = true;
      }
      if (any) arrived.notify_all();
    }
  }

  // Waits for the Observation of `step` of the current episode, or a SimStatus for it.
  msg::Observation Await(const char* command, uint32_t step, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex);
    const Clock::time_point deadline = Clock::now() + timeout;
    while (true) {
      while (!status_queue.empty()) {
        const msg::SimStatus s = status_queue.front();
        status_queue.pop_front();
        if (s.command == command && s.step == (std::string(command) == "reset" ? 0 : step)) {
          throw StatusError(s.status, s.message,
                            std::string("tevir-sim refused the ") + command + " of '" + source +
                                "' episode " + std::to_string(episode) + " step " +
                                std::to_string(step) + ": " + msg::StatusName(s.status) + ": " +
                                s.message);
        }
      }
      while (!obs_queue.empty()) {
        msg::Observation o = std::move(obs_queue.front());
        obs_queue.pop_front();
        if (o.step == step) {
          current_step = o.step;
          return o;
        }
      }
      if (arrived.wait_until(lock, deadline) == std::cv_status::timeout && obs_queue.empty() &&
          status_queue.empty()) {
        throw TimeoutError("no answer from tevir-sim to the " + std::string(command) + " of '" +
                           source + "' episode " + std::to_string(episode) + " step " +
                           std::to_string(step) + " within " + std::to_string(timeout.count()) +
                           " ms (is a bridge serving this source on this domain and tag?)");
      }
    }
  }

  std::string source;
  dds::Writer<msg::Reset> reset_writer;
  dds::Writer<msg::Action> action_writer;
  dds::Reader<msg::Observation> obs_reader;
  dds::Reader<msg::SimStatus> status_reader;
  dds::GuardCondition wake;
  dds::WaitSet waitset;

  std::mutex call_mutex;  // one command at a time
  std::mutex mutex;       // the queues and the episode
  std::condition_variable arrived;
  std::deque<msg::Observation> obs_queue;
  std::deque<msg::SimStatus> status_queue;
  uint64_t episode = 0;
  uint32_t current_step = 0;
  bool started = false;  // a Reset was sent
  std::atomic<bool> stop{false};
  std::thread thread;
};

SimClient::SimClient(const dds::Participant& participant, std::string source,
                     uint64_t first_episode)
    : impl_(std::make_unique<Impl>(participant, std::move(source), first_episode)) {}

SimClient::~SimClient() = default;

const std::string& SimClient::source() const { return impl_->source; }

void SimClient::WaitForBridge(std::chrono::milliseconds timeout) {
  const Clock::time_point deadline = Clock::now() + timeout;
  auto left = [&] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  };
  if (!impl_->reset_writer.WaitForReaders(1, left()) ||
      !impl_->action_writer.WaitForReaders(1, left()) ||
      !impl_->obs_reader.WaitForWriters(1, left()) ||
      !impl_->status_reader.WaitForWriters(1, left())) {
    throw TimeoutError("no tevir-sim bridge within " + std::to_string(timeout.count()) +
                       " ms (is one running on this domain and tag?)");
  }
}

msg::Observation SimClient::Reset(const SimResetSpec& spec, std::chrono::milliseconds timeout) {
  std::lock_guard<std::mutex> call(impl_->call_mutex);
  msg::Reset r;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    r.episode = ++impl_->episode;
    impl_->started = true;
    impl_->current_step = 0;
    impl_->obs_queue.clear();
    impl_->status_queue.clear();
  }
  r.source = impl_->source;
  r.task_name = spec.task_name;
  r.seed = spec.seed;
  r.max_steps = spec.max_steps;
  r.text = spec.text;
  r.overrides = spec.overrides;
  r.stamp_ns = msg::NowNs();
  impl_->reset_writer.Write(r);
  return impl_->Await("reset", 0, timeout);
}

msg::Observation SimClient::Step(const std::vector<double>& action,
                                 std::chrono::milliseconds timeout) {
  std::lock_guard<std::mutex> call(impl_->call_mutex);
  msg::Action a;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    TEVIR_THROW_UNLESS(impl_->started, "SimClient::Step before the first Reset");
    a.episode = impl_->episode;
    a.step = impl_->current_step + 1;
  }
  a.source = impl_->source;
  a.values = action;
  a.stamp_ns = msg::NowNs();
  impl_->action_writer.Write(a);
  return impl_->Await("action", a.step, timeout);
}

uint64_t SimClient::episode() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->episode;
}

uint32_t SimClient::step() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->current_step;
}

}  // namespace tevir::clients
