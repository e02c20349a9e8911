// The semantic map's storage behind one interface, with two backends: an SQLite file (one
// robot, the default; storage::Database) and a PostgreSQL database (robots sharing one map;
// storage::PgDatabase). Callers open a store with OpenMapStore from the --db value and never
// learn which backend they hold. See storage/README.md.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::storage {

// The check Open runs before using an SQLite file (PostgreSQL checks its own pages).
enum class StartupCheck {
  kQuick,  // PRAGMA quick_check: O(N); pages, b-trees, records, CHECK / NOT NULL constraints
  kFull,   // PRAGMA integrity_check: O(N log N); also UNIQUE constraints and index contents
  kNone,   // none (tools that must open a damaged file to read what is left)
};

struct DatabaseOptions {
  bool create_if_missing = true;  // SQLite: create the file (and parent directories) if missing
  double busy_timeout = 5.0;      // s, how long to wait for a lock held by another connection
                                  // (SQLite busy timeout; PostgreSQL lock_timeout)
  StartupCheck startup_check = StartupCheck::kQuick;  // SQLite only
  double connect_timeout = 10.0;  // s, PostgreSQL: how long to wait for the server (>= 2, libpq's
                                  // minimum; a URL's own connect_timeout wins)
  int max_retries = 5;  // PostgreSQL: how often a write that lost a deadlock or serialization
                        // conflict to another robot's transaction is re-run (0..100)
  // PostgreSQL: the durable outbox, an SQLite file where writes that cannot reach the database
  // (kUnavailable) are queued and answered OK, replayed in order when it is back (outbox_store.h).
  // Empty: no outbox, such a write fails with kUnavailable.
  std::string outbox_path;
  double outbox_retry_interval = 1.0;  // s, between replay attempts while writes are queued
                                       // (0.05..600)

  Status Validate() const;
};

enum class Backend { kSqlite, kPostgres };

// Where a --db value points: a plain path (or SQLite's ":memory:" / "file:" URI) is an SQLite
// file; postgresql://... or postgres://... a PostgreSQL database (libpq's URI form).
struct DatabaseLocation {
  Backend backend = Backend::kSqlite;
  std::string target;  // the path, or the libpq connection URI
};
// kInvalidArgument for an empty value, or a value of the form SCHEME://... with a scheme other
// than postgresql / postgres (a URL is never taken for a file path), naming the forms accepted.
Result<DatabaseLocation> ParseDatabaseLocation(const std::string& value);
// A --db value as it may be shown (messages, health): a PostgreSQL URL without its password.
std::string DescribeDatabaseLocation(const std::string& value);

// A landmark change committed to a shared database: landmark `id` of `world` was written (its
// geometry, its label) or removed. Read the landmark back for what changed.
struct LandmarkChange {
  std::string world;
  int id = 0;
};

// Shared landmark ids (schema v5) come in two ranges: objects from kFirstObjectLandmarkId up, the
// other kinds (the SLAM's planes, lines, points, door signs) below it.
inline constexpr int kFirstObjectLandmarkId = 1000000;

// The landmark changes committed on one database by any connection (any robot), as they commit.
class ChangeFeed {
 public:
  virtual ~ChangeFeed() = default;
  // Waits up to `timeout` s (0..60) for changes and returns those that arrived, in commit order
  // (empty when none did). kUnavailable when the connection to the database is lost (changes
  // committed meanwhile are not replayed: reload the landmarks), kInvalidArgument for a bad
  // timeout.
  virtual Result<std::vector<LandmarkChange>> Wait(double timeout) = 0;
};

// The state of a store's link to its database (health). An SQLite file is always connected.
struct StoreHealth {
  bool connected = true;  // false from a write or replay that could not reach the database until
                          // the outbox has drained
  std::optional<std::string> unavailable_since;  // ISO-8601 UTC; set while not connected
  std::int64_t queued_writes = 0;   // writes in the outbox, acknowledged, not yet in the database
  std::int64_t dropped_writes = 0;  // queued writes the database refused at replay (since start)
  std::string last_error;           // the last failure to reach the database or replay a write
};

// The semantic map store: the occupancy map of each world, its landmarks (with their labels,
// door-sign texts and object models) and a row version per landmark. Every write is one
// transaction; a successful return means it is committed durably. Thread-safe.
class MapStore {
 public:
  virtual ~MapStore() = default;

  virtual Backend backend() const = 0;
  // What to show people: the file's path, or the URL without its password.
  virtual std::string description() const = 0;
  virtual int schema_version() const = 0;  // after migrations; kSchemaVersion
  virtual bool is_open() const = 0;

  // Inserts or replaces the map of `world_name`. kInvalidArgument if the name is empty or the
  // grid is inconsistent (cells.size() != width*height, resolution <= 0, non-finite origin).
  virtual Status SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) = 0;
  // The stored map, or nullopt if none. kCorrupt if the stored row is inconsistent.
  virtual Result<std::optional<OccupancyGrid>> LoadOccupancyMap(
      const std::string& world_name) const = 0;
  // ISO-8601 UTC time of the last save of `world_name`, or nullopt if none.
  virtual Result<std::optional<std::string>> MapUpdatedAt(const std::string& world_name) const = 0;

  // Upserts `landmarks` of `world` and deletes the ids in `removed`, all in ONE transaction;
  // each upsert of an existing row adds 1 to its row version. An empty label keeps the stored
  // one. The checks (kInvalidArgument, nothing written) are storage::Database's.
  virtual Status SaveLandmarks(const std::string& world,
                               const std::vector<slam::Landmark>& landmarks,
                               const std::vector<int>& removed) = 0;
  Status SaveLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks) {
    return SaveLandmarks(world, landmarks, {});
  }
  // All landmarks of `world` ordered by id. kCorrupt if a stored row is inconsistent.
  virtual Result<std::vector<slam::Landmark>> LoadLandmarks(const std::string& world) const = 0;
  // The landmarks of `world` among `ids` (those stored; ordered by id), in one read.
  virtual Result<std::vector<slam::Landmark>> LoadLandmarksById(
      const std::string& world, const std::vector<int>& ids) const = 0;
  // Sets the (trimmed, validated) label of landmark `id`, adding 1 to its row version.
  // kInvalidArgument for a bad label, kNotFound if the landmark does not exist.
  virtual Status SetLandmarkLabel(const std::string& world, int id, const std::string& label) = 0;
  // Removes the label of landmark `id` (adding 1 to its row version). kNotFound if absent.
  virtual Status ClearLandmarkLabel(const std::string& world, int id) = 0;
  // The row version of landmark `id` (1 when written first, +1 per committed update), or nullopt.
  virtual Result<std::optional<std::int64_t>> LandmarkRowVersion(const std::string& world,
                                                                 int id) const = 0;

  // Several robots on one database (schema v5; server/shared_landmarks.h uses the two methods
  // below). A decorator of a store must forward both; AddLandmarks answers with ids only the
  // database hands out, so it cannot be queued while the database is away.
  // Which stored landmark a robot's own landmark is.
  // `mine` is a robot's landmark, `stored` the candidates among the world's stored landmarks; the
  // index in `stored` of the one `mine` is, or -1 for none.
  using LandmarkMatcher =
      std::function<int(const slam::Landmark& mine, const std::vector<slam::Landmark>& stored)>;
  // Adds `landmarks` (a robot's own, not in the database yet; their ids are the robot's and only
  // need to be unique in the batch) to `world`, in ONE transaction that holds the world's write
  // lock from its read of the stored landmarks to its commit, so two robots adding one landmark
  // at once cannot both add it. For each in turn, `match` (null: none matches) picks the stored
  // landmark it is among those not matched by an earlier one of the batch: it is merged into that
  // row (as MergeLandmarks; the row keeps its id and label); else it is stored under a new id of
  // its kind's range (kFirstObjectLandmarkId) that no store of this database handed out before
  // and no row holds (rows stored before v5 keep theirs), so robots adding at once never collide.
  // Returns the database's id of each landmark, in order. The checks are SaveLandmarks'; a
  // conflict is retried as in MergeLandmarks; kFailedPrecondition when an id range is used up.
  virtual Result<std::vector<int>> AddLandmarks(const std::string& world,
                                                const std::vector<slam::Landmark>& landmarks,
                                                const LandmarkMatcher& match) = 0;
  // Upserts `landmarks` of `world` in ONE transaction like SaveLandmarks, except that a landmark
  // already stored is merged with the stored row (slam::MergeStoredLandmark: a plane's hull is the
  // convex hull of both, a line's extent spans both, a stored label stays) instead of replacing
  // it. Each row is read, merged and written under its row version; when another writer changed
  // it in between (or created it), the transaction is rolled back and run again from the read
  // (at most DatabaseOptions::max_retries times, then kUnavailable, nothing written), so neither
  // writer's update is lost. The checks are SaveLandmarks'.
  virtual Status MergeLandmarks(const std::string& world,
                                const std::vector<slam::Landmark>& landmarks) = 0;

  // A feed of the landmark changes other connections (other robots) commit on this database
  // (this store's own writes are left out); nullptr for a database only this process writes
  // (SQLite: one robot per file). A feed whose Wait answered kUnavailable stays lost: watch
  // again (the call fails with kUnavailable while the database is away).
  virtual Result<std::unique_ptr<ChangeFeed>> WatchLandmarks() const = 0;

  // The link to the database (StoreHealth); an SQLite file's is always connected.
  virtual StoreHealth Health() const { return {}; }

  // A value of the `meta` table ("created_at", "semnav_version", the v5 id counters
  // "next_map_id" and "next_object_id"), or nullopt.
  virtual Result<std::optional<std::string>> GetMeta(const std::string& key) const = 0;

  // Closes the connection. Idempotent; afterwards every call returns kFailedPrecondition.
  virtual Status Close() = 0;
};

// Opens the store a --db value names (ParseDatabaseLocation), creating or migrating its schema
// to kSchemaVersion. The errors of ParseDatabaseLocation, Database::Open and PgDatabase::Open.
Result<std::unique_ptr<MapStore>> OpenMapStore(const std::string& location,
                                               const DatabaseOptions& options = {});

}  // namespace semnav::storage
