#include "semnav/storage/database.h"

#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <string_view>
#include <system_error>
#include <tuple>

#include "landmark_codec.h"
#include "semnav/core/semantic_map/label.h"
#include "sqlite_util.h"

#ifndef SEMNAV_VERSION
#define SEMNAV_VERSION "unknown"
#endif

namespace semnav::storage {

using internal::Binder;
using internal::Exec;
using internal::SqlError;
using internal::Stmt;
using internal::WriteTransaction;

namespace {

// The row adapter of landmark_codec.h for the current row of an SQLite statement.
class SqliteRow {
 public:
  explicit SqliteRow(sqlite3_stmt* st) : st_(st) {}
  std::optional<double> Real(int i) const {
    const int t = sqlite3_column_type(st_, i);
    if (t != SQLITE_FLOAT && t != SQLITE_INTEGER) return std::nullopt;
    return sqlite3_column_double(st_, i);
  }
  std::optional<std::int64_t> Int(int i) const {
    if (sqlite3_column_type(st_, i) != SQLITE_INTEGER) return std::nullopt;
    return sqlite3_column_int64(st_, i);
  }
  std::optional<std::string_view> Bytes(int i) const {
    if (sqlite3_column_type(st_, i) != SQLITE_BLOB) return std::nullopt;
    const void* p = sqlite3_column_blob(st_, i);
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(st_, i));
    return p == nullptr ? std::string_view() : std::string_view(static_cast<const char*>(p), n);
  }
  std::optional<std::string_view> Text(int i) const {
    const unsigned char* t = sqlite3_column_text(st_, i);
    if (t == nullptr) return std::nullopt;
    return std::string_view(reinterpret_cast<const char*>(t),
                            static_cast<std::size_t>(sqlite3_column_bytes(st_, i)));
  }

 private:
  sqlite3_stmt* st_;
};

// A shared statement of landmark_codec.h in SQLite's dialect, prepared on `db`.
Result<Stmt*> PrepareShared(sqlite3* db, const char* shared_sql, Stmt& out) {
  const std::string sql = internal::Dialect(shared_sql, Backend::kSqlite);
  return Stmt::Prepare(db, sql.c_str(), out);
}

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

// "ok" or the problems found, one per line. quick: PRAGMA quick_check (O(N): pages, b-tree
// structure, record formats, CHECK and NOT NULL constraints); otherwise PRAGMA integrity_check
// (O(N log N): also UNIQUE constraints and that every index matches its table).
Result<std::string> RunIntegrityCheck(sqlite3* db, bool quick) {
  Stmt s;
  const char* sql = quick ? "PRAGMA quick_check" : "PRAGMA integrity_check";
  if (auto r = Stmt::Prepare(db, sql, s); !r) return std::unexpected(r.error());
  std::string out;
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    const unsigned char* t = sqlite3_column_text(s.get(), 0);
    if (!out.empty()) out += '\n';
    out += t == nullptr ? "" : reinterpret_cast<const char*>(t);
  }
  if (rc != SQLITE_DONE) return SqlError(db, rc, sql);
  return out;
}

// A file path: kNotFound if it is missing and may not be created (else its parent directories
// are created), kIo if it is a directory.
Status PrepareFilePath(const std::string& path, bool create_if_missing) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  const bool exists = fs::exists(p, ec);
  if (!exists) {
    if (!create_if_missing) {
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
  return OkStatus();
}

// Extended result codes, the busy timeout (s), WAL, synchronous=FULL and foreign keys.
Status ConfigureConnection(sqlite3* db, double busy_timeout) {
  int rc = sqlite3_extended_result_codes(db, 1);
  if (rc != SQLITE_OK) return SqlError(db, rc, "extended result codes");
  rc = sqlite3_busy_timeout(db, static_cast<int>(std::lround(busy_timeout * 1000.0)));
  if (rc != SQLITE_OK) return SqlError(db, rc, "busy timeout");

  // The first statement reads the header: a non-database file fails here with SQLITE_NOTADB
  // (kCorrupt) before anything is written to it.
  auto mode = SingleText(db, "PRAGMA journal_mode = WAL");
  if (!mode) return std::unexpected(mode.error());
  if (*mode != "wal" && *mode != "memory") {
    return MakeError(ErrorCode::kIo, "cannot enable WAL journal (mode is " + *mode + ")");
  }
  return Exec(db, "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;", "pragmas");
}

// kCorrupt if the startup check finds problems.
Status RunStartupCheck(sqlite3* db, StartupCheck check) {
  if (check == StartupCheck::kNone) return OkStatus();
  const bool quick = check == StartupCheck::kQuick;
  auto integrity = RunIntegrityCheck(db, quick);
  if (!integrity) return std::unexpected(integrity.error());
  if (*integrity != "ok") {
    return MakeError(ErrorCode::kCorrupt, std::string(quick ? "quick_check" : "integrity_check") +
                                              " failed: " + *integrity);
  }
  return OkStatus();
}

// Records the last build that opened the file (created_at is written by migration v1).
Status RecordBuildVersion(sqlite3* db) {
  WriteTransaction txn(db);
  if (auto st = txn.Begin("meta"); !st) return st;
  Stmt s;
  if (auto r = PrepareShared(db, internal::kRecordBuildSql, s); !r) {
    return std::unexpected(r.error());
  }
  if (auto st = Binder(db, s.get()).Text(1, SEMNAV_VERSION).status("meta"); !st) return st;
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE) return SqlError(db, rc, "write meta");
  return txn.Commit("meta");
}

// Deletes the landmarks `removed` of `world` (absent ids are ignored).
Status DeleteLandmarks(sqlite3* db, const std::string& world, const std::vector<int>& removed) {
  Stmt s;
  if (auto r = PrepareShared(db, internal::kDeleteLandmarkSql, s); !r) {
    return std::unexpected(r.error());
  }
  for (int id : removed) {
    if (auto r = internal::ResetForNextRow(db, s.get()); !r) return r;
    if (auto b = Binder(db, s.get()).Text(1, world).Int64(2, id).status("remove"); !b) return b;
    const int rc = sqlite3_step(s.get());
    if (rc != SQLITE_DONE) {
      return SqlError(db, rc, "remove landmark " + std::to_string(id) + " of '" + world + "'");
    }
  }
  return OkStatus();
}

std::unexpected<Error> Closed() { return MakeError(ErrorCode::kFailedPrecondition, "database is closed"); }

}  // namespace

Database::Database(std::string path, sqlite3* db, int schema_version)
    : path_(std::move(path)), db_(db), schema_version_(schema_version) {}

Database::~Database() { (void)Close(); }

Result<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                 const DatabaseOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (path.empty()) return MakeError(ErrorCode::kInvalidArgument, "database path is empty");
  if (path.find('\0') != std::string::npos) {
    return MakeError(ErrorCode::kInvalidArgument, "database path contains NUL");
  }
  if (!IsSpecialPath(path)) {
    if (auto s = PrepareFilePath(path, options.create_if_missing); !s)
      return std::unexpected(s.error());
  }

  sqlite3* raw = nullptr;
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_FULLMUTEX | SQLITE_OPEN_URI;
  if (options.create_if_missing) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = "cannot open database " + path + ": " +
                      (raw != nullptr ? sqlite3_errmsg(raw) : sqlite3_errstr(rc));
    sqlite3_close_v2(raw);
    return MakeError(ErrorCode::kIo, msg);
  }
  // From here on `db` owns the connection; close it on every failure path.
  std::unique_ptr<sqlite3, decltype(&sqlite3_close_v2)> db(raw, &sqlite3_close_v2);
  auto prefix = [&](Error e) {
    e.message = path + ": " + e.message;
    return std::unexpected(std::move(e));
  };
  if (auto s = ConfigureConnection(db.get(), options.busy_timeout); !s) return prefix(s.error());
  if (auto s = RunStartupCheck(db.get(), options.startup_check); !s) return prefix(s.error());
  auto version = internal::ApplyMigrations(db.get(), Migrations());
  if (!version) return prefix(version.error());
  if (auto s = RecordBuildVersion(db.get()); !s) return prefix(s.error());
  return std::unique_ptr<Database>(new Database(path, db.release(), *version));
}

int Database::schema_version() const { return schema_version_; }
const std::string& Database::path() const { return path_; }
bool Database::is_open() const {
  std::lock_guard lock(mu_);
  return db_ != nullptr;
}

Status Database::SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) {
  if (auto s = internal::ValidateGrid(world_name, grid); !s) return s;
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();

  WriteTransaction txn(db_);
  if (auto s = txn.Begin("save map"); !s) return s;
  auto fail = [&](Error e) -> Status { return std::unexpected(std::move(e)); };  // txn rolls back
  {
    Stmt s;
    if (auto r = PrepareShared(db_, internal::kSaveMapSql, s); !r) return fail(r.error());
    Binder binder(db_, s.get());
    internal::BindMap(binder, world_name, grid);
    const auto bound = binder.status("map '" + world_name + "'");
    if (!bound) return fail(bound.error());
    const int rc = sqlite3_step(s.get());
    if (rc != SQLITE_DONE) return fail(SqlError(db_, rc, "save map '" + world_name + "'").error());
  }
  return txn.Commit("save map");
}

Result<std::optional<OccupancyGrid>> Database::LoadOccupancyMap(const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kLoadMapSql, s); !r) {
    return std::unexpected(r.error());
  }
  if (auto b = Binder(db_, s.get()).Text(1, world_name).status("load map"); !b)
    return std::unexpected(b.error());
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<OccupancyGrid>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "load map '" + world_name + "'");

  auto grid = internal::DecodeMapRow(SqliteRow(s.get()), world_name);
  if (!grid) return std::unexpected(grid.error());
  return std::optional<OccupancyGrid>(std::move(*grid));
}

Result<std::optional<std::string>> Database::MapUpdatedAt(const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kMapTimeSql, s); !r) {
    return std::unexpected(r.error());
  }
  if (auto b = Binder(db_, s.get()).Text(1, world_name).status("map time"); !b)
    return std::unexpected(b.error());
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "read map time");
  const unsigned char* t = sqlite3_column_text(s.get(), 0);
  return std::optional<std::string>(t == nullptr ? "" : reinterpret_cast<const char*>(t));
}

Status Database::SaveLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                               const std::vector<int>& removed) {
  // Validate the whole batch before touching the database.
  if (auto s = internal::ValidateBatch(world, landmarks, removed); !s) return s;

  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  WriteTransaction txn(db_);  // rolls back unless committed
  if (auto s = txn.Begin("save landmarks"); !s) return s;
  if (!landmarks.empty()) {
    if (auto s = UpsertLandmarks(world, landmarks); !s) return s;
  }
  if (!removed.empty()) {
    if (auto s = DeleteLandmarks(db_, world, removed); !s) return s;
  }
  return txn.Commit("save landmarks");
}

Status Database::UpsertLandmarks(const std::string& world,
                                 const std::vector<slam::Landmark>& landmarks) {
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kUpsertLandmarkSql, s); !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  std::string hull, cov;
  for (const auto& l : landmarks) {
    if (auto r = internal::ResetForNextRow(db_, st); !r) return r;
    Binder b(db_, st);
    internal::BindLandmark(b, world, l, hull, cov);
    if (auto bound = b.status("landmark " + std::to_string(l.id)); !bound) return bound;
    const int rc = sqlite3_step(st);
    if (rc != SQLITE_DONE) {
      return SqlError(db_, rc, "save landmark " + std::to_string(l.id) + " of '" + world + "'");
    }
    if (l.kind == slam::LandmarkKind::kObject) {
      if (auto so = SaveObjectModel(world, l.id, *l.object); !so) return so;
    }
  }
  return OkStatus();
}

Status Database::MergeLandmarks(const std::string& world,
                                const std::vector<slam::Landmark>& landmarks) {
  if (auto s = internal::ValidateBatch(world, landmarks, {}); !s) return s;
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  // BEGIN IMMEDIATE holds the write lock from the reads on: no other connection changes a row
  // between its read and its write, so the row-version condition holds on the first attempt.
  WriteTransaction txn(db_);
  if (auto s = txn.Begin("merge landmarks"); !s) return s;
  for (const auto& l : landmarks) {
    if (auto s = MergeLandmark(world, l); !s) return s;
  }
  return txn.Commit("merge landmarks");
}

Status Database::MergeLandmark(const std::string& world, const slam::Landmark& l) {
  const std::string what = "merge landmark " + std::to_string(l.id) + " of '" + world + "'";
  slam::Landmark merged = l;
  std::int64_t version = 0;  // no row yet
  {
    Stmt s;
    if (auto r = PrepareShared(db_, internal::kLoadLandmarkVersionedSql, s); !r)
      return std::unexpected(r.error());
    if (auto b = Binder(db_, s.get()).Text(1, world).Int64(2, l.id).status(what); !b) return b;
    const int rc = sqlite3_step(s.get());
    if (rc == SQLITE_ROW) {
      auto read = internal::MergeWithStoredRow(SqliteRow(s.get()), world, l);
      if (!read) return std::unexpected(read.error());
      std::tie(merged, version) = std::move(*read);
    } else if (rc != SQLITE_DONE) {
      return SqlError(db_, rc, what);
    }
  }
  if (auto v = internal::ValidateBatch(world, {merged}, {}); !v) return v;
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kMergeLandmarkSql, s); !r)
    return std::unexpected(r.error());
  std::string hull, cov;
  Binder b(db_, s.get());
  internal::BindLandmark(b, world, merged, hull, cov);
  b.Int64(24, version);
  if (auto bound = b.status(what); !bound) return bound;
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE) return SqlError(db_, rc, what);
  if (sqlite3_changes(db_) == 0)
    return MakeError(ErrorCode::kUnavailable, what + ": the row changed meanwhile");
  if (merged.kind == slam::LandmarkKind::kObject)
    return SaveObjectModel(world, l.id, *merged.object);
  return OkStatus();
}

Result<int> Database::AllocateId(slam::LandmarkKind kind) {
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kAllocateIdSql, s); !r)
    return std::unexpected(r.error());
  if (auto b = Binder(db_, s.get()).Text(1, internal::IdRangeOf(kind)).status("allocate"); !b)
    return std::unexpected(b.error());
  int rc = sqlite3_step(s.get());
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "allocate a landmark id");
  const auto id = SqliteRow(s.get()).Int(0);
  rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE) return SqlError(db_, rc, "allocate a landmark id");
  return internal::CheckAllocatedId(kind, id);
}

Result<std::vector<int>> Database::AddLandmarks(const std::string& world,
                                                const std::vector<slam::Landmark>& landmarks,
                                                const LandmarkMatcher& match) {
  if (auto s = internal::ValidateBatch(world, landmarks, {}); !s) return std::unexpected(s.error());
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  WriteTransaction txn(db_);  // BEGIN IMMEDIATE: the write lock from the read on
  if (auto s = txn.Begin("add landmarks"); !s) return std::unexpected(s.error());
  std::vector<slam::Landmark> stored;
  if (auto s = LoadLandmarksLocked(world, stored); !s) return std::unexpected(s.error());
  auto ids = internal::AddEach(
      landmarks, stored, match, [&](slam::LandmarkKind k) { return AllocateId(k); },
      [&](const slam::Landmark& l) { return MergeLandmark(world, l); });
  if (!ids) return ids;
  if (auto s = txn.Commit("add landmarks"); !s) return std::unexpected(s.error());
  return ids;
}

Status Database::SaveObjectModel(const std::string& world, int id,
                                 const semantic_map::ObjectModel& m) {
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kSaveObjectModelSql, s); !r) {
    return std::unexpected(r.error());
  }
  std::string kp, box;
  Binder b(db_, s.get());
  internal::BindObjectModel(b, world, id, m, kp, box);
  if (auto bound = b.status("object model of landmark " + std::to_string(id)); !bound) return bound;
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE)
    return SqlError(db_, rc, "save the object model of landmark " + std::to_string(id));
  return OkStatus();
}

Status Database::LoadObjectModel(const std::string& world, slam::Landmark& l) const {
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kLoadObjectModelSql, s); !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  if (auto b = Binder(db_, st).Text(1, world).Int64(2, l.id).status("load object model"); !b)
    return b;
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_DONE) {
    return MakeError(ErrorCode::kCorrupt, "object model of landmark " + std::to_string(l.id) +
                                              " of '" + world + "' is corrupt: missing");
  }
  if (rc != SQLITE_ROW)
    return SqlError(db_, rc, "load the object model of landmark " + std::to_string(l.id));
  return internal::DecodeObjectModelRow(SqliteRow(st), world, l);
}

Result<std::vector<slam::Landmark>> Database::LoadLandmarks(const std::string& world) const {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  std::vector<slam::Landmark> out;
  if (auto s = LoadLandmarksLocked(world, out); !s) return std::unexpected(s.error());
  return out;
}

Result<std::vector<slam::Landmark>> Database::LoadLandmarksById(const std::string& world,
                                                                const std::vector<int>& ids) const {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  // Under mu_ no write of this process (the file's only writer) comes between the reads.
  const std::set<int> wanted(ids.begin(), ids.end());
  std::vector<slam::Landmark> out;
  for (int id : wanted)
    if (auto s = LoadLandmarksLocked(world, out, id); !s) return std::unexpected(s.error());
  return out;
}

Status Database::LoadLandmarksLocked(const std::string& world, std::vector<slam::Landmark>& out,
                                     std::optional<int> id) const {
  Stmt s;
  if (auto r = PrepareShared(db_, id ? internal::kLoadLandmarkSql : internal::kLoadLandmarksSql, s);
      !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  Binder binder(db_, st);
  binder.Text(1, world);
  if (id) binder.Int64(2, *id);
  if (auto b = binder.status("load landmarks"); !b) return b;
  const std::size_t first = out.size();
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    auto l = internal::DecodeLandmarkRow(SqliteRow(st), world);
    if (!l) return std::unexpected(l.error());
    out.push_back(std::move(*l));
  }
  if (rc != SQLITE_DONE) return SqlError(db_, rc, "load landmarks of '" + world + "'");
  for (std::size_t i = first; i < out.size(); ++i) {
    if (out[i].kind != slam::LandmarkKind::kObject) continue;
    if (auto so = LoadObjectModel(world, out[i]); !so) return so;
  }
  return OkStatus();
}

Status Database::SetLandmarkLabel(const std::string& world, int id, const std::string& label) {
  auto norm = semantic_map::NormalizeLabel(label);
  if (!norm) return std::unexpected(norm.error());
  return WriteLandmarkLabel(world, id, *norm);
}

Status Database::ClearLandmarkLabel(const std::string& world, int id) {
  return WriteLandmarkLabel(world, id, std::nullopt);
}

Status Database::WriteLandmarkLabel(const std::string& world, int id,
                                    const std::optional<std::string>& label) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  // An explicit IMMEDIATE transaction (not autocommit): the write lock is taken before the
  // statement runs, and COMMIT returns only once the change is fsynced (synchronous=FULL).
  WriteTransaction txn(db_);
  if (auto st = txn.Begin("label"); !st) return st;
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kLabelSql, s); !r) {
    return std::unexpected(r.error());
  }
  // '' = unlabeled (the column is NOT NULL)
  if (auto b = Binder(db_, s.get())
                   .Text(1, world)
                   .Int64(2, id)
                   .Text(3, label.value_or(""))
                   .status("label");
      !b) {
    return std::unexpected(b.error());
  }
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE) return SqlError(db_, rc, "label landmark " + std::to_string(id));
  if (sqlite3_changes(db_) == 0) {
    return MakeError(ErrorCode::kNotFound,
                     "landmark " + std::to_string(id) + " of '" + world + "' does not exist");
  }
  return txn.Commit("label landmark " + std::to_string(id));
}

Result<std::optional<std::int64_t>> Database::LandmarkRowVersion(const std::string& world,
                                                                 int id) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kRowVersionSql, s); !r) {
    return std::unexpected(r.error());
  }
  if (auto b = Binder(db_, s.get()).Text(1, world).Int64(2, id).status("row version"); !b)
    return std::unexpected(b.error());
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<std::int64_t>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "read the row version");
  const auto v = SqliteRow(s.get()).Int(0);
  if (!v) return MakeError(ErrorCode::kCorrupt, "row_version is not an integer");
  return std::optional<std::int64_t>(*v);
}

Result<std::optional<std::string>> Database::GetMeta(const std::string& key) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = PrepareShared(db_, internal::kGetMetaSql, s); !r) {
    return std::unexpected(r.error());
  }
  if (auto b = Binder(db_, s.get()).Text(1, key).status("meta key"); !b)
    return std::unexpected(b.error());
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return SqlError(db_, rc, "read meta");
  const unsigned char* t = sqlite3_column_text(s.get(), 0);
  return std::optional<std::string>(t == nullptr ? "" : reinterpret_cast<const char*>(t));
}

Result<std::string> Database::IntegrityCheck() const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  return RunIntegrityCheck(db_, /*quick=*/false);
}

Result<std::string> Database::QuickCheck() const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  return RunIntegrityCheck(db_, /*quick=*/true);
}

Result<std::string> Database::JournalMode() const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  return SingleText(db_, "PRAGMA journal_mode");
}

Status Database::Close() {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return OkStatus();
  // Fold the WAL back into the main file so a closed database is a single self-contained file.
  // A failed checkpoint loses nothing: the WAL stays next to the file and the next Open replays it.
  Status result = OkStatus();
  int rc = sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  if (rc != SQLITE_OK) result = SqlError(db_, rc, path_ + ": checkpoint on close");
  rc = sqlite3_close_v2(db_);  // SQLITE_OK unless a statement leaked (a programming error)
  assert(rc == SQLITE_OK && "statements left open at Close");
  if (rc != SQLITE_OK && result) result = SqlError(db_, rc, path_ + ": close");
  db_ = nullptr;
  return result;
}

}  // namespace semnav::storage
