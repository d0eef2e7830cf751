// kill -9 during recording leaves a bag that reads, holding a prefix of what was published.

#include <chrono>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "clients/bag/bag_file.h"
#include "idl/dds.h"
#include "idl/raw_topic.h"
#include "tests/support/child_process.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

TEST(BagCrashTest, KillNineKeepsCommittedSamples) {
  const fs::path dir =
      fs::temp_directory_path() / ("tevir_bag_crash_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bag = (dir / "crash.db3").string();
  dds::DdsConfig config = dds::TestConfig(42);
  testing::ChildProcess recorder({TEVIR_BAG_BIN, "record", "--out", bag, "--domain", "42", "--tag",
                                  config.tag, "--topics", "observation"},
                                 (dir / "record.log").string());
  dds::Participant p(config);
  dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
  ASSERT_TRUE(obs.WaitForReaders(1, 20s)) << recorder.Log();
  // Publish for a while, then kill the recorder in the middle of the stream.
  uint32_t published = 0;
  const auto kill_at = std::chrono::steady_clock::now() + 1500ms;
  while (std::chrono::steady_clock::now() < kill_at) {
    msg::Observation o;
    o.source = "env";
    o.episode = 1;
    o.step = published++;
    o.views = {{"left", 64, 64, msg::Encoding::kRgb8, std::vector<uint8_t>(64 * 64 * 3, 9)}};
    obs.Write(o);
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_TRUE(recorder.Signal(SIGKILL, 5s).has_value());

  const BagReader reader(bag);
  const BagSummary s = reader.Summary();
  ASSERT_EQ(s.topics.size(), 1u);
  EXPECT_GT(s.messages, 0);
  EXPECT_LE(s.messages, static_cast<int64_t>(published));
  // What is there is a prefix of the stream: steps 0, 1, 2, ... without holes, all decodable.
  const dds::CdrCodec decoder(p, dds::TopicKind::kObservation);
  uint32_t expected = 0;
  reader.ForEach({}, 0, [&](const BagMessage& m) {
    EXPECT_EQ(decoder.Decode<msg::Observation>(m.data).step, expected);
    ++expected;
    return true;
  });
  EXPECT_EQ(static_cast<int64_t>(expected), s.messages);
  std::printf("published %u, recorded before kill -9: %lld\n", published,
              static_cast<long long>(s.messages));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir::bag
