#pragma once

// ROS 2 messages as C++ values (the fields of the ROS 2 interface definitions, in wire order):
// what a robot cell's cameras and operators publish, and tevir_msgs/Reward. On the wire they
// are the types of ros2_interfaces.idl; ros2_topic.h publishes, takes and serialises them.

#include <cstdint>
#include <string>
#include <vector>

namespace tevir::ros2 {

/// builtin_interfaces/msg/Time.
struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;  ///< documented as < 1e9; recordings hold larger values (Normalized())
  /// The same instant with nanosec < 1e9 (whole seconds carried into sec).
  Time Normalized() const {
    return Time{sec + static_cast<int32_t>(nanosec / 1000000000u), nanosec % 1000000000u};
  }
  int64_t ToNs() const {
    const Time t = Normalized();
    return static_cast<int64_t>(t.sec) * 1000000000 + t.nanosec;
  }
  static Time FromNs(int64_t ns) {
    const int64_t s = ns >= 0 ? ns / 1000000000 : (ns - 999999999) / 1000000000;
    return Time{static_cast<int32_t>(s), static_cast<uint32_t>(ns - s * 1000000000)};
  }
};

/// std_msgs/msg/Header.
struct Header {
  Time stamp;
  std::string frame_id;
};

/// std_msgs/msg/String.
struct String {
  std::string data;
};

/// std_msgs/msg/Float32.
struct Float32 {
  float data = 0.0f;
};

/// sensor_msgs/msg/Image: `step` bytes per row, `height` rows.
struct Image {
  Header header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::string encoding;  ///< rgb8, bgr8, rgba8, bgra8, mono8, ...
  uint8_t is_bigendian = 0;
  uint32_t step = 0;
  std::vector<uint8_t> data;
};

/// sensor_msgs/msg/CompressedImage: `format` as compressed_image_transport writes it, e.g.
/// "bgr8; jpeg compressed bgr8", or just "jpeg" / "png".
struct CompressedImage {
  Header header;
  std::string format;
  std::vector<uint8_t> data;
};

/// tevir_msgs/msg/Reward (idl/ros2/tevir_msgs/msg/Reward.msg): the reward of one synchronised
/// set of camera frames, stamped with the set's header.
struct TevirReward {
  Header header;
  std::string source;
  uint64_t episode = 0;
  uint32_t step = 0;
  uint8_t status = 0;  ///< tevir's StatusCode
  std::string message;
  double total = 0.0;
  double dist = 0.0;
  double prog = 0.0;
  double expl = 0.0;
  uint32_t h_star = 0;
  uint32_t m = 0;
};

}  // namespace tevir::ros2
