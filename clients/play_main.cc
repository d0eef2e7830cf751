// tevir-play: plays a demonstration (or a drawn synthetic episode) to a running tevir-server
// over DDS, one observation at a time, and prints each reward as it arrives.
//
//   tevir-play make-demo --out DIR [--seed S] [--steps N]   write a synthetic expert demo
//   tevir-play run [--demo DIR | --seed S --policy expert|random] [--json] ...

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/model/demonstration.h"

namespace {

using namespace tevir;

struct RunOptions {
  uint32_t domain = 0;
  std::string tag;
  std::string keystore;  // DDS Security (docs/security.md)
  std::string enclave;
  std::string source = "tevir-play";
  uint64_t episode = 1;
  std::string task = "drawer-open";
  std::string text = "Open a drawer.";
  std::string demo_dir;
  uint64_t seed = 1;
  int steps = 40;
  std::string policy = "expert";
  double timeout_s = 10.0;
  bool json = false;
  bool png = false;
};

msg::Image ToWire(const std::string& name, const RgbImage& image, bool png) {
  msg::Image out;
  out.name = name;
  out.width = static_cast<uint32_t>(image.width);
  out.height = static_cast<uint32_t>(image.height);
  out.encoding = png ? msg::Encoding::kPng : msg::Encoding::kRgb8;
  out.data = png ? EncodePng(image) : image.pixels;
  return out;
}

int Run(const RunOptions& o) {
  // The frames to play: a demonstration folder, or the synthetic scene.
  std::vector<std::string> views = SyntheticScene::views();
  std::vector<std::vector<RgbImage>> frames;
  std::vector<bool> success;
  if (!o.demo_dir.empty()) {
    Demonstration demo = LoadDemonstration(o.demo_dir, views);
    for (size_t t = 0; t < demo.frames.size(); ++t) {
      success.push_back(demo.success_step >= 0 && static_cast<int>(t) >= demo.success_step);
    }
    frames = std::move(demo.frames);
  } else {
    SyntheticScene scene(o.seed);
    for (int t = 0; t < o.steps; ++t) {
      const bool expert = o.policy == "expert";
      const SceneState s =
          expert ? scene.ExpertState(static_cast<double>(t) / (o.steps - 1)) : scene.RandomState(t);
      frames.push_back(scene.Render(s));
      success.push_back(expert && t == o.steps - 1);
    }
  }

  dds::DdsConfig config;
  config.domain_id = o.domain;
  config.tag = o.tag;
  config.keystore = o.keystore;
  config.enclave = o.enclave;
  dds::Participant participant(config);
  const std::vector<std::string> partitions = participant.PartitionsOf(o.source);
  dds::Writer<msg::Task> task_writer(participant, dds::kTaskTopic, dds::QosProfile::kTask,
                                     partitions);
  dds::Writer<msg::Observation> obs_writer(participant, dds::kObservationTopic,
                                           dds::QosProfile::kObservation, partitions);
  dds::Reader<msg::Reward> reward_reader(participant, dds::kRewardTopic, dds::QosProfile::kReward,
                                         partitions);
  const auto wait = std::chrono::milliseconds(static_cast<int64_t>(o.timeout_s * 1000));
  if (!obs_writer.WaitForReaders(1, wait) || !reward_reader.WaitForWriters(1, wait)) {
    std::cerr << "tevir-play: no tevir-server found on domain " << o.domain << " within "
              << o.timeout_s << " s\n";
    return 3;
  }

  msg::Task task;
  task.source = o.source;
  task.episode = o.episode;
  task.task_name = o.task;
  task.text = o.text;
  task.overrides.seed = o.seed;
  task.stamp_ns = msg::NowNs();
  task_writer.Write(task);

  if (!o.json) {
    std::printf("episode %s#%llu  task '%s'  \"%s\"  %zu steps\n", o.source.c_str(),
                static_cast<unsigned long long>(o.episode), o.task.c_str(), o.text.c_str(),
                frames.size());
    std::printf("%5s %8s %8s %8s %8s %3s %3s %9s  %s\n", "step", "total", "dist", "prog", "expl",
                "h*", "M", "latency", "status");
  }
  nlohmann::json rows = nlohmann::json::array();
  double ret = 0.0;
  std::vector<msg::Reward> got;
  for (size_t t = 0; t < frames.size(); ++t) {
    msg::Observation obs;
    obs.source = o.source;
    obs.episode = o.episode;
    obs.step = static_cast<uint32_t>(t);
    for (size_t v = 0; v < views.size(); ++v)
      obs.views.push_back(ToWire(views[v], frames[t][v], o.png));
    obs.has_sparse = true;
    obs.sparse_reward = success[t] ? 1.0 : 0.0;
    obs.last = (t + 1 == frames.size());
    obs.stamp_ns = msg::NowNs();
    obs_writer.Write(obs);

    // Lockstep, as an RL worker would: wait for this step's reward before the next step.
    std::optional<msg::Reward> reward;
    const auto deadline = std::chrono::steady_clock::now() + wait;
    while (!reward && std::chrono::steady_clock::now() < deadline) {
      got.clear();
      reward_reader.Take(&got);
      for (const msg::Reward& r : got) {
        if (r.source == o.source && r.episode == o.episode && r.step == t) reward = r;
      }
      if (!reward) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (!reward) {
      std::cerr << "tevir-play: no reward for step " << t << " within " << o.timeout_s << " s\n";
      return 4;
    }
    const double latency_ms = static_cast<double>(msg::NowNs() - reward->obs_stamp_ns) * 1e-6;
    ret += reward->total;
    if (o.json) {
      rows.push_back({{"step", reward->step},
                      {"status", msg::StatusName(reward->status)},
                      {"message", reward->message},
                      {"total", reward->total},
                      {"dist", reward->dist},
                      {"prog", reward->prog},
                      {"expl", reward->expl},
                      {"h_star", reward->h_star},
                      {"m", reward->m},
                      {"latency_ms", latency_ms}});
    } else {
      std::printf("%5u %8.4f %8.4f %8.4f %8.4f %3u %3u %7.2fms  %s%s%s\n", reward->step,
                  reward->total, reward->dist, reward->prog, reward->expl, reward->h_star,
                  reward->m, latency_ms, msg::StatusName(reward->status),
                  reward->message.empty() ? "" : ": ", reward->message.c_str());
    }
  }
  task_writer.Dispose(task);  // the episode is over: free its durable Task instance
  if (o.json) {
    std::cout << rows.dump(2) << "\n";
  } else {
    std::printf("return %.4f over %zu steps\n", ret, frames.size());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-play: play an episode to tevir-server and print its rewards"};
  app.require_subcommand(1);

  std::string out_dir;
  uint64_t demo_seed = 0;
  int demo_steps = 40;
  CLI::App* make = app.add_subcommand("make-demo", "write a synthetic expert demonstration");
  make->add_option("--out", out_dir, "folder to write")->required();
  make->add_option("--seed", demo_seed, "scene seed");
  make->add_option("--steps", demo_steps, "frames")->check(CLI::Range(2, 100000));

  RunOptions o;
  CLI::App* run = app.add_subcommand("run", "play an episode and print the rewards");
  run->add_option("--domain", o.domain, "DDS domain id");
  run->add_option("--tag", o.tag, "DDS discovery tag (must match the server's)");
  run->add_option("--keystore", o.keystore, "DDS Security keystore (docs/security.md)");
  run->add_option("--enclave", o.enclave, "this client's enclave in the keystore");
  run->add_option("--source", o.source, "episode source name");
  run->add_option("--episode", o.episode, "episode number");
  run->add_option("--task", o.task, "task name");
  run->add_option("--text", o.text, "instruction");
  run->add_option("--demo", o.demo_dir, "play this demonstration folder")
      ->check(CLI::ExistingDirectory);
  run->add_option("--seed", o.seed, "synthetic scene seed");
  run->add_option("--steps", o.steps, "synthetic episode length")->check(CLI::Range(2, 100000));
  run->add_option("--policy", o.policy, "synthetic policy")
      ->check(CLI::IsMember({"expert", "random"}));
  run->add_option("--timeout", o.timeout_s, "seconds to wait for the server and each reward");
  run->add_flag("--png", o.png, "send PNG-encoded views instead of raw RGB");
  run->add_flag("--json", o.json, "print the rewards as JSON");
  CLI11_PARSE(app, argc, argv);

  try {
    if (*make) {
      SaveDemonstration(out_dir, SyntheticScene(demo_seed).ExpertDemo(demo_steps));
      std::cout << "wrote " << demo_steps << " frames x 3 views to " << out_dir << "\n";
      return 0;
    }
    return Run(o);
  } catch (const std::exception& e) {
    std::cerr << "tevir-play: " << e.what() << "\n";
    return 1;
  }
}
