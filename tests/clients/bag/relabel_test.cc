// Relabel: a recorded session replayed into a fresh server gives the same rewards.

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "clients/bag/bag_file.h"
#include "clients/bag/player.h"
#include "clients/bag/recorder.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "idl/raw_topic.h"
#include "reward_server/model/demonstration.h"
#include "tests/support/child_process.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kSteps = 16;

struct Server {
  Server(const fs::path& dir, const std::string& name, const dds::DdsConfig& dds) {
    const fs::path config = dir / (name + ".yaml");
    std::ofstream(config) << "server_id: " << name << "\ndds: {domain_id: " << dds.domain_id
                          << ", tag: " << dds.tag << "}\n"
                          << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n";
    process = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config", config.string()},
        (dir / (name + ".log")).string());
  }
  std::unique_ptr<testing::ChildProcess> process;
};

using Key = std::pair<uint64_t, uint32_t>;  // episode, step

std::map<Key, msg::Reward> Collect(dds::Reader<msg::Reward>& reader, size_t n) {
  std::map<Key, msg::Reward> out;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  std::vector<msg::Reward> batch;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    batch.clear();
    reader.Take(&batch);
    for (const auto& r : batch) out[{r.episode, r.step}] = r;
    if (batch.empty()) std::this_thread::sleep_for(2ms);
  }
  return out;
}

TEST(RelabelTest, ReplayIntoFreshServerReproducesRewards) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_relabel_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  SaveDemonstration((dir / "demo").string(), SyntheticScene(0).ExpertDemo(24));
  dds::DdsConfig live = dds::TestConfig(43);
  dds::DdsConfig fresh = dds::TestConfig(44);
  fresh.tag += "-fresh";

  // 1. A live session: server, recorder, and a worker that plays two episodes.
  Server server1(dir, "live", live);
  RecordOptions ro;
  ro.dds = live;
  ro.out = (dir / "session.db3").string();
  ro.report_s = 0;
  Recorder recorder(ro);
  std::thread rec([&] { recorder.Run(); });
  {
    dds::Participant p(live);
    dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
    dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
    dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
    ASSERT_TRUE(obs.WaitForReaders(2, 20s)) << server1.process->Log();  // server + recorder
    ASSERT_TRUE(rewards.WaitForWriters(1, 20s));
    for (uint64_t e = 1; e <= 2; ++e) {
      tasks.Write(msg::Task{"worker", e, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
      const SyntheticScene scene(10 + e);
      for (uint32_t s = 0; s < kSteps; ++s) {
        msg::Observation o = MakeObservation("worker", e, s, SyntheticScene::views(),
                                             scene.Render(scene.ExpertState(s / (kSteps - 1.0))));
        o.last = (s + 1 == kSteps);
        obs.Write(o);
      }
    }
    ASSERT_EQ(Collect(rewards, 2 * kSteps).size(), 2u * kSteps);
    std::this_thread::sleep_for(300ms);  // the recorder takes the last rewards too
  }
  recorder.Stop();
  rec.join();

  // 2. The recorded rewards.
  std::map<Key, msg::Reward> recorded;
  {
    const BagReader reader(ro.out);
    dds::Participant p(fresh);
    const dds::CdrDecoder decoder(p, dds::TopicKind::kReward);
    int64_t reward_topic = -1;
    for (const BagTopic& t : reader.topics()) {
      if (t.type == "tevir_msg::Reward") reward_topic = t.id;
    }
    reader.ForEach({reward_topic}, 0, [&](const BagMessage& m) {
      if (m.disposed) return true;  // the server disposes an episode's Reward instance at its end
      const msg::Reward r = decoder.Decode<msg::Reward>(m.data);
      recorded[{r.episode, r.step}] = r;
      return true;
    });
  }
  ASSERT_EQ(recorded.size(), 2u * kSteps);

  // 3. Replay Task and Observation into a fresh server and compare its rewards.
  Server server2(dir, "fresh", fresh);
  dds::Participant p(fresh);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << server2.process->Log();
  PlayOptions po;
  po.dds = fresh;
  po.file = ro.out;
  po.rate = 0;  // as fast as the server takes them
  po.topics = {"task", "observation"};
  po.wait_for_readers_s = 10;
  Player player(po);
  player.Run();
  const auto relabelled = Collect(rewards, 2 * kSteps);
  ASSERT_EQ(relabelled.size(), 2u * kSteps) << server2.process->Log();
  for (const auto& [key, r] : recorded) {
    const msg::Reward& n = relabelled.at(key);
    ASSERT_EQ(r.status, msg::Status::kOk);
    EXPECT_EQ(n.status, msg::Status::kOk) << n.message;
    EXPECT_EQ(n.dist, r.dist) << "episode " << key.first << " step " << key.second;
    EXPECT_EQ(n.prog, r.prog);
    EXPECT_EQ(n.h_star, r.h_star);
    EXPECT_EQ(n.m, r.m);
    EXPECT_EQ(n.obs_stamp_ns, r.obs_stamp_ns);  // the replayed observation is the recorded one
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir::bag
