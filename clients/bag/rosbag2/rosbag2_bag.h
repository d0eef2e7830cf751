#pragma once

// A rosbag2 bag as ROS 2 tools see it: a folder with metadata.yaml and its storage files
// (sqlite3 .db3 or MCAP .mcap). Rosbag2Reader reads one (or a single storage file);
// Rosbag2Writer writes a new one that `ros2 bag info` and `ros2 bag play` take. docs/rosbag2.md.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "clients/bag/rosbag2/mcap.h"
#include "clients/bag/rosbag2/rosbag2_metadata.h"
#include "clients/bag/rosbag2/sqlite3_storage.h"

namespace tevir::bag::rosbag2 {

/// A message type's definition as bags store it (MCAP Schema, sqlite3 schema 4
/// message_definitions): e.g. encoding "ros2msg" and the .msg text with its dependencies.
struct MessageDefinition {
  std::string encoding;  ///< "ros2msg", "ros2idl"; "" when the bag has none
  std::string text;
};

/// A topic of a bag: what metadata.yaml says of it (or the storage, without one), and the
/// definition of its type when the storage has it.
struct Rosbag2Topic {
  TopicMetadata metadata;
  uint64_t message_count = 0;
  MessageDefinition definition;
};

/// Whether `path` is a rosbag2 bag for `tevir-bag info`: a folder, an MCAP file, or a SQLite
/// file whose schema table is not tevir's (bag_file.h kDistro). False for a file that is
/// neither SQLite nor MCAP. Throws BagError when the path cannot be read.
bool IsRosbag2Path(const std::string& path);

/// Reads a rosbag2 bag: a folder (metadata.yaml and the files of its relative_file_paths; with
/// no metadata.yaml, the folder's single .db3 or .mcap), or one .db3/.mcap file. The
/// constructor opens every storage file (see Sqlite3Reader and McapReader for what is checked)
/// and throws BagError when the bag cannot be read: no storage file or several without
/// metadata.yaml, a missing file, metadata refused (versions outside 4 to 9), compressed bags
/// (compression_mode file or message), a topic whose type differs between metadata.yaml and a
/// file. Not thread-safe.
class Rosbag2Reader {
 public:
  /// Called per message with the topic's index in topics(), the receive time (ns since the
  /// Unix epoch) and the serialized message (CDR with its 4-byte header); return false to stop.
  using MessageFn =
      std::function<bool(size_t topic, int64_t timestamp_ns, const std::vector<uint8_t>& cdr)>;

  explicit Rosbag2Reader(const std::string& path);
  ~Rosbag2Reader();
  Rosbag2Reader(const Rosbag2Reader&) = delete;
  Rosbag2Reader& operator=(const Rosbag2Reader&) = delete;

  const std::string& path() const { return path_; }
  /// "sqlite3" or "mcap".
  const std::string& storage_identifier() const { return metadata_.storage_identifier; }
  /// metadata.yaml's version; 0 when the bag has none (the metadata is then derived from the
  /// storage).
  int metadata_version() const { return has_metadata_file_ ? metadata_.version : 0; }
  bool has_metadata_file() const { return has_metadata_file_; }
  /// metadata.yaml as read, or derived from the storage (topics, counts, times, files).
  const BagMetadata& metadata() const { return metadata_; }
  /// The topics: metadata.yaml's order, then any the storage has beyond them.
  const std::vector<Rosbag2Topic>& topics() const { return topics_; }
  /// The index in topics() of the topic named `name` (a ROS name, e.g. "/cam/image_raw"),
  /// or -1.
  int TopicIndex(const std::string& name) const;
  uint64_t message_count() const { return metadata_.message_count; }
  /// Receive time of the first message and of the last, ns since the Unix epoch.
  int64_t start_ns() const { return metadata_.starting_time_ns; }
  int64_t end_ns() const { return metadata_.starting_time_ns + metadata_.duration_ns; }
  int64_t duration_ns() const { return metadata_.duration_ns; }
  /// The storage files, as paths.
  const std::vector<std::string>& files() const { return files_; }
  /// The Header profile of the first MCAP file ("ros2" for rosbag2 files); "" for sqlite3.
  const std::string& mcap_profile() const { return mcap_profile_; }

  /// Calls `fn` for every message of the named topics (all if empty) in receive-time order
  /// over all files (ties: file order, then each storage's order: id for sqlite3, file order
  /// for MCAP). Stops early when fn returns false. Throws BagError for a topic name the bag
  /// does not have and for storage that cannot be read.
  void ForEach(const std::vector<std::string>& topic_names, const MessageFn& fn);

 private:
  struct File;
  void OpenFile(const std::string& path);
  void AddStorageTopics(File& file);
  void DeriveMetadata();

  std::string path_;
  bool has_metadata_file_ = false;
  BagMetadata metadata_;
  std::vector<Rosbag2Topic> topics_;
  std::vector<std::string> files_;
  std::vector<std::unique_ptr<File>> open_files_;
  std::string mcap_profile_;
};

/// Options of Rosbag2Writer.
struct Rosbag2WriterOptions {
  /// "sqlite3" (schema version 3) or "mcap".
  std::string storage_identifier = "sqlite3";
  /// metadata.yaml version, 4 to 9; 0 picks the storage's distro default: 5 for sqlite3
  /// (Humble, whose default storage it is), 9 for mcap (Jazzy, whose default it is). QoS are
  /// written as integers below 9, as names from 9 (Humble cannot read the names).
  int metadata_version = 0;
  /// Goes into the sqlite3 schema table, metadata.yaml (v8+) and the MCAP rosbag2 record;
  /// "" picks "humble" below version 7, "iron" for 7 and 8, "jazzy" for 9.
  std::string ros_distro;
  McapCompression mcap_compression = McapCompression::kZstd;
  size_t mcap_chunk_size = 1 << 20;  ///< uncompressed bytes per MCAP chunk
};

/// Writes a new rosbag2 bag folder: one storage file `<folder name>_0.db3` or `_0.mcap` and, at
/// Close(), metadata.yaml with the counts, start, duration and file list. sqlite3: Humble's
/// schema 3 (Sqlite3Writer), the metadata table filled at Close(). mcap: profile ros2, a schema
/// per type (encoding of the MessageDefinition, "ros2msg" by default), a channel per topic with
/// message encoding = serialization_format and metadata offered_qos_profiles and
/// topic_type_hash, log_time = publish_time = the receive time, a per-channel sequence from 1,
/// a `rosbag2` metadata record (ROS_DISTRO, serialized_metadata). Not thread-safe.
class Rosbag2Writer {
 public:
  /// Creates `folder` (and its parents); refuses an existing path. Throws BagError.
  explicit Rosbag2Writer(const std::string& folder, const Rosbag2WriterOptions& options = {});
  /// Closes (see Close()); errors there are lost, so call Close() to see them.
  ~Rosbag2Writer();
  Rosbag2Writer(const Rosbag2Writer&) = delete;
  Rosbag2Writer& operator=(const Rosbag2Writer&) = delete;

  /// Adds a topic (an empty serialization_format means "cdr"); returns its index for Write().
  /// Throws BagError for a name already added.
  size_t AddTopic(const TopicMetadata& topic, const MessageDefinition& definition = {});
  /// Appends a message: the topic index from AddTopic(), the receive time (ns since the Unix
  /// epoch, not negative) and the serialized message (CDR with its 4-byte header).
  void Write(size_t topic, int64_t timestamp_ns, const uint8_t* data, size_t size);
  void Write(size_t topic, int64_t timestamp_ns, const std::vector<uint8_t>& cdr) {
    Write(topic, timestamp_ns, cdr.data(), cdr.size());
  }
  /// Finishes the storage file and writes metadata.yaml. Idempotent. Throws BagError.
  void Close();

  /// The metadata so far (complete after Close()).
  const BagMetadata& metadata() const { return metadata_; }
  /// The storage file's path.
  const std::string& file_path() const { return file_path_; }

 private:
  std::string folder_;
  Rosbag2WriterOptions options_;
  BagMetadata metadata_;
  std::string file_path_;
  std::unique_ptr<Sqlite3Writer> sqlite_;
  std::unique_ptr<McapWriter> mcap_;
  std::vector<int64_t> storage_ids_;       ///< sqlite3 topic id or MCAP channel id per topic
  std::vector<uint32_t> sequences_;        ///< MCAP sequence per topic
  std::vector<std::string> schema_types_;  ///< MCAP: types with a schema
  std::vector<uint16_t> schema_ids_;
  int64_t first_ns_ = 0;
  int64_t last_ns_ = 0;
  bool closed_ = false;
};

}  // namespace tevir::bag::rosbag2
