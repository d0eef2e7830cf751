// Scale-out: two tevir-server processes on one loopback domain share the episodes by key hash;
// every observation is answered exactly once, by the server that owns its episode.

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/service/episode_key.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kDomain = 25;
constexpr int kEpisodes = 12;
constexpr int kSteps = 4;

// The shard function is a fixed formula: the same key lands on the same shard everywhere.
TEST(ServerShardTest, ShardOfIsStableAndSpreads) {
  EXPECT_EQ(ShardOf(EpisodeKey{"env", 1}, 1), 0u);
  EXPECT_EQ(ShardOf(EpisodeKey{"env", 7}, 4), ShardOf(EpisodeKey{"env", 7}, 4));
  std::map<uint32_t, int> count;
  for (uint64_t e = 0; e < 400; ++e) ++count[ShardOf(EpisodeKey{"worker/3", e}, 4)];
  ASSERT_EQ(count.size(), 4u);
  for (const auto& [shard, n] : count) EXPECT_GT(n, 60) << shard;
}

TEST(ServerShardTest, TwoServersShareTheEpisodes) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_shard_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  SaveDemonstration((dir / "demo").string(), SyntheticScene(0).ExpertDemo(8));
  const std::string tag = "tevir-shard-" + std::to_string(::getpid());
  std::vector<std::unique_ptr<testing::ChildProcess>> servers;
  for (int i = 0; i < 2; ++i) {
    const fs::path yaml = dir / ("server" + std::to_string(i) + ".yaml");
    std::ofstream(yaml) << "server_id: shard-" << i << "\n"
                        << "dds: {domain_id: " << kDomain << ", tag: " << tag << "}\n"
                        << "shard: {index: " << i << ", count: 2}\n"
                        << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n";
    servers.push_back(std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config", yaml.string()},
        (dir / ("server" + std::to_string(i) + ".log")).string()));
  }
  dds::DdsConfig config = dds::TestConfig(kDomain);
  config.tag = tag;
  dds::Participant p(config);
  dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
  dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
  ASSERT_TRUE(obs.WaitForReaders(2, 20s)) << servers[0]->Log() << servers[1]->Log();
  ASSERT_TRUE(rewards.WaitForWriters(2, 20s));
  // Each server's Reward writer has matched this reader once its heartbeat arrives
  // (tests/support/heartbeat.h).
  ASSERT_TRUE(testing::WaitForServers(status, 2, 20s)) << servers[0]->Log() << servers[1]->Log();

  const SyntheticScene scene(2);
  for (uint64_t e = 1; e <= kEpisodes; ++e) {
    msg::Task t;
    t.source = "sh";
    t.episode = e;
    t.task_name = "drawer-open";
    t.text = "Open a drawer.";
    tasks.Write(t);
    for (uint32_t s = 0; s < kSteps; ++s) {
      obs.Write(MakeObservation("sh", e, s, SyntheticScene::views(),
                                scene.Render(scene.ExpertState(s / (kSteps - 1.0)))));
    }
  }
  // Every (episode, step) exactly once; a little longer than needed, to catch duplicates.
  std::map<std::pair<uint64_t, uint32_t>, int> answers;
  size_t total = 0;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (total < kEpisodes * kSteps && std::chrono::steady_clock::now() < deadline) {
    std::vector<msg::Reward> batch;
    rewards.Take(&batch);
    for (const msg::Reward& r : batch) {
      EXPECT_EQ(r.status, msg::Status::kOk) << r.episode << "/" << r.step << ": " << r.message;
      ++answers[{r.episode, r.step}];
    }
    total += batch.size();
    if (batch.empty()) std::this_thread::sleep_for(5ms);
  }
  std::this_thread::sleep_for(300ms);
  std::vector<msg::Reward> late;
  rewards.Take(&late);
  EXPECT_TRUE(late.empty()) << late.size() << " more rewards than observations";
  ASSERT_EQ(answers.size(), static_cast<size_t>(kEpisodes * kSteps));
  for (const auto& [key, n] : answers) EXPECT_EQ(n, 1) << key.first << "/" << key.second;

  // Each server started exactly the episodes of its shard.
  for (int i = 0; i < 2; ++i) {
    const std::string log = servers[i]->Log();
    for (uint64_t e = 1; e <= kEpisodes; ++e) {
      const bool mine = ShardOf(EpisodeKey{"sh", e}, 2) == static_cast<uint32_t>(i);
      EXPECT_EQ(log.find("episode sh#" + std::to_string(e) + " started") != std::string::npos, mine)
          << "server " << i << " episode " << e;
    }
  }
  servers.clear();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir
