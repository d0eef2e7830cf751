#include "clients/bag/relabeler.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "clients/bag/bag_file.h"
#include "clients/bag/recorder.h"
#include "clients/bag/relabel_report.h"
#include "clients/child_peer.h"
#include "clients/reward_client.h"
#include "idl/raw_topic.h"
#include "reward_server/core/check.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// The bag topic of a tevir type (by type, whatever topic prefix the recording used), or null.
const BagTopic* FindBagTopic(const BagReader& reader, dds::TopicKind kind) {
  for (const dds::TopicInfo& info : dds::AllTopics()) {
    if (info.kind != kind) continue;
    for (const BagTopic& t : reader.topics()) {
      if (t.type == info.type_name) return &t;
    }
  }
  return nullptr;
}

// A recorded episode: its Task and its observations (ids in the bag, in receive order).
struct Recorded {
  std::string source;
  uint64_t episode = 0;
  std::optional<msg::Task> task;
  std::vector<int64_t> observation_ids;
  std::vector<int64_t> observation_ns;
};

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

// One episode being relabelled on a lane: its observations and the current attempt.
struct Job {
  size_t recorded = 0;  // index into the recorded episodes
  clients::EpisodeSpec spec;
  std::vector<msg::Observation> observations;
  std::vector<int64_t> observation_ns;  // recorded receive times
  // The attempt: a fresh episode of the lane's source, from the first observation.
  uint64_t attempt = 0;
  uint64_t episode = 0;
  int window = 1;
  size_t next = 0;
  size_t in_flight = 0;
  std::vector<std::optional<msg::Reward>> answers;
  std::vector<bool> busy;
  std::vector<int64_t> sent_ns, received_ns;
  bool hold = false;        // a BUSY or a timeout: send nothing until the window drains
  bool timed_out = false;
  int64_t lost_at_ns = 0;   // when the timeout was seen (a server heartbeat after it is needed)
  Clock::time_point resume_at{};
  milliseconds backoff{50};
  std::optional<msg::Plan> plan;
  int64_t plan_received_ns = 0;
  int plans = 0;
  Clock::time_point complete_since{};
  RelabelEpisode result;
};

struct Lane {
  std::unique_ptr<clients::RewardClient> client;
  std::optional<Job> job;
};

bool Contains(const std::vector<std::string>& list, const std::string& s) {
  return std::find(list.begin(), list.end(), s) != list.end();
}

}  // namespace

RelabelSummary Relabel(const RelabelOptions& options,
                       const std::function<void(const RelabelSummary&)>& progress,
                       const std::atomic<bool>* stop) {
  TEVIR_THROW_UNLESS(options.window >= 1, "--window must be at least 1, got ", options.window);
  TEVIR_THROW_UNLESS(options.parallel >= 0, "--parallel must be >= 0, got ", options.parallel);
  TEVIR_THROW_UNLESS(options.timeout_s > 0, "--timeout must be positive");
  TEVIR_THROW_UNLESS(options.connect || !options.config.empty(),
                     "relabel needs --config (a server of its own) or --connect (a running one)");
  TEVIR_THROW_UNLESS(!fs::exists(options.out), "output folder '", options.out,
                     "' exists already; relabel writes a new one");
  auto stopped = [stop] { return stop != nullptr && stop->load(); };

  // 1. The recording: its episodes, each with its Task and observation ids.
  const BagReader reader(options.in);
  const BagTopic* task_topic = FindBagTopic(reader, dds::TopicKind::kTask);
  const BagTopic* obs_topic = FindBagTopic(reader, dds::TopicKind::kObservation);
  const BagTopic* old_reward_topic = FindBagTopic(reader, dds::TopicKind::kReward);
  const BagTopic* old_plan_topic = FindBagTopic(reader, dds::TopicKind::kPlan);
  TEVIR_THROW_UNLESS(obs_topic != nullptr, options.in, " has no Observation topic to relabel");
  TEVIR_THROW_UNLESS(task_topic != nullptr, options.in,
                     " has no Task topic: record at least `task,observation`");
  // Decoding and encoding need Cyclone's type objects: a participant on the run's domain.
  dds::DdsConfig dds = options.dds;
  if (!options.connect) {
    dds.domain_id = 60 + static_cast<uint32_t>(::getpid() % 80);
    dds.tag = "tevir-bag-relabel-" + std::to_string(::getpid());
    dds.interface = "lo";
  }
  const dds::Participant participant(dds);
  const dds::CdrCodec task_codec(participant, dds::TopicKind::kTask);
  const dds::CdrCodec obs_codec(participant, dds::TopicKind::kObservation);
  const dds::CdrCodec reward_codec(participant, dds::TopicKind::kReward);
  const dds::CdrCodec plan_codec(participant, dds::TopicKind::kPlan);

  std::vector<Recorded> recorded;
  {
    std::map<std::pair<std::string, uint64_t>, size_t> by_key;
    for (const BagIndexEntry& e : reader.Index(obs_topic->id)) {
      if (e.disposed) continue;
      auto [it, fresh] = by_key.emplace(std::make_pair(e.source, e.episode), recorded.size());
      if (fresh) recorded.push_back(Recorded{e.source, e.episode, {}, {}, {}});
      recorded[it->second].observation_ids.push_back(e.id);
      recorded[it->second].observation_ns.push_back(e.timestamp);
    }
    reader.ForEach({task_topic->id}, 0, [&](const BagMessage& m) {
      if (m.disposed) return true;
      const auto it = by_key.find({m.source, m.episode});
      if (it != by_key.end()) recorded[it->second].task = task_codec.Decode<msg::Task>(m.data);
      return true;
    });
  }
  if (!options.episodes.empty()) {
    std::vector<Recorded> chosen;
    for (Recorded& r : recorded) {
      if (Contains(options.episodes, r.source + "/" + std::to_string(r.episode)))
        chosen.push_back(std::move(r));
    }
    TEVIR_THROW_UNLESS(chosen.size() == options.episodes.size(),
                       "some --episode keys are not episodes of ", options.in, " (found ",
                       chosen.size(), " of ", options.episodes.size(), ")");
    recorded = std::move(chosen);
  }
  TEVIR_THROW_UNLESS(!recorded.empty(), options.in, " holds no observations to relabel");

  RelabelSummary summary;
  summary.window = options.window;
  summary.episodes = static_cast<int64_t>(recorded.size());
  for (const Recorded& r : recorded)
    if (r.task) summary.observations += static_cast<int64_t>(r.observation_ids.size());

  // 2. The server: our own on a private domain, or the running one.
  fs::create_directories(options.out);
  std::unique_ptr<clients::ChildPeer> server;
  std::vector<std::string> server_args;
  int server_starts = 0;
  auto start_server = [&] {
    server = std::make_unique<clients::ChildPeer>(
        server_args, options.out + "/logs/tevir-server" +
                         (server_starts > 0 ? "-" + std::to_string(server_starts) : "") + ".log");
    ++server_starts;
  };
  if (!options.connect) {
    fs::create_directories(options.out + "/logs");
    const std::string bin =
        options.server_bin.empty() ? clients::ExecutableDir() + "/tevir-server" : options.server_bin;
    server_args = {bin,     "serve", "--config",    options.config, "--domain",
                   std::to_string(dds.domain_id), "--tag", dds.tag, "--log-level", "warn"};
    if (!options.bundle.empty()) {
      server_args.push_back("--bundle");
      server_args.push_back(options.bundle);
    }
    start_server();
  }
  const std::string source_base = "relabel-" + std::to_string(::getpid());
  EventQueue events;  // before the lanes: their clients' threads push into it until they end
  std::vector<Lane> lanes;
  lanes.push_back(Lane{std::make_unique<clients::RewardClient>(participant, source_base + "-0"), {}});
  // A heartbeat newer than `after_ns`, waiting up to server_wait_s (restarting our own server
  // if it exited). Throws when none comes.
  auto wait_for_server = [&](int64_t after_ns) {
    const auto deadline = Clock::now() + milliseconds(static_cast<int64_t>(options.server_wait_s * 1000));
    for (;;) {
      if (server && !server->Running()) {
        TEVIR_THROW_UNLESS(server_starts < 4, "tevir-server exited ", server_starts,
                           " times; its log ends:\n", server->LogTail());
        start_server();
      }
      const auto status = lanes[0].client->LatestServerStatus();
      if (status && status->stamp_ns > after_ns) return *status;
      if (stopped()) throw std::runtime_error("stopped while waiting for a server");
      if (Clock::now() > deadline) {
        throw std::runtime_error(
            "no reward server heartbeat for " + std::to_string(options.server_wait_s) + " s" +
            (server ? "; the server's log ends:\n" + server->LogTail()
                    : " on domain " + std::to_string(dds.domain_id) + " (tag '" + dds.tag + "')"));
      }
      std::this_thread::sleep_for(milliseconds(50));
    }
  };
  const msg::ServerStatus status = wait_for_server(0);
  summary.model_id = status.model_id;
  summary.server_id = status.server_id;
  summary.parallel = options.parallel > 0 ? options.parallel
                                          : std::max(1, static_cast<int>(status.workers));
  summary.parallel = std::min<int>(summary.parallel, static_cast<int>(recorded.size()));
  for (int k = 1; k < summary.parallel; ++k) {
    lanes.push_back(Lane{std::make_unique<clients::RewardClient>(
                             participant, source_base + "-" + std::to_string(k)),
                         {}});
  }
  std::map<std::string, size_t> lane_of_source;
  for (size_t k = 0; k < lanes.size(); ++k) lane_of_source[lanes[k].client->source()] = k;
  dds::RawReader plans(participant, dds::TopicKind::kPlan);

  // 3. The new bag: the recording without its Reward and Plan, which the new ones replace.
  summary.bag = options.out + "/relabelled.db3";
  nlohmann::json meta = {{"tool", "tevir-bag relabel"},
                         {"version", TEVIR_VERSION},
                         {"relabelled_from", fs::absolute(options.in).string()},
                         {"model_id", summary.model_id},
                         {"server_id", summary.server_id},
                         {"config", options.connect ? std::string() : options.config},
                         {"started_ns", msg::NowNs()}};
  BagWriter writer(summary.bag, meta.dump());
  {
    std::vector<int64_t> copied;
    std::map<int64_t, int64_t> new_id;
    for (const BagTopic& t : reader.topics()) {
      if ((old_reward_topic && t.id == old_reward_topic->id) ||
          (old_plan_topic && t.id == old_plan_topic->id)) {
        continue;
      }
      new_id[t.id] = writer.AddTopic(t, ProtocolIdl());
      copied.push_back(t.id);
    }
    int64_t n = 0;
    reader.ForEach(copied, 0, [&](const BagMessage& m) {
      BagMessage c = m;
      c.topic_id = new_id.at(m.topic_id);
      writer.Write(c);
      if (++n % 2000 == 0) writer.Commit();
      return true;
    });
    writer.Commit();
  }
  // The new topics take the recorded names (or the observation topic's prefix).
  const std::string prefix = obs_topic->name.substr(0, obs_topic->name.size() -
                                                           std::string("observation").size());
  auto new_topic = [&](const BagTopic* old, dds::TopicKind kind) {
    const dds::TopicInfo* info = nullptr;
    for (const dds::TopicInfo& t : dds::AllTopics())
      if (t.kind == kind) info = &t;
    return writer.AddTopic(BagTopic{0, old ? old->name : prefix + info->short_name,
                                    info->type_name, "cdr", dds::DescribeQos(info->profile)},
                           ProtocolIdl());
  };
  const int64_t reward_out = new_topic(old_reward_topic, dds::TopicKind::kReward);
  const int64_t plan_out = new_topic(old_plan_topic, dds::TopicKind::kPlan);
  ReportWriter report(options.out, options.curves);

  // 4. The closed loop.
  const milliseconds timeout(static_cast<int64_t>(options.timeout_s * 1000));
  uint64_t attempts = 0;
  size_t next_recorded = 0;
  int64_t first_send_ns = 0, last_answer_ns = 0;
  std::vector<std::optional<RelabelEpisode>> done(recorded.size());

  auto start_attempt = [&](Lane& lane, int window) {
    Job& job = *lane.job;
    job.attempt = ++attempts;
    job.episode = lane.client->StartEpisode(job.spec);
    job.window = window;
    job.next = 0;
    job.in_flight = 0;
    job.answers.assign(job.observations.size(), std::nullopt);
    job.busy.assign(job.observations.size(), false);
    job.sent_ns.assign(job.observations.size(), 0);
    job.received_ns.assign(job.observations.size(), 0);
    job.hold = false;
    job.timed_out = false;
    job.plan.reset();
    job.plans = 0;
    job.complete_since = {};
    ++job.result.attempts;
    if (job.result.attempts > 1) ++summary.restarts;
  };
  auto restart_attempt = [&](Lane& lane, int window) {
    lane.client->EndEpisode(lane.job->episode);
    start_attempt(lane, window);
  };
  auto pump = [&](size_t k) {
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
        lane.client->Send(o, timeout, [&events, k, attempt, i](const clients::RewardResult& r) {
          events.Push(Event{k, attempt, i, r, msg::SteadyNs()});
        });
      } catch (const std::exception&) {
        // The write timed out: a lost server's reader stays matched (and full) until its lease
        // ends. Nothing was sent, so this observation is sent again, in order, after a pause.
        job.busy[i] = true;
        job.hold = true;
        ++summary.write_retries;
        return;
      }
      ++job.in_flight;
    }
  };
  auto assign = [&](size_t k) {
    Lane& lane = lanes[k];
    while (!lane.job && next_recorded < recorded.size()) {
      const size_t idx = next_recorded++;
      const Recorded& rec = recorded[idx];
      RelabelEpisode result;
      result.source = rec.source;
      result.episode = rec.episode;
      result.steps = static_cast<int64_t>(rec.observation_ids.size());
      if (!rec.task) {
        result.skipped = "no Task recorded for it";
        done[idx] = std::move(result);
        continue;
      }
      result.task_name = rec.task->task_name;
      result.text = rec.task->text;
      Job job;
      job.recorded = idx;
      job.spec = clients::EpisodeSpec{rec.task->task_name, rec.task->text, rec.task->overrides};
      job.observation_ns = rec.observation_ns;
      for (const BagMessage& m : reader.Messages(rec.observation_ids)) {
        msg::Observation o = obs_codec.Decode<msg::Observation>(m.data);
        o.source = lane.client->source();
        job.observations.push_back(std::move(o));
      }
      job.result = std::move(result);
      lane.job = std::move(job);
      start_attempt(lane, options.window);
    }
  };
  // Writes a finished episode's new Reward and Plan samples under the recorded key.
  auto finish = [&](size_t k) {
    Lane& lane = lanes[k];
    Job& job = *lane.job;
    const Recorded& rec = recorded[job.recorded];
    RelabelEpisode& result = job.result;
    std::vector<msg::Reward> answers;
    for (size_t i = 0; i < job.answers.size(); ++i) {
      msg::Reward r = *job.answers[i];
      r.source = rec.source;
      r.episode = rec.episode;
      const int64_t at = job.observation_ns[i] + (job.received_ns[i] - job.sent_ns[i]);
      writer.Write(BagMessage{0, reward_out, at, at, rec.source, rec.episode,
                              reward_codec.Encode(r), false});
      ++result.new_status[msg::StatusName(r.status)];
      ++summary.new_status[msg::StatusName(r.status)];
      answers.push_back(std::move(r));
    }
    if (job.plan) {
      msg::Plan p = *job.plan;
      p.source = rec.source;
      p.episode = rec.episode;
      const int64_t at = job.observation_ns[0] + (job.plan_received_ns - job.sent_ns[0]);
      writer.Write(BagMessage{0, plan_out, at, at, rec.source, rec.episode, plan_codec.Encode(p),
                              false});
      result.plan = true;
    }
    writer.Commit();
    // The recorded rewards of the episode, to compare.
    std::vector<msg::Reward> old;
    if (old_reward_topic != nullptr) {
      for (const BagMessage& m : reader.Episode(old_reward_topic->id, rec.source, rec.episode)) {
        if (!m.disposed) old.push_back(reward_codec.Decode<msg::Reward>(m.data));
      }
    }
    report.AddEpisode(&result, answers, old,
                      std::vector<int64_t>(job.received_ns.begin(), job.received_ns.end()),
                      job.sent_ns);
    lane.client->EndEpisode(job.episode);
    done[job.recorded] = std::move(result);
    ++summary.episodes_done;
    lane.job.reset();
  };

  // Final answers: the episodes written and the answers of the running attempts.
  auto update = [&] {
    int64_t answered = 0;
    for (const auto& d : done)
      if (d && d->skipped.empty()) answered += d->steps;
    for (const Lane& l : lanes) {
      if (!l.job) continue;
      for (const auto& a : l.job->answers) answered += a.has_value() ? 1 : 0;
    }
    summary.answered = answered;
    summary.seconds =
        static_cast<double>(std::max<int64_t>(last_answer_ns - first_send_ns, 0)) * 1e-9;
    summary.observations_per_s =
        summary.seconds > 0 ? static_cast<double>(answered) / summary.seconds : 0.0;
  };
  auto last_progress = Clock::now();
  for (size_t k = 0; k < lanes.size(); ++k) {
    assign(k);
    if (lanes[k].job) pump(k);
  }
  for (;;) {
    if (stopped()) {
      summary.interrupted = true;
      break;
    }
    bool active = false;
    for (const Lane& l : lanes) active = active || l.job.has_value();
    if (!active) break;

    // Answers.
    for (Event& e : events.Wait(milliseconds(20))) {
      Lane& lane = lanes[e.lane];
      if (!lane.job || lane.job->attempt != e.attempt) continue;  // a superseded attempt
      Job& job = *lane.job;
      --job.in_flight;
      job.received_ns[e.index] = e.received_ns;
      last_answer_ns = std::max(last_answer_ns, e.received_ns);
      if (e.result.reward) {
        job.answers[e.index] = *e.result.reward;
        job.backoff = milliseconds(50);
        continue;
      }
      try {
        std::rethrow_exception(e.result.error);
      } catch (const clients::StatusError& err) {
        if (err.status() == msg::Status::kBusy) {
          job.busy[e.index] = true;
          job.hold = true;
          ++job.result.busy_retries;
          ++summary.busy_retries;
        } else {
          // A final answer other than OK: kept as the server gave it.
          msg::Reward r;
          r.step = job.observations[e.index].step;
          r.status = err.status();
          r.message = err.peer_message();
          r.obs_stamp_ns = job.observations[e.index].stamp_ns;
          r.stamp_ns = msg::NowNs();
          job.answers[e.index] = r;
        }
      } catch (const clients::TimeoutError&) {
        if (!job.timed_out) {
          job.timed_out = true;
          job.lost_at_ns = msg::NowNs();
        }
        job.hold = true;
      }
    }

    // Plans: the first of an attempt is kept; a second means a server built a new one
    // mid-episode (a restart or a reshard), so the attempt's later rewards used another plan.
    std::vector<dds::RawSample> samples;
    plans.Take(&samples);
    for (const dds::RawSample& s : samples) {
      if (s.disposed) continue;
      const auto it = lane_of_source.find(s.source);
      if (it == lane_of_source.end()) continue;
      Lane& lane = lanes[it->second];
      if (!lane.job || lane.job->episode != s.episode) continue;
      Job& job = *lane.job;
      if (++job.plans == 1) {
        job.plan = plan_codec.Decode<msg::Plan>(s.cdr);
        job.plan_received_ns = msg::SteadyNs();
      } else {
        ++job.result.plan_changes;
        restart_attempt(lane, job.window);  // the attempt's answers still to come are ignored
      }
    }

    // Lanes: decide after a BUSY or a timeout, finish complete episodes, send more.
    for (size_t k = 0; k < lanes.size(); ++k) {
      Lane& lane = lanes[k];
      if (!lane.job) continue;
      Job& job = *lane.job;
      if (job.hold && job.in_flight == 0) {
        if (job.timed_out) {
          // The server is gone: wait for a heartbeat sent after the loss, then start again.
          ++job.result.timeouts;
          wait_for_server(job.lost_at_ns);
          restart_attempt(lane, job.window);
        } else {
          size_t first = job.busy.size();
          for (size_t i = 0; i < job.busy.size() && first == job.busy.size(); ++i)
            if (job.busy[i]) first = i;
          bool later_answered = false;
          for (size_t i = first + 1; i < job.answers.size(); ++i)
            later_answered = later_answered || job.answers[i].has_value();
          job.resume_at = Clock::now() + job.backoff;
          job.backoff = std::min(job.backoff * 2, milliseconds(2000));
          if (!later_answered) {
            // Nothing after the first BUSY was taken: send again from there, in order.
            std::fill(job.busy.begin(), job.busy.end(), false);
            job.next = first;
            job.hold = false;
          } else {
            // A later step was answered past a refused one: the server's progress state skipped
            // a step. Start again, one observation at a time (a BUSY then just repeats).
            restart_attempt(lane, 1);
            job.resume_at = Clock::now() + job.backoff;
          }
        }
      }
      if (!job.hold && job.in_flight == 0 && job.next == job.observations.size()) {
        bool any_ok = false;
        for (const auto& a : job.answers) any_ok = any_ok || a->status == msg::Status::kOk;
        if (job.complete_since == Clock::time_point{}) job.complete_since = Clock::now();
        // An episode with OK answers had a plan: give its sample the answer timeout to arrive.
        if (!any_ok || job.plan || Clock::now() - job.complete_since > timeout) {
          finish(k);
          assign(k);
        }
      }
      if (lane.job) pump(k);
    }

    if (progress && Clock::now() - last_progress > milliseconds(500)) {
      update();
      progress(summary);
      last_progress = Clock::now();
    }
  }

  for (Lane& l : lanes) l.job.reset();  // an interrupted attempt's answers are not written
  update();
  lanes.clear();  // the clients stop before the queue they report to
  for (auto& d : done)
    if (d) summary.results.push_back(std::move(*d));
  meta["stopped_ns"] = msg::NowNs();
  meta["interrupted"] = summary.interrupted;
  writer.SetMetadata(meta.dump());
  writer.Commit();
  report.Finish(summary);
  if (progress) progress(summary);
  return summary;
}

}  // namespace tevir::bag
