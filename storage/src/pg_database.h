// The PostgreSQL backend of MapStore (internal: callers open it through OpenMapStore with a
// postgresql:// URL). One libpq connection per store, serialized by a mutex; every write is one
// transaction (READ COMMITTED; a row's upsert locks it, so concurrent writers of one landmark
// queue up and each sees the other's committed row), re-run when it loses a deadlock or
// serialization conflict. See storage/README.md.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "semnav/storage/map_store.h"
#include "semnav/storage/migrations.h"

struct pg_conn;

namespace semnav::storage {

class PgDatabase : public MapStore {
 public:
  // Connects to `uri` (libpq's postgresql:// form), sets lock_timeout = busy_timeout and
  // synchronous_commit = on, and applies the forward migrations up to kSchemaVersion, each in its
  // own transaction under an advisory lock (two robots starting at once migrate once).
  // Errors: kInvalidArgument (bad options or URL), kUnavailable (the server cannot be reached or
  // refuses the login), kFailedPrecondition (the database's schema is newer than this build).
  static Result<std::unique_ptr<PgDatabase>> Open(const std::string& uri,
                                                  const DatabaseOptions& options = {});
  // Open with a given migration list (tests: a failing migration must leave the version as it
  // was).
  static Result<std::unique_ptr<PgDatabase>> OpenWithMigrations(
      const std::string& uri, const DatabaseOptions& options,
      std::span<const Migration> migrations);
  ~PgDatabase() override;
  PgDatabase(const PgDatabase&) = delete;
  PgDatabase& operator=(const PgDatabase&) = delete;

  Backend backend() const override { return Backend::kPostgres; }
  std::string description() const override { return description_; }
  int schema_version() const override { return schema_version_; }
  bool is_open() const override;
  // The connection is up as far as libpq knows (it learns of a loss at the next statement):
  // false after a call failed because the server could not be reached.
  bool connected() const;

  Status SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) override;
  Result<std::optional<OccupancyGrid>> LoadOccupancyMap(
      const std::string& world_name) const override;
  Result<std::optional<std::string>> MapUpdatedAt(const std::string& world_name) const override;
  Status SaveLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                       const std::vector<int>& removed) override;
  using MapStore::SaveLandmarks;
  Result<std::vector<slam::Landmark>> LoadLandmarks(const std::string& world) const override;
  Result<std::vector<slam::Landmark>> LoadLandmarksById(const std::string& world,
                                                        const std::vector<int>& ids) const override;
  Status SetLandmarkLabel(const std::string& world, int id, const std::string& label) override;
  Status ClearLandmarkLabel(const std::string& world, int id) override;
  Result<std::optional<std::int64_t>> LandmarkRowVersion(const std::string& world,
                                                         int id) const override;
  Result<std::vector<int>> AddLandmarks(const std::string& world,
                                        const std::vector<slam::Landmark>& landmarks,
                                        const LandmarkMatcher& match) override;
  Status MergeLandmarks(const std::string& world,
                        const std::vector<slam::Landmark>& landmarks) override;
  // A connection of its own LISTENing on channel semnav_landmarks; every write (SaveLandmarks'
  // upserts and removals, a label set or cleared) notifies it with "ID WORLD" when it commits.
  // The notifications of this store's own connection (PGnotify::be_pid = its backend pid, also
  // after a reconnection) are left out. The store must outlive the feed.
  Result<std::unique_ptr<ChangeFeed>> WatchLandmarks() const override;
  Result<std::optional<std::string>> GetMeta(const std::string& key) const override;
  Status Close() override;

 private:
  PgDatabase(pg_conn* conn, std::string uri, std::string description, int schema_version,
             int max_retries, double connect_timeout);
  // Runs `body` between BEGIN (`begin`) and COMMIT; rolls back on any failure and re-runs the
  // whole transaction (at most max_retries_ times) when it lost a deadlock or serialization
  // conflict. Caller holds mu_.
  Status InTransaction(const std::string& what, const std::function<Status()>& body,
                       const char* begin = "BEGIN") const;
  Status WriteLabel(const std::string& world, int id, const std::string& label);
  // Inside InTransaction (caller holds mu_): the landmarks of `world` (`ids`: those only) and
  // their object models into `out`; a new id of `kind`'s range.
  Status LoadLandmarksIn(const std::string& world, std::vector<slam::Landmark>& out,
                         const std::optional<std::vector<int>>& ids = std::nullopt) const;
  Result<int> AllocateId(slam::LandmarkKind kind) const;
  // MergeLandmarks' read, merge and conditional write of one row; sets row_conflict_ when the row
  // changed after the read. Caller holds mu_, inside InTransaction.
  Status MergeLandmark(const std::string& world, const slam::Landmark& l) const;
  // A connection lost since the last call (a database restart) is re-established (PQreset, the
  // session settings again): kUnavailable while the server cannot be reached. Every call tries
  // again, so the store works again as soon as the database is back. Caller holds mu_.
  Status EnsureConnected(const std::string& what) const;
  // All landmarks of `world` (`ids` unset) or those among `ids`, in one snapshot.
  Result<std::vector<slam::Landmark>> LoadLandmarkRows(
      const std::string& world, const std::optional<std::vector<int>>& ids) const;

  pg_conn* conn_ = nullptr;
  std::string uri_;  // with its password: never shown (description_ is)
  std::string description_;
  double connect_timeout_ = 10.0;
  int schema_version_ = 0;
  int max_retries_ = 0;
  std::string session_;  // the session settings, run again after a reconnection
  // The writing connection's backend pid (0 when none), shared with the change feeds.
  std::shared_ptr<std::atomic<int>> backend_pid_ = std::make_shared<std::atomic<int>>(0);
  mutable std::mutex mu_;  // serializes use of the connection (one transaction at a time)
  // Set by a transaction's body that lost a row-version race; InTransaction re-runs it. Under mu_.
  mutable bool row_conflict_ = false;
};

// The URL with its password left out (what may be printed or reported in health).
std::string RedactPostgresUri(const std::string& uri);

}  // namespace semnav::storage
