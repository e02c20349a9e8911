// Internal helpers around the SQLite C API (not part of the public interface).
#pragma once

#include <sqlite3.h>

#include <span>
#include <string>

#include "semnav/core/status.h"
#include "semnav/storage/migrations.h"

namespace semnav::storage::internal {

// Maps an SQLite result code to an ErrorCode.
ErrorCode CodeFor(int sqlite_rc);
// An Error for the last failure on `db`, prefixed with `what`.
std::unexpected<Error> SqlError(sqlite3* db, int rc, const std::string& what);

// Runs one or more statements without results.
Status Exec(sqlite3* db, const std::string& sql, const std::string& what);

// RAII prepared statement.
class Stmt {
 public:
  Stmt() = default;
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  static Result<Stmt*> Prepare(sqlite3* db, const char* sql, Stmt& out);
  sqlite3_stmt* get() const { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

// Reads PRAGMA user_version.
Result<int> UserVersion(sqlite3* db);

// Applies every migration whose version is above the current user_version, each in its own
// IMMEDIATE transaction together with the user_version bump; a failing migration is rolled
// back and leaves the database at the previous version. Refuses (kFailedPrecondition) a
// database newer than the last migration. Returns the resulting version.
Result<int> ApplyMigrations(sqlite3* db, std::span<const Migration> migrations);

}  // namespace semnav::storage::internal
