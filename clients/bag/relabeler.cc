#include "clients/bag/relabeler.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "clients/bag/bag_topics.h"
#include "clients/bag/closed_loop.h"
#include "clients/bag/recorder.h"
#include "clients/bag/relabel_report.h"
#include "clients/bag/relabel_server.h"
#include "idl/raw_topic.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;

// A recorded episode: its Task and its observations (ids in the bag, in receive order).
struct Recorded {
  std::string source;
  uint64_t episode = 0;
  std::optional<msg::Task> task;
  std::vector<int64_t> observation_ids;
  std::vector<int64_t> observation_ns;
  std::vector<int64_t> old_reward_ids;  // the recorded Rewards of the episode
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
  RelabelServer server(RelabelServerOptions{options.config, options.bundle, options.connect,
                                            options.dds, options.server_bin,
                                            options.out + "/logs"});
  const dds::DdsConfig& dds = server.dds();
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
      if (fresh) recorded.push_back(Recorded{e.source, e.episode, {}, {}, {}, {}});
      recorded[it->second].observation_ids.push_back(e.id);
      recorded[it->second].observation_ns.push_back(e.timestamp);
    }
    if (old_reward_topic != nullptr) {
      for (const BagIndexEntry& e : reader.Index(old_reward_topic->id)) {
        const auto it = by_key.find({e.source, e.episode});
        if (!e.disposed && it != by_key.end()) recorded[it->second].old_reward_ids.push_back(e.id);
      }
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

  // 2. The server: our own on a private domain (started again if it exits), or the running one.
  fs::create_directories(options.out);
  server.Launch();
  ClosedLoopOptions loop_options;
  loop_options.parallel = options.parallel;
  loop_options.window = options.window;
  loop_options.timeout_s = options.timeout_s;
  loop_options.server_wait_s = options.server_wait_s;
  loop_options.source_prefix = RelabelSourcePrefix("relabel");
  ClosedLoop loop(participant, loop_options, [&] { server.RestartIfExited(); });
  const msg::ServerStatus status = loop.WaitForServer(0, stop);
  summary.model_id = status.model_id;
  summary.server_id = status.server_id;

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
  const std::string prefix =
      obs_topic->name.substr(0, obs_topic->name.size() - std::string("observation").size());
  auto new_topic = [&](const BagTopic* old, dds::TopicKind kind) {
    const dds::TopicInfo* info = nullptr;
    for (const dds::TopicInfo& t : dds::AllTopics())
      if (t.kind == kind) info = &t;
    return writer.AddTopic(BagTopic{0, old ? old->name : prefix + info->short_name, info->type_name,
                                    "cdr", dds::DescribeQos(info->profile)},
                           ProtocolIdl());
  };
  const int64_t reward_out = new_topic(old_reward_topic, dds::TopicKind::kReward);
  const int64_t plan_out = new_topic(old_plan_topic, dds::TopicKind::kPlan);
  ReportWriter report(options.out, options.curves);

  // 4. The closed loop over the episodes that have a Task.
  std::vector<std::optional<RelabelEpisode>> done(recorded.size());
  std::vector<size_t> scored_of;  // loop episode -> recorded episode
  std::vector<ScoreEpisode> episodes;
  for (size_t i = 0; i < recorded.size(); ++i) {
    const Recorded& rec = recorded[i];
    RelabelEpisode result;
    result.source = rec.source;
    result.episode = rec.episode;
    result.steps = static_cast<int64_t>(rec.observation_ids.size());
    if (!rec.task) {
      result.skipped = "no Task recorded for it";
      done[i] = std::move(result);
      continue;
    }
    scored_of.push_back(i);
    episodes.push_back(
        ScoreEpisode{clients::EpisodeSpec{rec.task->task_name, rec.task->text, rec.task->overrides},
                     rec.observation_ids.size(), [&reader, &obs_codec, &rec] {
                       std::vector<msg::Observation> out;
                       for (const BagMessage& m : reader.Messages(rec.observation_ids))
                         out.push_back(obs_codec.Decode<msg::Observation>(m.data));
                       return out;
                     }});
  }
  auto copy_stats = [&](const ClosedLoopStats& st) {
    summary.parallel = st.parallel;
    summary.answered = st.answered;
    summary.episodes_done = st.episodes_done;
    summary.busy_retries = st.busy_retries;
    summary.restarts = st.restarts;
    summary.write_retries = st.write_retries;
    summary.seconds = st.seconds;
    summary.observations_per_s = st.observations_per_s;
  };
  // A finished episode: its new Reward and Plan samples under the recorded key, and its report.
  auto finish = [&](size_t loop_index, ScoredEpisode&& scored) {
    const size_t idx = scored_of[loop_index];
    const Recorded& rec = recorded[idx];
    RelabelEpisode result;
    result.source = rec.source;
    result.episode = rec.episode;
    result.task_name = rec.task->task_name;
    result.text = rec.task->text;
    result.steps = static_cast<int64_t>(rec.observation_ids.size());
    result.attempts = scored.attempts;
    result.busy_retries = scored.busy_retries;
    result.timeouts = scored.timeouts;
    result.plan_changes = scored.plan_changes;
    for (size_t i = 0; i < scored.answers.size(); ++i) {
      msg::Reward& r = scored.answers[i];
      r.source = rec.source;
      r.episode = rec.episode;
      const int64_t at = rec.observation_ns[i] + (scored.received_ns[i] - scored.sent_ns[i]);
      writer.Write(BagMessage{0, reward_out, at, at, rec.source, rec.episode,
                              reward_codec.Encode(r), false});
      ++result.new_status[msg::StatusName(r.status)];
      ++summary.new_status[msg::StatusName(r.status)];
    }
    if (scored.plan) {
      msg::Plan p = *scored.plan;
      p.source = rec.source;
      p.episode = rec.episode;
      const int64_t at = rec.observation_ns[0] + (scored.plan_received_ns - scored.sent_ns[0]);
      writer.Write(
          BagMessage{0, plan_out, at, at, rec.source, rec.episode, plan_codec.Encode(p), false});
      result.plan = true;
    }
    writer.Commit();
    // The recorded rewards of the episode, to compare.
    std::vector<msg::Reward> old;
    for (const BagMessage& m : reader.Messages(rec.old_reward_ids))
      old.push_back(reward_codec.Decode<msg::Reward>(m.data));
    report.AddEpisode(&result, scored.answers, old, scored.received_ns, scored.sent_ns);
    done[idx] = std::move(result);
  };
  const bool finished = loop.Run(
      std::move(episodes), finish,
      [&](const ClosedLoopStats& st) {
        copy_stats(st);
        if (progress) progress(summary);
      },
      stop);
  copy_stats(loop.stats());
  summary.interrupted = !finished;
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
