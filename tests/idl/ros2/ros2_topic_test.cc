// ROS 2 on the wire: names, types, QoS, and byte-exact CDR (XCDR1) in both directions, against
// fixtures written from the CDR rules and rmw's field order (../shared/reference/ros2-interop.md).

#include "idl/ros2/ros2_topic.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir::ros2 {
namespace {

using namespace std::chrono_literals;
using Bytes = std::vector<uint8_t>;

dds::Participant MakeParticipant(uint32_t domain) {
  return dds::Participant(dds::TestConfig(domain));
}

void Append(Bytes* b, std::initializer_list<uint8_t> bytes) { b->insert(b->end(), bytes); }
void AppendU32(Bytes* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void AppendString(Bytes* b, const std::string& s) {
  AppendU32(b, static_cast<uint32_t>(s.size() + 1));
  b->insert(b->end(), s.begin(), s.end());
  b->push_back(0);
}

TEST(Ros2NamesTest, TopicsAndTypesAsRmwCycloneNamesThem) {
  EXPECT_EQ(DdsTopicName("/cam_left/image_raw"), "rt/cam_left/image_raw");
  EXPECT_EQ(DdsTopicName("/tevir/reward"), "rt/tevir/reward");
  EXPECT_THROW(DdsTopicName("cam/image_raw"), InvalidArgument);
  EXPECT_THROW(DdsTopicName("/"), InvalidArgument);
  EXPECT_THROW(DdsTopicName("/cam/"), InvalidArgument);
  EXPECT_STREQ(DdsTypeName<Image>(), "sensor_msgs::msg::dds_::Image_");
  EXPECT_STREQ(DdsTypeName<CompressedImage>(), "sensor_msgs::msg::dds_::CompressedImage_");
  EXPECT_STREQ(DdsTypeName<Header>(), "std_msgs::msg::dds_::Header_");
  EXPECT_STREQ(DdsTypeName<String>(), "std_msgs::msg::dds_::String_");
  EXPECT_STREQ(DdsTypeName<Float32>(), "std_msgs::msg::dds_::Float32_");
  EXPECT_STREQ(DdsTypeName<TevirReward>(), "tevir_msgs::msg::dds_::Reward_");
}

// std_msgs/String "hello": Cyclone pads the 10-byte payload to 12 and says so in the options
// (00 02); rmw (and so a bag) writes options 00 00 and no pad. Both read back.
TEST(Ros2CdrTest, StringBothPaddings) {
  const dds::Participant p = MakeParticipant(61);
  Bytes cyclone = {0x00, 0x01, 0x00, 0x02};
  AppendString(&cyclone, "hello");
  Append(&cyclone, {0x00, 0x00});
  EXPECT_EQ(Serialize(p, String{"hello"}), cyclone);
  EXPECT_EQ(Deserialize<String>(p, cyclone).data, "hello");
  Bytes rmw = {0x00, 0x01, 0x00, 0x00};
  AppendString(&rmw, "hello");
  EXPECT_EQ(Deserialize<String>(p, rmw).data, "hello");
  EXPECT_THROW(Deserialize<String>(p, Bytes{0x00, 0x01, 0x00, 0x00, 0xff, 0xff}), InvalidArgument);
}

TEST(Ros2CdrTest, Float32) {
  const dds::Participant p = MakeParticipant(61);
  const Bytes fixture = {0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f};  // 1.5f
  EXPECT_EQ(Serialize(p, Float32{1.5f}), fixture);
  EXPECT_EQ(Deserialize<Float32>(p, fixture).data, 1.5f);
}

// A 2x2 mono8 Image laid out as rmw serialises it (72 bytes): the 3 pad bytes after frame_id
// and the one after is_bigendian. A real bag had 0x61 in the second: pad bytes are not checked.
Bytes ImageFixture(uint8_t pad_after_frame, uint8_t pad_after_bigendian) {
  Bytes b = {0x00, 0x01, 0x00, 0x00};
  AppendU32(&b, 0);                          // sec
  AppendU32(&b, 5);                          // nanosec
  AppendString(&b, "camera_optical_frame");  // 4 + 21 bytes: ends at payload offset 33
  Append(&b, {pad_after_frame, pad_after_frame, pad_after_frame});
  AppendU32(&b, 2);  // height
  AppendU32(&b, 2);  // width
  AppendString(&b, "mono8");
  b.push_back(0);  // is_bigendian
  b.push_back(pad_after_bigendian);
  AppendU32(&b, 2);  // step
  AppendU32(&b, 4);  // data count
  Append(&b, {0x00, 0x80, 0x80, 0xff});
  return b;
}

TEST(Ros2CdrTest, ImageBothDirectionsWithNonZeroPadBytes) {
  const dds::Participant p = MakeParticipant(61);
  Image image;
  image.header = Header{Time{0, 5}, "camera_optical_frame"};
  image.height = 2;
  image.width = 2;
  image.encoding = "mono8";
  image.step = 2;
  image.data = {0x00, 0x80, 0x80, 0xff};
  const Bytes clean = ImageFixture(0, 0);
  ASSERT_EQ(clean.size(), 72u);
  EXPECT_EQ(Serialize(p, image), clean);  // 68-byte payload: no trailing pad, options 00 00
  const Image back = Deserialize<Image>(p, ImageFixture(0x5a, 0x61));
  EXPECT_EQ(back.header.stamp.nanosec, 5u);
  EXPECT_EQ(back.header.frame_id, "camera_optical_frame");
  EXPECT_EQ(back.height, 2u);
  EXPECT_EQ(back.width, 2u);
  EXPECT_EQ(back.encoding, "mono8");
  EXPECT_EQ(back.step, 2u);
  EXPECT_EQ(back.data, image.data);
}

// CompressedImage with an empty frame_id: a 35-byte payload, padded to 36 by Cyclone (00 01).
TEST(Ros2CdrTest, CompressedImageBothPaddings) {
  const dds::Participant p = MakeParticipant(61);
  Bytes rmw = {0x00, 0x01, 0x00, 0x00};
  AppendU32(&rmw, 1);
  AppendU32(&rmw, 2);
  AppendString(&rmw, "");
  Append(&rmw, {0x07, 0x07, 0x07});  // pad to 16
  AppendString(&rmw, "jpeg");
  Append(&rmw, {0x07, 0x07, 0x07});  // pad to 28
  AppendU32(&rmw, 3);
  Append(&rmw, {0xff, 0xd8, 0xff});
  const CompressedImage back = Deserialize<CompressedImage>(p, rmw);
  EXPECT_EQ(back.header.stamp.sec, 1);
  EXPECT_EQ(back.header.stamp.nanosec, 2u);
  EXPECT_EQ(back.format, "jpeg");
  EXPECT_EQ(back.data, (Bytes{0xff, 0xd8, 0xff}));
  Bytes cyclone = rmw;
  cyclone[3] = 0x01;  // one pad byte at the end
  for (size_t i : {17u, 18u, 19u, 29u, 30u, 31u}) cyclone[i] = 0;
  cyclone.push_back(0);
  EXPECT_EQ(Serialize(p, back), cyclone);
}

TEST(Ros2CdrTest, TevirRewardRoundTrip) {
  const dds::Participant p = MakeParticipant(61);
  TevirReward r;
  r.header = Header{Time{1700000000, 123456789}, "cell"};
  r.source = "cell/0";
  r.episode = 1234567890123ull;
  r.step = 7;
  r.status = 8;
  r.message = "server busy";
  r.total = 1.25;
  r.dist = 0.75;
  r.prog = 0.5;
  r.h_star = 3;
  r.m = 4;
  const Bytes bytes = Serialize(p, r);
  EXPECT_EQ(bytes[1], 0x01);  // XCDR1 little-endian, what rmw_cyclonedds accepts
  const TevirReward back = Deserialize<TevirReward>(p, bytes);
  EXPECT_EQ(back.header.stamp.sec, r.header.stamp.sec);
  EXPECT_EQ(back.header.frame_id, "cell");
  EXPECT_EQ(back.source, r.source);
  EXPECT_EQ(back.episode, r.episode);
  EXPECT_EQ(back.status, 8);
  EXPECT_EQ(back.message, r.message);
  EXPECT_EQ(back.total, 1.25);
  EXPECT_EQ(back.h_star, 3u);
  EXPECT_EQ(back.m, 4u);
}

TEST(Ros2TimeTest, NormalisesNanosecondsAndConverts) {
  EXPECT_EQ((Time{3, 2500000000u}.Normalized().sec), 5);
  EXPECT_EQ((Time{3, 2500000000u}.Normalized().nanosec), 500000000u);
  EXPECT_EQ((Time{1, 5}.ToNs()), 1000000005);
  EXPECT_EQ(Time::FromNs(-1).sec, -1);
  EXPECT_EQ(Time::FromNs(-1).nanosec, 999999999u);
  EXPECT_EQ(Time::FromNs(Time{7, 9}.ToNs()).nanosec, 9u);
}

// Live: a sensor-data subscription on the rt/ topic receives from a reliable publisher; a
// reliable subscription does not match a best-effort publisher (ROS 2's rule).
TEST(Ros2TopicTest, PublishAndTakeWithRosQos) {
  const dds::Participant p = MakeParticipant(62);
  Publisher<Image> pub(p, "/cam/image_raw", Qos::kDefault);
  Subscription<Image> sub(p, "/cam/image_raw", Qos::kSensorData);
  EXPECT_EQ(pub.dds_topic(), "rt/cam/image_raw");
  ASSERT_TRUE(pub.WaitForSubscribers(1, 5s));
  Image image;
  image.header.frame_id = "cam";
  image.height = 1;
  image.width = 2;
  image.encoding = "rgb8";
  image.step = 6;
  image.data = {1, 2, 3, 4, 5, 6};
  pub.Publish(image);
  std::vector<Image> got;
  std::vector<int64_t> stamps;
  for (int i = 0; i < 500 && got.empty(); ++i) {
    sub.Take(&got, &stamps);
    if (got.empty()) std::this_thread::sleep_for(2ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data, image.data);
  EXPECT_GT(stamps[0], 0);

  Publisher<String> best_effort(p, "/operator/instruction", Qos::kSensorData);
  Subscription<String> reliable(p, "/operator/instruction", Qos::kDefault);
  EXPECT_FALSE(reliable.WaitForPublishers(1, 300ms));
}

}  // namespace
}  // namespace tevir::ros2
