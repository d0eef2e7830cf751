#pragma once

// SQLite helpers shared by tevir's bag file (bag_file.cc) and rosbag2's sqlite3 storage
// (rosbag2/sqlite3_storage.cc): errors as BagError, prepared statements, text columns.

#include <sqlite3.h>

#include <string>

#include "clients/bag/bag_file.h"

namespace tevir::bag::sqlite {

/// Turns a SQLite error into BagError (`what` first); damage is named as such.
inline void Check(int rc, sqlite3* db, const std::string& what) {
  if (rc == SQLITE_OK || rc == SQLITE_DONE || rc == SQLITE_ROW) return;
  const std::string message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  const int primary = rc & 0xFF;
  if (primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB) {
    throw BagError(what + ": the database is damaged (" + message + ")");
  }
  throw BagError(what + ": " + message);
}

/// A prepared statement, finalized when it goes out of scope.
struct Statement {
  Statement(sqlite3* db, const std::string& sql) {
    Check(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), db, "prepare '" + sql + "'");
  }
  ~Statement() { sqlite3_finalize(stmt); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  sqlite3_stmt* stmt = nullptr;
};

/// Column `col` of the current row as text ("" for NULL).
inline std::string Text(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t == nullptr ? std::string() : reinterpret_cast<const char*>(t);
}

}  // namespace tevir::bag::sqlite
