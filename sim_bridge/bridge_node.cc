#include "sim_bridge/bridge_node.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "idl/dds.h"
#include "idl/dds_error.h"
#include "sim_bridge/renderer.h"

namespace tevir::sim {
namespace {

constexpr int64_t kResetToken = 1;
constexpr int64_t kActionToken = 2;
constexpr int64_t kStopToken = 3;
constexpr uint32_t kMaxSteps = 100000;  // per episode, from a Reset

// One environment instance: its env, its renderer (tied to the env's model) and episode.
struct Slot {
  std::string source;
  std::unique_ptr<SimEnv> env;
  std::unique_ptr<Renderer> renderer;
  bool active = false;
  msg::Task task;  // the published Task of the current episode
  // The writers of this source's Task and Observations: the bridge's shared ones, or with
  // source partitions (docs/security.md) the slot's own, in the source's partition.
  dds::Writer<msg::Task>* task_writer = nullptr;
  dds::Writer<msg::Observation>* obs_writer = nullptr;
  std::unique_ptr<dds::Writer<msg::Task>> own_task_writer;
  std::unique_ptr<dds::Writer<msg::Observation>> own_obs_writer;
};

// A reader that stays full makes a reliable write time out after 1 s: retry a few times before
// giving up, so that a briefly slow client does not lose a step it cannot ask for again.
constexpr int kWriteAttempts = 5;

}  // namespace

struct BridgeNode::Impl {
  explicit Impl(const BridgeConfig& c)
      : config(c),
        participant(c.dds),
        reset_reader(participant, dds::kResetTopic, dds::QosProfile::kCommand),
        action_reader(participant, dds::kActionTopic, dds::QosProfile::kCommand),
        status_writer(participant, dds::kSimStatusTopic, dds::QosProfile::kCommand),
        stop_condition(participant),
        waitset(participant) {
    TEVIR_THROW_UNLESS(c.envs >= 1 && c.envs <= 256, "envs must be in [1, 256], got ", c.envs);
    TEVIR_THROW_UNLESS(c.image_size >= 8 && c.image_size <= 1024,
                       "image size must be in [8, 1024], got ", c.image_size);
    if (!participant.source_partitions()) {
      task_writer = std::make_unique<dds::Writer<msg::Task>>(participant, dds::kTaskTopic,
                                                             dds::QosProfile::kTask);
      obs_writer = std::make_unique<dds::Writer<msg::Observation>>(
          participant, dds::kObservationTopic, dds::QosProfile::kObservation);
    }
    for (int i = 0; i < c.envs; ++i) {
      Slot slot;
      slot.source = c.prefix + "/" + std::to_string(i);
      slot.task_writer = task_writer.get();
      slot.obs_writer = obs_writer.get();
      if (participant.source_partitions()) {
        const std::vector<std::string> partitions = participant.PartitionsOf(slot.source);
        slot.own_task_writer = std::make_unique<dds::Writer<msg::Task>>(
            participant, dds::kTaskTopic, dds::QosProfile::kTask, partitions);
        slot.own_obs_writer = std::make_unique<dds::Writer<msg::Observation>>(
            participant, dds::kObservationTopic, dds::QosProfile::kObservation, partitions);
        slot.task_writer = slot.own_task_writer.get();
        slot.obs_writer = slot.own_obs_writer.get();
      }
      slots.emplace(slot.source, std::move(slot));
    }
    waitset.Attach(reset_reader.read_condition(), kResetToken);
    waitset.Attach(action_reader.read_condition(), kActionToken);
    waitset.Attach(stop_condition.handle(), kStopToken);
  }

  void Answer(const std::string& source, uint64_t episode, uint32_t step, const char* command,
              msg::Status status, const std::string& message) {
    spdlog::warn("{} {}#{} step {}: {}: {}", command, source, episode, step,
                 msg::StatusName(status), message);
    msg::SimStatus s{source, episode, step, command, status, message, msg::NowNs()};
    try {
      status_writer.Write(s);
    } catch (const std::exception& e) {
      spdlog::error("cannot publish SimStatus: {}", e.what());
    }
  }

  void PublishObservation(Slot& slot) {
    const std::vector<RgbImage> images = slot.renderer->Render(slot.env->model(), slot.env->data());
    msg::Observation o;
    o.source = slot.source;
    o.episode = slot.task.episode;
    o.step = static_cast<uint32_t>(slot.env->step());
    static const char* kViews[] = {"left", "top", "close"};
    for (size_t v = 0; v < images.size(); ++v) {
      o.views.push_back(msg::Image{kViews[v], static_cast<uint32_t>(images[v].width),
                                   static_cast<uint32_t>(images[v].height), msg::Encoding::kRgb8,
                                   images[v].pixels});
    }
    o.has_sparse = true;
    o.sparse_reward = slot.env->success() ? 1.0 : 0.0;
    o.last = slot.env->done();
    o.state = slot.env->State();
    o.stamp_ns = msg::NowNs();
    const std::array<double, 4> expert = slot.env->ExpertAction();
    o.expert_action.assign(expert.begin(), expert.end());
    o.has_shaped = true;
    o.shaped_reward = slot.env->ShapedReward();
    dds::RetryOnTimeout([&] { slot.obs_writer->Write(o); }, kWriteAttempts);
    if (o.last) {
      slot.active = false;
      slot.task_writer->Dispose(slot.task);  // the episode is over: free its durable Task
    }
  }

  void HandleReset(const msg::Reset& r) {
    auto it = slots.find(r.source);
    if (it == slots.end()) {
      // Sources of other bridges are theirs; answer only those that claim our prefix.
      if (r.source.rfind(config.prefix + "/", 0) == 0) {
        Answer(r.source, r.episode, 0, "reset", msg::Status::kUnknownEpisode,
               "no environment '" + r.source + "' in this bridge (it serves " + config.prefix +
                   "/0.." + std::to_string(config.envs - 1) + ")");
      }
      return;
    }
    Slot& slot = it->second;
    const std::vector<std::string> names = TaskNames();
    if (std::find(names.begin(), names.end(), r.task_name) == names.end()) {
      Answer(r.source, r.episode, 0, "reset", msg::Status::kBadValue,
             "unknown task '" + r.task_name + "'");
      return;
    }
    if (r.max_steps > kMaxSteps) {
      Answer(r.source, r.episode, 0, "reset", msg::Status::kBadValue,
             "max_steps " + std::to_string(r.max_steps) + " is over the limit " +
                 std::to_string(kMaxSteps));
      return;
    }
    try {
      if (slot.active) slot.task_writer->Dispose(slot.task);
      slot.active = false;
      SimOptions options = config.sim;
      if (r.max_steps > 0) options.max_steps = static_cast<int>(r.max_steps);
      if (!slot.env || !slot.renderer || slot.env->task_name() != r.task_name ||
          slot.env->options().max_steps != options.max_steps) {
        // Both or neither: a failure leaves the slot without an env, never half-built.
        slot.renderer.reset();
        slot.env.reset();
        auto env = std::make_unique<SimEnv>(r.task_name, options);
        auto renderer =
            std::make_unique<Renderer>(env->model(), config.image_size, config.image_size,
                                       std::vector<std::string>{"left", "top", "close"});
        slot.env = std::move(env);
        slot.renderer = std::move(renderer);
      }
      slot.env->Reset(r.seed);
      slot.task = msg::Task{};
      slot.task.source = r.source;
      slot.task.episode = r.episode;
      slot.task.task_name = r.task_name;
      slot.task.text = r.text.empty() ? slot.env->text() : r.text;
      slot.task.overrides = r.overrides;
      if (slot.task.overrides.seed == 0) slot.task.overrides.seed = r.seed;
      slot.task.stamp_ns = msg::NowNs();
      dds::RetryOnTimeout([&] { slot.task_writer->Write(slot.task); }, kWriteAttempts);
      slot.active = true;
      PublishObservation(slot);
    } catch (const std::exception& e) {
      slot.active = false;
      Answer(r.source, r.episode, 0, "reset", msg::Status::kInternal, e.what());
    }
  }

  void HandleAction(const msg::Action& a) {
    auto it = slots.find(a.source);
    if (it == slots.end()) return;  // another bridge's source
    Slot& slot = it->second;
    if (!slot.active || slot.task.episode != a.episode) {
      Answer(a.source, a.episode, a.step, "action", msg::Status::kUnknownEpisode,
             "no running episode " + std::to_string(a.episode) + " on '" + a.source +
                 "' (send a Reset first)");
      return;
    }
    const uint32_t expected = static_cast<uint32_t>(slot.env->step()) + 1;
    if (a.step != expected) {
      Answer(a.source, a.episode, a.step, "action", msg::Status::kStepOutOfOrder,
             "action for step " + std::to_string(a.step) + ", expected step " +
                 std::to_string(expected));
      return;
    }
    if (a.values.size() != 4) {
      Answer(
          a.source, a.episode, a.step, "action", msg::Status::kBadValue,
          "an action has 4 values (dx, dy, dz, gripper), got " + std::to_string(a.values.size()));
      return;
    }
    std::array<double, 4> act{};
    for (size_t i = 0; i < 4; ++i) {
      if (!std::isfinite(a.values[i]) || std::abs(a.values[i]) > 1.0 + 1e-9) {
        Answer(a.source, a.episode, a.step, "action", msg::Status::kBadValue,
               "action[" + std::to_string(i) + "] = " + std::to_string(a.values[i]) +
                   " is not a number in [-1, 1]");
        return;
      }
      act[i] = a.values[i];
    }
    try {
      slot.env->Step(act);
      PublishObservation(slot);
    } catch (const std::exception& e) {
      Answer(a.source, a.episode, a.step, "action", msg::Status::kInternal, e.what());
    }
  }

  BridgeConfig config;
  dds::Participant participant;
  dds::Reader<msg::Reset> reset_reader;
  dds::Reader<msg::Action> action_reader;
  // Shared by all slots without source partitions; null with them.
  std::unique_ptr<dds::Writer<msg::Task>> task_writer;
  std::unique_ptr<dds::Writer<msg::Observation>> obs_writer;
  dds::Writer<msg::SimStatus> status_writer;
  dds::GuardCondition stop_condition;
  dds::WaitSet waitset;
  std::map<std::string, Slot> slots;
  std::atomic<bool> stop{false};
};

BridgeNode::BridgeNode(const BridgeConfig& config) : impl_(std::make_unique<Impl>(config)) {}
BridgeNode::~BridgeNode() = default;

std::vector<std::string> BridgeNode::sources() const {
  std::vector<std::string> out;
  for (const auto& [name, slot] : impl_->slots) out.push_back(name);
  return out;
}

void BridgeNode::Stop() {
  impl_->stop = true;
  impl_->stop_condition.Trigger();
}

void BridgeNode::Run() {
  Impl& s = *impl_;
  spdlog::info("tevir-sim serving {} environment(s) {}/0..{} on domain {} ({}x{} views)",
               s.config.envs, s.config.prefix, s.config.envs - 1, s.config.dds.domain_id,
               s.config.image_size, s.config.image_size);
  std::vector<msg::Reset> resets;
  std::vector<msg::Action> actions;
  while (!s.stop) {
    s.waitset.Wait(std::chrono::milliseconds(100));
    // A storm of Resets for one source: only the newest of a batch runs, the rest are told.
    resets.clear();
    s.reset_reader.Take(&resets, 1024);
    std::map<std::string, size_t> newest;
    for (size_t i = 0; i < resets.size(); ++i) newest[resets[i].source] = i;
    for (size_t i = 0; i < resets.size(); ++i) {
      const msg::Reset& r = resets[i];
      if (newest[r.source] != i) {
        if (s.slots.count(r.source) > 0) {
          s.Answer(r.source, r.episode, 0, "reset", msg::Status::kBusy,
                   "superseded by a newer Reset for the same source");
        }
        continue;
      }
      s.HandleReset(r);
    }
    actions.clear();
    s.action_reader.Take(&actions, 1024);
    for (const msg::Action& a : actions) s.HandleAction(a);
  }
  // The renderers' GL contexts are current on this thread: release them here.
  for (auto& [name, slot] : s.slots) {
    slot.renderer.reset();
    slot.active = false;
  }
  spdlog::info("tevir-sim stopped");
}

}  // namespace tevir::sim
