#pragma once

// A rosbag2 bag's metadata.yaml (root key `rosbag2_bagfile_information`, versions 4 to 9) and
// the offered QoS profiles it stores per topic as a YAML string. docs/rosbag2.md.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace tevir::bag::rosbag2 {

/// The oldest and newest metadata.yaml versions read (Foxy 4, Humble 5, Iron 7, Jazzy 9).
inline constexpr int kMinMetadataVersion = 4;
inline constexpr int kMaxMetadataVersion = 9;

/// RMW reliability; the integer values are rmw's (metadata up to v8 stores them).
enum class Reliability {
  kSystemDefault = 0,
  kReliable = 1,
  kBestEffort = 2,
  kUnknown = 3,
  kBestAvailable = 4
};
/// RMW durability; the integer values are rmw's.
enum class Durability {
  kSystemDefault = 0,
  kTransientLocal = 1,
  kVolatile = 2,
  kUnknown = 3,
  kBestAvailable = 4
};
/// RMW history; the integer values are rmw's. Profiles recorded from discovery say kUnknown
/// with depth 0.
enum class History { kSystemDefault = 0, kKeepLast = 1, kKeepAll = 2, kUnknown = 3 };

/// One publisher's offered QoS, the policies that decide replay and compatibility. Deadline,
/// lifespan and liveliness are not kept: they are written back as "unspecified"/automatic.
struct QosProfile {
  Reliability reliability = Reliability::kReliable;
  Durability durability = Durability::kVolatile;
  History history = History::kKeepLast;
  int depth = 10;  ///< queue depth for keep_last (0 when unknown)
};

bool operator==(const QosProfile& a, const QosProfile& b);

/// rmw's names: "reliable", "best_effort", "system_default", "unknown", ...
const char* ToString(Reliability r);
const char* ToString(Durability d);
const char* ToString(History h);

/// "reliable/volatile/keep_last 10" (keep_all and unknown history carry no depth).
std::string QosSummary(const QosProfile& qos);

/// Parses an `offered_qos_profiles` string: a YAML sequence with one mapping per publisher,
/// enums as integers (metadata v8 and older) or names (v9); an empty string is no profile.
/// Throws BagError naming the field that is wrong.
std::vector<QosProfile> ParseQosProfiles(const std::string& yaml);

/// The `offered_qos_profiles` string rosbag2 writes for these profiles: integer enums below
/// metadata version 9, names from 9; deadline, lifespan and lease "unspecified" (0 s 0 ns),
/// liveliness automatic. An empty list gives "".
std::string QosProfilesYaml(const std::vector<QosProfile>& profiles, int metadata_version);

/// A topic as rosbag2 describes it.
struct TopicMetadata {
  std::string name;                   ///< ROS name, e.g. "/cam/image_raw"
  std::string type;                   ///< e.g. "sensor_msgs/msg/Image"
  std::string serialization_format;   ///< "cdr" (with the 4-byte encapsulation header)
  std::vector<QosProfile> qos;        ///< one per recorded publisher (may be empty)
  std::string type_description_hash;  ///< "RIHS01_..." (Iron and later), often empty
};

/// A topic and how many messages the bag holds on it.
struct TopicInformation {
  TopicMetadata topic;
  uint64_t message_count = 0;
};

/// One storage file of the bag (metadata v5 and later).
struct FileInformation {
  std::string path;  ///< relative to the bag folder
  int64_t starting_time_ns = 0;
  int64_t duration_ns = 0;
  uint64_t message_count = 0;
};

/// The whole of metadata.yaml. Times are ns since the Unix epoch; durations ns.
struct BagMetadata {
  int version = 5;
  std::string storage_identifier;  ///< "sqlite3" or "mcap"
  int64_t duration_ns = 0;
  int64_t starting_time_ns = 0;
  uint64_t message_count = 0;
  std::vector<TopicInformation> topics;  ///< topics_with_message_count
  std::string compression_format;        ///< "" (uncompressed), "zstd", ... (v3+)
  std::string compression_mode;          ///< "", "file" or "message" (v3+)
  std::vector<std::string> relative_file_paths;
  std::vector<FileInformation> files;              ///< v5+
  std::map<std::string, std::string> custom_data;  ///< v6+
  std::string ros_distro;                          ///< v8+
};

/// Parses metadata.yaml text (with its root key). Refuses versions outside [4, 9] and missing
/// or mistyped fields with a BagError whose message starts with `where` (e.g. the file name).
BagMetadata ParseMetadata(const std::string& yaml_text, const std::string& where);

/// Reads and parses a metadata.yaml file; throws BagError.
BagMetadata ReadMetadataFile(const std::string& path);

/// The metadata mapping without the root key, with the fields of `m.version` (4 to 9): what
/// rosbag2 stores in the sqlite3 `metadata` table and the MCAP `rosbag2` metadata record.
/// Throws BagError for a version outside [4, 9].
std::string MetadataBodyYaml(const BagMetadata& m);

/// The full metadata.yaml text (root key `rosbag2_bagfile_information`).
std::string MetadataFileYaml(const BagMetadata& m);

/// Writes MetadataFileYaml(m) to `path` (replacing it); throws BagError when it cannot.
void WriteMetadataFile(const std::string& path, const BagMetadata& m);

}  // namespace tevir::bag::rosbag2
