#include "reward_server/service/server_node.h"

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "base/process_stats.h"
#include "idl/dds.h"
#include "idl/dds_error.h"
#include "reward_server/model/demo_plan_source.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/service/reward_service.h"

namespace tevir {
namespace {

constexpr int64_t kTaskToken = 1;
constexpr int64_t kObservationToken = 2;
constexpr int64_t kStopToken = 3;

// The server's writers of one topic: a single one in the default partition, or, with source
// partitions (docs/security.md), one per source partition, made when the source's first Task
// arrives, so each worker reads only its own Rewards and Plans. At most kMax are kept; the
// least recently used goes first.
template <typename M>
class SourceWriters {
 public:
  static constexpr size_t kMax = 1024;

  // Without source partitions the one writer is made now, so readers match it at start.
  SourceWriters(const dds::Participant& participant, const char* topic, dds::QosProfile profile)
      : participant_(participant), topic_(topic), profile_(profile) {
    if (!participant.source_partitions()) For({}, /*wait=*/false);
  }

  // The writer for `partitions` (Participant::PartitionsOf), made if need be. With `wait`, a
  // writer made less than kMatchNs ago first waits (up to kMatchNs from its making) for a
  // reader, so the first samples are not written before the worker's reader has matched it.
  std::shared_ptr<dds::Writer<M>> For(const std::vector<std::string>& partitions,
                                      bool wait = true) {
    int64_t age_ns = 0;
    std::shared_ptr<dds::Writer<M>> writer = Lookup(partitions, &age_ns);
    if (wait && !partitions.empty() && age_ns < kMatchNs && writer->MatchedReaders() == 0) {
      writer->WaitForReaders(1, std::chrono::milliseconds((kMatchNs - age_ns) / 1000000));
    }
    return writer;
  }

  // Whether a reader matches the writer for `partitions`, or may yet: a writer made less than
  // kMatchNs ago counts as read until its readers have had that time to match. Never waits.
  bool MaybeRead(const std::vector<std::string>& partitions) {
    int64_t age_ns = 0;
    std::shared_ptr<dds::Writer<M>> writer = Lookup(partitions, &age_ns);
    return age_ns < kMatchNs || writer->MatchedReaders() > 0;
  }

 private:
  std::shared_ptr<dds::Writer<M>> Lookup(const std::vector<std::string>& partitions,
                                         int64_t* age_ns) {
    const std::string key = partitions.empty() ? std::string() : partitions.front();
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = writers_.find(key);
    if (it == writers_.end()) {
      if (writers_.size() >= kMax) EvictOldest();
      Entry e{std::make_shared<dds::Writer<M>>(participant_, topic_, profile_, partitions),
              msg::SteadyNs(), 0};
      it = writers_.emplace(key, std::move(e)).first;
    }
    it->second.used = ++clock_;
    *age_ns = msg::SteadyNs() - it->second.created_ns;
    return it->second.writer;
  }

  static constexpr int64_t kMatchNs = 2000000000;
  struct Entry {
    std::shared_ptr<dds::Writer<M>> writer;
    int64_t created_ns;
    uint64_t used;
  };

  void EvictOldest() {
    auto oldest = writers_.begin();
    for (auto it = writers_.begin(); it != writers_.end(); ++it) {
      if (it->second.used < oldest->second.used) oldest = it;
    }
    writers_.erase(oldest);
  }

  const dds::Participant& participant_;
  const char* topic_;
  dds::QosProfile profile_;
  std::mutex mutex_;
  std::map<std::string, Entry> writers_;
  uint64_t clock_ = 0;
};

}  // namespace

struct ServerNode::Impl {
  Impl(const ServerConfig& c, ServerModels m)
      : config(c),
        models(std::move(m)),
        participant(c.dds),
        task_reader(participant, dds::kTaskTopic, dds::QosProfile::kTask,
                    participant.PartitionsMatching("*")),
        observation_reader(participant, dds::kObservationTopic, dds::QosProfile::kObservation,
                           participant.PartitionsMatching("*")),
        reward_writers(participant, dds::kRewardTopic, dds::QosProfile::kReward),
        plan_writers(participant, dds::kPlanTopic, dds::QosProfile::kPlan),
        status_writer(participant, dds::kServerStatusTopic, dds::QosProfile::kStatus),
        stop_condition(participant),
        waitset(participant),
        service(c, *models.encoder, *models.plans,
                RewardService::Sinks{[this](const msg::Reward& r) { WriteReward(r); },
                                     [this](const msg::Plan& p) { WritePlan(p); },
                                     [this](const EpisodeKey& k) { CloseEpisode(k); },
                                     [this](const std::string& s) { return PlanWanted(s); }},
                &msg::SteadyNs, models.exploration.get()) {
    waitset.Attach(task_reader.read_condition(), kTaskToken);
    waitset.Attach(observation_reader.read_condition(), kObservationToken);
    waitset.Attach(stop_condition.handle(), kStopToken);
  }

  // A Reward write blocks up to 1 s when a reader is full; it is tried twice, then counted
  // as dropped (ServerStatus.rewards_dropped) and logged.
  void WriteReward(const msg::Reward& r) {
    try {
      auto writer = reward_writers.For(participant.PartitionsOf(r.source));
      dds::RetryOnTimeout([&] { writer->Write(r); }, 2);
    } catch (const std::exception& e) {
      ++rewards_dropped;
      spdlog::error("dropped Reward {}#{} step {}: {}", r.source, r.episode, r.step, e.what());
    }
  }

  void WritePlan(const msg::Plan& p) {
    try {
      plan_writers.For(participant.PartitionsOf(p.source))->Write(p);
    } catch (const std::exception& e) {
      spdlog::error("cannot publish Plan for {}#{}: {}", p.source, p.episode, e.what());
    }
  }

  // Whether a Plan reader of `source`'s partitions is matched (or may yet be): an RL worker
  // reads only its Rewards, and then the plan's images are not made
  // (RewardService::Sinks::plan_wanted).
  bool PlanWanted(const std::string& source) {
    try {
      return plan_writers.MaybeRead(participant.PartitionsOf(source));
    } catch (const std::exception& e) {
      spdlog::warn("cannot tell whether Plans of {} are read ({}): making them", source, e.what());
      return true;
    }
  }

  // Disposes the episode's Plan and Reward instances so the writers do not keep them.
  void CloseEpisode(const EpisodeKey& key) {
    try {
      msg::Plan plan;
      plan.source = key.source;
      plan.episode = key.episode;
      const std::vector<std::string> partitions = participant.PartitionsOf(key.source);
      plan_writers.For(partitions, /*wait=*/false)->Dispose(plan);
      msg::Reward reward;
      reward.source = key.source;
      reward.episode = key.episode;
      reward_writers.For(partitions, /*wait=*/false)->Dispose(reward);
    } catch (const std::exception& e) {
      spdlog::warn("cannot dispose instances of {}: {}", key.ToString(), e.what());
    }
  }

  // With source partitions: whether a sample of `source` came in that source's own partition.
  // A peer that writes another source's Task or Observation from its own partition (the only
  // one its permissions allow) is refused here: the Task is dropped, the Observation answered
  // BAD_VALUE in the partition it came from. Never reaches the episode of `source`.
  bool InOwnPartition(const std::string& source, const std::string& partition, const char* what,
                      const msg::Observation* obs) {
    bool ok = false;
    try {
      ok = participant.PartitionsOf(source).front() == partition;
    } catch (const std::exception&) {
      ok = false;  // a source that cannot name a partition
    }
    if (ok) return true;
    ++refused_partition;
    if (refused_partition <= 10 || refused_partition % 1000 == 0) {  // a flood logs little
      const std::string shown = EpisodeKey{source, 0}.ToString();
      spdlog::warn("refused {} of source {} written in partition '{}' ({} refused so far)", what,
                   shown.substr(0, shown.size() - 2), partition.substr(0, 80), refused_partition);
    }
    if (obs != nullptr && partition != "?") {
      msg::Reward r;
      r.source = obs->source;
      r.episode = obs->episode;
      r.step = obs->step;
      r.status = msg::Status::kBadValue;
      r.message = "an Observation's source must be the one its partition names (" +
                  partition.substr(0, 200) +
                  "); a peer writes only its own sources (docs/security.md)";
      r.stamp_ns = msg::NowNs();
      try {
        // Written once the writer has matched a reader (a new one has not yet), from the loop.
        if (refusals.size() >= kMaxRefusals) refusals.erase(refusals.begin());
        refusals.push_back(
            Refusal{reward_writers.For({partition}, /*wait=*/false), r, msg::SteadyNs()});
      } catch (const std::exception& e) {
        spdlog::warn("cannot answer the refused Observation: {}", e.what());
      }
    }
    return false;
  }

  // Writes the answers to refused Observations whose writer has matched a reader, or that have
  // waited 2 s (then with nobody to read them, as for any Reward).
  void FlushRefusals() {
    const int64_t now = msg::SteadyNs();
    for (auto it = refusals.begin(); it != refusals.end();) {
      if (it->writer->MatchedReaders() == 0 && now - it->made_ns < 2000000000) {
        ++it;
        continue;
      }
      try {
        it->writer->Write(it->reward);
      } catch (const std::exception& e) {
        spdlog::warn("cannot answer the refused Observation: {}", e.what());
      }
      it = refusals.erase(it);
    }
  }

  // Whether this server answers the episode (scale-out by key hash, ServerConfig::shard_*).
  bool Mine(const EpisodeKey& key) const {
    return config.shard_count <= 1 || ShardOf(key, static_cast<uint32_t>(config.shard_count)) ==
                                          static_cast<uint32_t>(config.shard_index);
  }

  void Heartbeat() {
    const ServiceStats s = service.stats();
    msg::ServerStatus st;
    st.server_id = config.server_id;
    st.version = TEVIR_VERSION;
    st.model_id = model_id;
    st.stamp_ns = msg::NowNs();
    st.uptime_s = static_cast<double>(msg::SteadyNs() - start_ns) * 1e-9;
    st.episodes_active = s.episodes_active;
    st.episodes_waiting = s.episodes_waiting;
    st.queue_depth = s.queue_depth;
    st.workers = s.workers;
    st.load = s.load;
    st.rewards_ok = s.rewards_ok;
    st.rewards_error = s.rewards_error;
    st.rewards_dropped = rewards_dropped;
    st.cpu_s = ProcessCpuSeconds();
    st.rss_mb = ProcessResidentMb();
    try {
      status_writer.Write(st);
    } catch (const std::exception& e) {
      spdlog::error("cannot publish ServerStatus: {}", e.what());
    }
    spdlog::debug(
        "status: {} active, {} waiting, queue {}, load {:.2f}, ok {}, errors {}, plans {} ({} "
        "unread)",
        s.episodes_active, s.episodes_waiting, s.queue_depth, s.load, s.rewards_ok, s.rewards_error,
        s.plans, s.plans_unread);
  }

  ServerConfig config;
  ServerModels models;
  std::string model_id = config.plan_source + ":" + models.encoder->id();
  dds::Participant participant;
  dds::Reader<msg::Task> task_reader;
  dds::Reader<msg::Observation> observation_reader;
  SourceWriters<msg::Reward> reward_writers;
  SourceWriters<msg::Plan> plan_writers;
  dds::Writer<msg::ServerStatus> status_writer;
  dds::GuardCondition stop_condition;
  dds::WaitSet waitset;
  RewardService service;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> rewards_dropped{0};
  uint64_t refused_partition = 0;  // DDS thread only
  struct Refusal {
    std::shared_ptr<dds::Writer<msg::Reward>> writer;
    msg::Reward reward;
    int64_t made_ns;
  };
  static constexpr size_t kMaxRefusals = 256;
  std::vector<Refusal> refusals;  // DDS thread only
  int64_t start_ns = msg::SteadyNs();
};

ServerModels MakeBasicServerModels(const ServerConfig& config) {
  TEVIR_THROW_UNLESS(config.encoder == "pixels", "encoder '", config.encoder,
                     "' needs the learned models (MakeServerModels)");
  TEVIR_THROW_UNLESS(config.plan_source == "demo", "plan_source '", config.plan_source,
                     "' needs the learned models (MakeServerModels)");
  ServerModels m;
  auto encoder =
      std::make_unique<PixelEncoder>(config.image_width, config.image_height, config.pixel_side);
  m.plans = std::make_unique<DemoPlanSource>(config.demos, config.views, config.horizon, *encoder);
  m.encoder = std::move(encoder);
  return m;
}

ServerNode::ServerNode(const ServerConfig& config, ServerModels models)
    : impl_(std::make_unique<Impl>(config, std::move(models))) {}

ServerNode::ServerNode(const ServerConfig& config)
    : ServerNode(config, MakeBasicServerModels(config)) {}

ServerNode::~ServerNode() = default;

void ServerNode::Stop() {
  impl_->stop = true;
  impl_->stop_condition.Trigger();
}

void ServerNode::Run() {
  Impl& s = *impl_;
  spdlog::info("tevir-server '{}' serving on domain {} (interface {}, topics {}*), {} workers",
               s.config.server_id, s.config.dds.domain_id, s.config.dds.interface,
               s.config.dds.topic_prefix, s.config.workers);
  if (s.config.shard_count > 1) {
    spdlog::info("shard {} of {}: answering the episodes whose key hashes here",
                 s.config.shard_index, s.config.shard_count);
  }
  const int64_t heartbeat_ns = static_cast<int64_t>(s.config.heartbeat_s * 1e9);
  int64_t next_heartbeat = msg::SteadyNs();
  const int64_t save_ns = static_cast<int64_t>(s.config.rnd_save_every_s * 1e9);
  int64_t next_save = msg::SteadyNs() + save_ns;
  if (s.participant.source_partitions()) {
    spdlog::info(
        "source partitions: each source's Tasks and Observations are read, and its "
        "Rewards and Plans written, in partition {}<source>",
        dds::kSourcePartitionPrefix);
  }
  const bool check_partitions = s.participant.source_partitions();
  std::vector<msg::Task> tasks;
  std::vector<msg::Observation> observations;
  std::vector<std::string> partitions;
  while (!s.stop) {
    s.waitset.Wait(std::chrono::milliseconds(100));
    // Tasks first, so observations that arrive together with their Task need not wait.
    tasks.clear();
    partitions.clear();
    s.task_reader.Take(&tasks, 256, check_partitions ? &partitions : nullptr);
    for (size_t i = 0; i < tasks.size(); ++i) {
      const msg::Task& t = tasks[i];
      if (!s.Mine(EpisodeKey{t.source, t.episode})) continue;
      if (check_partitions) {
        if (!s.InOwnPartition(t.source, partitions[i], "a Task", nullptr)) continue;
        // Made now, so the worker's readers have matched them before the first answers.
        s.reward_writers.For({partitions[i]}, /*wait=*/false);
        s.plan_writers.For({partitions[i]}, /*wait=*/false);
      }
      s.service.OnTask(t);
    }
    observations.clear();
    partitions.clear();
    s.observation_reader.Take(&observations, 256, check_partitions ? &partitions : nullptr);
    for (size_t i = 0; i < observations.size(); ++i) {
      msg::Observation& o = observations[i];
      if (!s.Mine(EpisodeKey{o.source, o.episode})) continue;
      if (check_partitions && !s.InOwnPartition(o.source, partitions[i], "an Observation", &o)) {
        continue;
      }
      s.service.OnObservation(std::move(o));
    }
    if (!s.refusals.empty()) s.FlushRefusals();
    s.service.Tick();
    if (msg::SteadyNs() >= next_heartbeat) {
      s.Heartbeat();
      next_heartbeat = msg::SteadyNs() + heartbeat_ns;
    }
    if (s.models.exploration && msg::SteadyNs() >= next_save) {
      s.models.exploration->Save();
      next_save = msg::SteadyNs() + save_ns;
    }
  }
  spdlog::info("stopping: answering queued observations");
  s.service.Shutdown();
  if (s.models.exploration) s.models.exploration->Save();
  s.Heartbeat();
  const ServiceStats stats = s.service.stats();
  spdlog::info("stopped: {} rewards, {} plans ({} unread: no Plan reader, no images made)",
               stats.rewards_ok + stats.rewards_error, stats.plans, stats.plans_unread);
}

}  // namespace tevir
