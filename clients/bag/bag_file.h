#pragma once

// The bag file: one SQLite database whose tables follow rosbag2's sqlite3 storage (schema
// version 4: schema, metadata, topics, message_definitions, messages), with three more message
// columns (source timestamp, and the sample's key: source and episode). docs/bags.md.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace tevir::bag {

/// A bag that cannot be opened or read; what() says why (not SQLite, wrong schema, damaged).
class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kSchemaVersion = 4;
inline constexpr const char* kDistro = "tevir";

struct BagTopic {
  int64_t id = 0;
  std::string name;                  ///< full DDS topic name, e.g. "tevir/observation"
  std::string type;                  ///< e.g. "tevir_msg::Observation"
  std::string serialization_format;  ///< "cdr" (XCDR2, with the encapsulation header)
  std::string offered_qos;           ///< JSON
};

struct BagMessage {
  int64_t id = 0;
  int64_t topic_id = 0;
  int64_t timestamp = 0;         ///< receive time, ns since the Unix epoch
  int64_t source_timestamp = 0;  ///< the writer's source timestamp, ns
  std::string source;
  uint64_t episode = 0;
  std::vector<uint8_t> data;  ///< CDR bytes as received (empty when disposed)
  bool disposed = false;      ///< the instance was disposed (a lifecycle event, no data)
};

/// Where a message is, without its data (for reading a large bag episode by episode).
struct BagIndexEntry {
  int64_t id = 0;
  int64_t timestamp = 0;
  std::string source;
  uint64_t episode = 0;
  bool disposed = false;
};

/// Per-topic totals.
struct TopicSummary {
  BagTopic topic;
  int64_t count = 0;
  int64_t bytes = 0;
};

/// What `tevir-bag info` reports.
struct BagSummary {
  std::vector<TopicSummary> topics;
  int64_t messages = 0;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  int64_t file_bytes = 0;
  /// "source#episode" -> messages of that episode (all topics).
  std::map<std::string, int64_t> episodes;
  std::string metadata;  ///< the metadata record (JSON)
};

/// Writes a new bag. Write-ahead logging and batched transactions: a crash (even kill -9)
/// loses at most the open transaction. Not thread-safe.
class BagWriter {
 public:
  /// Creates `path`; refuses an existing file. `metadata_json` is stored in the metadata table.
  BagWriter(const std::string& path, const std::string& metadata_json);
  ~BagWriter();
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  int64_t AddTopic(const BagTopic& topic, const std::string& idl_definition);
  /// Appends a message inside the open transaction (opening one if needed).
  void Write(const BagMessage& message);
  /// Commits the open transaction (call it periodically; the destructor does too).
  void Commit();
  /// Replaces the metadata record (e.g. with the final counts).
  void SetMetadata(const std::string& metadata_json);
  int64_t uncommitted() const { return uncommitted_; }

 private:
  void Create(const std::string& path, const std::string& metadata_json);
  void Exec(const std::string& sql);
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  bool in_transaction_ = false;
  int64_t uncommitted_ = 0;
};

/// Reads a bag. The constructor checks that the file is a SQLite database with this schema
/// and throws BagError naming what is wrong otherwise.
class BagReader {
 public:
  explicit BagReader(const std::string& path);
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  const std::vector<BagTopic>& topics() const { return topics_; }
  BagSummary Summary() const;
  /// Calls `fn` for every message of the given topic ids (all if empty) with a receive time
  /// >= from_ns, in receive order (id breaks ties). Stops early when fn returns false.
  void ForEach(const std::vector<int64_t>& topic_ids, int64_t from_ns,
               const std::function<bool(const BagMessage&)>& fn) const;
  /// Messages of one episode on one topic, in order. Scans the table: for many episodes of a
  /// large bag, take Index() once and Messages() per episode.
  std::vector<BagMessage> Episode(int64_t topic_id, const std::string& source,
                                  uint64_t episode) const;
  /// Every message of one topic without its data, in receive order (one scan).
  std::vector<BagIndexEntry> Index(int64_t topic_id) const;
  /// The messages with these ids (rowid lookups), in the order given. Throws BagError for an
  /// id that is not in the bag.
  std::vector<BagMessage> Messages(const std::vector<int64_t>& ids) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
  std::vector<BagTopic> topics_;
};

}  // namespace tevir::bag
