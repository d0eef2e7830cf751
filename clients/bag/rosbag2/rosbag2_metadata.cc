#include "clients/bag/rosbag2/rosbag2_metadata.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <fstream>
#include <sstream>

#include "clients/bag/bag_file.h"

namespace tevir::bag::rosbag2 {
namespace {

// One enum value: its rmw integer and its rmw name.
template <typename E>
struct EnumName {
  E value;
  const char* name;
};

constexpr EnumName<Reliability> kReliabilityNames[] = {
    {Reliability::kSystemDefault, "system_default"}, {Reliability::kReliable, "reliable"},
    {Reliability::kBestEffort, "best_effort"},       {Reliability::kUnknown, "unknown"},
    {Reliability::kBestAvailable, "best_available"},
};
constexpr EnumName<Durability> kDurabilityNames[] = {
    {Durability::kSystemDefault, "system_default"},
    {Durability::kTransientLocal, "transient_local"},
    {Durability::kVolatile, "volatile"},
    {Durability::kUnknown, "unknown"},
    {Durability::kBestAvailable, "best_available"},
};
constexpr EnumName<History> kHistoryNames[] = {
    {History::kSystemDefault, "system_default"},
    {History::kKeepLast, "keep_last"},
    {History::kKeepAll, "keep_all"},
    {History::kUnknown, "unknown"},
};

template <typename E, size_t N>
const char* NameOf(E value, const EnumName<E> (&names)[N]) {
  for (const auto& n : names) {
    if (n.value == value) return n.name;
  }
  return "invalid";
}

bool IsInteger(const std::string& s) {
  if (s.empty() || s.size() > 9) return false;
  for (const char c : s) {
    if (std::isdigit(static_cast<unsigned char>(c)) == 0) return false;
  }
  return true;
}

// Reads one QoS enum field, written as rmw's integer or its name.
template <typename E, size_t N>
E ReadEnum(const YAML::Node& profile, const char* key, const EnumName<E> (&names)[N],
           const std::string& where) {
  const YAML::Node v = profile[key];
  if (!v) throw BagError(where + ": no '" + key + "'");
  if (!v.IsScalar()) throw BagError(where + ": '" + key + "' is not a scalar");
  const std::string text = v.Scalar();
  for (const auto& n : names) {
    if (text == n.name || (IsInteger(text) && std::stoi(text) == static_cast<int>(n.value))) {
      return n.value;
    }
  }
  throw BagError(where + ": '" + key + "' has an unknown value '" + text + "'");
}

// node[key] of a mapping, present; the one place a missing field becomes a BagError.
YAML::Node Field(const YAML::Node& node, const char* key, const std::string& where) {
  if (!node.IsMap()) throw BagError(where + " is not a mapping");
  const YAML::Node v = node[key];
  if (!v) throw BagError(where + ": no '" + key + "'");
  return v;
}

template <typename T>
T As(const YAML::Node& node, const char* key, const std::string& where) {
  const YAML::Node v = Field(node, key, where);
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    std::ostringstream shown;
    shown << v;
    throw BagError(where + ": '" + key + "' has a value of the wrong type: " + shown.str());
  }
}

YAML::Node TimeNode(const char* key, int64_t ns) {
  YAML::Node n;
  n[key] = ns;
  return n;
}

YAML::Node UnspecifiedDuration() {
  YAML::Node n;
  n["sec"] = 0;
  n["nsec"] = 0;
  return n;
}

YAML::Node BodyNode(const BagMetadata& m) {
  if (m.version < kMinMetadataVersion || m.version > kMaxMetadataVersion) {
    throw BagError("cannot write metadata version " + std::to_string(m.version) + " (writes " +
                   std::to_string(kMinMetadataVersion) + " to " +
                   std::to_string(kMaxMetadataVersion) + ")");
  }
  YAML::Node n;
  n["version"] = m.version;
  n["storage_identifier"] = m.storage_identifier;
  n["duration"] = TimeNode("nanoseconds", m.duration_ns);
  n["starting_time"] = TimeNode("nanoseconds_since_epoch", m.starting_time_ns);
  n["message_count"] = m.message_count;
  YAML::Node topics(YAML::NodeType::Sequence);
  for (const TopicInformation& t : m.topics) {
    YAML::Node tm;
    tm["name"] = t.topic.name;
    tm["type"] = t.topic.type;
    tm["serialization_format"] = t.topic.serialization_format;
    tm["offered_qos_profiles"] = QosProfilesYaml(t.topic.qos, m.version);
    if (m.version >= 7) tm["type_description_hash"] = t.topic.type_description_hash;
    YAML::Node entry;
    entry["topic_metadata"] = tm;
    entry["message_count"] = t.message_count;
    topics.push_back(entry);
  }
  n["topics_with_message_count"] = topics;
  n["compression_format"] = m.compression_format;
  n["compression_mode"] = m.compression_mode;
  YAML::Node paths(YAML::NodeType::Sequence);
  for (const std::string& p : m.relative_file_paths) paths.push_back(p);
  n["relative_file_paths"] = paths;
  if (m.version >= 5) {
    YAML::Node files(YAML::NodeType::Sequence);
    for (const FileInformation& f : m.files) {
      YAML::Node fn;
      fn["path"] = f.path;
      fn["starting_time"] = TimeNode("nanoseconds_since_epoch", f.starting_time_ns);
      fn["duration"] = TimeNode("nanoseconds", f.duration_ns);
      fn["message_count"] = f.message_count;
      files.push_back(fn);
    }
    n["files"] = files;
  }
  if (m.version >= 6) {
    // rosbag2 writes an empty map as null ("~").
    YAML::Node custom(YAML::NodeType::Null);
    for (const auto& [key, value] : m.custom_data) custom[key] = value;
    n["custom_data"] = custom;
  }
  if (m.version >= 8) n["ros_distro"] = m.ros_distro;
  return n;
}

std::string Emit(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return std::string(out.c_str()) + "\n";
}

}  // namespace

bool operator==(const QosProfile& a, const QosProfile& b) {
  return a.reliability == b.reliability && a.durability == b.durability && a.history == b.history &&
         a.depth == b.depth;
}

const char* ToString(Reliability r) { return NameOf(r, kReliabilityNames); }
const char* ToString(Durability d) { return NameOf(d, kDurabilityNames); }
const char* ToString(History h) { return NameOf(h, kHistoryNames); }

std::string QosSummary(const QosProfile& qos) {
  std::string s = std::string(ToString(qos.reliability)) + "/" + ToString(qos.durability) + "/" +
                  ToString(qos.history);
  if (qos.history == History::kKeepLast) s += " " + std::to_string(qos.depth);
  return s;
}

std::vector<QosProfile> ParseQosProfiles(const std::string& yaml) {
  if (yaml.find_first_not_of(" \t\r\n") == std::string::npos) return {};
  YAML::Node node;
  try {
    node = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw BagError(std::string("offered_qos_profiles is not YAML: ") + e.what());
  }
  if (node.IsNull()) return {};
  if (!node.IsSequence()) throw BagError("offered_qos_profiles is not a YAML sequence");
  std::vector<QosProfile> out;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string where = "offered_qos_profiles[" + std::to_string(i) + "]";
    const YAML::Node p = node[i];
    if (!p.IsMap()) throw BagError(where + " is not a mapping");
    QosProfile q;
    q.reliability = ReadEnum(p, "reliability", kReliabilityNames, where);
    q.durability = ReadEnum(p, "durability", kDurabilityNames, where);
    q.history = ReadEnum(p, "history", kHistoryNames, where);
    // rosbag2 reads the depth only for keep_last; discovery-recorded profiles say 0.
    q.depth = (q.history == History::kKeepLast || p["depth"]) ? As<int>(p, "depth", where) : 0;
    if (q.depth < 0) throw BagError(where + ": negative depth " + std::to_string(q.depth));
    out.push_back(q);
  }
  return out;
}

std::string QosProfilesYaml(const std::vector<QosProfile>& profiles, int metadata_version) {
  if (profiles.empty()) return "";
  const bool names = metadata_version >= 9;
  YAML::Node seq(YAML::NodeType::Sequence);
  for (const QosProfile& q : profiles) {
    YAML::Node p;
    if (names) {
      p["history"] = ToString(q.history);
      p["depth"] = q.depth;
      p["reliability"] = ToString(q.reliability);
      p["durability"] = ToString(q.durability);
    } else {
      p["history"] = static_cast<int>(q.history);
      p["depth"] = q.depth;
      p["reliability"] = static_cast<int>(q.reliability);
      p["durability"] = static_cast<int>(q.durability);
    }
    p["deadline"] = UnspecifiedDuration();
    p["lifespan"] = UnspecifiedDuration();
    if (names) {
      p["liveliness"] = "automatic";
    } else {
      p["liveliness"] = 1;
    }
    p["liveliness_lease_duration"] = UnspecifiedDuration();
    p["avoid_ros_namespace_conventions"] = false;
    seq.push_back(p);
  }
  return YAML::Dump(seq);
}

BagMetadata ParseMetadata(const std::string& yaml_text, const std::string& where) {
  YAML::Node doc;
  try {
    doc = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw BagError(where + ": not YAML: " + e.what());
  }
  if (!doc.IsMap() || !doc["rosbag2_bagfile_information"]) {
    throw BagError(where + ": no rosbag2_bagfile_information (not a rosbag2 metadata file)");
  }
  const YAML::Node info = doc["rosbag2_bagfile_information"];
  const std::string w = where + ": rosbag2_bagfile_information";
  BagMetadata m;
  m.version = As<int>(info, "version", w);
  if (m.version < kMinMetadataVersion || m.version > kMaxMetadataVersion) {
    throw BagError(where + ": metadata version " + std::to_string(m.version) +
                   " is not supported (this reader takes versions " +
                   std::to_string(kMinMetadataVersion) + " to " +
                   std::to_string(kMaxMetadataVersion) + ")");
  }
  m.storage_identifier = As<std::string>(info, "storage_identifier", w);
  m.duration_ns = As<int64_t>(Field(info, "duration", w), "nanoseconds", w + ".duration");
  m.starting_time_ns =
      As<int64_t>(Field(info, "starting_time", w), "nanoseconds_since_epoch", w + ".starting_time");
  m.message_count = As<uint64_t>(info, "message_count", w);

  // Topics, with their QoS string parsed.
  const YAML::Node topics = Field(info, "topics_with_message_count", w);
  if (!topics.IsSequence() && !topics.IsNull()) {
    throw BagError(w + ": topics_with_message_count is not a sequence");
  }
  for (size_t i = 0; i < topics.size(); ++i) {
    const std::string tw = w + ".topics_with_message_count[" + std::to_string(i) + "]";
    const YAML::Node entry = topics[i];
    const YAML::Node tm = Field(entry, "topic_metadata", tw);
    const std::string mw = tw + ".topic_metadata";
    TopicInformation t;
    t.topic.name = As<std::string>(tm, "name", mw);
    t.topic.type = As<std::string>(tm, "type", mw);
    t.topic.serialization_format = As<std::string>(tm, "serialization_format", mw);
    const std::string qos =
        tm["offered_qos_profiles"] ? As<std::string>(tm, "offered_qos_profiles", mw) : "";
    try {
      t.topic.qos = ParseQosProfiles(qos);
    } catch (const BagError& e) {
      throw BagError(mw + " (" + t.topic.name + "): " + e.what());
    }
    if (tm["type_description_hash"]) {
      t.topic.type_description_hash = As<std::string>(tm, "type_description_hash", mw);
    }
    t.message_count = As<uint64_t>(entry, "message_count", tw);
    m.topics.push_back(std::move(t));
  }

  if (info["compression_format"])
    m.compression_format = As<std::string>(info, "compression_format", w);
  if (info["compression_mode"]) m.compression_mode = As<std::string>(info, "compression_mode", w);
  const YAML::Node paths = Field(info, "relative_file_paths", w);
  if (!paths.IsSequence() && !paths.IsNull()) {
    throw BagError(w + ": relative_file_paths is not a sequence");
  }
  for (size_t i = 0; i < paths.size(); ++i) {
    if (!paths[i].IsScalar()) throw BagError(w + ": relative_file_paths holds a non-string");
    m.relative_file_paths.push_back(paths[i].Scalar());
  }
  if (m.version >= 5 && info["files"]) {
    const YAML::Node files = info["files"];
    if (!files.IsSequence() && !files.IsNull()) throw BagError(w + ": files is not a sequence");
    for (size_t i = 0; i < files.size(); ++i) {
      const std::string fw = w + ".files[" + std::to_string(i) + "]";
      FileInformation f;
      f.path = As<std::string>(files[i], "path", fw);
      f.starting_time_ns = As<int64_t>(Field(files[i], "starting_time", fw),
                                       "nanoseconds_since_epoch", fw + ".starting_time");
      f.duration_ns = As<int64_t>(Field(files[i], "duration", fw), "nanoseconds", fw + ".duration");
      f.message_count = As<uint64_t>(files[i], "message_count", fw);
      m.files.push_back(std::move(f));
    }
  }
  if (m.version >= 6 && info["custom_data"] && info["custom_data"].IsMap()) {
    for (const auto& kv : info["custom_data"]) {
      m.custom_data[kv.first.as<std::string>()] = kv.second.IsScalar() ? kv.second.Scalar() : "";
    }
  }
  if (m.version >= 8 && info["ros_distro"]) m.ros_distro = As<std::string>(info, "ros_distro", w);
  return m;
}

BagMetadata ReadMetadataFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BagError("cannot open '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw BagError("cannot read '" + path + "'");
  return ParseMetadata(text.str(), path);
}

std::string MetadataBodyYaml(const BagMetadata& m) { return Emit(BodyNode(m)); }

std::string MetadataFileYaml(const BagMetadata& m) {
  YAML::Node root;
  root["rosbag2_bagfile_information"] = BodyNode(m);
  return Emit(root);
}

void WriteMetadataFile(const std::string& path, const BagMetadata& m) {
  const std::string text = MetadataFileYaml(m);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw BagError("cannot create '" + path + "'");
  out << text;
  out.close();
  if (!out) throw BagError("cannot write '" + path + "'");
}

}  // namespace tevir::bag::rosbag2
