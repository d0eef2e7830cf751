#include "clients/bag/bag_file.h"

#include <sqlite3.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "clients/bag/sqlite_util.h"

namespace tevir::bag {
namespace {

using sqlite::Check;
using sqlite::Statement;
using sqlite::Text;

BagMessage ReadMessage(sqlite3_stmt* s) {
  BagMessage m;
  m.id = sqlite3_column_int64(s, 0);
  m.topic_id = sqlite3_column_int64(s, 1);
  m.timestamp = sqlite3_column_int64(s, 2);
  const auto* blob = static_cast<const uint8_t*>(sqlite3_column_blob(s, 3));
  m.data.assign(blob, blob + sqlite3_column_bytes(s, 3));
  m.source_timestamp = sqlite3_column_int64(s, 4);
  m.source = Text(s, 5);
  m.episode = static_cast<uint64_t>(sqlite3_column_int64(s, 6));
  m.disposed = sqlite3_column_int(s, 7) != 0;
  return m;
}

constexpr const char* kMessageColumns =
    "messages.id, topic_id, timestamp, data, source_timestamp, source, episode, disposed";

}  // namespace

BagWriter::BagWriter(const std::string& path, const std::string& metadata_json) {
  if (std::filesystem::exists(path)) throw BagError("'" + path + "' exists; not overwriting it");
  try {
    Create(path, metadata_json);
  } catch (...) {
    sqlite3_finalize(insert_);
    sqlite3_close(db_);
    std::error_code ec;
    std::filesystem::remove(path, ec);
    std::filesystem::remove(path + "-wal", ec);
    std::filesystem::remove(path + "-shm", ec);
    throw;
  }
}

void BagWriter::Create(const std::string& path, const std::string& metadata_json) {
  Check(sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr),
        db_, "cannot create '" + path + "'");
  // rosbag2's "resilient" preset: committed transactions survive a crash of the process.
  Exec("PRAGMA journal_mode=WAL");
  Exec("PRAGMA synchronous=NORMAL");
  Exec("CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL)");
  Exec(
      "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
      "metadata TEXT NOT NULL)");
  Exec(
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL)");
  Exec(
      "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, "
      "encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL)");
  Exec(
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
      "timestamp INTEGER NOT NULL, data BLOB NOT NULL, source_timestamp INTEGER NOT NULL, "
      "source TEXT NOT NULL, episode INTEGER NOT NULL, disposed INTEGER NOT NULL)");
  Exec("CREATE INDEX timestamp_idx ON messages (timestamp ASC)");
  Exec("INSERT INTO schema VALUES (" + std::to_string(kSchemaVersion) + ", '" + kDistro + "')");
  {
    Statement s(db_, "INSERT INTO metadata(id, metadata_version, metadata) VALUES (1, 1, ?)");
    sqlite3_bind_text(s.stmt, 1, metadata_json.c_str(), -1, SQLITE_TRANSIENT);
    Check(sqlite3_step(s.stmt), db_, "write metadata");
  }
  Check(sqlite3_prepare_v2(db_,
                           "INSERT INTO messages(topic_id, timestamp, data, source_timestamp, "
                           "source, episode, disposed) VALUES (?, ?, ?, ?, ?, ?, ?)",
                           -1, &insert_, nullptr),
        db_, "prepare insert");
}

BagWriter::~BagWriter() {
  try {
    Commit();
    // A cleanly closed bag is one self-contained file (no -wal/-shm needed to read it).
    Exec("PRAGMA journal_mode=DELETE");
  } catch (const BagError&) {
    // Nothing more can be saved; the file keeps what was committed.
  }
  sqlite3_finalize(insert_);
  sqlite3_close(db_);
}

void BagWriter::Exec(const std::string& sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error != nullptr ? error : "";
  sqlite3_free(error);
  if (rc != SQLITE_OK) throw BagError("'" + sql + "': " + message);
}

int64_t BagWriter::AddTopic(const BagTopic& topic, const std::string& idl_definition) {
  Commit();
  Statement s(db_,
              "INSERT INTO topics(name, type, serialization_format, offered_qos_profiles, "
              "type_description_hash) VALUES (?, ?, ?, ?, '')");
  sqlite3_bind_text(s.stmt, 1, topic.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 2, topic.type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 3, topic.serialization_format.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 4, topic.offered_qos.c_str(), -1, SQLITE_TRANSIENT);
  Check(sqlite3_step(s.stmt), db_, "add topic " + topic.name);
  const int64_t id = sqlite3_last_insert_rowid(db_);
  Statement d(db_,
              "INSERT INTO message_definitions(topic_type, encoding, encoded_message_definition, "
              "type_description_hash) VALUES (?, 'omgidl', ?, '')");
  sqlite3_bind_text(d.stmt, 1, topic.type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(d.stmt, 2, idl_definition.c_str(), -1, SQLITE_TRANSIENT);
  Check(sqlite3_step(d.stmt), db_, "add message definition " + topic.type);
  return id;
}

void BagWriter::Write(const BagMessage& m) {
  if (!in_transaction_) {
    Exec("BEGIN TRANSACTION");
    in_transaction_ = true;
  }
  sqlite3_bind_int64(insert_, 1, m.topic_id);
  sqlite3_bind_int64(insert_, 2, m.timestamp);
  if (m.data.empty()) {
    sqlite3_bind_zeroblob(insert_, 3, 0);  // a null pointer would bind NULL
  } else {
    sqlite3_bind_blob(insert_, 3, m.data.data(), static_cast<int>(m.data.size()), SQLITE_STATIC);
  }
  sqlite3_bind_int64(insert_, 4, m.source_timestamp);
  sqlite3_bind_text(insert_, 5, m.source.c_str(), -1, SQLITE_STATIC);
  sqlite3_bind_int64(insert_, 6, static_cast<int64_t>(m.episode));
  sqlite3_bind_int(insert_, 7, m.disposed ? 1 : 0);
  const int rc = sqlite3_step(insert_);
  sqlite3_reset(insert_);
  sqlite3_clear_bindings(insert_);
  Check(rc, db_, "write message");
  ++uncommitted_;
}

void BagWriter::Commit() {
  if (!in_transaction_) return;
  Exec("COMMIT");
  in_transaction_ = false;
  uncommitted_ = 0;
}

void BagWriter::SetMetadata(const std::string& metadata_json) {
  Commit();
  Statement s(db_, "UPDATE metadata SET metadata = ? WHERE id = 1");
  sqlite3_bind_text(s.stmt, 1, metadata_json.c_str(), -1, SQLITE_TRANSIENT);
  Check(sqlite3_step(s.stmt), db_, "update metadata");
}

BagReader::BagReader(const std::string& path) : path_(path) {
  // Refuse what is not a SQLite file before SQLite gets to say something vaguer.
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw BagError("cannot open '" + path + "'");
    char header[16] = {};
    in.read(header, sizeof(header));
    if (in.gcount() < 16 || std::memcmp(header, "SQLite format 3", 16) != 0) {
      throw BagError("'" + path + "' is not a tevir bag: not a SQLite database");
    }
  }
  // Read-write so that SQLite can recover the write-ahead log of a bag whose recorder died.
  int rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_close(db_);
    db_ = nullptr;
    rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
  }
  Check(rc, db_, "cannot open '" + path + "'");
  try {
    Statement s(db_, "SELECT schema_version, ros_distro FROM schema");
    if (sqlite3_step(s.stmt) != SQLITE_ROW) throw BagError("the schema table is empty");
    const int version = sqlite3_column_int(s.stmt, 0);
    const std::string distro = Text(s.stmt, 1);
    if (version != kSchemaVersion || distro != kDistro) {
      throw BagError("schema version " + std::to_string(version) + " (" + distro +
                     "), this tool reads version " + std::to_string(kSchemaVersion) + " (" +
                     kDistro + ")");
    }
    Statement t(db_,
                "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics "
                "ORDER BY id");
    while ((rc = sqlite3_step(t.stmt)) == SQLITE_ROW) {
      topics_.push_back(BagTopic{sqlite3_column_int64(t.stmt, 0), Text(t.stmt, 1), Text(t.stmt, 2),
                                 Text(t.stmt, 3), Text(t.stmt, 4)});
    }
    Check(rc, db_, "read topics");
    // The messages table must have the columns this tool reads.
    Statement m(db_, std::string("SELECT ") + kMessageColumns + " FROM messages LIMIT 1");
    Check(sqlite3_step(m.stmt), db_, "read messages");
    // A truncated or corrupted file fails the integrity check.
    Statement q(db_, "PRAGMA quick_check");
    if (sqlite3_step(q.stmt) != SQLITE_ROW || Text(q.stmt, 0) != "ok") {
      throw BagError("the database is damaged: " + Text(q.stmt, 0));
    }
  } catch (const BagError& e) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw BagError("'" + path + "' is not a readable tevir bag: " + e.what());
  }
}

BagReader::~BagReader() { sqlite3_close(db_); }

BagSummary BagReader::Summary() const {
  BagSummary out;
  for (const BagTopic& t : topics_) {
    Statement s(db_,
                "SELECT COUNT(*), COALESCE(SUM(LENGTH(data)), 0) FROM messages WHERE topic_id = ?");
    sqlite3_bind_int64(s.stmt, 1, t.id);
    Check(sqlite3_step(s.stmt), db_, "count messages");
    out.topics.push_back(
        TopicSummary{t, sqlite3_column_int64(s.stmt, 0), sqlite3_column_int64(s.stmt, 1)});
    out.messages += out.topics.back().count;
  }
  {
    Statement s(db_,
                "SELECT COALESCE(MIN(timestamp), 0), COALESCE(MAX(timestamp), 0) FROM messages");
    Check(sqlite3_step(s.stmt), db_, "time range");
    out.start_ns = sqlite3_column_int64(s.stmt, 0);
    out.end_ns = sqlite3_column_int64(s.stmt, 1);
  }
  {
    Statement s(db_, "SELECT source, episode, COUNT(*) FROM messages GROUP BY source, episode");
    int rc = 0;
    while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
      out.episodes[Text(s.stmt, 0) + "#" + std::to_string(sqlite3_column_int64(s.stmt, 1))] =
          sqlite3_column_int64(s.stmt, 2);
    }
    Check(rc, db_, "episodes");
  }
  {
    Statement s(db_, "SELECT metadata FROM metadata WHERE id = 1");
    if (sqlite3_step(s.stmt) == SQLITE_ROW) out.metadata = Text(s.stmt, 0);
  }
  std::error_code ec;
  out.file_bytes = static_cast<int64_t>(std::filesystem::file_size(path_, ec));
  return out;
}

void BagReader::ForEach(const std::vector<int64_t>& topic_ids, int64_t from_ns,
                        const std::function<bool(const BagMessage&)>& fn) const {
  std::string sql =
      std::string("SELECT ") + kMessageColumns + " FROM messages WHERE timestamp >= ?";
  if (!topic_ids.empty()) {
    sql += " AND topic_id IN (";
    for (size_t i = 0; i < topic_ids.size(); ++i)
      sql += (i ? "," : "") + std::to_string(topic_ids[i]);
    sql += ")";
  }
  sql += " ORDER BY timestamp, messages.id";
  Statement s(db_, sql);
  sqlite3_bind_int64(s.stmt, 1, from_ns);
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
    if (!fn(ReadMessage(s.stmt))) return;
  }
  Check(rc, db_, "read messages");
}

std::vector<BagMessage> BagReader::Episode(int64_t topic_id, const std::string& source,
                                           uint64_t episode) const {
  Statement s(db_, std::string("SELECT ") + kMessageColumns +
                       " FROM messages WHERE topic_id = ? AND source = ? AND episode = ? "
                       "ORDER BY timestamp, messages.id");
  sqlite3_bind_int64(s.stmt, 1, topic_id);
  sqlite3_bind_text(s.stmt, 2, source.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(s.stmt, 3, static_cast<int64_t>(episode));
  std::vector<BagMessage> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) out.push_back(ReadMessage(s.stmt));
  Check(rc, db_, "read episode");
  return out;
}

std::vector<BagIndexEntry> BagReader::Index(int64_t topic_id) const {
  Statement s(db_,
              "SELECT id, timestamp, source, episode, disposed FROM messages WHERE topic_id = ? "
              "ORDER BY timestamp, id");
  sqlite3_bind_int64(s.stmt, 1, topic_id);
  std::vector<BagIndexEntry> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
    out.push_back(BagIndexEntry{sqlite3_column_int64(s.stmt, 0), sqlite3_column_int64(s.stmt, 1),
                                Text(s.stmt, 2),
                                static_cast<uint64_t>(sqlite3_column_int64(s.stmt, 3)),
                                sqlite3_column_int64(s.stmt, 4) != 0});
  }
  Check(rc, db_, "index messages");
  return out;
}

std::vector<BagMessage> BagReader::Messages(const std::vector<int64_t>& ids) const {
  Statement s(db_, std::string("SELECT ") + kMessageColumns + " FROM messages WHERE id = ?");
  std::vector<BagMessage> out;
  out.reserve(ids.size());
  for (const int64_t id : ids) {
    sqlite3_reset(s.stmt);
    sqlite3_bind_int64(s.stmt, 1, id);
    const int rc = sqlite3_step(s.stmt);
    if (rc != SQLITE_ROW) {
      Check(rc, db_, "read message");
      throw BagError(path_ + ": no message " + std::to_string(id));
    }
    out.push_back(ReadMessage(s.stmt));
  }
  return out;
}

}  // namespace tevir::bag
