#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "clients/bag/bag_file.h"
#include "clients/bag/player.h"
#include "clients/bag/recorder.h"
#include "idl/dds.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// CDR bytes of the data samples per topic name suffix, in bag order.
std::map<std::string, std::vector<std::vector<uint8_t>>> BytesByTopic(const std::string& path) {
  const BagReader r(path);
  std::map<int64_t, std::string> names;
  for (const BagTopic& t : r.topics()) names[t.id] = t.name.substr(t.name.find('/') + 1);
  std::map<std::string, std::vector<std::vector<uint8_t>>> out;
  r.ForEach({}, 0, [&](const BagMessage& m) {
    if (!m.disposed) out[names[m.topic_id]].push_back(m.data);
    return true;
  });
  return out;
}

// Record, play into another prefix while recording again: every topic's samples come back
// byte-identical and in order, disposals included, and a replayed Task that is still live is
// durable for a late joiner while a disposed one is not.
TEST(RecorderPlayerTest, RecordPlayRecordIsByteIdentical) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_bag_rt_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  dds::DdsConfig a = dds::TestConfig(41);
  a.topic_prefix = "bagA/";
  dds::DdsConfig b = a;
  b.topic_prefix = "bagB/";

  // 1. Record what a publisher sends on prefix A.
  RecordOptions ro;
  ro.dds = a;
  ro.out = (dir / "first.db3").string();
  ro.report_s = 0;
  Recorder first(ro);
  std::thread rec1([&] { first.Run(); });
  {
    dds::Participant p(a);
    dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
    dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
    dds::Writer<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
    ASSERT_TRUE(obs.WaitForReaders(1, 10s));
    ASSERT_TRUE(rewards.WaitForReaders(1, 10s));
    tasks.Write(msg::Task{"env", 1, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
    tasks.Write(msg::Task{"env", 2, "door-open", "Open a door.", {}, msg::NowNs()});
    for (uint32_t s = 0; s < 50; ++s) {
      msg::Observation o;
      o.source = "env";
      o.episode = 1;
      o.step = s;
      o.views = {
          {"left", 8, 8, msg::Encoding::kRgb8, std::vector<uint8_t>(192, static_cast<uint8_t>(s))}};
      o.stamp_ns = msg::NowNs();
      obs.Write(o);
      msg::Reward r;
      r.source = "env";
      r.episode = 1;
      r.step = s;
      r.total = s * 0.5;
      rewards.Write(r);
      std::this_thread::sleep_for(1ms);
    }
    tasks.Dispose(msg::Task{"env", 1, "", "", {}, 0});  // the episode is over
    std::this_thread::sleep_for(300ms);
    // Stop recording while the publisher is alive: its exit would dispose episode 2's Task.
    first.Stop();
    rec1.join();
  }

  // 2. Play it into prefix B while a second recorder listens there.
  ro.dds = b;
  ro.out = (dir / "second.db3").string();
  ro.topics = {"task", "observation", "reward"};
  Recorder second(ro);
  std::thread rec2([&] { second.Run(); });
  PlayOptions po;
  po.dds = b;
  po.file = (dir / "first.db3").string();
  po.rate = 4.0;
  po.linger_s = 3.0;
  Player player(po);
  std::map<std::string, int64_t> published;
  std::thread play([&] { published = player.Run(); });
  // A late joiner still gets the durable Task while the player lingers (the recording is
  // about 0.4 s long, played at rate 4).
  std::this_thread::sleep_for(1000ms);
  dds::Participant late(b);
  dds::Reader<msg::Task> late_tasks(late, dds::kTaskTopic, dds::QosProfile::kTask);
  std::vector<msg::Task> got;
  const auto deadline = std::chrono::steady_clock::now() + 3s;
  while (got.empty() && std::chrono::steady_clock::now() < deadline) {
    late_tasks.Take(&got);
    std::this_thread::sleep_for(5ms);
  }
  play.join();
  std::this_thread::sleep_for(200ms);
  second.Stop();
  rec2.join();
  // Episode 1's Task was disposed in the recording, so only episode 2's is still durable.
  std::this_thread::sleep_for(100ms);
  late_tasks.Take(&got);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].episode, 2u);
  EXPECT_EQ(got[0].text, "Open a door.");
  EXPECT_EQ(published["observation"], 50);

  const auto before = BytesByTopic((dir / "first.db3").string());
  const auto after = BytesByTopic((dir / "second.db3").string());
  for (const char* topic : {"task", "observation", "reward"}) {
    ASSERT_EQ(before.at(topic).size(), after.at(topic).size()) << topic;
    EXPECT_EQ(before.at(topic), after.at(topic)) << topic;
  }
  EXPECT_EQ(before.at("observation").size(), 50u);
  // Episode 1's disposal is recorded, replayed and recorded again. (The second bag may also
  // hold episode 2's disposal: the player's writer disposes its instances when it goes, as the
  // original publisher would have.)
  auto disposed = [](const std::string& path) {
    const BagReader r(path);
    std::set<uint64_t> episodes;
    r.ForEach({}, 0, [&](const BagMessage& m) {
      if (m.disposed) episodes.insert(m.episode);
      return true;
    });
    return episodes;
  };
  EXPECT_EQ(disposed((dir / "first.db3").string()), std::set<uint64_t>{1});
  EXPECT_EQ(disposed((dir / "second.db3").string()).count(1), 1u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir::bag
