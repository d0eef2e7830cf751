#include "idl/raw_topic.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir::dds {
namespace {

using namespace std::chrono_literals;

template <typename R, typename S>
std::vector<S> TakeAtLeast(R& reader, size_t n) {
  std::vector<S> out;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    if (reader.Take(&out) == 0) std::this_thread::sleep_for(1ms);
  }
  return out;
}

// Bytes taken raw and written raw arrive as the same message, with the same bytes, the same
// key and the recorded source timestamp.
TEST(RawTopicTest, RawRoundTripIsExact) {
  DdsConfig config = TestConfig(12);
  config.topic_prefix = "raw_rt/";
  Participant p(config);
  Writer<msg::Observation> typed_writer(p, kObservationTopic, QosProfile::kObservation);
  RawReader raw_reader(p, TopicKind::kObservation);
  ASSERT_TRUE(typed_writer.WaitForReaders(1, 5s));
  msg::Observation o;
  o.source = "cell";
  o.episode = 42;
  o.step = 3;
  o.views = {{"left", 2, 1, msg::Encoding::kRgb8, {1, 2, 3, 4, 5, 6}}};
  o.state = {1.5};
  o.stamp_ns = 99;
  typed_writer.Write(o);
  const auto first = TakeAtLeast<RawReader, RawSample>(raw_reader, 1);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].source, "cell");
  EXPECT_EQ(first[0].episode, 42u);
  EXPECT_GT(first[0].source_ns, 0);
  EXPECT_GE(first[0].cdr.size(), 4u);

  // Replay the bytes on another prefix, read them back both raw and typed.
  DdsConfig replay_config = config;
  replay_config.topic_prefix = "raw_rt2/";
  Participant q(replay_config);
  RawWriter raw_writer(q, TopicKind::kObservation);
  RawReader raw_again(q, TopicKind::kObservation);
  Reader<msg::Observation> typed_reader(q, kObservationTopic, QosProfile::kObservation);
  ASSERT_TRUE(raw_writer.WaitForReaders(2, 5s));
  raw_writer.Write(first[0].cdr, first[0].source_ns);
  const auto again = TakeAtLeast<RawReader, RawSample>(raw_again, 1);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].cdr, first[0].cdr);
  EXPECT_EQ(again[0].source_ns, first[0].source_ns);
  const auto typed = TakeAtLeast<Reader<msg::Observation>, msg::Observation>(typed_reader, 1);
  ASSERT_EQ(typed.size(), 1u);
  EXPECT_EQ(typed[0].step, 3u);
  EXPECT_EQ(typed[0].views[0].data, o.views[0].data);

  // Decoding offline gives the message; garbage is refused.
  const CdrCodec decoder(q, TopicKind::kObservation);
  EXPECT_EQ(decoder.Decode<msg::Observation>(first[0].cdr).state, o.state);
  EXPECT_THROW(decoder.Decode<msg::Observation>({0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff}),
               InvalidArgument);
  EXPECT_THROW(decoder.Decode<msg::Reward>(first[0].cdr), InvalidArgument);
  EXPECT_THROW(raw_writer.Write({0, 1}, 0), InvalidArgument);

  // Encoding gives the bytes the writer sent; they decode to the message (relabel rekeys so).
  EXPECT_EQ(decoder.Encode(o), first[0].cdr);
  msg::Observation rekeyed = o;
  rekeyed.source = "relabel";
  rekeyed.episode = 7;
  const msg::Observation back = decoder.Decode<msg::Observation>(decoder.Encode(rekeyed));
  EXPECT_EQ(back.source, "relabel");
  EXPECT_EQ(back.episode, 7u);
  EXPECT_EQ(back.views[0].data, o.views[0].data);
  EXPECT_THROW(decoder.Encode(msg::Reward{}), InvalidArgument);
}

// Every topic is listed with a type and a QoS description.
TEST(RawTopicTest, TopicTable) {
  EXPECT_EQ(AllTopics().size(), 8u);
  ASSERT_NE(FindTopic("task"), nullptr);
  EXPECT_EQ(FindTopic("task")->profile, QosProfile::kTask);
  EXPECT_EQ(FindTopic("nope"), nullptr);
  EXPECT_NE(DescribeQos(QosProfile::kTask).find("transient_local"), std::string::npos);
}

}  // namespace
}  // namespace tevir::dds
