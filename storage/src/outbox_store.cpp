#include "outbox_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <functional>
#include <map>

#include "landmark_codec.h"
#include "pg_database.h"
#include "semnav/core/semantic_map/label.h"
#include "semnav/core/slam/shared_map.h"
#include "sqlite_util.h"

namespace semnav::storage {
namespace {

using internal::Binder;
using internal::Stmt;

// A statement's parameters as values (the binder interface of landmark_codec.h), and their
// encoding in one blob: per parameter a type byte ('n' NULL, 't' text, 'b' blob, 'd' float64,
// 'i' int64), a 4-byte little-endian length and the bytes (numbers little-endian).
class Params {
 public:
  Params& Text(int i, std::string_view t) { return Set(i, 't', std::string(t)); }
  Params& Blob(int i, std::string_view b) { return Set(i, 'b', std::string(b)); }
  Params& Double(int i, double v) { return Set(i, 'd', Le(std::bit_cast<std::uint64_t>(v))); }
  Params& Int64(int i, std::int64_t v) { return Set(i, 'i', Le(static_cast<std::uint64_t>(v))); }

  std::string Encode() const {
    std::string out;
    for (const auto& [type, bytes] : values_) {
      out.push_back(type);
      const auto n = static_cast<std::uint32_t>(bytes.size());
      for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((n >> (8 * k)) & 0xff));
      out += bytes;
    }
    return out;
  }
  static std::optional<Params> Decode(std::string_view in) {
    Params p;
    while (!in.empty()) {
      if (in.size() < 5) return std::nullopt;
      const char type = in[0];
      std::uint32_t n = 0;
      for (int k = 0; k < 4; ++k)
        n |= static_cast<std::uint32_t>(static_cast<unsigned char>(in[1 + k])) << (8 * k);
      in.remove_prefix(5);
      if (in.size() < n || std::string_view("ntbdi").find(type) == std::string_view::npos ||
          ((type == 'd' || type == 'i') && n != 8))
        return std::nullopt;
      p.values_.emplace_back(type, std::string(in.substr(0, n)));
      in.remove_prefix(n);
    }
    return p;
  }
  // The value of parameter `i` (1-based) if it has `type`.
  std::optional<std::string_view> Get(int i, char type) const {
    if (i < 1 || i > static_cast<int>(values_.size())) return std::nullopt;
    const auto& [t, bytes] = values_[static_cast<std::size_t>(i - 1)];
    if (t != type) return std::nullopt;
    return bytes;
  }

  static std::uint64_t FromLe(std::string_view b) {
    std::uint64_t v = 0;
    for (int k = 7; k >= 0; --k)
      v = v << 8 | static_cast<unsigned char>(b[static_cast<std::size_t>(k)]);
    return v;
  }

 private:
  static std::string Le(std::uint64_t v) {
    std::string s(8, '\0');
    for (int k = 0; k < 8; ++k)
      s[static_cast<std::size_t>(k)] = static_cast<char>((v >> (8 * k)) & 0xff);
    return s;
  }
  Params& Set(int i, char type, std::string value) {
    const auto k = static_cast<std::size_t>(i - 1);
    if (values_.size() <= k) values_.resize(k + 1, {'n', ""});
    values_[k] = {type, std::move(value)};
    return *this;
  }
  std::vector<std::pair<char, std::string>> values_;
};

// The row adapter of landmark_codec.h over parameters: column c is parameter c + `offset` (the
// binders number a landmark's columns from 2 (world first), an object model's from 3).
class ParamRow {
 public:
  ParamRow(const Params& p, int offset) : p_(p), offset_(offset) {}
  std::optional<double> Real(int c) const {
    if (auto d = p_.Get(c + offset_, 'd')) return std::bit_cast<double>(Params::FromLe(*d));
    if (auto v = Int(c)) return static_cast<double>(*v);
    return std::nullopt;
  }
  std::optional<std::int64_t> Int(int c) const {
    if (auto i = p_.Get(c + offset_, 'i')) return static_cast<std::int64_t>(Params::FromLe(*i));
    return std::nullopt;
  }
  std::optional<std::string_view> Bytes(int c) const { return p_.Get(c + offset_, 'b'); }
  std::optional<std::string_view> Text(int c) const { return p_.Get(c + offset_, 't'); }

 private:
  const Params& p_;
  int offset_;
};

constexpr const char* kSchema =
    "CREATE TABLE IF NOT EXISTS outbox ("
    " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
    " world TEXT NOT NULL,"
    " op TEXT NOT NULL CHECK (op IN ('save', 'merge', 'remove', 'label', 'unlabel')),"
    " id INTEGER NOT NULL,"
    " label TEXT,"     // label: the label
    " landmark BLOB,"  // save, merge: BindLandmark's parameters (Params)
    " model BLOB,"     // save or merge of an object: BindObjectModel's parameters
    " queued_at TEXT NOT NULL) STRICT";

std::string IsoNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

// One queued write. `landmark` is set for a save.
struct OutboxStore::Entry {
  std::int64_t seq = 0;
  std::string world;
  std::string op;  // save, remove, label, unlabel
  int id = 0;
  std::string label;
  std::optional<slam::Landmark> landmark;
};

Status OutboxOptions::Validate() const {
  if (path.empty()) return MakeError(ErrorCode::kInvalidArgument, "outbox path is empty");
  if (!std::isfinite(retry_interval) || retry_interval < 0.05 || retry_interval > 600.0)
    return MakeError(ErrorCode::kInvalidArgument, "outbox retry_interval must be in [0.05, 600] s");
  return OkStatus();
}

Result<std::unique_ptr<OutboxStore>> OutboxStore::Open(std::unique_ptr<PgDatabase> database,
                                                       const OutboxOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (database == nullptr) return MakeError(ErrorCode::kInvalidArgument, "no database");
  std::error_code ec;
  const auto parent = std::filesystem::path(options.path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  std::unique_ptr<OutboxStore> s(new OutboxStore());
  s->db_ = std::move(database);
  s->options_ = options;
  const std::string what = "outbox " + options.path;
  int rc =
      sqlite3_open_v2(options.path.c_str(), &s->outbox_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    auto e = internal::SqlError(s->outbox_, rc, "cannot open " + what);
    e.error().code = ErrorCode::kIo;
    return e;
  }
  // EXCLUSIVE locking: the first write takes the file's lock and keeps it (one server per outbox).
  const auto failed = [&](Error e) {
    if (e.code == ErrorCode::kUnavailable)
      e.message = what + " is in use by another server (one outbox per server: --db-outbox)";
    return std::unexpected(std::move(e));
  };
  if (auto st = internal::Exec(s->outbox_,
                               "PRAGMA locking_mode = EXCLUSIVE; PRAGMA journal_mode = WAL; "
                               "PRAGMA synchronous = FULL",
                               what);
      !st)
    return failed(st.error());
  if (auto st =
          internal::Exec(s->outbox_, std::string("BEGIN EXCLUSIVE; ") + kSchema + "; COMMIT", what);
      !st)
    return failed(st.error());
  {
    std::lock_guard lock(s->mu_);
    auto queued = s->Queued(std::nullopt);
    if (!queued) return std::unexpected(queued.error());
    s->queued_ = static_cast<std::int64_t>(queued->size());
    s->health_.queued_writes = s->queued_;
  }
  // What a previous run left is replayed first (the database was reachable: it opened).
  if (auto r = s->ReplayNow(); !r) return std::unexpected(r.error());
  s->thread_ = std::thread([p = s.get()] { p->Run(); });
  return s;
}

OutboxStore::~OutboxStore() { (void)Close(); }

bool OutboxStore::is_open() const {
  std::lock_guard lock(mu_);
  return outbox_ != nullptr && db_->is_open();
}

Status OutboxStore::Close() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard replay(replay_mu_);
  std::lock_guard lock(mu_);
  if (outbox_ != nullptr) {
    sqlite3_close_v2(outbox_);
    outbox_ = nullptr;
  }
  return db_->Close();
}

StoreHealth OutboxStore::Health() const {
  std::lock_guard lock(mu_);
  return health_;
}

void OutboxStore::MarkUnavailable(const std::string& error) {
  if (health_.connected) health_.unavailable_since = IsoNow();
  health_.connected = false;
  health_.last_error = error;
}

Status OutboxStore::SaveLandmarks(const std::string& world,
                                  const std::vector<slam::Landmark>& landmarks,
                                  const std::vector<int>& removed) {
  if (auto s = internal::ValidateBatch(world, landmarks, removed); !s) return s;
  std::vector<Entry> entries;
  for (const auto& l : landmarks) entries.push_back({0, world, "save", l.id, "", l});
  for (int id : removed) entries.push_back({0, world, "remove", id, "", std::nullopt});
  return WriteOrQueue([&] { return db_->SaveLandmarks(world, landmarks, removed); },
                      std::move(entries));
}

Status OutboxStore::MergeLandmarks(const std::string& world,
                                   const std::vector<slam::Landmark>& landmarks) {
  if (auto s = internal::ValidateBatch(world, landmarks, {}); !s) return s;
  std::vector<Entry> entries;
  for (const auto& l : landmarks) entries.push_back({0, world, "merge", l.id, "", l});
  return WriteOrQueue([&] { return db_->MergeLandmarks(world, landmarks); }, std::move(entries));
}

Result<std::vector<int>> OutboxStore::AddLandmarks(const std::string& world,
                                                   const std::vector<slam::Landmark>& landmarks,
                                                   const LandmarkMatcher& match) {
  {
    // New rows need the database's ids and its stored landmarks to match against: never
    // queued. Behind queued writes it waits for them (the caller adds again at its next save).
    std::lock_guard lock(mu_);
    if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
    if (queued_ > 0)
      return MakeError(ErrorCode::kUnavailable, "new landmarks wait for the " +
                                                    std::to_string(queued_) +
                                                    " writes queued while the database was away");
  }
  return db_->AddLandmarks(world, landmarks, match);
}

Status OutboxStore::SetLandmarkLabel(const std::string& world, int id, const std::string& label) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  auto norm = semantic_map::NormalizeLabel(label);
  if (!norm) return std::unexpected(norm.error());
  return WriteOrQueue([&] { return db_->SetLandmarkLabel(world, id, *norm); },
                      {{0, world, "label", id, *norm, std::nullopt}});
}

Status OutboxStore::ClearLandmarkLabel(const std::string& world, int id) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  return WriteOrQueue([&] { return db_->ClearLandmarkLabel(world, id); },
                      {{0, world, "unlabel", id, "", std::nullopt}});
}

Status OutboxStore::WriteOrQueue(const std::function<Status()>& direct,
                                 std::vector<Entry> entries) {
  {
    std::lock_guard lock(mu_);
    if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
    if (queued_ > 0) return Append(entries);  // behind the queued ones: the order is kept
  }
  Status s = direct();
  // Queued only when the database is away; a lock held too long (also kUnavailable) answers as
  // it would without an outbox (nothing written, the caller may retry).
  if (s || s.error().code != ErrorCode::kUnavailable || db_->connected()) return s;
  std::lock_guard lock(mu_);
  if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
  MarkUnavailable(s.error().message);
  auto queued = Append(entries);
  wake_.notify_all();
  return queued;
}

namespace {

// Runs `sql` with the parameters `bind` sets on the outbox; `*first_int` is the first column of
// its first row, if any.
Status Step(sqlite3* db, const char* sql, const std::function<void(Binder&)>& bind,
            const std::string& what, std::optional<std::int64_t>* first_int = nullptr) {
  Stmt st;
  if (auto r = Stmt::Prepare(db, sql, st); !r) return std::unexpected(r.error());
  Binder b(db, st.get());
  bind(b);
  if (auto bs = b.status(what); !bs) return bs;
  const int rc = sqlite3_step(st.get());
  if (rc == SQLITE_ROW && first_int != nullptr) *first_int = sqlite3_column_int64(st.get(), 0);
  if (rc != SQLITE_DONE && rc != SQLITE_ROW) return internal::SqlError(db, rc, what);
  return OkStatus();
}

void BlobOrNull(Binder& b, int i, const std::string& bytes) {
  if (bytes.empty())
    b.Null(i);
  else
    b.Blob(i, bytes);
}

}  // namespace

Status OutboxStore::Append(std::vector<Entry>& entries) {
  const std::string what = "queue in outbox " + options_.path;
  const auto insert = [&](const Entry& e, const std::string& landmark, const std::string& model) {
    return Step(
        outbox_,
        "INSERT INTO outbox (world, op, id, label, landmark, model, queued_at) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        [&](Binder& b) {
          b.Text(1, e.world).Text(2, e.op).Int64(3, e.id);
          if (e.op == "label")
            b.Text(4, e.label);
          else
            b.Null(4);
          BlobOrNull(b, 5, landmark);
          BlobOrNull(b, 6, model);
          b.Text(7, IsoNow());
        },
        what);
  };
  internal::WriteTransaction txn(outbox_);
  if (auto st = txn.Begin(what); !st) return st;
  for (const Entry& e : entries) {
    if (!e.landmark) {
      if (auto st = insert(e, "", ""); !st) return st;
      continue;
    }
    // The latest geometry replaces a queued save of this landmark made since its last queued
    // removal, in that save's place and with that save's label (the labels queued after it still
    // come after it); a label the new save carries is queued after them. A merge is queued as it
    // comes (each robot's part counts).
    std::optional<std::int64_t> seq;
    if (e.op == "save") {
      if (auto st = Step(
              outbox_,
              "SELECT seq FROM outbox WHERE seq = (SELECT max(seq) FROM outbox WHERE world = ?1 "
              "AND id = ?2 AND op IN ('save', 'remove')) AND op = 'save'",
              [&](Binder& b) { b.Text(1, e.world).Int64(2, e.id); }, what, &seq);
          !st)
        return st;
    }
    slam::Landmark l = *e.landmark;
    if (seq) {
      auto queued = Queued(std::nullopt, *seq);
      if (!queued) return std::unexpected(queued.error());
      l.label = queued->empty() ? "" : queued->front().landmark->label;
    }
    Params p;
    std::string hull, cov, model;
    internal::BindLandmark(p, e.world, l, hull, cov);
    if (l.kind == slam::LandmarkKind::kObject) {
      Params m;
      std::string kp, box;
      internal::BindObjectModel(m, e.world, e.id, *l.object, kp, box);
      model = m.Encode();
    }
    if (!seq) {
      if (auto st = insert(e, p.Encode(), model); !st) return st;
      continue;
    }
    if (auto st = Step(
            outbox_, "UPDATE outbox SET landmark = ?2, model = ?3 WHERE seq = ?1",
            [&](Binder& b) {
              b.Int64(1, *seq).Blob(2, p.Encode());
              BlobOrNull(b, 3, model);
            },
            what);
        !st)
      return st;
    if (e.landmark->label.empty()) continue;
    if (auto st = insert({0, e.world, "label", e.id, e.landmark->label, std::nullopt}, "", ""); !st)
      return st;
  }
  // COMMIT returns after the fsync (synchronous=FULL): from here the write is durable.
  if (auto st = txn.Commit(what); !st) return st;
  std::optional<std::int64_t> count;
  if (auto st = Step(
          outbox_, "SELECT count(*) FROM outbox", [](Binder&) {}, what, &count);
      !st)
    return st;
  queued_ = count.value_or(0);
  health_.queued_writes = queued_;
  return OkStatus();
}

Result<std::vector<OutboxStore::Entry>> OutboxStore::Queued(std::optional<std::string> world,
                                                            std::optional<std::int64_t> seq) const {
  const std::string what = "read outbox " + options_.path;
  Stmt s;
  const std::string sql = std::string("SELECT seq, world, op, id, label, landmark, model FROM ") +
                          (world ? "outbox WHERE world = ?1 ORDER BY seq"
                           : seq ? "outbox WHERE seq = ?1"
                                 : "outbox ORDER BY seq");
  if (auto r = Stmt::Prepare(outbox_, sql.c_str(), s); !r) return std::unexpected(r.error());
  Binder binder(outbox_, s.get());
  if (world)
    binder.Text(1, *world);
  else if (seq)
    binder.Int64(1, *seq);
  if (auto bs = binder.status(what); !bs) return std::unexpected(bs.error());
  std::vector<Entry> out;
  int rc;
  const auto text = [&](int c) {
    const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s.get(), c));
    return t != nullptr ? std::string(t, static_cast<std::size_t>(sqlite3_column_bytes(s.get(), c)))
                        : std::string();
  };
  const auto blob = [&](int c) {
    const auto* b = static_cast<const char*>(sqlite3_column_blob(s.get(), c));
    return b != nullptr
               ? std::string_view(b, static_cast<std::size_t>(sqlite3_column_bytes(s.get(), c)))
               : std::string_view();
  };
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    Entry e;
    e.seq = sqlite3_column_int64(s.get(), 0);
    e.world = text(1);
    e.op = text(2);
    e.id = static_cast<int>(sqlite3_column_int64(s.get(), 3));
    e.label = text(4);
    if (e.op == "save" || e.op == "merge") {
      const auto corrupt = [&](const std::string& why) {
        return MakeError(ErrorCode::kCorrupt,
                         what + ": entry " + std::to_string(e.seq) + ": " + why);
      };
      auto p = Params::Decode(blob(5));
      if (!p) return corrupt("bad landmark encoding");
      auto l = internal::DecodeLandmarkRow(ParamRow(*p, 2), e.world);
      if (!l) return corrupt(l.error().message);
      if (l->kind == slam::LandmarkKind::kObject) {
        auto m = Params::Decode(blob(6));
        if (!m) return corrupt("bad object model encoding");
        if (auto d = internal::DecodeObjectModelRow(ParamRow(*m, 3), e.world, *l); !d)
          return corrupt(d.error().message);
      }
      e.landmark = std::move(*l);
    }
    out.push_back(std::move(e));
  }
  if (rc != SQLITE_DONE) return internal::SqlError(outbox_, rc, what);
  return out;
}

Result<std::int64_t> OutboxStore::ReplayNow() {
  std::lock_guard replay(replay_mu_);
  // Passes until the outbox is empty: entries queued during a pass come after its entries (a
  // higher seq) and are taken by the next.
  for (;;) {
    std::vector<Entry> entries;
    {
      std::lock_guard lock(mu_);
      if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
      auto q = Queued(std::nullopt);
      if (!q) return std::unexpected(q.error());
      entries = std::move(*q);
      if (entries.empty()) {
        queued_ = 0;
        health_.queued_writes = 0;
        health_.connected = true;
        health_.unavailable_since.reset();
        return 0;
      }
    }
    // In order; each entry is removed only after its commit.
    for (const Entry& e : entries) {
      Status s = e.op == "save"     ? db_->SaveLandmarks(e.world, {*e.landmark}, {})
                 : e.op == "merge"  ? db_->MergeLandmarks(e.world, {*e.landmark})
                 : e.op == "remove" ? db_->SaveLandmarks(e.world, {}, {e.id})
                 : e.op == "label"  ? db_->SetLandmarkLabel(e.world, e.id, e.label)
                                    : db_->ClearLandmarkLabel(e.world, e.id);
      std::lock_guard lock(mu_);
      if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
      if (!s && (s.error().code == ErrorCode::kUnavailable ||
                 s.error().code == ErrorCode::kFailedPrecondition)) {
        // Away (or a lock held too long): this entry and the rest stay for the next pass.
        if (db_->connected())
          health_.last_error = s.error().message;
        else
          MarkUnavailable(s.error().message);
        return queued_;
      }
      if (!s) {  // refused for good (e.g. the landmark is gone): dropped, counted
        ++health_.dropped_writes;
        health_.last_error = "dropped queued " + e.op + " of landmark " + std::to_string(e.id) +
                             ": " + s.error().message;
      }
      if (auto st = Step(
              outbox_, "DELETE FROM outbox WHERE seq = ?1", [&](Binder& b) { b.Int64(1, e.seq); },
              "remove a replayed entry from the outbox");
          !st)
        return std::unexpected(st.error());
      queued_ = std::max<std::int64_t>(0, queued_ - 1);
      health_.queued_writes = queued_;
    }
  }
}

void OutboxStore::Run() {
  const auto interval = std::chrono::duration<double>(options_.retry_interval);
  std::unique_lock lock(mu_);
  while (!stop_) {
    wake_.wait_for(lock, interval, [&] { return stop_; });
    if (stop_ || queued_ == 0) continue;
    lock.unlock();
    (void)ReplayNow();  // errors show in Health(); the next pass tries again
    lock.lock();
  }
}

Result<std::vector<slam::Landmark>> OutboxStore::LoadLandmarks(const std::string& world) const {
  auto stored = db_->LoadLandmarks(world);
  if (!stored) return stored;
  return Overlay(world, std::move(*stored), nullptr);
}

Result<std::vector<slam::Landmark>> OutboxStore::LoadLandmarksById(
    const std::string& world, const std::vector<int>& ids) const {
  auto stored = db_->LoadLandmarksById(world, ids);
  if (!stored) return stored;
  return Overlay(world, std::move(*stored), &ids);
}

Result<std::vector<slam::Landmark>> OutboxStore::Overlay(const std::string& world,
                                                         std::vector<slam::Landmark> stored,
                                                         const std::vector<int>* only) const {
  std::vector<Entry> entries;
  {
    std::lock_guard lock(mu_);
    if (outbox_ == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "store is closed");
    if (queued_ == 0) return stored;
    auto q = Queued(world);
    if (!q) return std::unexpected(q.error());
    entries = std::move(*q);
  }
  std::map<int, slam::Landmark> by_id;
  for (auto& l : stored) by_id.emplace(l.id, std::move(l));
  for (const Entry& e : entries) {
    if (only != nullptr && std::find(only->begin(), only->end(), e.id) == only->end()) continue;
    const auto it = by_id.find(e.id);
    if (e.op == "save") {
      slam::Landmark l = *e.landmark;
      if (l.label.empty() && it != by_id.end()) l.label = it->second.label;  // a save keeps it
      by_id[e.id] = std::move(l);
    } else if (e.op == "merge") {
      by_id[e.id] =
          it != by_id.end() ? slam::MergeStoredLandmark(it->second, *e.landmark) : *e.landmark;
    } else if (e.op == "remove") {
      if (it != by_id.end()) by_id.erase(it);
    } else if (it != by_id.end()) {
      it->second.label = e.op == "label" ? e.label : "";
    }
  }
  std::vector<slam::Landmark> out;
  for (auto& [id, l] : by_id) out.push_back(std::move(l));
  return out;
}

}  // namespace semnav::storage
