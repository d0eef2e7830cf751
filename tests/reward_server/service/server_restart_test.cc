// Restart behaviour of the real tevir-server process over loopback DDS: after kill -9 and a
// restart, a Task published before the restart is still known (durable topic), new episodes are
// served, and the RND state comes back from disk.

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/model/demonstration.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kDomain = 23;

msg::Observation Frame(uint64_t episode, uint32_t step) {
  const SyntheticScene scene(9);
  return MakeObservation("rs", episode, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(step / 11.0)));
}

// Rewards of `count` observations, or fewer if they do not come within 30 s.
std::vector<msg::Reward> Collect(dds::Reader<msg::Reward>& reader, size_t count) {
  std::vector<msg::Reward> got;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    std::vector<msg::Reward> batch;
    reader.Take(&batch);
    got.insert(got.end(), batch.begin(), batch.end());
    if (batch.empty()) std::this_thread::sleep_for(5ms);
  }
  return got;
}

// Called just after a restart: drops the heartbeats already queued (the killed server's), then
// waits up to 20 s for one of a server that started less than 5 s ago; false if none came.
bool WaitForFreshHeartbeat(dds::Reader<msg::ServerStatus>& status) {
  std::vector<msg::ServerStatus> statuses;
  status.Take(&statuses);
  const auto up = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < up) {
    statuses.clear();
    status.Take(&statuses);
    for (const msg::ServerStatus& st : statuses) {
      if (st.uptime_s < 5.0) return true;
    }
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

TEST(ServerRestartTest, DurableTaskNewEpisodesAndRndSurviveKill9) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_restart_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  SaveDemonstration((dir / "demo").string(), SyntheticScene(0).ExpertDemo(12));
  const std::string tag = "tevir-rs-" + std::to_string(::getpid());
  std::ofstream(dir / "server.yaml") << "dds: {domain_id: " << kDomain << ", tag: " << tag << "}\n"
                                     << "plan_source: {kind: demo, horizon: 8, demos: "
                                        "{default: demo}}\n"
                                     << "rnd: {dir: rnd, save_every_s: 0.2}\n";
  const std::vector<std::string> args = {TEVIR_SERVER_BIN, "serve", "--config",
                                         (dir / "server.yaml").string()};
  auto server = std::make_unique<testing::ChildProcess>(args, (dir / "first.log").string());

  dds::DdsConfig config = dds::TestConfig(kDomain);
  config.tag = tag;
  dds::Participant p(config);
  dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
  dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
  ASSERT_TRUE(obs.WaitForReaders(1, 20s)) << server->Log();
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << server->Log();
  // The server's Reward writer has matched this reader once a heartbeat arrives
  // (tests/support/heartbeat.h).
  ASSERT_FALSE(testing::WaitForHeartbeat(status, 20s).empty()) << server->Log();
  auto task = [&](uint64_t episode) {
    msg::Task t;
    t.source = "rs";
    t.episode = episode;
    t.task_name = "drawer-open";
    t.text = "Open a drawer.";
    t.overrides.has_beta = true;
    t.overrides.beta = 0.5;
    tasks.Write(t);
  };

  // Before: episode 1, five steps with the exploration term.
  task(1);
  for (uint32_t t = 0; t < 5; ++t) obs.Write(Frame(1, t));
  auto before = Collect(rewards, 5);
  ASSERT_EQ(before.size(), 5u) << server->Log();
  for (const msg::Reward& r : before) {
    EXPECT_EQ(r.status, msg::Status::kOk) << r.message;
    EXPECT_GT(r.expl, 0.0);
  }
  // The RND state reaches the disk (saved every 0.2 s).
  const fs::path state = dir / "rnd" / "drawer-open.rnd";
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (!fs::exists(state) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(fs::exists(state)) << server->Log();
  std::this_thread::sleep_for(600ms);  // three more save periods, after the fifth update

  // kill -9, then a new server on the same config.
  ASSERT_TRUE(server->Signal(SIGKILL, 5s).has_value());
  server = std::make_unique<testing::ChildProcess>(args, (dir / "second.log").string());
  // The killed server's reader stays matched until its lease runs out, so a matched reader
  // proves nothing: wait for the new server's first heartbeat (by then its endpoints are
  // discovered too).
  ASSERT_TRUE(WaitForFreshHeartbeat(status)) << server->Log();
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << server->Log();

  // Episode 1 goes on without re-sending its Task: the durable Task reaches the new server.
  for (uint32_t t = 5; t < 8; ++t) obs.Write(Frame(1, t));
  // Episode 2 is new.
  task(2);
  for (uint32_t t = 0; t < 3; ++t) obs.Write(Frame(2, t));
  const auto after = Collect(rewards, 6);
  ASSERT_EQ(after.size(), 6u) << server->Log();
  int episode1 = 0, episode2 = 0;
  for (const msg::Reward& r : after) {
    EXPECT_EQ(r.status, msg::Status::kOk) << r.episode << "/" << r.step << ": " << r.message;
    (r.episode == 1 ? episode1 : episode2) += 1;
  }
  EXPECT_EQ(episode1, 3);
  EXPECT_EQ(episode2, 3);
  // The task's RND was restored with the five updates of the first server.
  const std::string log = server->Log();
  EXPECT_NE(log.find("RND of task 'drawer-open' restored from"), std::string::npos) << log;
  EXPECT_NE(log.find("(5 updates)"), std::string::npos) << log;
  server.reset();
  fs::remove_all(dir);
}

// With state.dir, an episode goes on after kill -9 with its own plan and progress pointer (the
// restarted server does not plan again, and M does not fall back to 1).
TEST(ServerRestartTest, AnEpisodeKeepsItsPlanAndPointerAcrossKill9) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_restart2_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  SaveDemonstration((dir / "demo").string(), SyntheticScene(9).ExpertDemo(12));
  const std::string tag = "tevir-rs2-" + std::to_string(::getpid());
  std::ofstream(dir / "server.yaml")
      << "dds: {domain_id: " << kDomain + 1 << ", tag: " << tag << "}\n"
      << "plan_source: {kind: demo, horizon: 8, demos: "
         "{default: demo}}\n"
      << "state: {dir: state}\nlog_level: info\n";
  const std::vector<std::string> args = {TEVIR_SERVER_BIN, "serve", "--config",
                                         (dir / "server.yaml").string()};
  auto server = std::make_unique<testing::ChildProcess>(args, (dir / "first.log").string());
  dds::DdsConfig config = dds::TestConfig(kDomain + 1);
  config.tag = tag;
  dds::Participant p(config);
  dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
  dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
  ASSERT_TRUE(obs.WaitForReaders(1, 20s)) << server->Log();
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << server->Log();
  ASSERT_FALSE(testing::WaitForHeartbeat(status, 20s).empty()) << server->Log();
  msg::Task t;
  t.source = "rs";
  t.episode = 1;
  t.task_name = "drawer-open";
  t.text = "Open a drawer.";
  tasks.Write(t);
  // The expert follows the plan (its own demonstration): M rises.
  for (uint32_t s = 0; s < 6; ++s) obs.Write(Frame(1, s));
  const auto before = Collect(rewards, 6);
  ASSERT_EQ(before.size(), 6u) << server->Log();
  const uint32_t m_before = before.back().m;
  ASSERT_GT(m_before, 1u) << "the pointer must have moved for the test to mean anything";
  std::this_thread::sleep_for(200ms);
  ASSERT_TRUE(server->Signal(SIGKILL, 5s).has_value());
  ASSERT_FALSE(fs::is_empty(dir / "state"));

  server = std::make_unique<testing::ChildProcess>(args, (dir / "second.log").string());
  ASSERT_TRUE(WaitForFreshHeartbeat(status)) << server->Log();
  for (uint32_t s = 6; s < 9; ++s) obs.Write(Frame(1, s));
  const auto after = Collect(rewards, 3);
  ASSERT_EQ(after.size(), 3u) << server->Log();
  for (const msg::Reward& r : after) EXPECT_EQ(r.status, msg::Status::kOk) << r.message;
  EXPECT_GE(after.front().m, m_before) << "M fell back after the restart";
  const std::string log = server->Log();
  EXPECT_NE(log.find("restored from"), std::string::npos) << log;
  // The last step ends the episode, and its saved state goes with it.
  msg::Observation last = Frame(1, 9);
  last.last = true;
  obs.Write(last);
  ASSERT_EQ(Collect(rewards, 1).size(), 1u);
  std::this_thread::sleep_for(200ms);
  EXPECT_TRUE(fs::is_empty(dir / "state"));
  server.reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir
