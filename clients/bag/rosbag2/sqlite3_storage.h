#pragma once

// rosbag2's sqlite3 storage: one `.db3` file of a bag. The reader takes schema versions 1 to 4
// (Foxy's 2 without a schema table, Humble's 3, Iron/Jazzy's 4); the writer writes version 3
// as Humble does. docs/rosbag2.md.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace tevir::bag::rosbag2 {

/// The newest schema version read.
inline constexpr int kMaxSqliteSchemaVersion = 4;
/// The schema version the writer writes (Humble's).
inline constexpr int kWrittenSqliteSchemaVersion = 3;

/// A row of the `topics` table.
struct Sqlite3Topic {
  int64_t id = 0;
  std::string name;                   ///< ROS name, e.g. "/cam/image_raw"
  std::string type;                   ///< e.g. "sensor_msgs/msg/Image"
  std::string serialization_format;   ///< "cdr"
  std::string offered_qos_profiles;   ///< the YAML string ("" in schema 1)
  std::string type_description_hash;  ///< schema 4 only, else ""
};

/// A row of the `message_definitions` table (schema 4).
struct Sqlite3MessageDefinition {
  std::string topic_type;
  std::string encoding;  ///< "ros2msg", "ros2idl" or "unknown"
  std::string encoded_message_definition;
  std::string type_description_hash;
};

/// A row of the `messages` table.
struct Sqlite3Message {
  int64_t id = 0;
  int64_t topic_id = 0;
  int64_t timestamp_ns = 0;   ///< receive time, ns since the Unix epoch
  std::vector<uint8_t> data;  ///< CDR with its 4-byte encapsulation header
};

/// The `ros_distro` of a .db3 file's `schema` table ("" when the file has none, as in Foxy's
/// schema 2). Tells tevir bags (kDistro) from rosbag2 ones. Throws BagError when the file is
/// not a readable SQLite database.
std::string SqliteRosDistro(const std::string& path);

/// Reads one .db3 file, opened read-only. The constructor checks that it is SQLite, not
/// truncated (the header's page count against the file size), and has the tables and columns of
/// its schema version, and throws BagError naming what is wrong otherwise; a file damaged further
/// in fails when read (BagError too), or up front with CheckIntegrity(). Not thread-safe.
class Sqlite3Reader {
 public:
  /// Iterates messages in (timestamp, id) order. Move-only; must not outlive its reader.
  class Cursor {
   public:
    Cursor(Cursor&& other) noexcept;
    Cursor& operator=(Cursor&&) = delete;
    Cursor(const Cursor&) = delete;
    Cursor& operator=(const Cursor&) = delete;
    ~Cursor();
    /// Reads the next message into `*out`; false at the end. Throws BagError.
    bool Next(Sqlite3Message* out);

   private:
    friend class Sqlite3Reader;
    Cursor(sqlite3* db, sqlite3_stmt* stmt, const std::string* path);
    sqlite3* db_ = nullptr;
    sqlite3_stmt* stmt_ = nullptr;
    const std::string* path_ = nullptr;
  };

  explicit Sqlite3Reader(const std::string& path);
  ~Sqlite3Reader();
  Sqlite3Reader(const Sqlite3Reader&) = delete;
  Sqlite3Reader& operator=(const Sqlite3Reader&) = delete;

  const std::string& path() const { return path_; }
  /// 1 to 4: from the `schema` table, else 2 when topics has offered_qos_profiles, else 1.
  int schema_version() const { return schema_version_; }
  /// From the `schema` table ("" before schema 3).
  const std::string& ros_distro() const { return ros_distro_; }
  /// The last row of the `metadata` table (schema 3+): its version (0 when none) and YAML.
  int metadata_version() const { return metadata_version_; }
  const std::string& metadata_yaml() const { return metadata_yaml_; }
  const std::vector<Sqlite3Topic>& topics() const { return topics_; }
  const std::vector<Sqlite3MessageDefinition>& message_definitions() const { return definitions_; }

  /// Messages per topic id (one query).
  std::map<int64_t, uint64_t> MessageCounts() const;
  /// Earliest and latest message timestamp, ns; {0, 0} when there are none.
  std::pair<int64_t, int64_t> TimeRange() const;
  /// A cursor over the messages of these topic ids (all if empty).
  Cursor Messages(const std::vector<int64_t>& topic_ids) const;
  /// Calls `fn` for each message of these topic ids (all if empty) in (timestamp, id) order;
  /// stops when fn returns false. Throws BagError.
  void ForEach(const std::vector<int64_t>& topic_ids,
               const std::function<bool(const Sqlite3Message&)>& fn) const;
  /// SQLite's quick_check over the whole file (reads all of it); throws BagError if damaged.
  void CheckIntegrity() const;

 private:
  void Load();
  std::string path_;
  sqlite3* db_ = nullptr;
  int schema_version_ = 0;
  std::string ros_distro_;
  int metadata_version_ = 0;
  std::string metadata_yaml_;
  std::vector<Sqlite3Topic> topics_;
  std::vector<Sqlite3MessageDefinition> definitions_;
};

/// Writes a new .db3 file of schema version 3, as Humble's rosbag2 does: write-ahead log with
/// synchronous NORMAL (the "resilient" preset) while writing, tables schema, metadata, topics
/// and messages, index timestamp_idx; messages in batched transactions. Close() switches the
/// journal back to DELETE so that the finished file stands alone. Not thread-safe.
class Sqlite3Writer {
 public:
  /// Creates `path`; refuses an existing file. `ros_distro` goes into the schema table.
  Sqlite3Writer(const std::string& path, const std::string& ros_distro);
  /// Closes (see Close()); errors there are lost, so call Close() to see them.
  ~Sqlite3Writer();
  Sqlite3Writer(const Sqlite3Writer&) = delete;
  Sqlite3Writer& operator=(const Sqlite3Writer&) = delete;

  /// Adds a topic row (topic.id is ignored); returns its id.
  int64_t AddTopic(const Sqlite3Topic& topic);
  /// Appends a message to the open transaction (committed every 1000 messages and at Close()).
  void Write(int64_t topic_id, int64_t timestamp_ns, const uint8_t* data, size_t size);
  /// Adds a row to the metadata table (the metadata YAML without its root key).
  void SetMetadata(int metadata_version, const std::string& yaml);
  /// Commits and closes the file. Idempotent. Throws BagError.
  void Close();

 private:
  void Create(const std::string& path, const std::string& ros_distro);
  void Exec(const std::string& sql);
  void Commit();
  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  bool in_transaction_ = false;
  int64_t uncommitted_ = 0;
};

}  // namespace tevir::bag::rosbag2
