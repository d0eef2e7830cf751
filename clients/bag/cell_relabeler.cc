#include "clients/bag/cell_relabeler.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/bag/bag_topics.h"
#include "clients/bag/closed_loop.h"
#include "clients/bag/relabel_server.h"
#include "clients/bag/rosbag2/rosbag2_bag.h"
#include "clients/cell/cell_config.h"
#include "clients/cell/frame_assembler.h"
#include "clients/observation.h"
#include "idl/ros2/ros2_topic.h"

namespace tevir::bag {

const char* TevirRewardMsg();  // generated from idl/ros2/tevir_msgs/msg/Reward.msg

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kImageType = "sensor_msgs/msg/Image";
constexpr const char* kCompressedType = "sensor_msgs/msg/CompressedImage";
constexpr const char* kStringType = "std_msgs/msg/String";
constexpr const char* kRewardType = "tevir_msgs/msg/Reward";

// tevir_msgs/msg/Reward as rosbag2 stores a definition (ros2msg): the message, then each
// dependency after a separator line.
std::string RewardDefinition() {
  const std::string sep(80, '=');
  return std::string(TevirRewardMsg()) + "\n" + sep +
         "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + sep +
         "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
}

// A synchronised set from the bag: its views and where it came from.
struct BagSet {
  cell::FrameSet set;
  int64_t completed_bag_ns = 0;  // bag receive time of the set's last frame
};

}  // namespace

CellRelabelSummary RelabelCell(const CellRelabelOptions& options,
                               const std::function<void(int64_t, int64_t)>& progress,
                               const std::atomic<bool>* stop) {
  TEVIR_THROW_UNLESS(options.window >= 1, "--window must be at least 1, got ", options.window);
  TEVIR_THROW_UNLESS(options.timeout_s > 0, "--timeout must be positive");
  TEVIR_THROW_UNLESS(options.connect || !options.config.empty(),
                     "relabel needs --config (a server of its own) or --connect (a running one)");
  TEVIR_THROW_UNLESS(options.bag_storage.empty() || options.bag_storage == "sqlite3" ||
                         options.bag_storage == "mcap",
                     "--bag must be sqlite3 or mcap, got '", options.bag_storage, "'");
  TEVIR_THROW_UNLESS(!fs::exists(options.out), "output folder '", options.out,
                     "' exists already; relabel writes a new one");

  // 1. The cell config, with the command line's task and text; the bag's camera topics.
  cell::CellConfig config;
  try {
    YAML::Node root = YAML::LoadFile(options.cell);
    if (!options.task.empty()) root["task"] = options.task;
    if (!options.text.empty()) root["text"] = options.text;
    config = cell::ParseCellConfig(YAML::Dump(root));
  } catch (const YAML::Exception& e) {
    throw InvalidArgument("cannot read cell config '" + options.cell + "': " + e.what());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("'" + options.cell + "': " + e.what());
  }
  rosbag2::Rosbag2Reader reader(options.in);
  std::vector<std::string> camera_topics;
  for (const cell::CameraConfig& cam : config.cameras) {
    const int t = reader.TopicIndex(cam.topic);
    TEVIR_THROW_UNLESS(t >= 0, options.in, " has no topic ", cam.topic, " (view '", cam.view, "')");
    const std::string& type = reader.topics()[static_cast<size_t>(t)].metadata.type;
    const char* want = cam.compressed ? kCompressedType : kImageType;
    TEVIR_THROW_UNLESS(type == want, "topic ", cam.topic, " (view '", cam.view, "') is ", type,
                       " in ", options.in, ", the cell config reads it as ", want);
    camera_topics.push_back(cam.topic);
  }

  RelabelServer server(RelabelServerOptions{options.config, options.bundle, options.connect,
                                            options.dds, options.server_bin,
                                            options.out + "/logs"});
  const dds::Participant participant(server.dds());

  CellRelabelSummary summary;
  summary.task = config.task;
  summary.text = config.text;
  if (summary.text.empty() && !config.instruction_topic.empty() &&
      reader.TopicIndex(config.instruction_topic) >= 0) {
    reader.ForEach({config.instruction_topic},
                   [&](size_t, int64_t, const std::vector<uint8_t>& cdr) {
                     summary.text = ros2::Deserialize<ros2::String>(participant, cdr).data;
                     return summary.text.empty();
                   });
  }
  TEVIR_THROW_UNLESS(!summary.text.empty(), "no instruction: give --text (the cell config has ",
                     config.instruction_topic.empty()
                         ? "no text"
                         : "no text and the bag no message on " + config.instruction_topic,
                     ")");

  // 2. The cameras synchronised as the live cell does, in the bag's receive order.
  std::vector<BagSet> sets;
  cell::FrameAssembler assembler(config, [&](cell::FrameSet&& s) {
    const int64_t completed = s.completed_ns;  // the bag time of its last frame
    sets.push_back(BagSet{std::move(s), completed});
  });
  std::vector<int> camera_of(reader.topics().size(), -1);
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    camera_of[static_cast<size_t>(reader.TopicIndex(config.cameras[i].topic))] =
        static_cast<int>(i);
  }
  int64_t bad_cdr = 0;
  reader.ForEach(camera_topics, [&](size_t topic, int64_t ts, const std::vector<uint8_t>& cdr) {
    const int cam = camera_of[topic];
    ++summary.frames;
    std::string error;
    try {
      if (config.cameras[static_cast<size_t>(cam)].compressed) {
        assembler.Add(cam, ros2::Deserialize<ros2::CompressedImage>(participant, cdr), ts, &error);
      } else {
        assembler.Add(cam, ros2::Deserialize<ros2::Image>(participant, cdr), ts, &error);
      }
    } catch (const InvalidArgument&) {
      ++bad_cdr;  // not a sample of the type: counted, skipped
    }
    return stop == nullptr || !stop->load();
  });
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    const cell::CameraCounts& c = assembler.counts()[i];
    summary.cameras.push_back({{"received", c.received},
                               {"used", c.used},
                               {"dropped_by_sync", c.dropped},
                               {"bad_encoding", c.bad_encoding},
                               {"bad_layout", c.bad_layout},
                               {"undecodable", c.undecodable},
                               {"out_of_order", c.out_of_order}});
  }
  summary.sets = static_cast<int64_t>(sets.size());
  TEVIR_THROW_UNLESS(!sets.empty(), options.in, ": the cameras ", camera_topics.size(),
                     " topics gave no synchronised set (", summary.frames, " frames, ", bad_cdr,
                     " not decodable as their type)");

  // Episodes: the whole recording, cut by the config's max_steps or timeout_s if set.
  std::vector<std::pair<size_t, size_t>> ranges;  // [begin, end) into sets
  for (size_t b = 0; b < sets.size();) {
    size_t e = b + 1;
    const int64_t start = sets[b].set.header.stamp.ToNs();
    while (e < sets.size() && (config.episode.max_steps == 0 || e - b < config.episode.max_steps) &&
           (config.episode.timeout_s <= 0 ||
            sets[e].set.header.stamp.ToNs() - start <=
                static_cast<int64_t>(config.episode.timeout_s * 1e9))) {
      ++e;
    }
    ranges.push_back({b, e});
    b = e;
  }
  summary.episodes = static_cast<int64_t>(ranges.size());

  // 3. The server, and the closed loop.
  fs::create_directories(options.out);
  server.Launch();
  ClosedLoopOptions loop_options;
  loop_options.window = options.window;
  loop_options.timeout_s = options.timeout_s;
  loop_options.server_wait_s = options.server_wait_s;
  loop_options.parallel = 1;  // one cell: its episodes in order
  loop_options.source_prefix = RelabelSourcePrefix("relabel-cell");
  ClosedLoop loop(participant, loop_options, [&] { server.RestartIfExited(); });
  const msg::ServerStatus status = loop.WaitForServer(0, stop);
  summary.model_id = status.model_id;
  summary.server_id = status.server_id;

  std::vector<std::string> names;
  for (const cell::CameraConfig& cam : config.cameras) names.push_back(cam.view);
  std::vector<ScoreEpisode> episodes;
  for (const auto& [b, e] : ranges) {
    clients::EpisodeSpec spec{config.task, summary.text, {}};
    spec.overrides.seed = config.plan_seed;
    const size_t begin = b, end = e;
    episodes.push_back(ScoreEpisode{spec, end - begin, [&sets, &names, begin, end] {
                                      std::vector<msg::Observation> out;
                                      for (size_t i = begin; i < end; ++i) {
                                        msg::Observation o =
                                            MakeObservation("", 0, static_cast<uint32_t>(i - begin),
                                                            names, sets[i].set.views);
                                        o.stamp_ns = sets[i].set.header.stamp.ToNs();
                                        o.last = i + 1 == end;
                                        out.push_back(std::move(o));
                                      }
                                      return out;
                                    }});
  }
  std::vector<std::optional<ScoredEpisode>> scored(ranges.size());
  const int64_t total = summary.sets;
  const bool finished = loop.Run(
      std::move(episodes), [&](size_t i, ScoredEpisode&& s) { scored[i] = std::move(s); },
      [&](const ClosedLoopStats& st) {
        if (progress) progress(st.answered, total);
      },
      stop);
  summary.interrupted = !finished;
  summary.seconds = loop.stats().seconds;
  summary.observations_per_s = loop.stats().observations_per_s;

  // 4. rewards.csv and rewards.json, and the new bag.
  std::ofstream csv(options.out + "/rewards.csv");
  csv << "episode,step,stamp_ns,spread_ns,bag_time_ns,status,total,dist,prog,expl,h_star,m\n";
  json episodes_json = json::array();
  std::vector<ros2::TevirReward> bag_rewards;
  std::vector<int64_t> bag_times;
  for (size_t k = 0; k < ranges.size(); ++k) {
    if (!scored[k]) continue;
    const auto [b, e] = ranges[k];
    const ScoredEpisode& s = *scored[k];
    json steps = json::array();
    double ret = 0.0;
    for (size_t i = 0; i < s.answers.size(); ++i) {
      const msg::Reward& r = s.answers[i];
      const BagSet& set = sets[b + i];
      const std::string st = msg::StatusName(r.status);
      ++summary.status[st];
      if (r.status == msg::Status::kOk) ++summary.rewards_ok, ret += r.total;
      csv << k << ',' << i << ',' << set.set.header.stamp.ToNs() << ',' << set.set.spread_ns << ','
          << set.completed_bag_ns << ',' << st << ',' << r.total << ',' << r.dist << ',' << r.prog
          << ',' << r.expl << ',' << r.h_star << ',' << r.m << '\n';
      steps.push_back({{"step", i},
                       {"stamp_ns", set.set.header.stamp.ToNs()},
                       {"status", st},
                       {"total", r.total},
                       {"dist", r.dist},
                       {"prog", r.prog},
                       {"expl", r.expl},
                       {"h_star", r.h_star},
                       {"m", r.m}});
      ros2::TevirReward out;
      out.header = set.set.header;
      out.source = config.source;
      out.episode = k;
      out.step = static_cast<uint32_t>(i);
      out.status = static_cast<uint8_t>(r.status);
      out.message = r.message;
      out.total = r.total, out.dist = r.dist, out.prog = r.prog, out.expl = r.expl;
      out.h_star = r.h_star, out.m = r.m;
      bag_rewards.push_back(std::move(out));
      // In the bag, a reward comes as long after its set's last frame as it took here, and
      // never before the previous one (a live cell publishes them in order).
      int64_t at = set.completed_bag_ns + (s.received_ns[i] - s.sent_ns[i]);
      if (!bag_times.empty()) at = std::max(at, bag_times.back());
      bag_times.push_back(at);
    }
    episodes_json.push_back({{"episode", k},
                             {"sets", e - b},
                             {"first_stamp_ns", sets[b].set.header.stamp.ToNs()},
                             {"return", ret},
                             {"attempts", s.attempts},
                             {"steps", steps}});
  }
  csv.close();

  if (!options.bag_storage.empty()) {
    rosbag2::Rosbag2WriterOptions wo;
    wo.storage_identifier = options.bag_storage;
    summary.bag = options.out + "/bag";
    rosbag2::Rosbag2Writer writer(summary.bag, wo);
    std::vector<size_t> out_topic(reader.topics().size());
    for (size_t t = 0; t < reader.topics().size(); ++t) {
      out_topic[t] = writer.AddTopic(reader.topics()[t].metadata, reader.topics()[t].definition);
    }
    rosbag2::TopicMetadata reward_topic;
    reward_topic.name = config.reward_topic;
    reward_topic.type = kRewardType;
    reward_topic.serialization_format = "cdr";
    reward_topic.qos = {rosbag2::QosProfile{}};  // reliable, volatile, keep_last 10
    const size_t reward_index =
        writer.AddTopic(reward_topic, rosbag2::MessageDefinition{"ros2msg", RewardDefinition()});
    // The recording and the rewards merged in time order.
    size_t next = 0;
    auto write_rewards_until = [&](int64_t ts) {
      while (next < bag_rewards.size() && bag_times[next] <= ts) {
        writer.Write(reward_index, bag_times[next],
                     ros2::Serialize(participant, bag_rewards[next]));
        ++next;
      }
    };
    reader.ForEach({}, [&](size_t topic, int64_t ts, const std::vector<uint8_t>& cdr) {
      write_rewards_until(ts);
      writer.Write(out_topic[topic], ts, cdr);
      return true;
    });
    write_rewards_until(std::numeric_limits<int64_t>::max());
    writer.Close();
  }

  json report = {{"tool", "tevir-bag relabel --cell"},
                 {"bag", fs::absolute(options.in).string()},
                 {"cell", fs::absolute(options.cell).string()},
                 {"model_id", summary.model_id},
                 {"server_id", summary.server_id},
                 {"task", summary.task},
                 {"text", summary.text},
                 {"frames", summary.frames},
                 {"frames_not_decodable", bad_cdr},
                 {"cameras", json::array()},
                 {"sets", summary.sets},
                 {"rewards_ok", summary.rewards_ok},
                 {"status", summary.status},
                 {"seconds", summary.seconds},
                 {"observations_per_s", summary.observations_per_s},
                 {"interrupted", summary.interrupted},
                 {"new_bag", summary.bag},
                 {"episodes", episodes_json}};
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    json c = summary.cameras[i];
    c["view"] = config.cameras[i].view;
    c["topic"] = config.cameras[i].topic;
    report["cameras"].push_back(c);
  }
  std::ofstream(options.out + "/rewards.json") << report.dump(2) << "\n";
  return summary;
}

}  // namespace tevir::bag
