#include "pg_database.h"

#include <libpq-fe.h>
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <set>
#include <string_view>
#include <tuple>

#include "landmark_codec.h"
#include "semnav/core/semantic_map/label.h"

#ifndef SEMNAV_VERSION
#define SEMNAV_VERSION "unknown"
#endif

namespace semnav::storage {
namespace {

// Type OIDs of the built-in types used here (pg_type.dat; fixed since PostgreSQL 7).
constexpr Oid kByteaOid = 17, kInt8Oid = 20, kInt2Oid = 21, kInt4Oid = 23, kTextOid = 25,
              kFloat8Oid = 701;

// The advisory lock key migrations run under ("semnav" in ASCII).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(126943986278774)";
// A world's write lock of AddLandmarks (until the transaction ends): "semn", then the world's
// name hashed.
constexpr const char* kWorldLock = "SELECT pg_advisory_xact_lock(1936027502, hashtext(?1))";

using ResultPtr = std::unique_ptr<PGresult, decltype(&PQclear)>;

std::uint64_t ReadBigEndian(const char* p, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = v << 8 | static_cast<unsigned char>(p[i]);
  return v;
}
void AppendBigEndian(std::string& out, std::uint64_t v) {
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// The error code a failed statement's SQLSTATE stands for.
ErrorCode CodeForSqlState(std::string_view state) {
  if (state == "55P03" || state == "57014" || state == "40001" || state == "40P01")
    return ErrorCode::kUnavailable;  // lock or statement timeout, lost a conflict
  if (state.starts_with("08") || state.starts_with("57P")) return ErrorCode::kUnavailable;
  if (state.starts_with("23") || state.starts_with("22")) return ErrorCode::kInvalidArgument;
  if (state == "XX001" || state == "XX002") return ErrorCode::kCorrupt;
  if (state.starts_with("53") || state.starts_with("58")) return ErrorCode::kIo;
  return ErrorCode::kInternal;
}

bool IsRetryable(std::string_view state) { return state == "40001" || state == "40P01"; }

// A statement's parameters, all sent in binary (text as its bytes, bytea raw, numbers in network
// byte order); an unset parameter is NULL. The binder interface of landmark_codec.h.
class PgParams {
 public:
  PgParams& Text(int i, std::string_view t) { return Set(i, kTextOid, std::string(t)); }
  PgParams& Blob(int i, std::string_view b) { return Set(i, kByteaOid, std::string(b)); }
  PgParams& Double(int i, double v) {
    std::string s;
    AppendBigEndian(s, std::bit_cast<std::uint64_t>(v));
    return Set(i, kFloat8Oid, std::move(s));
  }
  PgParams& Int64(int i, std::int64_t v) {
    std::string s;
    AppendBigEndian(s, static_cast<std::uint64_t>(v));
    return Set(i, kInt8Oid, std::move(s));
  }
  // At least `n` parameters (the statement's highest $N; the ones never set are NULL).
  void Extend(int n) {
    if (n > size()) Resize(static_cast<std::size_t>(n));
  }
  int size() const { return static_cast<int>(values_.size()); }
  const Oid* types() const { return types_.data(); }
  const int* formats() const { return formats_.data(); }
  // Pointers into the values (valid while this object lives and is not changed).
  std::vector<const char*> pointers() const {
    std::vector<const char*> p(values_.size(), nullptr);
    for (std::size_t k = 0; k < values_.size(); ++k)
      if (set_[k]) p[k] = values_[k].data();
    return p;
  }
  std::vector<int> lengths() const {
    std::vector<int> n(values_.size());
    for (std::size_t k = 0; k < values_.size(); ++k) n[k] = static_cast<int>(values_[k].size());
    return n;
  }

 private:
  PgParams& Set(int i, Oid type, std::string value) {
    const auto k = static_cast<std::size_t>(i - 1);
    if (values_.size() <= k) Resize(k + 1);
    values_[k] = std::move(value);
    types_[k] = type;
    set_[k] = true;
    return *this;
  }
  void Resize(std::size_t n) {
    values_.resize(n);
    types_.resize(n, 0);
    formats_.resize(n, 1);
    set_.resize(n, false);
  }
  std::vector<std::string> values_;
  std::vector<Oid> types_;
  std::vector<int> formats_;
  std::vector<bool> set_;
};

// The row adapter of landmark_codec.h for row `row` of a binary-format result.
class PgRow {
 public:
  PgRow(const PGresult* r, int row) : r_(r), row_(row) {}
  std::optional<double> Real(int i) const {
    if (PQgetisnull(r_, row_, i)) return std::nullopt;
    const Oid t = PQftype(r_, i);
    if (t == kFloat8Oid && PQgetlength(r_, row_, i) == 8)
      return std::bit_cast<double>(ReadBigEndian(PQgetvalue(r_, row_, i), 8));
    if (auto v = Int(i)) return static_cast<double>(*v);
    return std::nullopt;
  }
  std::optional<std::int64_t> Int(int i) const {
    if (PQgetisnull(r_, row_, i)) return std::nullopt;
    const Oid t = PQftype(r_, i);
    const int n = PQgetlength(r_, row_, i);
    const char* p = PQgetvalue(r_, row_, i);
    if (t == kInt8Oid && n == 8) return static_cast<std::int64_t>(ReadBigEndian(p, 8));
    if (t == kInt4Oid && n == 4)
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(ReadBigEndian(p, 4)));
    if (t == kInt2Oid && n == 2)
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(ReadBigEndian(p, 2)));
    return std::nullopt;
  }
  std::optional<std::string_view> Bytes(int i) const { return Raw(i, kByteaOid); }
  std::optional<std::string_view> Text(int i) const { return Raw(i, kTextOid); }

 private:
  std::optional<std::string_view> Raw(int i, Oid type) const {
    if (PQgetisnull(r_, row_, i) || PQftype(r_, i) != type) return std::nullopt;
    return std::string_view(PQgetvalue(r_, row_, i),
                            static_cast<std::size_t>(PQgetlength(r_, row_, i)));
  }
  const PGresult* r_;
  int row_;
};

// The outcome of one statement: its result, or an Error carrying the SQLSTATE.
struct Outcome {
  ResultPtr result{nullptr, &PQclear};
  std::string sqlstate;  // of a failure; empty on success
};

std::unexpected<Error> PgError(PGconn* conn, const PGresult* r, const std::string& what,
                               std::string* sqlstate) {
  const char* state = r != nullptr ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  if (sqlstate != nullptr) *sqlstate = state != nullptr ? state : "";
  std::string msg = r != nullptr ? PQresultErrorMessage(r) : "";
  if (msg.empty()) msg = PQerrorMessage(conn);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  const ErrorCode code = state != nullptr                  ? CodeForSqlState(state)
                         : PQstatus(conn) != CONNECTION_OK ? ErrorCode::kUnavailable
                                                           : ErrorCode::kInternal;
  return MakeError(code, what + ": " + msg);
}

// Runs one shared statement (landmark_codec.h) with `params`; results in binary format.
// `*sqlstate` is set to the failure's SQLSTATE.
Result<ResultPtr> Run(PGconn* conn, const char* shared_sql, PgParams& params,
                      const std::string& what, std::string* sqlstate = nullptr) {
  const std::string sql = internal::Dialect(shared_sql, Backend::kPostgres);
  for (std::size_t i = sql.find('$'); i != std::string::npos; i = sql.find('$', i + 1)) {
    int n = 0;
    for (std::size_t j = i + 1; j < sql.size() && std::isdigit(static_cast<unsigned char>(sql[j]));
         ++j)
      n = n * 10 + (sql[j] - '0');
    params.Extend(n);
  }
  const auto values = params.pointers();
  const auto lengths = params.lengths();
  ResultPtr r(PQexecParams(conn, sql.c_str(), params.size(), params.types(), values.data(),
                           lengths.data(), params.formats(), /*resultFormat=*/1),
              &PQclear);
  const auto status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)
    return PgError(conn, r.get(), what, sqlstate);
  return r;
}

// Runs a query of one text parameter whose answer is one text column: the first row's value
// ('' for NULL), or nullopt when there is no row.
Result<std::optional<std::string>> QueryOptionalText(PGconn* conn, const char* shared_sql,
                                                     const std::string& param,
                                                     const std::string& what) {
  PgParams p;
  p.Text(1, param);
  auto r = Run(conn, shared_sql, p, what);
  if (!r) return std::unexpected(r.error());
  if (PQntuples(r->get()) == 0) return std::optional<std::string>();
  return std::optional<std::string>(std::string(PgRow(r->get(), 0).Text(0).value_or("")));
}

// Runs statements without parameters or results (several allowed: migrations, session set-up).
Status Exec(PGconn* conn, const char* sql, const std::string& what,
            std::string* sqlstate = nullptr) {
  ResultPtr r(PQexec(conn, sql), &PQclear);
  const auto status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)
    return PgError(conn, r.get(), what, sqlstate);
  return OkStatus();
}

// The schema version recorded in table schema_version (created at 0 when missing).
Result<int> ReadSchemaVersion(PGconn* conn) {
  ResultPtr r(PQexecParams(conn, "SELECT version FROM schema_version", 0, nullptr, nullptr, nullptr,
                           nullptr, 1),
              &PQclear);
  if (!r || PQresultStatus(r.get()) != PGRES_TUPLES_OK)
    return PgError(conn, r.get(), "read the schema version", nullptr);
  if (PQntuples(r.get()) != 1)
    return MakeError(ErrorCode::kCorrupt, "table schema_version must hold exactly one row");
  auto v = PgRow(r.get(), 0).Int(0);
  if (!v) return MakeError(ErrorCode::kCorrupt, "schema_version.version is not an integer");
  return static_cast<int>(*v);
}

// Each migration above the database's version in its own transaction, under the advisory lock,
// with the version re-read after taking it (another robot may have migrated meanwhile).
Result<int> ApplyPgMigrations(PGconn* conn, std::span<const Migration> migrations) {
  const auto rollback = [&] { (void)Exec(conn, "ROLLBACK", "rollback"); };
  const auto locked = [&](const std::string& what) -> Status {
    if (auto s = Exec(conn, "BEGIN", what); !s) return s;
    if (auto s = Exec(conn, kMigrationLock, what); !s) {
      rollback();
      return s;
    }
    return OkStatus();
  };
  if (auto s = locked("create schema_version"); !s) return std::unexpected(s.error());
  if (auto s = Exec(conn,
                    "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL); "
                    "INSERT INTO schema_version (version) SELECT 0 "
                    "WHERE NOT EXISTS (SELECT 1 FROM schema_version); COMMIT",
                    "create schema_version");
      !s) {
    rollback();
    return std::unexpected(s.error());
  }
  const int latest = migrations.empty() ? 0 : migrations.back().version;
  for (const Migration& m : migrations) {
    const std::string what = "migration " + std::to_string(m.version) + " (" + m.name + ")";
    if (auto s = locked(what); !s) return std::unexpected(s.error());
    auto version = ReadSchemaVersion(conn);
    if (!version) {
      rollback();
      return version;
    }
    if (*version > latest) {
      rollback();
      return MakeError(ErrorCode::kFailedPrecondition,
                       "the database's schema version " + std::to_string(*version) +
                           " is newer than this build's " + std::to_string(latest));
    }
    if (*version >= m.version) {
      rollback();
      continue;
    }
    const std::string bump =
        "UPDATE schema_version SET version = " + std::to_string(m.version) + "; COMMIT";
    for (const char* sql : {m.sql, bump.c_str()}) {
      if (auto s = Exec(conn, sql, what); !s) {
        rollback();
        return std::unexpected(s.error());
      }
    }
  }
  auto version = ReadSchemaVersion(conn);
  if (version && *version > latest) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the database's schema version " + std::to_string(*version) +
                         " is newer than this build's " + std::to_string(latest));
  }
  return version;
}

std::unexpected<Error> Closed() {
  return MakeError(ErrorCode::kFailedPrecondition, "database is closed");
}

void IgnoreNotice(void*, const char*) {}

using ConnPtr = std::unique_ptr<PGconn, decltype(&PQfinish)>;

// A connection to `uri` (kUnavailable, naming `description`, when there is none).
Result<ConnPtr> Connect(const std::string& uri, const std::string& description,
                        double connect_timeout) {
  // connect_timeout before dbname: a URL's own connect_timeout overrides it.
  const std::string timeout = std::to_string(std::lround(std::ceil(connect_timeout)));
  const char* keys[] = {"connect_timeout", "application_name", "dbname", nullptr};
  const char* values[] = {timeout.c_str(), "semnav-server", uri.c_str(), nullptr};
  ConnPtr conn(PQconnectdbParams(keys, values, /*expand_dbname=*/1), &PQfinish);
  if (!conn) return MakeError(ErrorCode::kInternal, description + ": out of memory");
  if (PQstatus(conn.get()) != CONNECTION_OK) {
    std::string msg = PQerrorMessage(conn.get());
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    return MakeError(ErrorCode::kUnavailable, description + ": cannot connect: " + msg);
  }
  PQsetNoticeProcessor(conn.get(), IgnoreNotice, nullptr);
  return conn;
}

constexpr const char* kChannel = "semnav_landmarks";

// LISTEN on a connection of its own; Wait polls its socket.
class PgChangeFeed : public ChangeFeed {
 public:
  // `writer_pid`: the backend pid of the store's writing connection, whose notifications are
  // left out.
  PgChangeFeed(ConnPtr conn, std::shared_ptr<const std::atomic<int>> writer_pid)
      : conn_(std::move(conn)), writer_pid_(std::move(writer_pid)) {}
  Result<std::vector<LandmarkChange>> Wait(double timeout) override {
    if (!std::isfinite(timeout) || timeout < 0.0 || timeout > 60.0)
      return MakeError(ErrorCode::kInvalidArgument, "timeout must be in [0, 60] s");
    std::vector<LandmarkChange> out;
    if (auto s = Drain(out); !s) return std::unexpected(s.error());
    if (!out.empty()) return out;
    pollfd p{PQsocket(conn_.get()), POLLIN, 0};
    if (p.fd < 0) return MakeError(ErrorCode::kUnavailable, "change feed: connection lost");
    const int n = ::poll(&p, 1, static_cast<int>(std::lround(timeout * 1000.0)));
    if (n < 0 && errno != EINTR)
      return MakeError(ErrorCode::kIo, std::string("change feed: poll: ") + std::strerror(errno));
    if (auto s = Drain(out); !s) return std::unexpected(s.error());
    return out;
  }

 private:
  Status Drain(std::vector<LandmarkChange>& out) {
    if (PQconsumeInput(conn_.get()) == 0 || PQstatus(conn_.get()) != CONNECTION_OK)
      return PgError(conn_.get(), nullptr, "change feed", nullptr);
    while (PGnotify* n = PQnotifies(conn_.get())) {
      // "ID WORLD": the id, a space, the world name (which may hold spaces).
      const std::string payload = n->extra != nullptr ? n->extra : "";
      const bool own = n->be_pid == writer_pid_->load();
      PQfreemem(n);
      if (own) continue;  // this store's own write: its robot has it already
      const auto space = payload.find(' ');
      int id = -1;
      const auto r =
          std::from_chars(payload.data(), payload.data() + std::min(space, payload.size()), id);
      if (space == std::string::npos || r.ec != std::errc() || id < 0) continue;  // not ours
      out.push_back({payload.substr(space + 1), id});
    }
    return OkStatus();
  }
  ConnPtr conn_;
  std::shared_ptr<const std::atomic<int>> writer_pid_;
};

// Queues the notification of a change of landmark `id` of `world` (sent when the transaction
// commits, not at all when it rolls back; PostgreSQL folds repeats within one transaction).
Status Notify(PGconn* conn, const std::string& world, int id) {
  PgParams p;
  p.Text(1, kChannel).Text(2, std::to_string(id) + " " + world);
  auto r = Run(conn, "SELECT pg_notify(?1, ?2)", p, "notify the change");
  return r ? OkStatus() : Status(std::unexpected(r.error()));
}

}  // namespace

std::string RedactPostgresUri(const std::string& uri) {
  char* err = nullptr;
  PQconninfoOption* opts = PQconninfoParse(uri.c_str(), &err);
  if (opts == nullptr) {
    PQfreemem(err);
    return "postgresql://(unparsable URL)";
  }
  std::string user, host, port, dbname;
  for (PQconninfoOption* o = opts; o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    const std::string_view k = o->keyword;
    if (k == "user") user = o->val;
    if (k == "host" || (k == "hostaddr" && host.empty())) host = o->val;
    if (k == "port") port = o->val;
    if (k == "dbname") dbname = o->val;
  }
  PQconninfoFree(opts);
  return "postgresql://" + (user.empty() ? "" : user + "@") + host +
         (port.empty() ? "" : ":" + port) + "/" + dbname;
}

Result<std::unique_ptr<PgDatabase>> PgDatabase::Open(const std::string& uri,
                                                     const DatabaseOptions& options) {
  return OpenWithMigrations(uri, options, PostgresMigrations());
}

Result<std::unique_ptr<PgDatabase>> PgDatabase::OpenWithMigrations(
    const std::string& uri, const DatabaseOptions& options, std::span<const Migration> migrations) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  const std::string description = RedactPostgresUri(uri);
  {
    char* err = nullptr;
    PQconninfoOption* parsed = PQconninfoParse(uri.c_str(), &err);
    if (parsed == nullptr) {
      std::string msg = err != nullptr ? err : "cannot parse";
      PQfreemem(err);
      while (!msg.empty() && msg.back() == '\n') msg.pop_back();
      return MakeError(ErrorCode::kInvalidArgument, "bad PostgreSQL URL: " + msg);
    }
    PQconninfoFree(parsed);
  }
  auto connected = Connect(uri, description, options.connect_timeout);
  if (!connected) return std::unexpected(connected.error());
  ConnPtr conn = std::move(*connected);
  PGconn* raw = conn.get();
  auto prefix = [&](Error e) {
    e.message = description + ": " + e.message;
    return std::unexpected(std::move(e));
  };
  const std::string session = "SET lock_timeout = '" +
                              std::to_string(std::lround(options.busy_timeout * 1000.0)) +
                              "ms'; SET synchronous_commit = on; SET client_min_messages = warning";
  if (auto s = Exec(raw, session.c_str(), "session settings"); !s) return prefix(s.error());
  auto version = ApplyPgMigrations(raw, migrations);
  if (!version) return prefix(version.error());
  std::unique_ptr<PgDatabase> db(new PgDatabase(conn.release(), uri, description, *version,
                                                options.max_retries, options.connect_timeout));
  db->session_ = session;
  db->backend_pid_->store(PQbackendPID(db->conn_));
  const auto record = db->InTransaction("record the build", [&]() -> Status {
    PgParams p;
    p.Text(1, SEMNAV_VERSION);
    auto r = Run(db->conn_, internal::kRecordBuildSql, p, "write meta");
    return r ? OkStatus() : Status(std::unexpected(r.error()));
  });
  if (!record) return prefix(record.error());
  return db;
}

PgDatabase::PgDatabase(pg_conn* conn, std::string uri, std::string description, int schema_version,
                       int max_retries, double connect_timeout)
    : conn_(conn),
      uri_(std::move(uri)),
      description_(std::move(description)),
      connect_timeout_(connect_timeout),
      schema_version_(schema_version),
      max_retries_(max_retries) {}

PgDatabase::~PgDatabase() { (void)Close(); }

bool PgDatabase::is_open() const {
  std::lock_guard lock(mu_);
  return conn_ != nullptr;
}

bool PgDatabase::connected() const {
  std::lock_guard lock(mu_);
  return conn_ != nullptr && PQstatus(conn_) == CONNECTION_OK;
}

Status PgDatabase::Close() {
  std::lock_guard lock(mu_);
  if (conn_ != nullptr) PQfinish(conn_);
  conn_ = nullptr;
  return OkStatus();
}

Status PgDatabase::EnsureConnected(const std::string& what) const {
  if (PQstatus(conn_) == CONNECTION_OK) return OkStatus();
  // Lost since the last call (a database restart, a network failure): one new connection, with
  // the session settings of Open.
  PQreset(conn_);
  if (PQstatus(conn_) != CONNECTION_OK)
    return PgError(conn_, nullptr, what + ": connection lost", nullptr);
  backend_pid_->store(PQbackendPID(conn_));
  return Exec(conn_, session_.c_str(), what + ": session settings");
}

Status PgDatabase::InTransaction(const std::string& what, const std::function<Status()>& body,
                                 const char* begin) const {
  for (int attempt = 0;; ++attempt) {
    if (auto c = EnsureConnected(what); !c) return c;
    std::string state;
    Status st = Exec(conn_, begin, what, &state);
    if (st) {
      st = body();
      if (st) st = Exec(conn_, "COMMIT", what + ": commit", &state);
    }
    if (st) return st;
    (void)Exec(conn_, "ROLLBACK", "rollback");
    // A conflict with another robot's transaction: the whole transaction is run again.
    const bool lost_row = row_conflict_;
    row_conflict_ = false;
    const bool retry = attempt < max_retries_ &&
                       (lost_row || IsRetryable(state) ||
                        st.error().message.find("deadlock detected") != std::string::npos);
    if (!retry) return st;
  }
}

Status PgDatabase::SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) {
  if (auto s = internal::ValidateGrid(world_name, grid); !s) return s;
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  return InTransaction("save map '" + world_name + "'", [&]() -> Status {
    PgParams p;
    internal::BindMap(p, world_name, grid);
    auto r = Run(conn_, internal::kSaveMapSql, p, "save map '" + world_name + "'");
    return r ? OkStatus() : Status(std::unexpected(r.error()));
  });
}

Result<std::optional<OccupancyGrid>> PgDatabase::LoadOccupancyMap(
    const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  if (auto c = EnsureConnected("read"); !c) return std::unexpected(c.error());
  PgParams p;
  p.Text(1, world_name);
  auto r = Run(conn_, internal::kLoadMapSql, p, "load map '" + world_name + "'");
  if (!r) return std::unexpected(r.error());
  if (PQntuples(r->get()) == 0) return std::optional<OccupancyGrid>();
  auto grid = internal::DecodeMapRow(PgRow(r->get(), 0), world_name);
  if (!grid) return std::unexpected(grid.error());
  return std::optional<OccupancyGrid>(std::move(*grid));
}

Result<std::optional<std::string>> PgDatabase::MapUpdatedAt(const std::string& world_name) const {
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  if (auto c = EnsureConnected("read"); !c) return std::unexpected(c.error());
  return QueryOptionalText(conn_, internal::kMapTimeSql, world_name, "read map time");
}

namespace {

// `landmarks` in id order: the order every write locks rows in.
std::vector<const slam::Landmark*> ById(const std::vector<slam::Landmark>& landmarks) {
  std::vector<const slam::Landmark*> ordered;
  for (const auto& l : landmarks) ordered.push_back(&l);
  std::stable_sort(ordered.begin(), ordered.end(),
                   [](const slam::Landmark* a, const slam::Landmark* b) { return a->id < b->id; });
  return ordered;
}

}  // namespace

Status PgDatabase::SaveLandmarks(const std::string& world,
                                 const std::vector<slam::Landmark>& landmarks,
                                 const std::vector<int>& removed) {
  if (auto s = internal::ValidateBatch(world, landmarks, removed); !s) return s;
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  // Rows are locked in id order (upserts, then removals), the same order in every robot's
  // transaction, so two robots writing overlapping batches wait for each other instead of
  // deadlocking (PostgreSQL finds a deadlock only after deadlock_timeout, 1 s, then aborts one).
  const std::vector<const slam::Landmark*> ordered = ById(landmarks);
  std::vector<int> removed_ordered = removed;
  std::sort(removed_ordered.begin(), removed_ordered.end());
  return InTransaction("save landmarks", [&]() -> Status {
    std::string hull, cov, kp, box;
    for (const slam::Landmark* lp : ordered) {
      const slam::Landmark& l = *lp;
      const std::string what = "save landmark " + std::to_string(l.id) + " of '" + world + "'";
      PgParams p;
      internal::BindLandmark(p, world, l, hull, cov);
      if (auto r = Run(conn_, internal::kUpsertLandmarkSql, p, what); !r)
        return std::unexpected(r.error());
      if (auto n = Notify(conn_, world, l.id); !n) return n;
      if (l.kind != slam::LandmarkKind::kObject) continue;
      PgParams m;
      internal::BindObjectModel(m, world, l.id, *l.object, kp, box);
      if (auto r = Run(conn_, internal::kSaveObjectModelSql, m, what + ": object model"); !r)
        return std::unexpected(r.error());
    }
    for (int id : removed_ordered) {
      PgParams p;
      p.Text(1, world).Int64(2, id);
      if (auto r = Run(conn_, internal::kDeleteLandmarkSql, p,
                       "remove landmark " + std::to_string(id) + " of '" + world + "'");
          !r)
        return std::unexpected(r.error());
      if (auto n = Notify(conn_, world, id); !n) return n;
    }
    return OkStatus();
  });
}

Status PgDatabase::MergeLandmarks(const std::string& world,
                                  const std::vector<slam::Landmark>& landmarks) {
  if (auto s = internal::ValidateBatch(world, landmarks, {}); !s) return s;
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  // Rows are locked in id order (MergeLandmark reads FOR UPDATE), as in SaveLandmarks: two
  // robots merging overlapping batches wait for each other, never deadlock or re-run.
  const std::vector<const slam::Landmark*> ordered = ById(landmarks);
  return InTransaction("merge landmarks", [&]() -> Status {
    for (const slam::Landmark* l : ordered) {
      if (auto s = MergeLandmark(world, *l); !s) return s;
    }
    return OkStatus();
  });
}

Status PgDatabase::MergeLandmark(const std::string& world, const slam::Landmark& l) const {
  const std::string what = "merge landmark " + std::to_string(l.id) + " of '" + world + "'";
  PgParams q;
  q.Text(1, world).Int64(2, l.id);
  // The row stays locked until the commit: no other robot writes it between the read and the
  // write. A row another robot creates meanwhile still makes the write's row version check fail
  // (and the transaction run again).
  static const std::string kLockRowSql =
      std::string(internal::kLoadLandmarkVersionedSql) + " FOR UPDATE";
  auto read = Run(conn_, kLockRowSql.c_str(), q, what);
  if (!read) return std::unexpected(read.error());
  slam::Landmark merged = l;
  std::int64_t version = 0;  // no row yet
  if (PQntuples(read->get()) > 0) {
    auto stored = internal::MergeWithStoredRow(PgRow(read->get(), 0), world, l);
    if (!stored) return std::unexpected(stored.error());
    std::tie(merged, version) = std::move(*stored);
  }
  if (auto v = internal::ValidateBatch(world, {merged}, {}); !v) return v;
  std::string hull, cov, kp, box;
  PgParams p;
  internal::BindLandmark(p, world, merged, hull, cov);
  p.Int64(24, version);
  auto write = Run(conn_, internal::kMergeLandmarkSql, p, what);
  if (!write) return std::unexpected(write.error());
  if (std::strcmp(PQcmdTuples(write->get()), "0") == 0) {
    // Another robot committed this row after the read: read and merge again.
    row_conflict_ = true;
    return MakeError(ErrorCode::kUnavailable, what + ": the row changed meanwhile");
  }
  if (auto n = Notify(conn_, world, l.id); !n) return n;
  if (merged.kind != slam::LandmarkKind::kObject) return OkStatus();
  PgParams m;
  internal::BindObjectModel(m, world, l.id, *merged.object, kp, box);
  auto r = Run(conn_, internal::kSaveObjectModelSql, m, what + ": object model");
  return r ? OkStatus() : Status(std::unexpected(r.error()));
}

Result<int> PgDatabase::AllocateId(slam::LandmarkKind kind) const {
  PgParams p;
  p.Text(1, internal::IdRangeOf(kind));
  auto r = Run(conn_, internal::kAllocateIdSql, p, "allocate a landmark id");
  if (!r) return std::unexpected(r.error());
  return internal::CheckAllocatedId(
      kind, PQntuples(r->get()) == 1 ? PgRow(r->get(), 0).Int(0) : std::nullopt);
}

Result<std::vector<int>> PgDatabase::AddLandmarks(const std::string& world,
                                                  const std::vector<slam::Landmark>& landmarks,
                                                  const LandmarkMatcher& match) {
  if (auto s = internal::ValidateBatch(world, landmarks, {}); !s) return std::unexpected(s.error());
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  std::vector<int> ids;
  const auto st = InTransaction("add landmarks", [&]() -> Status {
    // The world's write lock (until commit): one robot at a time reads, matches and adds.
    PgParams w;
    w.Text(1, world);
    if (auto r = Run(conn_, kWorldLock, w, "lock the world '" + world + "'"); !r)
      return std::unexpected(r.error());
    std::vector<slam::Landmark> stored;
    if (auto s = LoadLandmarksIn(world, stored); !s) return s;
    auto added = internal::AddEach(
        landmarks, stored, match, [&](slam::LandmarkKind k) { return AllocateId(k); },
        [&](const slam::Landmark& l) { return MergeLandmark(world, l); });
    if (!added) return std::unexpected(added.error());
    ids = std::move(*added);
    return OkStatus();
  });
  if (!st) return std::unexpected(st.error());
  return ids;
}

Status PgDatabase::LoadLandmarksIn(const std::string& world, std::vector<slam::Landmark>& out,
                                   const std::optional<std::vector<int>>& ids) const {
  out.clear();
  const std::string what = "load landmarks of '" + world + "'";
  // The rows of one statement: all of the world's, or landmark `id`'s.
  const auto rows = [&](std::optional<int> id) -> Status {
    PgParams p;
    p.Text(1, world);
    if (id) p.Int64(2, *id);
    auto r = Run(conn_, id ? internal::kLoadLandmarkSql : internal::kLoadLandmarksSql, p, what);
    if (!r) return std::unexpected(r.error());
    for (int row = 0; row < PQntuples(r->get()); ++row) {
      auto l = internal::DecodeLandmarkRow(PgRow(r->get(), row), world);
      if (!l) return std::unexpected(l.error());
      out.push_back(std::move(*l));
    }
    return OkStatus();
  };
  if (!ids) {
    if (auto s = rows(std::nullopt); !s) return s;
  } else {
    for (int id : std::set<int>(ids->begin(), ids->end()))
      if (auto s = rows(id); !s) return s;
  }
  for (auto& l : out) {
    if (l.kind != slam::LandmarkKind::kObject) continue;
    PgParams q;
    q.Text(1, world).Int64(2, l.id);
    auto m = Run(conn_, internal::kLoadObjectModelSql, q,
                 "load the object model of landmark " + std::to_string(l.id));
    if (!m) return std::unexpected(m.error());
    if (PQntuples(m->get()) == 0) {
      return MakeError(ErrorCode::kCorrupt, "object model of landmark " + std::to_string(l.id) +
                                                " of '" + world + "' is corrupt: missing");
    }
    if (auto d = internal::DecodeObjectModelRow(PgRow(m->get(), 0), world, l); !d) return d;
  }
  return OkStatus();
}

Result<std::vector<slam::Landmark>> PgDatabase::LoadLandmarks(const std::string& world) const {
  return LoadLandmarkRows(world, std::nullopt);
}

Result<std::vector<slam::Landmark>> PgDatabase::LoadLandmarksById(
    const std::string& world, const std::vector<int>& ids) const {
  return LoadLandmarkRows(world, ids);
}

Result<std::vector<slam::Landmark>> PgDatabase::LoadLandmarkRows(
    const std::string& world, const std::optional<std::vector<int>>& ids) const {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  std::vector<slam::Landmark> out;
  // One snapshot for the landmarks and their object models.
  auto st = InTransaction(
      "load landmarks of '" + world + "'",
      [&]() -> Status { return LoadLandmarksIn(world, out, ids); },
      "BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY");
  if (!st) return std::unexpected(st.error());
  return out;
}

Status PgDatabase::SetLandmarkLabel(const std::string& world, int id, const std::string& label) {
  auto norm = semantic_map::NormalizeLabel(label);
  if (!norm) return std::unexpected(norm.error());
  return WriteLabel(world, id, *norm);
}

Status PgDatabase::ClearLandmarkLabel(const std::string& world, int id) {
  return WriteLabel(world, id, "");
}

Status PgDatabase::WriteLabel(const std::string& world, int id, const std::string& label) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  const std::string what = "label landmark " + std::to_string(id);
  return InTransaction(what, [&]() -> Status {
    PgParams p;
    p.Text(1, world).Int64(2, id).Text(3, label);  // '' = unlabeled (the column is NOT NULL)
    auto r = Run(conn_, internal::kLabelSql, p, what);
    if (!r) return std::unexpected(r.error());
    if (std::strcmp(PQcmdTuples(r->get()), "0") == 0) {
      return MakeError(ErrorCode::kNotFound,
                       "landmark " + std::to_string(id) + " of '" + world + "' does not exist");
    }
    return Notify(conn_, world, id);
  });
}

Result<std::unique_ptr<ChangeFeed>> PgDatabase::WatchLandmarks() const {
  if (!is_open()) return Closed();
  auto conn = Connect(uri_, description_, connect_timeout_);
  if (!conn) return std::unexpected(conn.error());
  if (auto s = Exec(conn->get(), (std::string("LISTEN ") + kChannel).c_str(), "listen"); !s)
    return std::unexpected(s.error());
  return std::unique_ptr<ChangeFeed>(new PgChangeFeed(std::move(*conn), backend_pid_));
}

Result<std::optional<std::int64_t>> PgDatabase::LandmarkRowVersion(const std::string& world,
                                                                   int id) const {
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  if (auto c = EnsureConnected("read"); !c) return std::unexpected(c.error());
  PgParams p;
  p.Text(1, world).Int64(2, id);
  auto r = Run(conn_, internal::kRowVersionSql, p, "read the row version");
  if (!r) return std::unexpected(r.error());
  if (PQntuples(r->get()) == 0) return std::optional<std::int64_t>();
  const auto v = PgRow(r->get(), 0).Int(0);
  if (!v) return MakeError(ErrorCode::kCorrupt, "row_version is not an integer");
  return std::optional<std::int64_t>(*v);
}

Result<std::optional<std::string>> PgDatabase::GetMeta(const std::string& key) const {
  std::lock_guard lock(mu_);
  if (conn_ == nullptr) return Closed();
  if (auto c = EnsureConnected("read"); !c) return std::unexpected(c.error());
  return QueryOptionalText(conn_, internal::kGetMetaSql, key, "read meta");
}

}  // namespace semnav::storage
