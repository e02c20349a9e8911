#include "semnav/storage/database.h"

#include <sqlite3.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "sqlite_util.h"

#ifndef SEMNAV_VERSION
#define SEMNAV_VERSION "unknown"
#endif

namespace semnav::storage {

using internal::Exec;
using internal::SqlError;
using internal::Stmt;

namespace {

bool IsSpecialPath(const std::string& path) {
  return path == ":memory:" || path.rfind("file:", 0) == 0;
}

Result<std::string> SingleText(sqlite3* db, const char* sql) {
  Stmt s;
  if (auto r = Stmt::Prepare(db, sql, s); !r) return std::unexpected(r.error());
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_ROW) return SqlError(db, rc, sql);
  const unsigned char* t = sqlite3_column_text(s.get(), 0);
  return t == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(t));
}

Result<std::string> RunIntegrityCheck(sqlite3* db) {
  Stmt s;
  if (auto r = Stmt::Prepare(db, "PRAGMA integrity_check", s); !r) return std::unexpected(r.error());
  std::string out;
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    const unsigned char* t = sqlite3_column_text(s.get(), 0);
    if (!out.empty()) out += '\n';
    out += t == nullptr ? "" : reinterpret_cast<const char*>(t);
  }
  if (rc != SQLITE_DONE) return SqlError(db, rc, "integrity_check");
  return out;
}

Status ValidateGrid(const std::string& world_name, const OccupancyGrid& g) {
  if (world_name.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  if (!(std::isfinite(g.resolution) && g.resolution > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "map resolution must be finite and > 0");
  }
  if (!std::isfinite(g.origin.x()) || !std::isfinite(g.origin.y())) {
    return MakeError(ErrorCode::kInvalidArgument, "map origin must be finite");
  }
  if (g.width < 0 || g.height < 0) {
    return MakeError(ErrorCode::kInvalidArgument, "map width and height must be >= 0");
  }
  const auto expected = static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height);
  if (g.cells.size() != expected) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "map has " + std::to_string(g.cells.size()) + " cells, expected width*height = " +
                         std::to_string(expected));
  }
  return OkStatus();
}

std::unexpected<Error> Closed() { return MakeError(ErrorCode::kFailedPrecondition, "database is closed"); }

}  // namespace

Status DatabaseOptions::Validate() const {
  if (!std::isfinite(busy_timeout) || busy_timeout < 0.0 || busy_timeout > 3600.0) {
    return MakeError(ErrorCode::kInvalidArgument, "busy_timeout must be in [0, 3600] s");
  }
  return OkStatus();
}

Database::Database(std::string path, sqlite3* db, int schema_version)
    : path_(std::move(path)), db_(db), schema_version_(schema_version) {}

Database::~Database() { Close(); }

Result<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                 const DatabaseOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (path.empty()) return MakeError(ErrorCode::kInvalidArgument, "database path is empty");
  if (path.find('\0') != std::string::npos) {
    return MakeError(ErrorCode::kInvalidArgument, "database path contains NUL");
  }

  if (!IsSpecialPath(path)) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path p(path);
    const bool exists = fs::exists(p, ec);
    if (!exists) {
      if (!options.create_if_missing) {
        return MakeError(ErrorCode::kNotFound, "database " + path + " does not exist");
      }
      if (p.has_parent_path()) {
        fs::create_directories(p.parent_path(), ec);
        if (ec) {
          return MakeError(ErrorCode::kIo, "cannot create directory " + p.parent_path().string() +
                                               ": " + ec.message());
        }
      }
    } else if (fs::is_directory(p, ec)) {
      return MakeError(ErrorCode::kIo, "database path " + path + " is a directory");
    }
  }

  sqlite3* raw = nullptr;
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_FULLMUTEX | SQLITE_OPEN_URI;
  if (options.create_if_missing) flags |= SQLITE_OPEN_CREATE;
  int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = "cannot open database " + path + ": " +
                      (raw != nullptr ? sqlite3_errmsg(raw) : sqlite3_errstr(rc));
    sqlite3_close_v2(raw);
    return MakeError(ErrorCode::kIo, msg);
  }
  // From here on `db` owns the connection; close it on every failure path.
  std::unique_ptr<sqlite3, decltype(&sqlite3_close_v2)> db(raw, &sqlite3_close_v2);
  sqlite3_extended_result_codes(db.get(), 1);
  sqlite3_busy_timeout(db.get(), static_cast<int>(std::lround(options.busy_timeout * 1000.0)));

  auto prefix = [&](Error e) {
    e.message = path + ": " + e.message;
    return std::unexpected(std::move(e));
  };

  // The first statement reads the header: a non-database file fails here with SQLITE_NOTADB
  // (kCorrupt) before anything is written to it.
  auto mode = SingleText(db.get(), "PRAGMA journal_mode = WAL");
  if (!mode) return prefix(mode.error());
  if (*mode != "wal" && *mode != "memory") {
    return MakeError(ErrorCode::kIo, path + ": cannot enable WAL journal (mode is " + *mode + ")");
  }
  if (auto s = Exec(db.get(), "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;", "pragmas"); !s) {
    return prefix(s.error());
  }

  auto integrity = RunIntegrityCheck(db.get());
  if (!integrity) return prefix(integrity.error());
  if (*integrity != "ok") {
    return MakeError(ErrorCode::kCorrupt, path + ": integrity check failed: " + *integrity);
  }

  auto version = internal::ApplyMigrations(db.get(), Migrations());
  if (!version) return prefix(version.error());

  // Record the last build that opened the file (created_at is written by migration v1).
  {
    Stmt s;
    if (auto r = Stmt::Prepare(db.get(),
                               "INSERT INTO meta (key, value) VALUES ('semnav_version', ?1) "
                               "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                               s);
        !r) {
      return prefix(r.error());
    }
    sqlite3_bind_text(s.get(), 1, SEMNAV_VERSION, -1, SQLITE_STATIC);
    rc = sqlite3_step(s.get());
    if (rc != SQLITE_DONE) return prefix(SqlError(db.get(), rc, "write meta").error());
  }

  return std::unique_ptr<Database>(new Database(path, db.release(), *version));
}

int Database::schema_version() const { return schema_version_; }
const std::string& Database::path() const { return path_; }
bool Database::is_open() const {
  std::lock_guard lock(mu_);
  return db_ != nullptr;
}

Status Database::SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) {
  if (auto s = ValidateGrid(world_name, grid); !s) return s;
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();

  if (auto s = Exec(db_, "BEGIN IMMEDIATE", "begin"); !s) return s;
  auto fail = [&](Error e) -> Status {
    Exec(db_, "ROLLBACK", "rollback");
    return std::unexpected(std::move(e));
  };
  {
    Stmt s;
    if (auto r = Stmt::Prepare(
            db_,
            "INSERT INTO maps (world, resolution, origin_x, origin_y, width, height, cells, updated_at) "
            "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, strftime('%Y-%m-%dT%H:%M:%fZ', 'now')) "
            "ON CONFLICT(world) DO UPDATE SET resolution = excluded.resolution, "
            "origin_x = excluded.origin_x, origin_y = excluded.origin_y, width = excluded.width, "
            "height = excluded.height, cells = excluded.cells, updated_at = excluded.updated_at",
            s);
        !r) {
      return fail(r.error());
    }
    sqlite3_bind_text(s.get(), 1, world_name.data(), static_cast<int>(world_name.size()), SQLITE_TRANSIENT);
    sqlite3_bind_double(s.get(), 2, grid.resolution);
    sqlite3_bind_double(s.get(), 3, grid.origin.x());
    sqlite3_bind_double(s.get(), 4, grid.origin.y());
    sqlite3_bind_int(s.get(), 5, grid.width);
    sqlite3_bind_int(s.get(), 6, grid.height);
    // zeroblob for an empty grid: a NULL blob pointer would bind SQL NULL and violate NOT NULL.
    if (grid.cells.empty()) {
      sqlite3_bind_zeroblob(s.get(), 7, 0);
    } else {
      sqlite3_bind_blob64(s.get(), 7, grid.cells.data(), grid.cells.size(), SQLITE_STATIC);
    }
    const int rc = sqlite3_step(s.get());
    if (rc != SQLITE_DONE) return fail(SqlError(db_, rc, "save map '" + world_name + "'").error());
  }
  if (auto s = Exec(db_, "COMMIT", "commit"); !s) return fail(s.error());
  return OkStatus();
}

Result<std::optional<OccupancyGrid>> Database::LoadOccupancyMap(const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = Stmt::Prepare(db_,
                             "SELECT resolution, origin_x, origin_y, width, height, cells FROM maps "
                             "WHERE world = ?1",
                             s);
      !r) {
    return std::unexpected(r.error());
  }
  sqlite3_bind_text(s.get(), 1, world_name.data(), static_cast<int>(world_name.size()), SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<OccupancyGrid>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "load map '" + world_name + "'");

  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "stored map '" + world_name + "' is corrupt: " + why);
  };
  OccupancyGrid g;
  g.resolution = sqlite3_column_double(s.get(), 0);
  g.origin = Eigen::Vector2d(sqlite3_column_double(s.get(), 1), sqlite3_column_double(s.get(), 2));
  const sqlite3_int64 w = sqlite3_column_int64(s.get(), 3);
  const sqlite3_int64 h = sqlite3_column_int64(s.get(), 4);
  if (!(std::isfinite(g.resolution) && g.resolution > 0.0)) return corrupt("bad resolution");
  if (!std::isfinite(g.origin.x()) || !std::isfinite(g.origin.y())) return corrupt("bad origin");
  if (w < 0 || h < 0 || w > (1 << 20) || h > (1 << 20)) return corrupt("bad size");
  if (sqlite3_column_type(s.get(), 5) != SQLITE_BLOB) return corrupt("cells is not a blob");
  const void* blob = sqlite3_column_blob(s.get(), 5);
  const auto bytes = static_cast<std::size_t>(sqlite3_column_bytes(s.get(), 5));
  const auto expected = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (bytes != expected) {
    return corrupt("blob has " + std::to_string(bytes) + " bytes, expected width*height = " +
                   std::to_string(expected));
  }
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.cells.resize(bytes);
  if (bytes > 0) std::memcpy(g.cells.data(), blob, bytes);
  return std::optional<OccupancyGrid>(std::move(g));
}

Result<std::optional<std::string>> Database::MapUpdatedAt(const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = Stmt::Prepare(db_, "SELECT updated_at FROM maps WHERE world = ?1", s); !r) {
    return std::unexpected(r.error());
  }
  sqlite3_bind_text(s.get(), 1, world_name.data(), static_cast<int>(world_name.size()), SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "read map time");
  const unsigned char* t = sqlite3_column_text(s.get(), 0);
  return std::optional<std::string>(t == nullptr ? "" : reinterpret_cast<const char*>(t));
}

Result<std::optional<std::string>> Database::GetMeta(const std::string& key) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = Stmt::Prepare(db_, "SELECT value FROM meta WHERE key = ?1", s); !r) {
    return std::unexpected(r.error());
  }
  sqlite3_bind_text(s.get(), 1, key.data(), static_cast<int>(key.size()), SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "read meta");
  const unsigned char* t = sqlite3_column_text(s.get(), 0);
  return std::optional<std::string>(t == nullptr ? "" : reinterpret_cast<const char*>(t));
}

Result<std::string> Database::IntegrityCheck() const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  return RunIntegrityCheck(db_);
}

Result<std::string> Database::JournalMode() const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  return SingleText(db_, "PRAGMA journal_mode");
}

void Database::Close() {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return;
  // Fold the WAL back into the main file so a closed database is a single self-contained file.
  sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  sqlite3_close_v2(db_);
  db_ = nullptr;
}

}  // namespace semnav::storage
