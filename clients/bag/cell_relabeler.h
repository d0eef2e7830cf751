#pragma once

// `tevir-bag relabel --cell`: a recorded robot-cell episode (a rosbag2 folder of camera topics)
// scored by a reward server, the cameras synchronised as the live cell does (clients/cell/), and
// the per-step rewards written as CSV and JSON, optionally as a new rosbag2 folder with the
// reward topic added (docs/robot-cell.md, "Relabelling a bag").

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "idl/dds_config.h"

namespace tevir::bag {

struct CellRelabelOptions {
  std::string in;    ///< rosbag2 folder (or one .db3 / .mcap file)
  std::string out;   ///< folder to create: rewards.csv, rewards.json, logs/, and bag/ if asked
  std::string cell;  ///< the cell config (views, sync, resize, episodes)
  std::string task;  ///< overrides the cell config's task
  std::string text;  ///< overrides its text (else the text, or the bag's first instruction)
  std::string config, bundle;  ///< the server (as RelabelOptions)
  bool connect = false;
  dds::DdsConfig dds;
  std::string server_bin;
  int window = 4;
  double timeout_s = 30.0;
  double server_wait_s = 60.0;
  /// "sqlite3" or "mcap": also write out/bag, the input's topics and messages with
  /// the cell's reward topic (tevir_msgs/msg/Reward) added; "": no bag.
  std::string bag_storage;
};

struct CellRelabelSummary {
  std::string model_id, server_id;
  std::string task, text;
  int64_t frames = 0;                                   ///< camera messages read
  std::vector<std::map<std::string, int64_t>> cameras;  ///< per camera: counts as in the status
  int64_t sets = 0;
  int64_t episodes = 0;
  int64_t rewards_ok = 0;
  std::map<std::string, int64_t> status;  ///< final answers by status
  double seconds = 0.0;                   ///< scoring, first observation to last answer
  double observations_per_s = 0.0;
  std::string bag;  ///< the new rosbag2 folder, if written
  bool interrupted = false;
};

/// Relabels the recorded cell episode `options.in` into `options.out` (which must not exist).
/// Throws InvalidArgument for bad options, a camera topic the bag lacks or holds with another
/// type, or a bag with no synchronised set; BagError for an unreadable bag; std::runtime_error
/// when no server answers.
CellRelabelSummary RelabelCell(
    const CellRelabelOptions& options,
    const std::function<void(int64_t answered, int64_t total)>& progress = {},
    const std::atomic<bool>* stop = nullptr);

}  // namespace tevir::bag
