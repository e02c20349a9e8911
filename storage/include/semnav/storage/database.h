// Durable storage for semnav: one SQLite file per robot holding the metric map and (in later
// schema versions) the semantic map. See storage/README.md for the schema, migrations and
// durability choices. Every write happens inside a transaction; a successful return means the
// transaction is committed and synced to disk (synchronous=FULL in WAL mode).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

struct sqlite3;

namespace semnav::storage {

struct DatabaseOptions {
  bool create_if_missing = true;  // create the file (and parent directories) if it is missing
  double busy_timeout = 5.0;      // s, how long to wait for a lock held by another connection

  Status Validate() const;
};

class Database {
 public:
  // Opens `path` (creating parent dirs and the file if allowed), sets journal_mode=WAL,
  // synchronous=FULL and foreign_keys=ON, runs PRAGMA integrity_check and applies forward
  // migrations up to kSchemaVersion, each in its own transaction.
  // Errors: kInvalidArgument (bad options / empty path), kNotFound (missing and
  // !create_if_missing), kIo (cannot open/create), kCorrupt (not a database or integrity check
  // failed), kFailedPrecondition (the file's schema is newer than this build), kUnavailable
  // (locked by another connection for longer than busy_timeout).
  static Result<std::unique_ptr<Database>> Open(const std::string& path,
                                                const DatabaseOptions& options = {});
  ~Database();  // Close()
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  int schema_version() const;  // PRAGMA user_version after migrations
  const std::string& path() const;
  bool is_open() const;

  // Inserts or replaces the map of `world_name` in one transaction; updated_at is SQLite's UTC
  // clock. kInvalidArgument if the name is empty or the grid is inconsistent
  // (cells.size() != width*height, resolution <= 0, non-finite origin).
  Status SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid);
  // The stored map, or nullopt if none. kCorrupt if the stored row is inconsistent.
  Result<std::optional<OccupancyGrid>> LoadOccupancyMap(const std::string& world_name) const;
  // ISO-8601 UTC time of the last save of `world_name`, or nullopt if none.
  Result<std::optional<std::string>> MapUpdatedAt(const std::string& world_name) const;

  // A value of the `meta` table (e.g. "created_at", "semnav_version"), or nullopt.
  Result<std::optional<std::string>> GetMeta(const std::string& key) const;

  // "ok", or the problems PRAGMA integrity_check reports, one per line.
  Result<std::string> IntegrityCheck() const;
  // Current journal mode as SQLite reports it ("wal").
  Result<std::string> JournalMode() const;

  // Checkpoints the WAL into the main file and closes. Idempotent; afterwards every call
  // returns kFailedPrecondition.
  void Close();

 private:
  Database(std::string path, sqlite3* db, int schema_version);

  std::string path_;
  sqlite3* db_ = nullptr;
  int schema_version_ = 0;
  mutable std::mutex mu_;  // serializes use of the connection (one transaction at a time)
};

}  // namespace semnav::storage
