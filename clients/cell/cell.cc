#include "clients/cell/cell.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "base/stats.h"
#include "clients/cell/frame_assembler.h"
#include "clients/observation.h"
#include "clients/reward_client.h"
#include "idl/dds.h"
#include "idl/ros2/ros2_topic.h"

namespace tevir::cell {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

bool SameDomain(const dds::DdsConfig& a, const dds::DdsConfig& b) {
  return a.domain_id == b.domain_id && a.interface == b.interface && a.tag == b.tag &&
         a.extra_xml == b.extra_xml && a.max_participant_index == b.max_participant_index &&
         a.topic_prefix == b.topic_prefix && a.keystore == b.keystore && a.enclave == b.enclave;
}

// A bad frame is logged the first 3 times per camera, then every 100th.
bool ShouldLog(int64_t bad_count) { return bad_count <= 3 || bad_count % 100 == 0; }

}  // namespace

struct Cell::Impl {
  explicit Impl(CellConfig c);
  // The client first: its destructor completes pending requests through OnReward, which uses
  // the publishers and the shared counters below.
  ~Impl() { client.reset(); }

  void Run(const std::atomic<bool>& stop);
  json Status() const;

  // The run loop's pieces (run-loop thread only, except where noted).
  void TakeCameras(int64_t now);
  void TakeControl();
  void CheckCameras(int64_t now);
  void OnSet(FrameSet&& set);
  void StartEpisode(int64_t now);
  void EndEpisode(const char* why);
  void PublishStatus();
  void OnReward(const ros2::Header& header, uint64_t episode, uint32_t step, int64_t completed_ns,
                const clients::RewardResult& result);  // on the RewardClient's thread

  const CellConfig config;
  std::unique_ptr<dds::Participant> ros_participant;
  std::unique_ptr<dds::Participant> own_tevir_participant;  // when the domains differ
  const dds::Participant* tevir_participant = nullptr;

  std::vector<std::unique_ptr<ros2::Subscription<ros2::Image>>> raw;
  std::vector<std::unique_ptr<ros2::Subscription<ros2::CompressedImage>>> compressed;
  std::unique_ptr<ros2::Subscription<ros2::String>> instruction;
  std::unique_ptr<ros2::Subscription<ros2::String>> operator_commands;
  std::unique_ptr<dds::Reader<msg::Task>> tasks;
  std::unique_ptr<ros2::Publisher<ros2::TevirReward>> reward_out;
  std::unique_ptr<ros2::Publisher<ros2::Float32>> total_out;
  std::unique_ptr<ros2::Publisher<ros2::String>> status_out;
  std::unique_ptr<dds::WaitSet> waitset;
  std::unique_ptr<clients::RewardClient> client;
  std::unique_ptr<FrameAssembler> assembler;

  // Episode state (run-loop thread).
  std::string text;
  bool want_start = false;  // operator mode: a "start" is pending
  std::optional<uint64_t> episode;
  uint32_t step = 0;
  int64_t episode_started_ns = 0;
  std::optional<uint64_t> pending_task_episode;  // tevir_task mode: waiting for a set
  std::optional<uint64_t> last_task_episode;     // tevir_task mode: the last one started

  // Camera liveness (run-loop thread).
  std::vector<int64_t> last_frame_ns;
  std::vector<bool> stopped;
  int64_t started_ns = 0;
  int64_t last_status_ns = 0;

  std::atomic<bool> serving{false};  // a server was found and frames are taken

  // Shared with the RewardClient's thread.
  mutable std::mutex mu;
  std::vector<CameraCounts> counts;  // copy of the assembler's, refreshed by the run loop
  std::vector<bool> stopped_copy;
  int64_t sets = 0, sent = 0, send_failures = 0, rewards_ok = 0, episodes = 0;
  std::map<std::string, int64_t> errors;  // by status name ("TIMEOUT" for none)
  std::deque<double> latencies_ms;        // last frame of a set to its reward published
  double first_step_ms = 0.0;             // the same for an episode's first set (the plan)
  std::optional<uint64_t> episode_copy;
  std::string text_copy;
};

Cell::Impl::Impl(CellConfig c) : config(std::move(c)) {
  TEVIR_THROW_UNLESS(!config.cameras.empty(), "a cell needs at least one camera");
  const bool shared = SameDomain(config.ros_dds, config.tevir_dds);
  TEVIR_THROW_UNLESS(shared || config.ros_dds.domain_id != config.tevir_dds.domain_id,
                     "the 'ros' and 'tevir' DDS settings differ but name the same domain id ",
                     config.ros_dds.domain_id, ": give them the same settings or different ids");
  ros_participant = std::make_unique<dds::Participant>(config.ros_dds);
  if (shared) {
    tevir_participant = ros_participant.get();
  } else {
    own_tevir_participant = std::make_unique<dds::Participant>(config.tevir_dds);
    tevir_participant = own_tevir_participant.get();
  }
  waitset = std::make_unique<dds::WaitSet>(*ros_participant);
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    const CameraConfig& cam = config.cameras[i];
    if (cam.compressed) {
      compressed.push_back(std::make_unique<ros2::Subscription<ros2::CompressedImage>>(
          *ros_participant, cam.topic, config.camera_qos));
      raw.push_back(nullptr);
      waitset->Attach(compressed.back()->read_condition(), static_cast<int64_t>(i));
    } else {
      raw.push_back(std::make_unique<ros2::Subscription<ros2::Image>>(*ros_participant, cam.topic,
                                                                      config.camera_qos));
      compressed.push_back(nullptr);
      waitset->Attach(raw.back()->read_condition(), static_cast<int64_t>(i));
    }
  }
  if (!config.instruction_topic.empty()) {
    instruction = std::make_unique<ros2::Subscription<ros2::String>>(
        *ros_participant, config.instruction_topic, ros2::Qos::kDefault);
  }
  if (config.episode.start == EpisodeStart::kOperator) {
    operator_commands = std::make_unique<ros2::Subscription<ros2::String>>(
        *ros_participant, config.episode.operator_topic, ros2::Qos::kDefault);
  }
  if (config.episode.start == EpisodeStart::kTevirTask) {
    tasks = std::make_unique<dds::Reader<msg::Task>>(
        *tevir_participant, dds::kTaskTopic, dds::QosProfile::kTask,
        tevir_participant->PartitionsOf(config.source));
  }
  reward_out = std::make_unique<ros2::Publisher<ros2::TevirReward>>(
      *ros_participant, config.reward_topic, ros2::Qos::kDefault);
  total_out = std::make_unique<ros2::Publisher<ros2::Float32>>(
      *ros_participant, config.reward_total_topic, ros2::Qos::kDefault);
  status_out = std::make_unique<ros2::Publisher<ros2::String>>(
      *ros_participant, config.status_topic, ros2::Qos::kDefault);
  client = std::make_unique<clients::RewardClient>(*tevir_participant, config.source);
  assembler =
      std::make_unique<FrameAssembler>(config, [this](FrameSet&& set) { OnSet(std::move(set)); });
  text = config.text;
  last_frame_ns.assign(config.cameras.size(), 0);
  stopped.assign(config.cameras.size(), false);
  stopped_copy = stopped;
  counts.resize(config.cameras.size());
}

void Cell::Impl::Run(const std::atomic<bool>& stop) {
  spdlog::info("cell '{}': waiting up to {:.0f} s for a reward server", config.source,
               config.server_wait_s);
  const msg::ServerStatus server = client->WaitForServer(
      std::chrono::milliseconds(static_cast<int64_t>(config.server_wait_s * 1000)));
  spdlog::info("cell '{}': server '{}' is up; {} cameras, task '{}', rewards on {}", config.source,
               server.server_id, config.cameras.size(), config.task, config.reward_topic);
  started_ns = msg::SteadyNs();
  last_status_ns = started_ns;
  serving = true;
  while (!stop.load()) {
    waitset->Wait(std::chrono::milliseconds(20));
    const int64_t now = msg::SteadyNs();
    TakeControl();
    TakeCameras(now);
    CheckCameras(now);
    if (episode && config.episode.timeout_s > 0 &&
        now - episode_started_ns > static_cast<int64_t>(config.episode.timeout_s * 1e9)) {
      EndEpisode("timeout");
    }
    if (now - last_status_ns >= static_cast<int64_t>(config.status_period_s * 1e9)) {
      PublishStatus();
      last_status_ns = now;
    }
  }
  if (episode) EndEpisode("cell stopped");
  PublishStatus();
  serving = false;
}

void Cell::Impl::TakeControl() {
  if (instruction) {
    std::vector<ros2::String> got;
    instruction->Take(&got);
    for (const ros2::String& s : got) {
      if (s.data.empty() || s.data == text) continue;
      spdlog::info("cell '{}': instruction \"{}\"", config.source, s.data);
      text = s.data;
      if (episode) EndEpisode("new instruction");
    }
  }
  if (operator_commands) {
    std::vector<ros2::String> got;
    operator_commands->Take(&got);
    for (const ros2::String& s : got) {
      if (s.data == "start") {
        if (episode) EndEpisode("operator start");
        want_start = true;
      } else if (s.data == "stop" || s.data == "end") {
        want_start = false;
        if (episode) EndEpisode("operator stop");
      } else {
        spdlog::warn("cell '{}': unknown operator command \"{}\" (start, stop)", config.source,
                     s.data);
      }
    }
  }
  if (tasks) {
    std::vector<msg::Task> got;
    tasks->Take(&got);
    for (const msg::Task& t : got) {
      if (t.source != config.source) continue;
      if (last_task_episode && *last_task_episode == t.episode) continue;  // running or ended
      if (episode) EndEpisode("new task");
      pending_task_episode = t.episode;
      text = t.text;
    }
  }
}

void Cell::Impl::TakeCameras(int64_t now) {
  std::vector<ros2::Image> images;
  std::vector<ros2::CompressedImage> packed;
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    std::string error;
    auto report = [&](bool ok) {
      if (ok) return;
      const CameraCounts& c = assembler->counts()[i];
      if (ShouldLog(c.bad())) {
        spdlog::warn("cell '{}': camera '{}' ({}): frame refused ({} bad so far): {}",
                     config.source, config.cameras[i].view, config.cameras[i].topic, c.bad(),
                     error);
      }
    };
    if (raw[i]) {
      images.clear();
      raw[i]->Take(&images);
      for (const ros2::Image& m : images) {
        last_frame_ns[i] = now;
        report(assembler->Add(static_cast<int>(i), m, now, &error));
      }
    } else {
      packed.clear();
      compressed[i]->Take(&packed);
      for (const ros2::CompressedImage& m : packed) {
        last_frame_ns[i] = now;
        report(assembler->Add(static_cast<int>(i), m, now, &error));
      }
    }
  }
  std::lock_guard<std::mutex> lock(mu);
  counts = assembler->counts();
}

void Cell::Impl::CheckCameras(int64_t now) {
  bool changed = false;
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    const int64_t since = last_frame_ns[i] > 0 ? last_frame_ns[i] : started_ns;
    const bool silent = now - since > static_cast<int64_t>(config.camera_timeout_s * 1e9);
    if (silent == stopped[i]) continue;
    stopped[i] = silent;
    changed = true;
    if (silent) {
      spdlog::warn("cell '{}': camera '{}' ({}) stopped: no frame for {:.2f} s", config.source,
                   config.cameras[i].view, config.cameras[i].topic, (now - since) / 1e9);
    } else {
      spdlog::info("cell '{}': camera '{}' ({}) is back", config.source, config.cameras[i].view,
                   config.cameras[i].topic);
    }
  }
  if (changed) {
    {
      std::lock_guard<std::mutex> lock(mu);
      stopped_copy = stopped;
    }
    PublishStatus();
    last_status_ns = now;
  }
}

void Cell::Impl::StartEpisode(int64_t now) {
  if (config.episode.start == EpisodeStart::kTevirTask) {
    episode = *pending_task_episode;
    last_task_episode = episode;
    pending_task_episode.reset();
  } else {
    clients::EpisodeSpec spec;
    spec.task_name = config.task;
    spec.text = text;
    spec.overrides.seed = config.plan_seed;
    episode = client->StartEpisode(spec);
    want_start = false;
  }
  step = 0;
  episode_started_ns = now;
  spdlog::info("cell '{}': episode {} starts: task '{}', \"{}\"", config.source, *episode,
               config.task, text);
  std::lock_guard<std::mutex> lock(mu);
  ++episodes;
  episode_copy = episode;
  text_copy = text;
}

void Cell::Impl::EndEpisode(const char* why) {
  spdlog::info("cell '{}': episode {} ends after {} sets ({})", config.source, *episode, step, why);
  if (config.episode.start != EpisodeStart::kTevirTask) {
    try {
      client->EndEpisode(*episode);
    } catch (const std::exception& e) {
      spdlog::warn("cell '{}': the Task of episode {} was not disposed: {}", config.source,
                   *episode, e.what());
    }
  }
  episode.reset();  // frames waiting in the synchroniser go to the next episode
  std::lock_guard<std::mutex> lock(mu);
  episode_copy.reset();
}

void Cell::Impl::OnSet(FrameSet&& set) {
  const int64_t now = msg::SteadyNs();
  {
    std::lock_guard<std::mutex> lock(mu);
    ++sets;
  }
  if (!episode) {
    const bool can_start = config.episode.start == EpisodeStart::kFirstSet ? !text.empty()
                           : config.episode.start == EpisodeStart::kOperator
                               ? want_start && !text.empty()
                               : pending_task_episode.has_value();
    if (!can_start) return;
    try {
      StartEpisode(now);
    } catch (const std::exception& e) {
      spdlog::warn("cell '{}': episode not started ({}); the set is skipped", config.source,
                   e.what());
      std::lock_guard<std::mutex> lock(mu);
      ++send_failures;
      return;
    }
  }
  std::vector<std::string> names;
  for (const CameraConfig& cam : config.cameras) names.push_back(cam.view);
  msg::Observation obs = MakeObservation(config.source, *episode, step, names, set.views);
  obs.stamp_ns = set.header.stamp.ToNs();
  const bool last = config.episode.max_steps > 0 && step + 1 >= config.episode.max_steps;
  obs.last = last;
  const uint64_t ep = *episode;
  const uint32_t st = step++;
  const ros2::Header header = set.header;
  const int64_t completed = set.completed_ns;
  try {
    client->Send(obs,
                 std::chrono::milliseconds(static_cast<int64_t>(config.reward_timeout_s * 1000)),
                 [this, header, ep, st, completed](const clients::RewardResult& r) {
                   OnReward(header, ep, st, completed, r);
                 });
    std::lock_guard<std::mutex> lock(mu);
    ++sent;
  } catch (const std::exception& e) {
    spdlog::warn("cell '{}': observation {} of episode {} not sent: {}", config.source, st, ep,
                 e.what());
    std::lock_guard<std::mutex> lock(mu);
    ++send_failures;
  }
  if (last) EndEpisode("max_steps");
}

void Cell::Impl::OnReward(const ros2::Header& header, uint64_t episode_id, uint32_t step_id,
                          int64_t completed_ns, const clients::RewardResult& result) {
  ros2::TevirReward out;
  out.header = header;
  out.source = config.source;
  out.episode = episode_id;
  out.step = step_id;
  std::string error_name;
  if (result.reward) {
    const msg::Reward& r = *result.reward;
    out.status = static_cast<uint8_t>(r.status);
    out.message = r.message;
    out.total = r.total;
    out.dist = r.dist;
    out.prog = r.prog;
    out.expl = r.expl;
    out.h_star = r.h_star;
    out.m = r.m;
  } else {
    try {
      std::rethrow_exception(result.error);
    } catch (const clients::StatusError& e) {
      out.status = static_cast<uint8_t>(e.status());
      out.message = e.what();
      error_name = msg::StatusName(e.status());
    } catch (const clients::TimeoutError& e) {
      // No reward came: published as INTERNAL, counted as TIMEOUT.
      out.status = static_cast<uint8_t>(msg::Status::kInternal);
      out.message = e.what();
      error_name = "TIMEOUT";
    } catch (const std::exception& e) {
      out.status = static_cast<uint8_t>(msg::Status::kInternal);
      out.message = e.what();
      error_name = "INTERNAL";
    }
  }
  try {
    reward_out->Publish(out);
    if (result.reward) total_out->Publish(ros2::Float32{static_cast<float>(out.total)});
  } catch (const std::exception& e) {
    spdlog::warn("cell '{}': reward of step {} not published: {}", config.source, step_id,
                 e.what());
  }
  const double latency_ms = (msg::SteadyNs() - completed_ns) / 1e6;
  std::lock_guard<std::mutex> lock(mu);
  if (result.reward) {
    ++rewards_ok;
    if (step_id == 0) {
      first_step_ms = latency_ms;  // waits for the episode's plan
    } else {
      latencies_ms.push_back(latency_ms);
      if (latencies_ms.size() > 10000) latencies_ms.pop_front();
    }
  } else {
    ++errors[error_name];
  }
}

json Cell::Impl::Status() const {
  std::lock_guard<std::mutex> lock(mu);
  json cams = json::array();
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    const CameraCounts& c = counts[i];
    cams.push_back({{"view", config.cameras[i].view},
                    {"topic", config.cameras[i].topic},
                    {"received", c.received},
                    {"used", c.used},
                    {"dropped_by_sync", c.dropped},
                    {"bad_encoding", c.bad_encoding},
                    {"bad_layout", c.bad_layout},
                    {"undecodable", c.undecodable},
                    {"out_of_order", c.out_of_order},
                    {"stopped", static_cast<bool>(stopped_copy[i])}});
  }
  const std::vector<double> lat(latencies_ms.begin(), latencies_ms.end());
  return json{{"source", config.source},
              {"serving", serving.load()},
              {"task", config.task},
              {"text", text_copy},
              {"episode", episode_copy ? json(*episode_copy) : json(nullptr)},
              {"episodes", episodes},
              {"cameras", cams},
              {"sets", sets},
              {"sent", sent},
              {"send_failures", send_failures},
              {"rewards_ok", rewards_ok},
              {"errors", errors},
              {"latency_ms",
               {{"p50", Percentile(lat, 50)}, {"p99", Percentile(lat, 99)}, {"n", lat.size()}}},
              {"first_step_ms", first_step_ms}};
}

void Cell::Impl::PublishStatus() {
  try {
    status_out->Publish(ros2::String{Status().dump()});
  } catch (const std::exception& e) {
    spdlog::warn("cell '{}': status not published: {}", config.source, e.what());
  }
}

Cell::Cell(CellConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
Cell::~Cell() = default;
void Cell::Run(const std::atomic<bool>& stop) { impl_->Run(stop); }
nlohmann::json Cell::Status() const { return impl_->Status(); }

}  // namespace tevir::cell
