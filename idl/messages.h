#pragma once

// The C++ face of the wire types in tevir.idl: plain structs with std containers. The DDS
// layer (dds.h) converts them to and from the idlc-generated C types; nothing else in the
// project sees those.

#include <cstdint>
#include <string>
#include <vector>

namespace tevir::msg {

/// Pixel encoding of one view (mirrors tevir_msg_Encoding).
enum class Encoding : int32_t { kRgb8 = 0, kPng = 1, kJpeg = 2 };

/// Outcome of one observation (mirrors tevir_msg_StatusCode).
enum class Status : int32_t {
  kOk = 0,
  kBadImage,
  kMissingView,
  kStepOutOfOrder,
  kUnknownEpisode,
  kEpisodeEnded,
  kBadValue,
  kTooLarge,
  kBusy,
  kPlanFailed,
  kInternal,
};

/// Upper-case wire name of a status, e.g. "BAD_IMAGE".
const char* StatusName(Status status);
/// Name of an encoding: "rgb8", "png" or "jpeg".
const char* EncodingName(Encoding encoding);

/// One camera view. For kRgb8, data is width*height*3 bytes, row-major, top row first.
struct Image {
  std::string name;
  uint32_t width = 0;
  uint32_t height = 0;
  Encoding encoding = Encoding::kRgb8;
  std::vector<uint8_t> data;
};

struct ViewWeight {
  std::string view;
  double weight = 0.0;
};

/// Per-episode overrides; a false has_* means "use the server's per-task value".
struct RewardOverrides {
  bool has_theta = false;
  double theta = 0.0;
  bool has_alpha = false;
  double alpha = 0.0;
  bool has_beta = false;
  double beta = 0.0;
  bool has_use_sparse = false;
  bool use_sparse = false;
  std::vector<ViewWeight> weights;
  uint64_t seed = 0;
};

struct Task {
  std::string source;
  uint64_t episode = 0;
  std::string task_name;
  std::string text;
  RewardOverrides overrides;
  int64_t stamp_ns = 0;
};

struct Observation {
  std::string source;
  uint64_t episode = 0;
  uint32_t step = 0;
  std::vector<Image> views;
  bool has_sparse = false;
  double sparse_reward = 0.0;
  bool last = false;
  std::vector<double> state;
  int64_t stamp_ns = 0;
  /// A simulator's scripted expert action for this state (empty: none, e.g. a real robot).
  std::vector<double> expert_action;
  /// A simulator's dense hand-written reward in [0, 10] (docs/rl.md); has_shaped false: none.
  bool has_shaped = false;
  double shaped_reward = 0.0;
};

struct Reward {
  std::string source;
  uint64_t episode = 0;
  uint32_t step = 0;
  Status status = Status::kOk;
  std::string message;
  double total = 0.0;
  double dist = 0.0;
  double prog = 0.0;
  double expl = 0.0;
  uint32_t h_star = 0;
  uint32_t m = 0;
  bool used_sparse = false;
  int64_t obs_stamp_ns = 0;
  int64_t stamp_ns = 0;
};

/// frames[h * view_names.size() + v] is view v of plan frame h, RGB8.
struct Plan {
  std::string source;
  uint64_t episode = 0;
  uint32_t horizon = 0;
  std::vector<std::string> view_names;
  std::vector<Image> frames;
  std::string model_id;
  double generation_s = 0.0;
  int64_t stamp_ns = 0;
};

struct Reset {
  std::string source;
  uint64_t episode = 0;
  std::string task_name;
  uint64_t seed = 0;
  uint32_t max_steps = 0;
  int64_t stamp_ns = 0;
  std::string text;           ///< the Task's instruction; empty: the task's own
  RewardOverrides overrides;  ///< copied into the Task; overrides.seed 0: the Reset's seed
};

struct Action {
  std::string source;
  uint64_t episode = 0;
  uint32_t step = 0;
  std::vector<double> values;
  int64_t stamp_ns = 0;
};

/// Sim bridge: a Reset or Action that could not be carried out.
struct SimStatus {
  std::string source;
  uint64_t episode = 0;
  uint32_t step = 0;
  std::string command;  ///< "reset" or "action"
  Status status = Status::kOk;
  std::string message;
  int64_t stamp_ns = 0;
};

struct ServerStatus {
  std::string server_id;
  std::string version;
  std::string model_id;
  int64_t stamp_ns = 0;
  double uptime_s = 0.0;
  uint32_t episodes_active = 0;
  uint32_t episodes_waiting = 0;
  uint32_t queue_depth = 0;
  uint32_t workers = 0;
  double load = 0.0;
  uint64_t rewards_ok = 0;
  uint64_t rewards_error = 0;
  uint64_t rewards_dropped = 0;
  double cpu_s = 0.0;   ///< the server process's CPU time, user + system
  double rss_mb = 0.0;  ///< the server process's resident memory, MiB
};

/// Nanoseconds since the Unix epoch, from the system clock (what stamp_ns fields carry).
int64_t NowNs();
/// Nanoseconds of the monotonic clock (for durations and deadlines; not for the wire).
int64_t SteadyNs();

}  // namespace tevir::msg
