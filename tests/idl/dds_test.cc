#include "idl/dds.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "idl/dds_error.h"

namespace tevir::dds {
namespace {

using namespace std::chrono_literals;

// Each test gets its own topic names on a loopback domain tagged with this process's pid.
DdsConfig ConfigFor(const std::string& test) {
  DdsConfig c = TestConfig(11);
  c.topic_prefix = "dds_test_" + test + "/";
  return c;
}

template <typename M>
std::vector<M> TakeAtLeast(Reader<M>& reader, size_t n, std::chrono::milliseconds timeout) {
  std::vector<M> out;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    if (reader.Take(&out, 1024) == 0) std::this_thread::sleep_for(1ms);
  }
  return out;
}

// The loopback configuration binds lo, tags discovery, and keeps the default interface out.
TEST(DdsConfigTest, LoopbackXml) {
  const DdsConfig c = TestConfig(3);
  const std::string xml = c.ToXml();
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\" multicast=\"true\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<Tag>tevir-test-"), std::string::npos);
  DdsConfig addr;
  addr.interface = "127.0.0.1";
  EXPECT_NE(addr.ToXml().find("address=\"127.0.0.1\""), std::string::npos);
}

// Every field of an Observation and a Reward survives the wire.
TEST(DdsTest, RoundTripsMessages) {
  Participant p(ConfigFor("roundtrip"));
  Writer<msg::Observation> ow(p, kObservationTopic, QosProfile::kObservation);
  Reader<msg::Observation> orr(p, kObservationTopic, QosProfile::kObservation);
  Writer<msg::Reward> rw(p, kRewardTopic, QosProfile::kReward);
  Reader<msg::Reward> rr(p, kRewardTopic, QosProfile::kReward);
  ASSERT_TRUE(ow.WaitForReaders(1, 5s));
  ASSERT_TRUE(rw.WaitForReaders(1, 5s));

  msg::Observation o;
  o.source = "cell-3";
  o.episode = 1ull << 40;
  o.step = 17;
  o.views = {{"left", 2, 1, msg::Encoding::kRgb8, {1, 2, 3, 4, 5, 6}},
             {"top", 0, 0, msg::Encoding::kPng, {9}}};
  o.has_sparse = true;
  o.sparse_reward = 1.0;
  o.last = true;
  o.state = {0.5, -2.0};
  o.stamp_ns = 123456789;
  ow.Write(o);
  msg::Reward r;
  r.source = "cell-3";
  r.episode = 2;
  r.step = 4;
  r.status = msg::Status::kMissingView;
  r.message = "no view 'close'";
  r.total = 1.5;
  r.h_star = 3;
  r.m = 4;
  r.used_sparse = true;
  r.obs_stamp_ns = 77;
  rw.Write(r);

  const auto obs = TakeAtLeast(orr, 1, 5000ms);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_EQ(obs[0].source, "cell-3");
  EXPECT_EQ(obs[0].episode, 1ull << 40);
  EXPECT_EQ(obs[0].step, 17u);
  ASSERT_EQ(obs[0].views.size(), 2u);
  EXPECT_EQ(obs[0].views[0].name, "left");
  EXPECT_EQ(obs[0].views[0].width, 2u);
  EXPECT_EQ(obs[0].views[0].data, (std::vector<uint8_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(obs[0].views[1].encoding, msg::Encoding::kPng);
  EXPECT_TRUE(obs[0].has_sparse);
  EXPECT_TRUE(obs[0].last);
  EXPECT_EQ(obs[0].state, (std::vector<double>{0.5, -2.0}));
  EXPECT_EQ(obs[0].stamp_ns, 123456789);
  const auto rewards = TakeAtLeast(rr, 1, 5000ms);
  ASSERT_EQ(rewards.size(), 1u);
  EXPECT_EQ(rewards[0].status, msg::Status::kMissingView);
  EXPECT_EQ(rewards[0].message, "no view 'close'");
  EXPECT_EQ(rewards[0].total, 1.5);
  EXPECT_EQ(rewards[0].h_star, 3u);
  EXPECT_EQ(rewards[0].m, 4u);
  EXPECT_TRUE(rewards[0].used_sparse);
  EXPECT_EQ(rewards[0].obs_stamp_ns, 77);
}

// Source partitions (docs/security.md): a writer in one source's partition reaches a reader of
// that partition and one of the wildcard, not one of another source's partition, and Take names
// each sample's writer's partition. Without a keystore no peer is put in a partition.
TEST(DdsTest, PartitionsRouteBySourceAndTakeNamesTheWritersPartition) {
  Participant p(ConfigFor("partitions"));
  EXPECT_FALSE(p.source_partitions());
  EXPECT_TRUE(p.PartitionsOf("w0").empty());
  EXPECT_TRUE(p.PartitionsMatching("*").empty());
  EXPECT_EQ(SourcePartition("sim/3"), "tevir.src.sim/3");
  Writer<msg::Observation> w0(p, kObservationTopic, QosProfile::kObservation,
                              {SourcePartition("w0")});
  Writer<msg::Observation> plain(p, kObservationTopic, QosProfile::kObservation);
  Reader<msg::Observation> all(p, kObservationTopic, QosProfile::kObservation,
                               {SourcePartition("*")});
  Reader<msg::Observation> own(p, kObservationTopic, QosProfile::kObservation,
                               {SourcePartition("w0")});
  Reader<msg::Observation> other(p, kObservationTopic, QosProfile::kObservation,
                                 {SourcePartition("w1")});
  Reader<msg::Observation> default_only(p, kObservationTopic, QosProfile::kObservation);
  ASSERT_TRUE(w0.WaitForReaders(2, 5s));
  ASSERT_TRUE(plain.WaitForReaders(1, 5s));
  EXPECT_EQ(w0.MatchedReaders(), 2);     // all and own
  EXPECT_EQ(plain.MatchedReaders(), 1);  // default_only
  msg::Observation o;
  o.source = "w1";  // the partition says w0: the reader tells which, the server checks
  o.step = 4;
  w0.Write(o);
  o.source = "plain";
  plain.Write(o);
  std::vector<msg::Observation> got;
  std::vector<std::string> partitions;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (got.empty() && std::chrono::steady_clock::now() < deadline) {
    all.Take(&got, 16, &partitions);
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].source, "w1");
  ASSERT_EQ(partitions.size(), 1u);
  EXPECT_EQ(partitions[0], "tevir.src.w0");
  EXPECT_EQ(TakeAtLeast(own, 1, 2s).size(), 1u);
  const std::vector<msg::Observation> from_default = TakeAtLeast(default_only, 1, 2s);
  ASSERT_EQ(from_default.size(), 1u);
  EXPECT_EQ(from_default[0].source, "plain");
  std::this_thread::sleep_for(200ms);
  EXPECT_TRUE(TakeAtLeast(other, 1, 100ms).empty());
}

// KEEP_ALL: a burst of 1000 three-view observations written at full speed all arrive, in
// order (with KEEP_LAST the writer would have overwritten unacknowledged ones).
TEST(DdsTest, KeepAllDeliversBurstInOrder) {
  Participant p(ConfigFor("burst"));
  Writer<msg::Observation> w(p, kObservationTopic, QosProfile::kObservation);
  Reader<msg::Observation> r(p, kObservationTopic, QosProfile::kObservation);
  ASSERT_TRUE(w.WaitForReaders(1, 5s));
  msg::Observation o;
  o.source = "burst";
  for (const char* name : {"left", "top", "close"}) {
    o.views.push_back({name, 64, 64, msg::Encoding::kRgb8, std::vector<uint8_t>(64 * 64 * 3, 7)});
  }
  constexpr uint32_t kCount = 1000;
  std::vector<msg::Observation> got;
  std::thread reader([&] { got = TakeAtLeast(r, kCount, 30000ms); });
  for (uint32_t i = 0; i < kCount; ++i) {
    o.step = i;
    o.episode = i % 3;
    w.Write(o);
  }
  reader.join();
  ASSERT_EQ(got.size(), kCount);
  // Per instance (episode), steps arrive in the order written.
  std::vector<int64_t> last(3, -1);
  for (const msg::Observation& g : got) {
    EXPECT_GT(static_cast<int64_t>(g.step), last[g.episode]);
    last[g.episode] = g.step;
  }
}

// Task is transient-local: a reader created after the write still receives it, and a
// disposed Task is not delivered to later readers.
TEST(DdsTest, TaskReachesLateJoiner) {
  Participant p(ConfigFor("late"));
  Writer<msg::Task> w(p, kTaskTopic, QosProfile::kTask);
  msg::Task t;
  t.source = "env";
  t.episode = 5;
  t.text = "Open a drawer.";
  w.Write(t);
  msg::Task gone = t;
  gone.episode = 6;
  w.Write(gone);
  w.Dispose(gone);
  Reader<msg::Task> late(p, kTaskTopic, QosProfile::kTask);
  const auto got = TakeAtLeast(late, 1, 5000ms);
  std::this_thread::sleep_for(200ms);
  std::vector<msg::Task> more = got;
  late.Take(&more);
  ASSERT_EQ(more.size(), 1u);
  EXPECT_EQ(more[0].episode, 5u);
  EXPECT_EQ(more[0].text, "Open a drawer.");
}

// A waitset wakes on data and on its guard condition.
TEST(DdsTest, WaitSetWakesOnDataAndGuard) {
  Participant p(ConfigFor("waitset"));
  Writer<msg::Action> w(p, kActionTopic, QosProfile::kCommand);
  Reader<msg::Action> r(p, kActionTopic, QosProfile::kCommand);
  GuardCondition stop(p);
  WaitSet ws(p);
  ws.Attach(r.read_condition(), 1);
  ws.Attach(stop.handle(), 2);
  ASSERT_TRUE(w.WaitForReaders(1, 5s));
  EXPECT_TRUE(ws.Wait(10ms).empty());
  w.Write(msg::Action{"env", 1, 2, {0.1, -0.2, 0.3, 1.0}, 0});
  auto woke = ws.Wait(5s);
  ASSERT_EQ(woke.size(), 1u);
  EXPECT_EQ(woke[0], 1);
  std::vector<msg::Action> actions;
  r.Take(&actions);
  ASSERT_EQ(actions.size(), 1u);
  EXPECT_EQ(actions[0].values.size(), 4u);
  stop.Trigger();
  woke = ws.Wait(5s);
  ASSERT_EQ(woke.size(), 1u);
  EXPECT_EQ(woke[0], 2);
}

// Cyclone errors become DdsError with the call and Cyclone's reason.
TEST(DdsTest, ErrorsAreTranslated) {
  try {
    TEVIR_DDS_CHECK(-3);  // DDS_RETCODE_BAD_PARAMETER
    FAIL() << "no throw";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.return_code(), -3);
    EXPECT_NE(std::string(e.what()).find("-3 failed"), std::string::npos) << e.what();
  }
  DdsConfig bad = ConfigFor("bad");
  bad.domain_id = 12;
  bad.extra_xml = "<NoSuchElement/>";
  EXPECT_THROW(Participant{bad}, DdsError);
}

}  // namespace
}  // namespace tevir::dds
