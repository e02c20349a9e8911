// Durable storage for semnav: one SQLite file per robot holding the metric map and (in later
// schema versions) the semantic map. See storage/README.md for the schema, migrations and
// durability choices. Every write happens inside a transaction; a successful return means the
// transaction is committed and synced to disk (synchronous=FULL in WAL mode).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"
#include "semnav/storage/map_store.h"

struct sqlite3;

namespace semnav::storage {

// The SQLite backend of MapStore: one file per robot.
class Database : public MapStore {
 public:
  // Opens `path` (creating parent dirs and the file if allowed), sets journal_mode=WAL,
  // synchronous=FULL, foreign_keys=ON and the busy timeout, runs the startup check (PRAGMA
  // quick_check by default) and applies forward migrations up to kSchemaVersion, each in its own
  // BEGIN IMMEDIATE transaction.
  // Errors: kInvalidArgument (bad options / empty path), kNotFound (missing and
  // !create_if_missing), kIo (cannot open/create), kCorrupt (not a database, or
  // the startup check failed; the message names the file), kFailedPrecondition (the file's
  // schema is newer than this build), kUnavailable
  // (locked by another connection for longer than busy_timeout).
  static Result<std::unique_ptr<Database>> Open(const std::string& path,
                                                const DatabaseOptions& options = {});
  // Close(), ignoring a failed checkpoint (the WAL is replayed on the next Open).
  ~Database() override;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  Backend backend() const override { return Backend::kSqlite; }
  std::string description() const override { return path_; }
  int schema_version() const override;  // PRAGMA user_version after migrations
  const std::string& path() const;
  bool is_open() const override;

  // Inserts or replaces the map of `world_name` in one transaction; updated_at is SQLite's UTC
  // clock. kInvalidArgument if the name is empty or the grid is inconsistent
  // (cells.size() != width*height, resolution <= 0, non-finite origin).
  Status SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) override;
  // The stored map, or nullopt if none. kCorrupt if the stored row is inconsistent.
  Result<std::optional<OccupancyGrid>> LoadOccupancyMap(
      const std::string& world_name) const override;
  // ISO-8601 UTC time of the last save of `world_name`, or nullopt if none.
  Result<std::optional<std::string>> MapUpdatedAt(const std::string& world_name) const override;

  // Semantic map (table `landmarks`, schema v2; object models in `object_models`, v3). Upserts
  // `landmarks` of `world` and deletes the ids in `removed` (absent ids are ignored), all in ONE
  // transaction: on any failure nothing changes. Only the columns of each landmark's kind are
  // stored (a line's plane/hull/point are not), so those fields load as their defaults. An empty
  // `label` keeps the stored label (the SLAM back end does not know labels; use SetLandmarkLabel);
  // a non-empty one replaces it. kInvalidArgument (nothing written) if `world` is empty, an id is <
  // 0 or repeated (also across `removed`), a value is not finite, observations < 0,
  // covariance_diag.size() is not 0 or the kind's parameter count (plane 4, line 2, point / door
  // sign / object 3), a non-plane has a hull, a hull has > 100000 vertices, an object lacks a valid
  // model (or another kind has one), or a non-empty label is not a valid label (see
  // SetLandmarkLabel; it must already be trimmed).
  Status SaveLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                       const std::vector<int>& removed) override;
  using MapStore::SaveLandmarks;
  // All landmarks of `world` ordered by id (empty if none). kCorrupt if a stored row is
  // inconsistent (bad blob length, non-finite value, missing column of its kind);
  // Object landmarks come with their model (kCorrupt if its row is missing or inconsistent).
  Result<std::vector<slam::Landmark>> LoadLandmarks(const std::string& world) const override;
  // Sets the label of landmark `id` of `world`. The label is trimmed of ASCII whitespace and
  // must then be 1..128 bytes of valid UTF-8 without control characters (kInvalidArgument).
  // kNotFound if the landmark does not exist.
  Status SetLandmarkLabel(const std::string& world, int id, const std::string& label) override;
  // Removes the label of landmark `id` of `world` (a no-op if it has none). kNotFound if the
  // landmark does not exist.
  Status ClearLandmarkLabel(const std::string& world, int id) override;
  Result<std::optional<std::int64_t>> LandmarkRowVersion(const std::string& world,
                                                         int id) const override;

  // nullptr: only this process writes the file.
  Result<std::unique_ptr<ChangeFeed>> WatchLandmarks() const override { return nullptr; }
  // A value of the `meta` table (e.g. "created_at", "semnav_version"), or nullopt.
  Result<std::optional<std::string>> GetMeta(const std::string& key) const override;

  // "ok", or the problems PRAGMA integrity_check reports, one per line.
  Result<std::string> IntegrityCheck() const;
  // "ok", or the problems PRAGMA quick_check reports, one per line.
  Result<std::string> QuickCheck() const;
  // Current journal mode as SQLite reports it ("wal").
  Result<std::string> JournalMode() const;

  // Checkpoints the WAL into the main file and closes. Idempotent; afterwards every call
  // returns kFailedPrecondition. An error (e.g. kUnavailable: another connection is reading)
  // means only that the WAL file stays; every committed write is kept.
  Status Close() override;

 private:
  Database(std::string path, sqlite3* db, int schema_version);
  Status WriteLandmarkLabel(const std::string& world, int id,
                            const std::optional<std::string>& label);
  // SaveLandmarks' upsert of the landmarks rows (and object models), inside its transaction.
  Status UpsertLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks);
  // object_models rows (schema v3), inside the caller's transaction / lock.
  Status SaveObjectModel(const std::string& world, int id, const semantic_map::ObjectModel& m);
  Status LoadObjectModel(const std::string& world, slam::Landmark& l) const;

  std::string path_;
  sqlite3* db_ = nullptr;
  int schema_version_ = 0;
  mutable std::mutex mu_;  // serializes use of the connection (one transaction at a time)
};

}  // namespace semnav::storage
