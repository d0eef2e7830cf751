#pragma once

// The cell config: which ROS 2 camera topic feeds which view, how frames are synchronised and
// resized, where the instruction comes from, how episodes start and end, and where rewards go
// (docs/robot-cell.md, "The cell config").

#include <cstdint>
#include <string>
#include <vector>

#include "clients/cell/approximate_sync.h"
#include "idl/dds_config.h"
#include "idl/ros2/ros2_topic.h"

namespace tevir::cell {

/// How a camera frame of another shape becomes the model's size.
enum class ResizePolicy {
  kCenterCrop,  ///< crop the centre to the model's aspect ratio, then scale (the default)
  kLetterbox,   ///< scale the whole frame inside, pad with black
  kStretch,     ///< scale each axis on its own
};

/// The interpolation of the scaling (OpenCV's): area averaging suits downscaling.
enum class Interpolation { kArea, kLinear, kNearest, kCubic };

struct CameraConfig {
  std::string view;         ///< the server's view name, e.g. "left"
  std::string topic;        ///< ROS topic, e.g. "/cam_left/image_raw"
  bool compressed = false;  ///< sensor_msgs/CompressedImage (default: topic ends in /compressed)
  double min_gap_s = 0.0;   ///< least time between two frames (0: unknown); see SyncParams
};

/// How episodes start and end.
enum class EpisodeStart {
  kFirstSet,   ///< an episode starts with the first synchronised set (and again after one ends)
  kOperator,   ///< "start" / "stop" (std_msgs/String) on the operator topic
  kTevirTask,  ///< a tevir Task for the cell's source (from an orchestrator) starts one
};

struct EpisodeConfig {
  EpisodeStart start = EpisodeStart::kFirstSet;
  std::string operator_topic = "/tevir/episode";
  double timeout_s = 0.0;  ///< an episode ends this long after its first set (0: never)
  uint32_t max_steps = 0;  ///< an episode ends after this many sets (0: never)
};

struct CellConfig {
  std::string source = "cell";  ///< the tevir source (unique on the domain)
  std::vector<CameraConfig> cameras;
  ros2::Qos camera_qos = ros2::Qos::kSensorData;

  std::string task;  ///< the server's task name (θ, α, weights)
  std::string text;  ///< a fixed instruction
  std::string
      instruction_topic;   ///< or the latest std_msgs/String here (a new one ends the episode)
  uint64_t plan_seed = 0;  ///< 0: the server's per-episode seed

  SyncParams sync;  ///< min_gap_ns is filled from the cameras
  EpisodeConfig episode;

  int width = 64, height = 64;
  ResizePolicy resize = ResizePolicy::kCenterCrop;
  Interpolation interpolation = Interpolation::kArea;
  /// Decode JPEG frames at 1/2, 1/4 or 1/8 scale where that still leaves the model's
  /// resolution in the region kept (MaxReduction); a full decode costs ~8 ms at 640x480 here.
  bool jpeg_reduced_decode = true;

  std::string reward_topic = "/tevir/reward";              ///< tevir_msgs/Reward
  std::string reward_total_topic = "/tevir/reward_total";  ///< std_msgs/Float32
  std::string status_topic = "/tevir/cell_status";         ///< std_msgs/String, JSON
  std::string frame_id = "tevir_cell";                     ///< frame_id of the rewards' header

  double camera_timeout_s = 0.5;  ///< a camera silent this long is reported stopped
  double status_period_s = 1.0;
  double reward_timeout_s = 30.0;
  double server_wait_s = 60.0;

  dds::DdsConfig ros_dds;    ///< the ROS 2 graph (ROS_DOMAIN_ID; no discovery tag)
  dds::DdsConfig tevir_dds;  ///< the reward server's domain
};

/// Parses a cell config (YAML text); relative paths in it (a keystore) are taken from
/// `base_dir`. Throws InvalidArgument naming the key that is wrong.
CellConfig ParseCellConfig(const std::string& yaml_text, const std::string& base_dir = ".");
/// Reads and parses a cell config file.
CellConfig LoadCellConfig(const std::string& path);

const char* ToString(ResizePolicy policy);
const char* ToString(Interpolation interpolation);

}  // namespace tevir::cell
