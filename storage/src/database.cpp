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
#include <string_view>
#include <system_error>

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
  if (auto r = Stmt::Prepare(db,
                             "INSERT INTO meta (key, value) VALUES ('semnav_version', ?1) "
                             "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                             s);
      !r) {
    return std::unexpected(r.error());
  }
  if (auto st = Binder(db, s.get()).Text(1, SEMNAV_VERSION).status("meta"); !st) return st;
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE) return SqlError(db, rc, "write meta");
  return txn.Commit("meta");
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

// ---- Landmarks (schema v2) ----

constexpr std::size_t kMaxHullVertices = 100000;

int ParamCount(slam::LandmarkKind kind) {
  switch (kind) {
    case slam::LandmarkKind::kPlane: return 4;
    case slam::LandmarkKind::kLine: return 2;
    case slam::LandmarkKind::kPoint: return 3;
    case slam::LandmarkKind::kDoorSign:
    case slam::LandmarkKind::kObject:
      return 3;
  }
  return -1;
}

std::optional<slam::LandmarkKind> KindFromName(std::string_view name) {
  for (auto k : {slam::LandmarkKind::kPlane, slam::LandmarkKind::kLine, slam::LandmarkKind::kPoint,
                 slam::LandmarkKind::kDoorSign, slam::LandmarkKind::kObject}) {
    if (name == slam::LandmarkKindName(k)) return k;
  }
  return std::nullopt;
}

// Little-endian float64 encoding, independent of the host's byte order.
void AppendDouble(std::string& out, double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}
double ReadDouble(const unsigned char* p) {
  std::uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return std::bit_cast<double>(bits);
}
void AppendU32(std::string& out, std::uint32_t bits) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}
std::uint32_t ReadU32(const unsigned char* p) {
  std::uint32_t bits = 0;
  for (int i = 0; i < 4; ++i) bits |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return bits;
}
constexpr std::size_t kKeypointBytes = 24;  // float32 x, y, size, angle, response; int32 octave

using semantic_map::NormalizeLabel;

bool AllFinite(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.allFinite(); }

Status ValidateLandmark(const slam::Landmark& l) {
  const auto bad = [&](const std::string& why) {
    return MakeError(ErrorCode::kInvalidArgument, "landmark " + std::to_string(l.id) + ": " + why);
  };
  if (l.id < 0) return bad("id must be >= 0");
  const int dim = ParamCount(l.kind);
  if (dim < 0) return bad("unknown kind");
  switch (l.kind) {
    case slam::LandmarkKind::kPlane:
      if (!l.plane.allFinite()) return bad("plane is not finite");
      if (l.hull.size() > kMaxHullVertices) return bad("hull has too many vertices");
      for (const auto& v : l.hull) {
        if (!v.allFinite()) return bad("hull vertex is not finite");
      }
      break;
    case slam::LandmarkKind::kLine:
      if (!l.line_from.allFinite() || !l.line_to.allFinite() || !std::isfinite(l.line_alpha) ||
          !std::isfinite(l.line_range)) {
        return bad("line is not finite");
      }
      break;
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kDoorSign:
      if (!l.point.allFinite()) return bad("point is not finite");
      break;
    case slam::LandmarkKind::kObject:
      if (!l.point.allFinite()) return bad("point is not finite");
      if (!l.object) return bad("an object landmark needs its object model");
      if (auto s = l.object->Validate(); !s) return bad(s.error().message);
      break;
  }
  if (l.kind != slam::LandmarkKind::kObject && l.object) return bad("only objects have a model");
  if (l.kind != slam::LandmarkKind::kPlane && !l.hull.empty()) return bad("only planes have a hull");
  if (l.kind != slam::LandmarkKind::kDoorSign && !l.text.empty())
    return bad("only door signs have a text");
  if (!semantic_map::IsValidUtf8(l.text)) return bad("text is not valid UTF-8");
  if (l.covariance_diag.size() != 0 && l.covariance_diag.size() != dim) {
    return bad("covariance_diag has " + std::to_string(l.covariance_diag.size()) +
               " entries, expected 0 or " + std::to_string(dim));
  }
  if (!AllFinite(l.covariance_diag)) return bad("covariance_diag is not finite");
  if (!std::isfinite(l.first_seen) || !std::isfinite(l.last_seen)) return bad("stamps are not finite");
  if (l.observations < 0) return bad("observations must be >= 0");
  if (!l.label.empty()) {
    auto norm = NormalizeLabel(l.label);
    if (!norm) return bad(norm.error().message);
    if (*norm != l.label) return bad("label has leading or trailing whitespace");
  }
  return OkStatus();
}

// SaveLandmarks' checks of a batch: a world name, valid landmarks, ids >= 0 and none twice.
Status ValidateBatch(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                     const std::vector<int>& removed) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::vector<int> ids;
  ids.reserve(landmarks.size() + removed.size());
  for (const auto& l : landmarks) {
    if (auto s = ValidateLandmark(l); !s) return s;
    ids.push_back(l.id);
  }
  for (int id : removed) {
    if (id < 0)
      return MakeError(ErrorCode::kInvalidArgument, "removed id " + std::to_string(id) + " is < 0");
    ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  if (auto it = std::adjacent_find(ids.begin(), ids.end()); it != ids.end()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "landmark id " + std::to_string(*it) + " appears more than once in the batch");
  }
  return OkStatus();
}

// Binds the landmarks row of `l` (UpsertLandmarks' statement); every kind-foreign column stays
// NULL. `hull` and `cov` are scratch buffers that must outlive the step.
void BindLandmark(Binder& b, const std::string& world, const slam::Landmark& l, std::string& hull,
                  std::string& cov) {
  b.Text(1, world).Int64(2, l.id).Text(3, slam::LandmarkKindName(l.kind));
  switch (l.kind) {
    case slam::LandmarkKind::kPlane:
      for (int k = 0; k < 4; ++k) b.Double(4 + k, l.plane[k]);
      hull.clear();
      for (const auto& v : l.hull) {
        for (int k = 0; k < 3; ++k) AppendDouble(hull, v[k]);
      }
      b.Blob(8, hull);
      break;
    case slam::LandmarkKind::kLine:
      b.Double(9, l.line_from.x()).Double(10, l.line_from.y());
      b.Double(11, l.line_to.x()).Double(12, l.line_to.y());
      b.Double(13, l.line_alpha).Double(14, l.line_range);
      break;
    case slam::LandmarkKind::kPoint:
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      break;
    case slam::LandmarkKind::kDoorSign:  // a point, and the decoded text
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      b.Text(23, l.text);
      break;
    case slam::LandmarkKind::kObject:  // the centroid; the model goes to object_models
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      break;
  }
  cov.clear();
  for (Eigen::Index k = 0; k < l.covariance_diag.size(); ++k)
    AppendDouble(cov, l.covariance_diag[k]);
  b.Blob(18, cov).Text(19, l.label).Double(20, l.first_seen).Double(21, l.last_seen);
  b.Int64(22, l.observations);
}

// Deletes the landmarks `removed` of `world` (absent ids are ignored).
Status DeleteLandmarks(sqlite3* db, const std::string& world, const std::vector<int>& removed) {
  Stmt s;
  if (auto r = Stmt::Prepare(db, "DELETE FROM landmarks WHERE world = ?1 AND id = ?2", s); !r) {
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

// Column helpers for LoadLandmarks: nullopt when the value is missing or has the wrong type.
std::optional<double> ColumnReal(sqlite3_stmt* s, int i) {
  const int t = sqlite3_column_type(s, i);
  if (t != SQLITE_FLOAT && t != SQLITE_INTEGER) return std::nullopt;
  const double v = sqlite3_column_double(s, i);
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

// Decodes a float64 blob; nullopt if it is not a blob, its length is not a multiple of
// 8 * group, or a value is not finite.
std::optional<std::vector<double>> ColumnDoubles(sqlite3_stmt* s, int i, std::size_t group) {
  if (sqlite3_column_type(s, i) != SQLITE_BLOB) return std::nullopt;
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s, i));
  const auto bytes = static_cast<std::size_t>(sqlite3_column_bytes(s, i));
  if (bytes % (8 * group) != 0) return std::nullopt;
  std::vector<double> out(bytes / 8);
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k] = ReadDouble(p + 8 * k);
    if (!std::isfinite(out[k])) return std::nullopt;
  }
  return out;
}

// Reads `n` consecutive REAL columns starting at `first`; false if one is missing.
bool ColumnReals(sqlite3_stmt* st, int first, int n, double* dst) {
  for (int k = 0; k < n; ++k) {
    auto v = ColumnReal(st, first + k);
    if (!v) return false;
    dst[k] = *v;
  }
  return true;
}

// The columns of `l.kind` of a landmarks row (LoadLandmarks' query) into `l`; what is corrupt
// about them, if anything.
std::optional<std::string> ReadKindColumns(sqlite3_stmt* st, slam::Landmark& l) {
  switch (l.kind) {
    case slam::LandmarkKind::kPlane: {
      if (!ColumnReals(st, 2, 4, l.plane.data())) return "missing or non-finite plane";
      auto hull = ColumnDoubles(st, 6, 3);
      if (!hull) return "hull blob is not a whole number of finite xyz float64 triples";
      l.hull.resize(hull->size() / 3);
      for (std::size_t k = 0; k < l.hull.size(); ++k) {
        l.hull[k] = Eigen::Vector3d((*hull)[3 * k], (*hull)[3 * k + 1], (*hull)[3 * k + 2]);
      }
      break;
    }
    case slam::LandmarkKind::kLine: {
      double v[6];
      if (!ColumnReals(st, 7, 6, v)) return "missing or non-finite line";
      l.line_from = Eigen::Vector2d(v[0], v[1]);
      l.line_to = Eigen::Vector2d(v[2], v[3]);
      l.line_alpha = v[4];
      l.line_range = v[5];
      break;
    }
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kObject:  // the centroid; LoadLandmarks reads the model
      if (!ColumnReals(st, 13, 3, l.point.data())) return "missing or non-finite point";
      break;
    case slam::LandmarkKind::kDoorSign: {
      if (!ColumnReals(st, 13, 3, l.point.data())) return "missing or non-finite door-sign point";
      const unsigned char* text = sqlite3_column_text(st, 21);
      if (text != nullptr)
        l.text.assign(reinterpret_cast<const char*>(text),
                      static_cast<std::size_t>(sqlite3_column_bytes(st, 21)));
      break;
    }
  }
  return std::nullopt;
}

// One row of LoadLandmarks' query (without the object model); kCorrupt if it is inconsistent.
Result<slam::Landmark> ReadLandmark(sqlite3_stmt* st, const std::string& world) {
  const sqlite3_int64 id = sqlite3_column_int64(st, 0);
  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "stored landmark " + std::to_string(id) + " of '" +
                                              world + "' is corrupt: " + why);
  };
  if (sqlite3_column_type(st, 0) != SQLITE_INTEGER || id < 0 ||
      id > std::numeric_limits<int>::max()) {
    return corrupt("bad id");
  }
  slam::Landmark l;
  l.id = static_cast<int>(id);
  const unsigned char* kind_text = sqlite3_column_text(st, 1);
  const std::string kind_name =
      kind_text == nullptr ? "" : reinterpret_cast<const char*>(kind_text);
  const auto kind = KindFromName(kind_name);
  if (!kind) return corrupt("unknown kind '" + kind_name + "'");
  l.kind = *kind;
  if (auto why = ReadKindColumns(st, l)) return corrupt(*why);
  auto cov = ColumnDoubles(st, 16, 1);
  if (!cov) return corrupt("covariance_diag blob is not a whole number of finite float64 values");
  const int dim = ParamCount(l.kind);
  if (!cov->empty() && static_cast<int>(cov->size()) != dim) {
    return corrupt("covariance_diag has " + std::to_string(cov->size()) +
                   " values, expected 0 or " + std::to_string(dim));
  }
  l.covariance_diag =
      Eigen::Map<const Eigen::VectorXd>(cov->data(), static_cast<Eigen::Index>(cov->size()));
  const unsigned char* label = sqlite3_column_text(st, 17);
  l.label = label == nullptr ? ""
                             : std::string(reinterpret_cast<const char*>(label),
                                           static_cast<std::size_t>(sqlite3_column_bytes(st, 17)));
  auto first = ColumnReal(st, 18);
  auto last = ColumnReal(st, 19);
  if (!first || !last) return corrupt("missing or non-finite first_seen/last_seen");
  l.first_seen = *first;
  l.last_seen = *last;
  const sqlite3_int64 obs = sqlite3_column_int64(st, 20);
  if (sqlite3_column_type(st, 20) != SQLITE_INTEGER || obs < 0 ||
      obs > std::numeric_limits<int>::max()) {
    return corrupt("bad observations");
  }
  l.observations = static_cast<int>(obs);
  return l;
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
  if (auto s = ValidateGrid(world_name, grid); !s) return s;
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();

  WriteTransaction txn(db_);
  if (auto s = txn.Begin("save map"); !s) return s;
  auto fail = [&](Error e) -> Status { return std::unexpected(std::move(e)); };  // txn rolls back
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
    const auto bound =
        Binder(db_, s.get())
            .Text(1, world_name)
            .Double(2, grid.resolution)
            .Double(3, grid.origin.x())
            .Double(4, grid.origin.y())
            .Int64(5, grid.width)
            .Int64(6, grid.height)
            .Blob(7, std::string_view(reinterpret_cast<const char*>(grid.cells.data()),
                                      grid.cells.size()))
            .status("map '" + world_name + "'");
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
  if (auto r = Stmt::Prepare(db_,
                             "SELECT resolution, origin_x, origin_y, width, height, cells FROM maps "
                             "WHERE world = ?1",
                             s);
      !r) {
    return std::unexpected(r.error());
  }
  if (auto b = Binder(db_, s.get()).Text(1, world_name).status("load map"); !b)
    return std::unexpected(b.error());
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
  if (auto s = ValidateBatch(world, landmarks, removed); !s) return s;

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
  if (auto r = Stmt::Prepare(
          db_,
          "INSERT INTO landmarks (world, id, kind, plane_a, plane_b, plane_c, plane_d, hull, "
          "line_from_x, line_from_y, line_to_x, line_to_y, line_alpha, line_range, "
          "point_x, point_y, point_z, covariance_diag, label, first_seen, last_seen, "
          "observations, "
          "updated_at, text) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, "
          "?18, "
          "?19, ?20, ?21, ?22, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), ?23) "
          "ON CONFLICT(world, id) DO UPDATE SET kind = excluded.kind, "
          "plane_a = excluded.plane_a, plane_b = excluded.plane_b, plane_c = excluded.plane_c, "
          "plane_d = excluded.plane_d, hull = excluded.hull, "
          "line_from_x = excluded.line_from_x, line_from_y = excluded.line_from_y, "
          "line_to_x = excluded.line_to_x, line_to_y = excluded.line_to_y, "
          "line_alpha = excluded.line_alpha, line_range = excluded.line_range, "
          "point_x = excluded.point_x, point_y = excluded.point_y, point_z = excluded.point_z, "
          "covariance_diag = excluded.covariance_diag, "
          "label = CASE WHEN excluded.label <> '' THEN excluded.label ELSE landmarks.label END, "
          "first_seen = excluded.first_seen, last_seen = excluded.last_seen, "
          "observations = excluded.observations, updated_at = excluded.updated_at, "
          "text = excluded.text",
          s);
      !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  std::string hull, cov;
  for (const auto& l : landmarks) {
    if (auto r = internal::ResetForNextRow(db_, st); !r) return r;
    Binder b(db_, st);
    BindLandmark(b, world, l, hull, cov);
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

Status Database::SaveObjectModel(const std::string& world, int id,
                                 const semantic_map::ObjectModel& m) {
  Stmt s;
  if (auto r = Stmt::Prepare(
          db_,
          "INSERT OR REPLACE INTO object_models (world, id, descriptor_type, image_width, "
          "image_height, roi_u0, roi_v0, roi_u1, roi_v1, descriptor_rows, descriptor_cols, "
          "keypoints, descriptors, box, stamp) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)",
          s);
      !r) {
    return std::unexpected(r.error());
  }
  std::string kp, box;
  kp.reserve(m.keypoints.size() * kKeypointBytes);
  for (const auto& k : m.keypoints) {
    for (float f : {k.x, k.y, k.size, k.angle, k.response})
      AppendU32(kp, std::bit_cast<std::uint32_t>(f));
    AppendU32(kp, static_cast<std::uint32_t>(k.octave));
  }
  for (int k = 0; k < 3; ++k) AppendDouble(box, m.min[k]);
  for (int k = 0; k < 3; ++k) AppendDouble(box, m.max[k]);
  const std::string_view descriptors(reinterpret_cast<const char*>(m.descriptors.data()),
                                     m.descriptors.size());
  Binder b(db_, s.get());
  b.Text(1, world).Int64(2, id).Text(3, m.descriptor_type);
  b.Int64(4, m.image_width).Int64(5, m.image_height);
  b.Int64(6, m.roi.u0).Int64(7, m.roi.v0).Int64(8, m.roi.u1).Int64(9, m.roi.v1);
  b.Int64(10, m.descriptor_rows).Int64(11, m.descriptor_cols);
  b.Blob(12, kp).Blob(13, descriptors).Blob(14, box).Double(15, m.stamp);
  if (auto bound = b.status("object model of landmark " + std::to_string(id)); !bound) return bound;
  const int rc = sqlite3_step(s.get());
  if (rc != SQLITE_DONE)
    return SqlError(db_, rc, "save the object model of landmark " + std::to_string(id));
  return OkStatus();
}

Status Database::LoadObjectModel(const std::string& world, slam::Landmark& l) const {
  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "object model of landmark " + std::to_string(l.id) +
                                              " of '" + world + "' is corrupt: " + why);
  };
  Stmt s;
  if (auto r = Stmt::Prepare(
          db_,
          "SELECT descriptor_type, image_width, image_height, roi_u0, roi_v0, roi_u1, roi_v1, "
          "descriptor_rows, descriptor_cols, keypoints, descriptors, box, stamp FROM object_models "
          "WHERE world = ?1 AND id = ?2",
          s);
      !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  if (auto b = Binder(db_, st).Text(1, world).Int64(2, l.id).status("load object model"); !b)
    return b;
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_DONE) return corrupt("missing");
  if (rc != SQLITE_ROW)
    return SqlError(db_, rc, "load the object model of landmark " + std::to_string(l.id));
  auto m = std::make_shared<semantic_map::ObjectModel>();
  const unsigned char* type = sqlite3_column_text(st, 0);
  m->descriptor_type = type == nullptr ? "" : reinterpret_cast<const char*>(type);
  m->image_width = sqlite3_column_int(st, 1);
  m->image_height = sqlite3_column_int(st, 2);
  m->roi = {sqlite3_column_int(st, 3), sqlite3_column_int(st, 4), sqlite3_column_int(st, 5),
            sqlite3_column_int(st, 6)};
  m->descriptor_rows = sqlite3_column_int(st, 7);
  m->descriptor_cols = sqlite3_column_int(st, 8);
  const auto* kp = static_cast<const unsigned char*>(sqlite3_column_blob(st, 9));
  const auto kp_bytes = static_cast<std::size_t>(sqlite3_column_bytes(st, 9));
  if (kp_bytes % kKeypointBytes != 0) return corrupt("keypoint blob length");
  for (std::size_t off = 0; off < kp_bytes; off += kKeypointBytes) {
    semantic_map::ObjectKeypoint k;
    float* f[] = {&k.x, &k.y, &k.size, &k.angle, &k.response};
    for (int i = 0; i < 5; ++i) *f[i] = std::bit_cast<float>(ReadU32(kp + off + 4 * i));
    k.octave = static_cast<std::int32_t>(ReadU32(kp + off + 20));
    m->keypoints.push_back(k);
  }
  const auto* d = static_cast<const unsigned char*>(sqlite3_column_blob(st, 10));
  m->descriptors.assign(d, d + sqlite3_column_bytes(st, 10));
  auto box = ColumnDoubles(st, 11, 6);
  if (!box || box->size() != 6) return corrupt("box blob");
  m->min = Eigen::Vector3d((*box)[0], (*box)[1], (*box)[2]);
  m->max = Eigen::Vector3d((*box)[3], (*box)[4], (*box)[5]);
  auto stamp = ColumnReal(st, 12);
  if (!stamp) return corrupt("stamp");
  m->stamp = *stamp;
  m->centroid = l.point;
  m->label = l.label;
  if (auto v = m->Validate(); !v) return corrupt(v.error().message);
  l.object = std::move(m);
  return OkStatus();
}

Result<std::vector<slam::Landmark>> Database::LoadLandmarks(const std::string& world) const {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = Stmt::Prepare(
          db_,
          "SELECT id, kind, plane_a, plane_b, plane_c, plane_d, hull, line_from_x, line_from_y, "
          "line_to_x, line_to_y, line_alpha, line_range, point_x, point_y, point_z, "
          "covariance_diag, "
          "label, first_seen, last_seen, observations, text FROM landmarks WHERE world = ?1 ORDER "
          "BY id",
          s);
      !r) {
    return std::unexpected(r.error());
  }
  sqlite3_stmt* st = s.get();
  if (auto b = Binder(db_, st).Text(1, world).status("load landmarks"); !b)
    return std::unexpected(b.error());
  std::vector<slam::Landmark> out;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    auto l = ReadLandmark(st, world);
    if (!l) return std::unexpected(l.error());
    out.push_back(std::move(*l));
  }
  if (rc != SQLITE_DONE) return SqlError(db_, rc, "load landmarks of '" + world + "'");
  for (auto& l : out) {
    if (l.kind != slam::LandmarkKind::kObject) continue;
    if (auto so = LoadObjectModel(world, l); !so) return std::unexpected(so.error());
  }
  return out;
}

Status Database::SetLandmarkLabel(const std::string& world, int id, const std::string& label) {
  auto norm = NormalizeLabel(label);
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
  if (auto r = Stmt::Prepare(db_,
                             "UPDATE landmarks SET label = ?3, updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
                             "WHERE world = ?1 AND id = ?2",
                             s);
      !r) {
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

Result<std::optional<std::string>> Database::GetMeta(const std::string& key) const {
  std::lock_guard lock(mu_);
  if (db_ == nullptr) return Closed();
  Stmt s;
  if (auto r = Stmt::Prepare(db_, "SELECT value FROM meta WHERE key = ?1", s); !r) {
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
