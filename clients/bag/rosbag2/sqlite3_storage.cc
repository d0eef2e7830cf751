#include "clients/bag/rosbag2/sqlite3_storage.h"

#include <sqlite3.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "clients/bag/bag_file.h"
#include "clients/bag/sqlite_util.h"

namespace tevir::bag::rosbag2 {
namespace {

namespace fs = std::filesystem;

using sqlite::Check;
using sqlite::Statement;
using sqlite::Text;

uint32_t BigEndian32(const unsigned char* p) {
  return static_cast<uint32_t>(p[0]) << 24 | static_cast<uint32_t>(p[1]) << 16 |
         static_cast<uint32_t>(p[2]) << 8 | static_cast<uint32_t>(p[3]);
}

// Checks the 100-byte SQLite header: the magic, and that the file holds the pages the header
// counts (a truncated copy does not). The count is trusted only when the header says it is
// current, and not when a write-ahead log may hold further pages.
void CheckHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BagError("cannot open '" + path + "'");
  unsigned char h[100] = {};
  in.read(reinterpret_cast<char*>(h), sizeof(h));
  if (in.gcount() < 16 || std::memcmp(h, "SQLite format 3", 16) != 0) {
    throw BagError("'" + path + "' is not a SQLite database");
  }
  if (in.gcount() < 100) throw BagError("'" + path + "' is truncated: no full SQLite header");
  const uint32_t raw_page = static_cast<uint32_t>(h[16]) << 8 | h[17];
  const uint64_t page_size = raw_page == 1 ? 65536 : raw_page;
  const uint32_t pages = BigEndian32(h + 28);
  const bool count_valid = BigEndian32(h + 24) == BigEndian32(h + 92) && pages > 0;
  std::error_code ec;
  const bool has_wal = fs::exists(path + "-wal", ec) && fs::file_size(path + "-wal", ec) > 0;
  const uint64_t size = fs::file_size(path, ec);
  if (count_valid && !has_wal && !ec && page_size * pages > size) {
    throw BagError("'" + path + "' is truncated: its header counts " + std::to_string(pages) +
                   " pages of " + std::to_string(page_size) + " bytes (" +
                   std::to_string(page_size * pages) + " bytes), the file has " +
                   std::to_string(size));
  }
}

std::set<std::string> Tables(sqlite3* db) {
  Statement s(db, "SELECT name FROM sqlite_master WHERE type = 'table'");
  std::set<std::string> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) out.insert(Text(s.stmt, 0));
  Check(rc, db, "list tables");
  return out;
}

std::set<std::string> Columns(sqlite3* db, const std::string& table) {
  Statement s(db, "PRAGMA table_info(" + table + ")");
  std::set<std::string> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) out.insert(Text(s.stmt, 1));
  Check(rc, db, "columns of " + table);
  return out;
}

void RequireColumns(const std::set<std::string>& have, const std::string& table,
                    const std::vector<std::string>& need) {
  for (const std::string& c : need) {
    if (have.count(c) == 0) throw BagError("table " + table + " has no column " + c);
  }
}

std::string TopicFilter(const std::vector<int64_t>& topic_ids) {
  if (topic_ids.empty()) return "";
  std::string sql = " WHERE topic_id IN (";
  for (size_t i = 0; i < topic_ids.size(); ++i) {
    sql += (i ? "," : "") + std::to_string(topic_ids[i]);
  }
  return sql + ")";
}

}  // namespace

std::string SqliteRosDistro(const std::string& path) {
  CheckHeader(path);
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  std::string distro;
  try {
    Check(rc, db, "cannot open '" + path + "'");
    if (Tables(db).count("schema") > 0) {
      Statement s(db, "SELECT ros_distro FROM schema ORDER BY schema_version DESC LIMIT 1");
      if (sqlite3_step(s.stmt) == SQLITE_ROW) distro = Text(s.stmt, 0);
    }
  } catch (const BagError& e) {
    sqlite3_close(db);
    throw BagError("'" + path + "': " + e.what());
  }
  sqlite3_close(db);
  return distro;
}

Sqlite3Reader::Cursor::Cursor(sqlite3* db, sqlite3_stmt* stmt, const std::string* path)
    : db_(db), stmt_(stmt), path_(path) {}

Sqlite3Reader::Cursor::Cursor(Cursor&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), path_(other.path_) {
  other.stmt_ = nullptr;
}

Sqlite3Reader::Cursor::~Cursor() { sqlite3_finalize(stmt_); }

bool Sqlite3Reader::Cursor::Next(Sqlite3Message* out) {
  if (stmt_ == nullptr) return false;
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_DONE) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    return false;
  }
  if (rc != SQLITE_ROW) Check(rc, db_, "'" + *path_ + "': read messages");
  out->id = sqlite3_column_int64(stmt_, 0);
  out->topic_id = sqlite3_column_int64(stmt_, 1);
  out->timestamp_ns = sqlite3_column_int64(stmt_, 2);
  const auto* blob = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, 3));
  const int size = sqlite3_column_bytes(stmt_, 3);
  if (blob == nullptr && sqlite3_column_type(stmt_, 3) == SQLITE_NULL) {
    throw BagError("'" + *path_ + "': message " + std::to_string(out->id) + " has no data (NULL)");
  }
  out->data.assign(blob, blob + size);
  return true;
}

Sqlite3Reader::Sqlite3Reader(const std::string& path) : path_(path) {
  CheckHeader(path);
  const int rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
  try {
    Check(rc, db_, "cannot open");
    Load();
  } catch (const BagError& e) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw BagError("'" + path + "' is not a readable rosbag2 sqlite3 file: " + e.what());
  }
}

void Sqlite3Reader::Load() {
  const std::set<std::string> tables = Tables(db_);
  for (const char* t : {"topics", "messages"}) {
    if (tables.count(t) == 0) throw BagError(std::string("no table ") + t);
  }
  const std::set<std::string> topic_columns = Columns(db_, "topics");
  RequireColumns(topic_columns, "topics", {"id", "name", "type", "serialization_format"});
  RequireColumns(Columns(db_, "messages"), "messages", {"id", "topic_id", "timestamp", "data"});
  const bool has_qos = topic_columns.count("offered_qos_profiles") > 0;
  const bool has_hash = topic_columns.count("type_description_hash") > 0;

  // The schema version: from the schema table (Humble on), else from the columns (Foxy).
  if (tables.count("schema") > 0) {
    Statement s(db_,
                "SELECT schema_version, ros_distro FROM schema ORDER BY schema_version DESC "
                "LIMIT 1");
    const int step = sqlite3_step(s.stmt);
    Check(step, db_, "read schema");
    if (step != SQLITE_ROW) throw BagError("the schema table is empty");
    schema_version_ = sqlite3_column_int(s.stmt, 0);
    ros_distro_ = Text(s.stmt, 1);
  } else {
    schema_version_ = has_qos ? 2 : 1;
  }
  if (schema_version_ < 1 || schema_version_ > kMaxSqliteSchemaVersion) {
    throw BagError("schema version " + std::to_string(schema_version_) +
                   " is not supported (this reader takes 1 to " +
                   std::to_string(kMaxSqliteSchemaVersion) + ")");
  }
  if (schema_version_ >= 2 && !has_qos) {
    throw BagError("schema version " + std::to_string(schema_version_) +
                   " but topics has no column offered_qos_profiles");
  }

  // The metadata table (schema 3 on): rosbag2 appends a row when it closes the file.
  if (tables.count("metadata") > 0) {
    Statement s(db_, "SELECT metadata_version, metadata FROM metadata ORDER BY id DESC LIMIT 1");
    const int step = sqlite3_step(s.stmt);
    Check(step, db_, "read metadata");
    if (step == SQLITE_ROW) {
      metadata_version_ = sqlite3_column_int(s.stmt, 0);
      metadata_yaml_ = Text(s.stmt, 1);
    }
  }

  std::string sql = "SELECT id, name, type, serialization_format";
  sql += has_qos ? ", offered_qos_profiles" : ", ''";
  sql += has_hash ? ", type_description_hash" : ", ''";
  sql += " FROM topics ORDER BY id";
  Statement t(db_, sql);
  int step = 0;
  while ((step = sqlite3_step(t.stmt)) == SQLITE_ROW) {
    topics_.push_back(Sqlite3Topic{sqlite3_column_int64(t.stmt, 0), Text(t.stmt, 1),
                                   Text(t.stmt, 2), Text(t.stmt, 3), Text(t.stmt, 4),
                                   Text(t.stmt, 5)});
  }
  Check(step, db_, "read topics");

  if (tables.count("message_definitions") > 0) {
    Statement d(db_,
                "SELECT topic_type, encoding, encoded_message_definition, type_description_hash "
                "FROM message_definitions ORDER BY id");
    while ((step = sqlite3_step(d.stmt)) == SQLITE_ROW) {
      definitions_.push_back(Sqlite3MessageDefinition{Text(d.stmt, 0), Text(d.stmt, 1),
                                                      Text(d.stmt, 2), Text(d.stmt, 3)});
    }
    Check(step, db_, "read message_definitions");
  }
}

Sqlite3Reader::~Sqlite3Reader() { sqlite3_close(db_); }

std::map<int64_t, uint64_t> Sqlite3Reader::MessageCounts() const {
  Statement s(db_, "SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id");
  std::map<int64_t, uint64_t> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
    out[sqlite3_column_int64(s.stmt, 0)] = static_cast<uint64_t>(sqlite3_column_int64(s.stmt, 1));
  }
  Check(rc, db_, "'" + path_ + "': count messages");
  return out;
}

std::pair<int64_t, int64_t> Sqlite3Reader::TimeRange() const {
  Statement s(db_, "SELECT COALESCE(MIN(timestamp), 0), COALESCE(MAX(timestamp), 0) FROM messages");
  Check(sqlite3_step(s.stmt), db_, "'" + path_ + "': time range");
  return {sqlite3_column_int64(s.stmt, 0), sqlite3_column_int64(s.stmt, 1)};
}

Sqlite3Reader::Cursor Sqlite3Reader::Messages(const std::vector<int64_t>& topic_ids) const {
  const std::string sql = "SELECT id, topic_id, timestamp, data FROM messages" +
                          TopicFilter(topic_ids) + " ORDER BY timestamp, id";
  sqlite3_stmt* stmt = nullptr;
  Check(sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr), db_,
        "'" + path_ + "': prepare '" + sql + "'");
  return Cursor(db_, stmt, &path_);
}

void Sqlite3Reader::ForEach(const std::vector<int64_t>& topic_ids,
                            const std::function<bool(const Sqlite3Message&)>& fn) const {
  Cursor cursor = Messages(topic_ids);
  Sqlite3Message m;
  while (cursor.Next(&m)) {
    if (!fn(m)) return;
  }
}

void Sqlite3Reader::CheckIntegrity() const {
  Statement q(db_, "PRAGMA quick_check");
  const int rc = sqlite3_step(q.stmt);
  Check(rc, db_, "'" + path_ + "': quick_check");
  if (rc != SQLITE_ROW || Text(q.stmt, 0) != "ok") {
    throw BagError("'" + path_ + "': the database is damaged: " + Text(q.stmt, 0));
  }
}

Sqlite3Writer::Sqlite3Writer(const std::string& path, const std::string& ros_distro) : path_(path) {
  if (fs::exists(path)) throw BagError("'" + path + "' exists; not overwriting it");
  try {
    Create(path, ros_distro);
  } catch (...) {
    sqlite3_finalize(insert_);
    sqlite3_close(db_);
    db_ = nullptr;
    insert_ = nullptr;
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix, ec);
    throw;
  }
}

void Sqlite3Writer::Create(const std::string& path, const std::string& ros_distro) {
  Check(sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr),
        db_, "cannot create '" + path + "'");
  // The "resilient" preset: committed transactions survive a crash of the process.
  Exec("PRAGMA journal_mode=WAL");
  Exec("PRAGMA synchronous=NORMAL");
  // Humble's schema version 3, table by table.
  Exec("CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL)");
  Exec(
      "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,"
      "metadata TEXT NOT NULL)");
  Exec(
      "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
      "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL)");
  Exec(
      "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
      "timestamp INTEGER NOT NULL, data BLOB NOT NULL)");
  Exec("CREATE INDEX timestamp_idx ON messages (timestamp ASC)");
  {
    Statement s(db_, "INSERT INTO schema (schema_version, ros_distro) VALUES (?, ?)");
    sqlite3_bind_int(s.stmt, 1, kWrittenSqliteSchemaVersion);
    sqlite3_bind_text(s.stmt, 2, ros_distro.c_str(), -1, SQLITE_TRANSIENT);
    Check(sqlite3_step(s.stmt), db_, "write schema");
  }
  Check(sqlite3_prepare_v2(db_, "INSERT INTO messages (timestamp, topic_id, data) VALUES (?, ?, ?)",
                           -1, &insert_, nullptr),
        db_, "prepare insert");
}

Sqlite3Writer::~Sqlite3Writer() {
  try {
    Close();
  } catch (const BagError&) {
    // Nothing more can be saved; the file keeps what was committed.
  }
  sqlite3_finalize(insert_);
  sqlite3_close(db_);
}

void Sqlite3Writer::Exec(const std::string& sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error != nullptr ? error : "";
  sqlite3_free(error);
  if (rc != SQLITE_OK) throw BagError("'" + path_ + "': '" + sql + "': " + message);
}

int64_t Sqlite3Writer::AddTopic(const Sqlite3Topic& topic) {
  if (db_ == nullptr) throw BagError("'" + path_ + "' is closed");
  Commit();
  Statement s(db_,
              "INSERT INTO topics (name, type, serialization_format, offered_qos_profiles) "
              "VALUES (?, ?, ?, ?)");
  sqlite3_bind_text(s.stmt, 1, topic.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 2, topic.type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 3, topic.serialization_format.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 4, topic.offered_qos_profiles.c_str(), -1, SQLITE_TRANSIENT);
  Check(sqlite3_step(s.stmt), db_, "'" + path_ + "': add topic " + topic.name);
  return sqlite3_last_insert_rowid(db_);
}

void Sqlite3Writer::Write(int64_t topic_id, int64_t timestamp_ns, const uint8_t* data,
                          size_t size) {
  if (db_ == nullptr) throw BagError("'" + path_ + "' is closed");
  if (size > static_cast<size_t>(std::numeric_limits<int>::max())) {
    throw BagError("'" + path_ + "': a message of " + std::to_string(size) +
                   " bytes is larger than SQLite stores");
  }
  if (!in_transaction_) {
    Exec("BEGIN TRANSACTION");
    in_transaction_ = true;
  }
  sqlite3_bind_int64(insert_, 1, timestamp_ns);
  sqlite3_bind_int64(insert_, 2, topic_id);
  if (size == 0) {
    sqlite3_bind_zeroblob(insert_, 3, 0);  // a null pointer would bind NULL
  } else {
    sqlite3_bind_blob(insert_, 3, data, static_cast<int>(size), SQLITE_STATIC);
  }
  const int rc = sqlite3_step(insert_);
  sqlite3_reset(insert_);
  sqlite3_clear_bindings(insert_);
  Check(rc, db_, "'" + path_ + "': write message");
  if (++uncommitted_ >= 1000) Commit();
}

void Sqlite3Writer::Commit() {
  if (!in_transaction_) return;
  Exec("COMMIT");
  in_transaction_ = false;
  uncommitted_ = 0;
}

void Sqlite3Writer::SetMetadata(int metadata_version, const std::string& yaml) {
  if (db_ == nullptr) throw BagError("'" + path_ + "' is closed");
  Commit();
  Statement s(db_, "INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)");
  sqlite3_bind_int(s.stmt, 1, metadata_version);
  sqlite3_bind_text(s.stmt, 2, yaml.c_str(), -1, SQLITE_TRANSIENT);
  Check(sqlite3_step(s.stmt), db_, "'" + path_ + "': write metadata");
}

void Sqlite3Writer::Close() {
  if (db_ == nullptr) return;
  Commit();
  // A cleanly closed file stands alone (no -wal/-shm needed, readable on read-only media).
  Exec("PRAGMA journal_mode=DELETE");
  sqlite3_finalize(insert_);
  insert_ = nullptr;
  Check(sqlite3_close(db_), db_, "'" + path_ + "': close");
  db_ = nullptr;
}

}  // namespace tevir::bag::rosbag2
