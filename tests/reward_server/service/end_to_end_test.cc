// End to end over loopback DDS: the sim bridge (in this process), tevir-server with the shipped
// default bundle (its own process: VQ encoder, diffusion plans) and a client that resets and
// steps two episodes. Every observation the bridge publishes gets exactly one reward.

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "idl/dds.h"
#include "sim_bridge/bridge_node.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kDomain = 27;

TEST(EndToEndTest, SimBridgeServerAndClientTwoEpisodes) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_e2e_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string tag = "tevir-e2e-" + std::to_string(::getpid());
  std::ofstream(dir / "server.yaml") << "dds: {domain_id: " << kDomain << ", tag: " << tag << "}\n"
                                     << "bundle: " << TEVIR_SOURCE_DIR << "/models/default\n"
                                     << "encoder: {kind: vq}\n"
                                     << "plan_source: {kind: diffusion, horizon: 8}\n"
                                     << "limits: {task_wait_s: 10}\n";
  testing::ChildProcess server(
      {TEVIR_SERVER_BIN, "serve", "--config", (dir / "server.yaml").string()},
      (dir / "server.log").string());

  sim::BridgeConfig bridge_config;
  bridge_config.dds = dds::TestConfig(kDomain);
  bridge_config.dds.tag = tag;
  bridge_config.prefix = "e2e";
  bridge_config.sim.max_steps = 15;
  sim::BridgeNode bridge(bridge_config);
  std::thread bridge_thread([&bridge] { bridge.Run(); });

  dds::DdsConfig config = dds::TestConfig(kDomain);
  config.tag = tag;
  dds::Participant p(config);
  dds::Writer<msg::Reset> resets(p, dds::kResetTopic, dds::QosProfile::kCommand);
  dds::Writer<msg::Action> actions(p, dds::kActionTopic, dds::QosProfile::kCommand);
  dds::Reader<msg::Observation> observations(p, dds::kObservationTopic,
                                             dds::QosProfile::kObservation);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  dds::Reader<msg::Plan> plans(p, dds::kPlanTopic, dds::QosProfile::kPlan);
  dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
  ASSERT_TRUE(resets.WaitForReaders(1, 20s));
  ASSERT_TRUE(rewards.WaitForWriters(1, 30s)) << server.Log();
  // The server makes a plan's images only while a Plan reader is matched.
  ASSERT_TRUE(plans.WaitForWriters(1, 20s)) << server.Log();
  ASSERT_TRUE(observations.WaitForWriters(1, 20s));
  // The server's Reward writer has matched this reader once a heartbeat arrives
  // (tests/support/heartbeat.h).
  ASSERT_FALSE(testing::WaitForHeartbeat(status, 30s).empty()) << server.Log();

  // Two episodes: reset, then one action per observation until the bridge flags the last.
  std::set<std::pair<uint64_t, uint32_t>> observed;
  std::map<std::pair<uint64_t, uint32_t>, int> answered;
  std::vector<msg::Reward> got;
  const auto take_rewards = [&] {
    got.clear();
    rewards.Take(&got);
    for (const msg::Reward& r : got) {
      EXPECT_EQ(r.status, msg::Status::kOk) << r.episode << "/" << r.step << ": " << r.message;
      ++answered[{r.episode, r.step}];
    }
  };
  for (uint64_t episode = 1; episode <= 2; ++episode) {
    resets.Write(msg::Reset{"e2e/0", episode, "drawer-open", episode, 0, msg::NowNs(), "", {}});
    bool last = false;
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!last && std::chrono::steady_clock::now() < deadline) {
      std::vector<msg::Observation> batch;
      observations.Take(&batch);
      for (const msg::Observation& o : batch) {
        if (o.episode != episode) continue;
        observed.insert({o.episode, o.step});
        last = o.last;
        if (!last) {
          actions.Write(
              msg::Action{"e2e/0", episode, o.step + 1, {0.2, 0.0, -0.2, -1.0}, msg::NowNs()});
        }
      }
      take_rewards();
      if (batch.empty()) std::this_thread::sleep_for(2ms);
    }
    ASSERT_TRUE(last) << "episode " << episode << " did not finish\n" << server.Log();
  }
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (answered.size() < observed.size() && std::chrono::steady_clock::now() < deadline) {
    take_rewards();
    std::this_thread::sleep_for(5ms);
  }
  std::this_thread::sleep_for(200ms);
  take_rewards();
  EXPECT_EQ(observed.size(), 2u * 16u);  // steps 0..15 of each episode
  for (const auto& key : observed) {
    EXPECT_EQ(answered[key], 1) << key.first << "/" << key.second;
  }
  EXPECT_EQ(answered.size(), observed.size());
  // A Plan follows its episode's first rewards (its images are decoded after the latents).
  std::vector<msg::Plan> plan_batch;
  const auto plan_deadline = std::chrono::steady_clock::now() + 20s;
  while (plan_batch.size() < 2 && std::chrono::steady_clock::now() < plan_deadline) {
    std::vector<msg::Plan> more;
    plans.Take(&more);
    plan_batch.insert(plan_batch.end(), more.begin(), more.end());
    if (more.empty()) std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(plan_batch.size(), 2u);
  for (const msg::Plan& plan : plan_batch) {
    EXPECT_EQ(plan.frames.size(), 8u * 3u);
    EXPECT_NE(plan.model_id.find("tevir-8x8x8"), std::string::npos) << plan.model_id;
  }
  bridge.Stop();
  bridge_thread.join();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir
