#include "reward_server/service/server_node.h"

#include <chrono>
#include <mutex>

#include <spdlog/spdlog.h>

#include "base/check.h"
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

}  // namespace

struct ServerNode::Impl {
  Impl(const ServerConfig& c, ServerModels m)
      : config(c),
        models(std::move(m)),
        participant(c.dds),
        task_reader(participant, dds::kTaskTopic, dds::QosProfile::kTask),
        observation_reader(participant, dds::kObservationTopic, dds::QosProfile::kObservation),
        reward_writer(participant, dds::kRewardTopic, dds::QosProfile::kReward),
        plan_writer(participant, dds::kPlanTopic, dds::QosProfile::kPlan),
        status_writer(participant, dds::kServerStatusTopic, dds::QosProfile::kStatus),
        stop_condition(participant),
        waitset(participant),
        service(c, *models.encoder, *models.plans,
                RewardService::Sinks{[this](const msg::Reward& r) { WriteReward(r); },
                                     [this](const msg::Plan& p) { WritePlan(p); },
                                     [this](const EpisodeKey& k) { CloseEpisode(k); }},
                &msg::SteadyNs, models.exploration.get()) {
    waitset.Attach(task_reader.read_condition(), kTaskToken);
    waitset.Attach(observation_reader.read_condition(), kObservationToken);
    waitset.Attach(stop_condition.handle(), kStopToken);
  }

  // A Reward write blocks up to 1 s when a reader is full; it is tried twice, then counted
  // as dropped (ServerStatus.rewards_dropped) and logged.
  void WriteReward(const msg::Reward& r) {
    try {
      dds::RetryOnTimeout([&] { reward_writer.Write(r); }, 2);
    } catch (const std::exception& e) {
      ++rewards_dropped;
      spdlog::error("dropped Reward {}#{} step {}: {}", r.source, r.episode, r.step, e.what());
    }
  }

  void WritePlan(const msg::Plan& p) {
    try {
      plan_writer.Write(p);
    } catch (const std::exception& e) {
      spdlog::error("cannot publish Plan for {}#{}: {}", p.source, p.episode, e.what());
    }
  }

  // Disposes the episode's Plan and Reward instances so the writers do not keep them.
  void CloseEpisode(const EpisodeKey& key) {
    try {
      msg::Plan plan;
      plan.source = key.source;
      plan.episode = key.episode;
      plan_writer.Dispose(plan);
      msg::Reward reward;
      reward.source = key.source;
      reward.episode = key.episode;
      reward_writer.Dispose(reward);
    } catch (const std::exception& e) {
      spdlog::warn("cannot dispose instances of {}: {}", key.ToString(), e.what());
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
    try {
      status_writer.Write(st);
    } catch (const std::exception& e) {
      spdlog::error("cannot publish ServerStatus: {}", e.what());
    }
    spdlog::debug("status: {} active, {} waiting, queue {}, load {:.2f}, ok {}, errors {}",
                  s.episodes_active, s.episodes_waiting, s.queue_depth, s.load, s.rewards_ok,
                  s.rewards_error);
  }

  ServerConfig config;
  ServerModels models;
  std::string model_id = config.plan_source + ":" + models.encoder->id();
  dds::Participant participant;
  dds::Reader<msg::Task> task_reader;
  dds::Reader<msg::Observation> observation_reader;
  dds::Writer<msg::Reward> reward_writer;
  dds::Writer<msg::Plan> plan_writer;
  dds::Writer<msg::ServerStatus> status_writer;
  dds::GuardCondition stop_condition;
  dds::WaitSet waitset;
  RewardService service;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> rewards_dropped{0};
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
  std::vector<msg::Task> tasks;
  std::vector<msg::Observation> observations;
  while (!s.stop) {
    s.waitset.Wait(std::chrono::milliseconds(100));
    // Tasks first, so observations that arrive together with their Task need not wait.
    tasks.clear();
    s.task_reader.Take(&tasks, 256);
    for (const msg::Task& t : tasks) {
      if (s.Mine(EpisodeKey{t.source, t.episode})) s.service.OnTask(t);
    }
    observations.clear();
    s.observation_reader.Take(&observations, 256);
    for (msg::Observation& o : observations) {
      if (s.Mine(EpisodeKey{o.source, o.episode})) s.service.OnObservation(std::move(o));
    }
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
  spdlog::info("stopped");
}

}  // namespace tevir
