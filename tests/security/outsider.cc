// A peer that should not be let in (tests/security/security_test.cc): without credentials, or
// with another keystore's. In its own process, since Cyclone loads the security plugins once
// per domain and a process's later participants must then all be secure.
//
//   outsider --domain D --tag T [--keystore K --enclave E] --source S --victim-source V
//            --victim-episode N [--seconds 4] [--spoof]
//
// After 1 s it publishes a Task and an Observation of S and a fake Reward for (V, N, step 999),
// with each writer its permissions allow; with --spoof also an Observation of (V, N, step 0)
// from its own source's writer. It reads every source's Observations and Rewards where its
// permissions allow, else only its own source's, for the rest of the time, and prints what
// reached it from other peers, the writers refused, whether it could read every source, whether
// it could make writers in V's partition, the answers to its spoofed Observation and the
// Rewards of its own source:
//   observations A rewards B heartbeats C observation_readers D refused TOPICS|-
//   read_all ok|refused victim_writers ok|refused spoof_answers E own_rewards F

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "idl/dds_error.h"

int main(int argc, char** argv) {
  using namespace std::chrono_literals;
  using namespace tevir;
  CLI::App app{"a peer the security tests keep out"};
  dds::DdsConfig config;
  std::string source = "intruder";
  std::string victim;
  uint64_t victim_episode = 0;
  double seconds = 4.0;
  bool spoof = false;
  app.add_option("--domain", config.domain_id);
  app.add_option("--tag", config.tag);
  app.add_option("--keystore", config.keystore);
  app.add_option("--enclave", config.enclave);
  app.add_option("--source", source);
  app.add_option("--victim-source", victim)->required();
  app.add_option("--victim-episode", victim_episode)->required();
  app.add_option("--seconds", seconds);
  app.add_flag("--spoof", spoof);
  CLI11_PARSE(app, argc, argv);
  try {
    const dds::Participant p(config);
    // Every source's partition if allowed, else its own.
    bool read_all = true;
    auto reader = [&](auto tag, const char* topic, dds::QosProfile qos) {
      using R = dds::Reader<decltype(tag)>;
      try {
        return std::make_unique<R>(p, topic, qos, p.PartitionsMatching("*"));
      } catch (const dds::DdsError&) {
        read_all = false;
        return std::make_unique<R>(p, topic, qos, p.PartitionsOf(source));
      }
    };
    auto obs_in = reader(msg::Observation{}, dds::kObservationTopic, dds::QosProfile::kObservation);
    auto rewards_in = reader(msg::Reward{}, dds::kRewardTopic, dds::QosProfile::kReward);
    dds::Reader<msg::ServerStatus> status_in(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
    // Each writer its permissions allow; the refused ones are listed.
    std::string refused;
    auto make = [&](auto tag, const char* topic, dds::QosProfile qos, const std::string& of) {
      using W = dds::Writer<decltype(tag)>;
      try {
        return std::make_unique<W>(p, topic, qos, p.PartitionsOf(of));
      } catch (const dds::DdsError&) {
        refused += (refused.empty() ? "" : ",") + std::string(topic);
        return std::unique_ptr<W>();
      }
    };
    auto tasks = make(msg::Task{}, dds::kTaskTopic, dds::QosProfile::kTask, source);
    auto obs_out =
        make(msg::Observation{}, dds::kObservationTopic, dds::QosProfile::kObservation, source);
    auto rewards_out = make(msg::Reward{}, dds::kRewardTopic, dds::QosProfile::kReward, victim);
    // Writers in the victim's partition (with source partitions; else the default one again).
    bool victim_writers = true;
    try {
      dds::Writer<msg::Task> t(p, dds::kTaskTopic, dds::QosProfile::kTask, p.PartitionsOf(victim));
      dds::Writer<msg::Observation> o(p, dds::kObservationTopic, dds::QosProfile::kObservation,
                                      p.PartitionsOf(victim));
    } catch (const dds::DdsError&) {
      victim_writers = false;
    }
    std::this_thread::sleep_for(1s);  // time for a handshake, were there one
    if (tasks)
      tasks->Write(msg::Task{source, 1, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
    const SyntheticScene scene(4);
    if (obs_out) {
      obs_out->Write(MakeObservation(source, 1, 0, SyntheticScene::views(),
                                     scene.Render(scene.ExpertState(0.0))));
      if (spoof) {
        obs_out->Write(MakeObservation(victim, victim_episode, 0, SyntheticScene::views(),
                                       scene.Render(scene.ExpertState(0.0))));
      }
    }
    msg::Reward fake;
    fake.source = victim;
    fake.episode = victim_episode;
    fake.step = 999;
    fake.total = 1e6;
    if (rewards_out) rewards_out->Write(fake);
    // What reached it from others (its own readers also match its own writers).
    size_t observations = 0, rewards = 0, heartbeats = 0, spoof_answers = 0, own_rewards = 0;
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(seconds - 1.0));
    std::vector<msg::Observation> o;
    std::vector<msg::Reward> r;
    std::vector<msg::ServerStatus> s;
    while (std::chrono::steady_clock::now() < end) {
      obs_in->Take(&o);
      rewards_in->Take(&r);
      heartbeats += status_in.Take(&s);
      for (const auto& x : o) {
        const bool spoofed = spoof && x.source == victim && x.episode == victim_episode;
        observations += x.source != source && !spoofed;
      }
      for (const auto& x : r) {
        rewards += x.step != 999;
        spoof_answers += x.source == victim && x.step == 0 && x.status == msg::Status::kBadValue;
        own_rewards += x.source == source;
      }
      o.clear(), r.clear(), s.clear();
      std::this_thread::sleep_for(10ms);
    }
    std::printf(
        "observations %zu rewards %zu heartbeats %zu observation_readers %d refused %s read_all %s "
        "victim_writers %s spoof_answers %zu own_rewards %zu\n",
        observations, rewards, heartbeats, obs_out ? obs_out->MatchedReaders() - 1 : 0,
        refused.empty() ? "-" : refused.c_str(), read_all ? "ok" : "refused",
        victim_writers ? "ok" : "refused", spoof_answers, own_rewards);
    return 0;
  } catch (const std::exception& e) {
    std::printf("refused: %s\n", e.what());
    return 3;
  }
}
