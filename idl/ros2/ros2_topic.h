#pragma once

// ROS 2 topics on Cyclone DDS without ROS: the names, types and QoS rmw_cyclonedds_cpp uses,
// so a ROS 2 node on rmw_cyclonedds and tevir see each other's samples, and the bytes
// rosbag2 stores (docs/robot-cell.md; ../shared/reference/ros2-interop.md holds the facts).

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "idl/dds.h"
#include "idl/ros2/ros2_messages.h"

namespace tevir::ros2 {

/// The DDS topic of a ROS topic: "/cam/image_raw" -> "rt/cam/image_raw". Throws
/// InvalidArgument for a name that is not absolute or ends in '/'.
std::string DdsTopicName(const std::string& ros_topic);

/// The DDS type name rmw gives a message, e.g. "sensor_msgs::msg::dds_::Image_".
template <typename M>
const char* DdsTypeName();

/// ROS 2's QoS profiles (ros2/rmw qos_profiles.h). A best-effort reader matches a reliable
/// writer, not the reverse.
enum class Qos {
  kSensorData,  ///< KEEP_LAST 5, BEST_EFFORT, VOLATILE (cameras)
  kDefault,     ///< KEEP_LAST 10, RELIABLE, VOLATILE
};

/// Serialises `message` as a Cyclone writer of its type sends it: XCDR1 little-endian, the
/// payload padded to a multiple of 4 with the pad count in the encapsulation options.
template <typename M>
std::vector<uint8_t> Serialize(const dds::Participant& participant, const M& message);
/// Deserialises bytes of either encoder: Cyclone's (padded) or rmw's as bags store them (options
/// 00 00, no trailing pad); pad bytes inside are never checked. Throws InvalidArgument for bytes
/// that are not a sample of M.
template <typename M>
M Deserialize(const dds::Participant& participant, const std::vector<uint8_t>& cdr);

/// Publishes M on a ROS topic.
template <typename M>
class Publisher {
 public:
  Publisher(const dds::Participant& participant, const std::string& ros_topic, Qos qos);
  void Publish(const M& message);
  bool WaitForSubscribers(int count, std::chrono::milliseconds timeout) const;
  const std::string& dds_topic() const { return dds_topic_; }

 private:
  std::string dds_topic_;
  dds::Entity topic_;
  dds::Entity writer_;
};

/// Takes M from a ROS topic.
template <typename M>
class Subscription {
 public:
  Subscription(const dds::Participant& participant, const std::string& ros_topic, Qos qos);
  /// Appends up to `max` samples with their source timestamps (ns); never blocks.
  size_t Take(std::vector<M>* out, std::vector<int64_t>* source_ns = nullptr, size_t max = 64);
  bool WaitForPublishers(int count, std::chrono::milliseconds timeout) const;
  int32_t read_condition() const { return condition_.handle(); }
  const std::string& dds_topic() const { return dds_topic_; }

 private:
  std::string dds_topic_;
  dds::Entity topic_;
  dds::Entity reader_;
  dds::Entity condition_;
};

}  // namespace tevir::ros2
