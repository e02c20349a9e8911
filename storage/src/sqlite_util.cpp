#include "sqlite_util.h"

#include <cassert>

namespace semnav::storage::internal {

ErrorCode CodeFor(int rc) {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return ErrorCode::kCorrupt;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return ErrorCode::kUnavailable;
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
    case SQLITE_RANGE:
      return ErrorCode::kInvalidArgument;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_NOLFS:
    case SQLITE_PROTOCOL:
      return ErrorCode::kIo;
    default:
      return ErrorCode::kInternal;
  }
}

std::unexpected<Error> SqlError(sqlite3* db, int rc, const std::string& what) {
  std::string msg = what + ": " + sqlite3_errstr(rc);
  if (db != nullptr) {
    const char* detail = sqlite3_errmsg(db);
    if (detail != nullptr && std::string(detail) != sqlite3_errstr(rc)) msg += std::string(" (") + detail + ")";
  }
  return MakeError(CodeFor(rc), msg);
}

Status Exec(sqlite3* db, const std::string& sql, const std::string& what) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = what + ": " + (err != nullptr ? err : sqlite3_errstr(rc));
    sqlite3_free(err);
    return MakeError(CodeFor(rc), msg);
  }
  return OkStatus();
}

Result<Stmt*> Stmt::Prepare(sqlite3* db, const char* sql, Stmt& out) {
  assert(out.stmt_ == nullptr);
  const int rc = sqlite3_prepare_v2(db, sql, -1, &out.stmt_, nullptr);
  if (rc != SQLITE_OK) return SqlError(db, rc, std::string("prepare '") + sql + "'");
  return &out;
}

Binder& Binder::Check(int rc) {
  if (rc_ == SQLITE_OK && rc != SQLITE_OK) rc_ = rc;
  return *this;
}
Binder& Binder::Text(int i, std::string_view t) {
  return Check(sqlite3_bind_text64(stmt_, i, t.data(), t.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
}
Binder& Binder::Blob(int i, std::string_view bytes) {
  // zeroblob for an empty blob: a NULL blob pointer would bind SQL NULL.
  if (bytes.empty()) return Check(sqlite3_bind_zeroblob(stmt_, i, 0));
  return Check(sqlite3_bind_blob64(stmt_, i, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
}
Binder& Binder::Double(int i, double v) { return Check(sqlite3_bind_double(stmt_, i, v)); }
Binder& Binder::Int64(int i, sqlite3_int64 v) { return Check(sqlite3_bind_int64(stmt_, i, v)); }
Binder& Binder::Null(int i) { return Check(sqlite3_bind_null(stmt_, i)); }
Status Binder::status(const std::string& what) const {
  if (rc_ == SQLITE_OK) return OkStatus();
  return SqlError(db_, rc_, "bind " + what);
}

Status ResetForNextRow(sqlite3* db, sqlite3_stmt* stmt) {
  (void)sqlite3_reset(stmt);  // repeats the previous step's code, already handled by the caller
  const int rc = sqlite3_clear_bindings(stmt);
  if (rc != SQLITE_OK) return SqlError(db, rc, "clear bindings");
  return OkStatus();
}

WriteTransaction::~WriteTransaction() {
  // Some errors (SQLITE_FULL, SQLITE_IOERR, ...) roll back by themselves: only roll back an
  // open transaction. If even ROLLBACK fails the connection stays in the transaction and the
  // next Begin() reports it; nothing is committed either way.
  if (open_ && sqlite3_get_autocommit(db_) == 0) (void)Exec(db_, "ROLLBACK", "rollback");
}

Status WriteTransaction::Begin(const std::string& what) {
  assert(!open_);
  if (auto s = Exec(db_, "BEGIN IMMEDIATE", "begin " + what); !s) return s;
  open_ = true;
  return OkStatus();
}

Status WriteTransaction::Commit(const std::string& what) {
  assert(open_);
  if (auto s = Exec(db_, "COMMIT", "commit " + what); !s) return s;  // destructor rolls back
  open_ = false;
  return OkStatus();
}

Result<int> UserVersion(sqlite3* db) {
  Stmt s;
  if (auto r = Stmt::Prepare(db, "PRAGMA user_version", s); !r) return std::unexpected(r.error());
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_ROW) return SqlError(db, rc, "read user_version");
  return sqlite3_column_int(s.get(), 0);
}

Result<int> ApplyMigrations(sqlite3* db, std::span<const Migration> migrations) {
  for (size_t i = 0; i < migrations.size(); ++i) {
    assert(migrations[i].version == static_cast<int>(i) + 1 && "migrations must be 1..N");
  }
  const int latest = static_cast<int>(migrations.size());
  auto current = UserVersion(db);
  if (!current) return current;
  if (*current > latest) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "database schema version " + std::to_string(*current) +
                         " is newer than this build supports (" + std::to_string(latest) +
                         "); upgrade semnav");
  }
  if (*current < 0) {
    return MakeError(ErrorCode::kCorrupt, "negative schema version " + std::to_string(*current));
  }
  for (int v = *current + 1; v <= latest; ++v) {
    const Migration& m = migrations[v - 1];
    // IMMEDIATE takes the write lock up front, so two processes opening the same fresh file
    // cannot both run the same migration; the loser re-reads the version after waiting.
    const std::string what = "migration v" + std::to_string(v) + " (" + m.name + ")";
    int now_version = 0;
    {
      WriteTransaction txn(db);  // rolls back unless committed
      if (auto s = txn.Begin(what); !s) return std::unexpected(s.error());
      auto now = UserVersion(db);
      if (!now) return now;
      now_version = *now;
      if (now_version < v) {
        if (auto s = Exec(db, m.sql, what); !s) return std::unexpected(s.error());
        if (auto s = Exec(db, "PRAGMA user_version = " + std::to_string(v), "set user_version"); !s)
          return std::unexpected(s.error());
        if (auto s = txn.Commit(what); !s) return std::unexpected(s.error());
        continue;
      }
    }
    // Someone else migrated meanwhile.
    if (now_version > latest) return ApplyMigrations(db, migrations);  // reports the newer version
    v = now_version;
  }
  return UserVersion(db);
}

}  // namespace semnav::storage::internal
