#include "clients/cell/cell_config.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "base/check.h"
#include "base/yaml_read.h"
#include "idl/dds_config_yaml.h"

namespace tevir::cell {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

template <typename E>
E ReadEnum(const YAML::Node& node, const char* key, const std::string& where,
           const std::vector<std::pair<std::string, E>>& names, E fallback) {
  std::string value;
  ReadYaml(node, key, &value, where);
  if (value.empty()) return fallback;
  std::string known;
  for (const auto& [name, e] : names) {
    if (name == value) return e;
    known += (known.empty() ? "" : ", ") + name;
  }
  TEVIR_THROW_UNLESS(false, "bad value '", value, "' for '", key, "' in ", where, " (one of ",
                     known, ")");
  return fallback;
}

}  // namespace

const char* ToString(ResizePolicy policy) {
  switch (policy) {
    case ResizePolicy::kCenterCrop:
      return "center_crop";
    case ResizePolicy::kLetterbox:
      return "letterbox";
    case ResizePolicy::kStretch:
      return "stretch";
  }
  return "?";
}

const char* ToString(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::kArea:
      return "area";
    case Interpolation::kLinear:
      return "linear";
    case Interpolation::kNearest:
      return "nearest";
    case Interpolation::kCubic:
      return "cubic";
  }
  return "?";
}

CellConfig ParseCellConfig(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "cannot parse cell config: ", e.what());
  }
  TEVIR_THROW_UNLESS(root.IsMap(), "a cell config must be a mapping");
  CellConfig c;
  const std::string where = "the cell config";
  CheckYamlKeys(root,
                {"source", "views", "camera_qos", "task", "text", "instruction_topic", "plan_seed",
                 "sync", "episode", "image", "outputs", "camera_timeout_s", "status_period_s",
                 "reward_timeout_s", "server_wait_s", "ros", "tevir"},
                where);
  ReadYaml(root, "source", &c.source, where);
  ReadYaml(root, "task", &c.task, where);
  ReadYaml(root, "text", &c.text, where);
  ReadYaml(root, "instruction_topic", &c.instruction_topic, where);
  ReadYaml(root, "plan_seed", &c.plan_seed, where);
  ReadYaml(root, "camera_timeout_s", &c.camera_timeout_s, where);
  ReadYaml(root, "status_period_s", &c.status_period_s, where);
  ReadYaml(root, "reward_timeout_s", &c.reward_timeout_s, where);
  ReadYaml(root, "server_wait_s", &c.server_wait_s, where);
  c.camera_qos = ReadEnum<ros2::Qos>(
      root, "camera_qos", where,
      {{"sensor_data", ros2::Qos::kSensorData}, {"default", ros2::Qos::kDefault}},
      ros2::Qos::kSensorData);

  const YAML::Node views = root["views"];
  TEVIR_THROW_UNLESS(views && views.IsMap() && views.size() > 0,
                     "the cell config needs 'views': a mapping of view name to camera topic");
  for (const auto& kv : views) {
    CameraConfig cam;
    cam.view = kv.first.as<std::string>();
    const std::string w = "views." + cam.view;
    if (kv.second.IsScalar()) {
      cam.topic = kv.second.as<std::string>();
      cam.compressed = EndsWith(cam.topic, "/compressed");
    } else {
      CheckYamlKeys(kv.second, {"topic", "compressed", "min_gap_s"}, w);
      ReadYaml(kv.second, "topic", &cam.topic, w);
      cam.compressed = EndsWith(cam.topic, "/compressed");
      ReadYaml(kv.second, "compressed", &cam.compressed, w);
      ReadYaml(kv.second, "min_gap_s", &cam.min_gap_s, w);
    }
    TEVIR_THROW_UNLESS(!cam.topic.empty(), w, " needs a topic");
    ros2::DdsTopicName(cam.topic);  // throws for a name that is not a ROS topic
    TEVIR_THROW_UNLESS(std::isfinite(cam.min_gap_s) && cam.min_gap_s >= 0.0 && cam.min_gap_s <= 1e6,
                       w, ".min_gap_s must be in [0, 1e6], got ", cam.min_gap_s);
    for (const CameraConfig& other : c.cameras) {
      TEVIR_THROW_UNLESS(other.topic != cam.topic, "views '", other.view, "' and '", cam.view,
                         "' name the same topic ", cam.topic);
    }
    c.cameras.push_back(cam);
  }

  double max_interval_s = 0.1;
  if (const YAML::Node sync = root["sync"]) {
    CheckYamlKeys(sync, {"queue_size", "max_interval_s", "age_penalty"}, "sync");
    ReadYaml(sync, "queue_size", &c.sync.queue_size, "sync");
    ReadYaml(sync, "max_interval_s", &max_interval_s, "sync");
    ReadYaml(sync, "age_penalty", &c.sync.age_penalty, "sync");
  }
  TEVIR_THROW_UNLESS(c.sync.queue_size >= 1, "sync.queue_size must be >= 1");
  TEVIR_THROW_UNLESS(
      std::isfinite(max_interval_s) && max_interval_s >= 0.0 && max_interval_s <= 1e6,
      "sync.max_interval_s must be in [0, 1e6], got ", max_interval_s);
  TEVIR_THROW_UNLESS(c.sync.age_penalty >= 0.0, "sync.age_penalty must be >= 0");
  c.sync.max_interval_ns = static_cast<int64_t>(std::llround(max_interval_s * 1e9));
  c.sync.min_gap_ns.clear();
  for (const CameraConfig& cam : c.cameras) {
    c.sync.min_gap_ns.push_back(static_cast<int64_t>(std::llround(cam.min_gap_s * 1e9)));
  }

  if (const YAML::Node ep = root["episode"]) {
    CheckYamlKeys(ep, {"start", "operator_topic", "timeout_s", "max_steps"}, "episode");
    c.episode.start = ReadEnum<EpisodeStart>(ep, "start", "episode",
                                             {{"first_set", EpisodeStart::kFirstSet},
                                              {"operator", EpisodeStart::kOperator},
                                              {"tevir_task", EpisodeStart::kTevirTask}},
                                             EpisodeStart::kFirstSet);
    ReadYaml(ep, "operator_topic", &c.episode.operator_topic, "episode");
    ReadYaml(ep, "timeout_s", &c.episode.timeout_s, "episode");
    ReadYaml(ep, "max_steps", &c.episode.max_steps, "episode");
  }
  TEVIR_THROW_UNLESS(c.episode.timeout_s >= 0.0, "episode.timeout_s must be >= 0");
  if (c.episode.start == EpisodeStart::kOperator) ros2::DdsTopicName(c.episode.operator_topic);

  if (const YAML::Node image = root["image"]) {
    CheckYamlKeys(image, {"width", "height", "resize", "interpolation", "jpeg_reduced_decode"},
                  "image");
    ReadYaml(image, "jpeg_reduced_decode", &c.jpeg_reduced_decode, "image");
    ReadYaml(image, "width", &c.width, "image");
    ReadYaml(image, "height", &c.height, "image");
    c.resize = ReadEnum<ResizePolicy>(image, "resize", "image",
                                      {{"center_crop", ResizePolicy::kCenterCrop},
                                       {"letterbox", ResizePolicy::kLetterbox},
                                       {"stretch", ResizePolicy::kStretch}},
                                      ResizePolicy::kCenterCrop);
    c.interpolation = ReadEnum<Interpolation>(image, "interpolation", "image",
                                              {{"area", Interpolation::kArea},
                                               {"linear", Interpolation::kLinear},
                                               {"nearest", Interpolation::kNearest},
                                               {"cubic", Interpolation::kCubic}},
                                              Interpolation::kArea);
  }
  TEVIR_THROW_UNLESS(c.width > 0 && c.height > 0 && c.width <= 4096 && c.height <= 4096,
                     "image.width and image.height must be in 1..4096");

  if (const YAML::Node out = root["outputs"]) {
    CheckYamlKeys(out, {"reward", "reward_total", "status", "frame_id"}, "outputs");
    ReadYaml(out, "reward", &c.reward_topic, "outputs");
    ReadYaml(out, "reward_total", &c.reward_total_topic, "outputs");
    ReadYaml(out, "status", &c.status_topic, "outputs");
    ReadYaml(out, "frame_id", &c.frame_id, "outputs");
  }
  for (const std::string* t : {&c.reward_topic, &c.reward_total_topic, &c.status_topic}) {
    ros2::DdsTopicName(*t);
  }
  if (!c.instruction_topic.empty()) ros2::DdsTopicName(c.instruction_topic);

  dds::ReadDdsConfig(root["ros"], "ros", base_dir, &c.ros_dds);
  dds::ReadDdsConfig(root["tevir"], "tevir", base_dir, &c.tevir_dds);

  TEVIR_THROW_UNLESS(!c.source.empty(), "source must not be empty");
  TEVIR_THROW_UNLESS(!c.task.empty(), "the cell config needs 'task' (the server's task name)");
  TEVIR_THROW_UNLESS(c.episode.start == EpisodeStart::kTevirTask || !c.text.empty() ||
                         !c.instruction_topic.empty(),
                     "the cell config needs 'text' or 'instruction_topic'");
  // Seconds are bounded so that their nanoseconds fit 64 bits with room to add.
  auto seconds = [](double v, double low, const char* name) {
    TEVIR_THROW_UNLESS(std::isfinite(v) && v >= low && v <= 1e6, name, " must be in [", low,
                       ", 1e6] s, got ", v);
  };
  seconds(c.camera_timeout_s, 1e-3, "camera_timeout_s");
  seconds(c.status_period_s, 1e-3, "status_period_s");
  seconds(c.reward_timeout_s, 1e-3, "reward_timeout_s");
  seconds(c.server_wait_s, 0.0, "server_wait_s");
  seconds(c.episode.timeout_s, 0.0, "episode.timeout_s");
  return c;
}

CellConfig LoadCellConfig(const std::string& path) {
  std::ifstream in(path);
  TEVIR_THROW_UNLESS(in.good(), "cannot read cell config '", path, "'");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return ParseCellConfig(text.str(), std::filesystem::absolute(path).parent_path().string());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("'" + path + "': " + e.what());
  }
}

}  // namespace tevir::cell
