// A MapStore in front of a shared database (PostgreSQL) that keeps the robot working while the
// database is away: a write that cannot reach it (kUnavailable) is appended to a local SQLite
// outbox file (synchronous=FULL: fsynced before the call returns OK, so an acknowledged write is
// durable), and a background thread replays the outbox in order when the database is back,
// removing each entry only after its commit. While the outbox holds entries every write goes to
// it too (the order is kept). A landmark's geometry save replaces an earlier queued save of the
// same landmark (the latest counts). Reads of the database see the queued writes applied on top.
// Only a lost connection queues: a write that waited too long for a lock answers kUnavailable as
// before (nothing written). Internal: OpenMapStore returns it for a postgresql:// location with
// an outbox path.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "pg_database.h"
#include "semnav/storage/map_store.h"

struct sqlite3;

namespace semnav::storage {

struct OutboxOptions {
  std::string path;             // the outbox file (created with its folder if missing)
  double retry_interval = 1.0;  // s, between replay attempts while entries are queued (0.05..600)
  Status Validate() const;
};

class OutboxStore : public MapStore {
 public:
  // Opens (or creates) the outbox file, takes its lock (one server per outbox: a second one gets
  // kUnavailable), replays what a previous run left in it, and starts the replay thread.
  // kInvalidArgument for bad options, kIo when the file cannot be opened.
  static Result<std::unique_ptr<OutboxStore>> Open(std::unique_ptr<PgDatabase> database,
                                                   const OutboxOptions& options);
  ~OutboxStore() override;  // Close()
  OutboxStore(const OutboxStore&) = delete;
  OutboxStore& operator=(const OutboxStore&) = delete;

  Backend backend() const override { return db_->backend(); }
  std::string description() const override { return db_->description(); }
  int schema_version() const override { return db_->schema_version(); }
  bool is_open() const override;

  Status SaveOccupancyMap(const std::string& world_name, const OccupancyGrid& grid) override {
    return db_->SaveOccupancyMap(world_name, grid);
  }
  Result<std::optional<OccupancyGrid>> LoadOccupancyMap(
      const std::string& world_name) const override {
    return db_->LoadOccupancyMap(world_name);
  }
  Result<std::optional<std::string>> MapUpdatedAt(const std::string& world_name) const override {
    return db_->MapUpdatedAt(world_name);
  }
  // Queued when the database is away (each landmark its own entry; its removal too), after the
  // checks of the database (kInvalidArgument).
  Status SaveLandmarks(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                       const std::vector<int>& removed) override;
  using MapStore::SaveLandmarks;
  // Queued like SaveLandmarks (one entry per landmark, never replaced by a later one), replayed
  // with the database's MergeLandmarks.
  Status MergeLandmarks(const std::string& world,
                        const std::vector<slam::Landmark>& landmarks) override;
  // The database's (new rows need its ids): kUnavailable while it is away or writes are queued.
  Result<std::vector<int>> AddLandmarks(const std::string& world,
                                        const std::vector<slam::Landmark>& landmarks,
                                        const LandmarkMatcher& match) override;
  // The database's landmarks with the queued writes applied.
  Result<std::vector<slam::Landmark>> LoadLandmarks(const std::string& world) const override;
  Result<std::vector<slam::Landmark>> LoadLandmarksById(const std::string& world,
                                                        const std::vector<int>& ids) const override;
  // Queued when the database is away, after the label checks (kInvalidArgument); kNotFound only
  // from the database (a queued label of a landmark the database lacks is dropped at replay and
  // counted in Health().dropped_writes).
  Status SetLandmarkLabel(const std::string& world, int id, const std::string& label) override;
  Status ClearLandmarkLabel(const std::string& world, int id) override;
  Result<std::optional<std::int64_t>> LandmarkRowVersion(const std::string& world,
                                                         int id) const override {
    return db_->LandmarkRowVersion(world, id);
  }
  Result<std::unique_ptr<ChangeFeed>> WatchLandmarks() const override {
    return db_->WatchLandmarks();
  }
  Result<std::optional<std::string>> GetMeta(const std::string& key) const override {
    return db_->GetMeta(key);
  }
  StoreHealth Health() const override;
  // Stops the replay thread and closes the outbox (its entries stay for the next Open) and the
  // database. Idempotent.
  Status Close() override;

  // Tests: one replay pass now (what the thread does every retry_interval); the entries left.
  Result<std::int64_t> ReplayNow();

 private:
  struct Entry;
  OutboxStore() = default;
  // Runs `direct` on the database unless entries are queued; queues `entry` instead when
  // entries are queued or `direct` answers kUnavailable.
  Status WriteOrQueue(const std::function<Status()>& direct, std::vector<Entry> entries);
  Status Append(std::vector<Entry>& entries);  // caller holds mu_
  // The queued entries in order (those of `world`, or entry `seq` only); caller holds mu_.
  Result<std::vector<Entry>> Queued(std::optional<std::string> world,
                                    std::optional<std::int64_t> seq = std::nullopt) const;
  void MarkUnavailable(const std::string& error);  // caller holds mu_
  Result<std::vector<slam::Landmark>> Overlay(const std::string& world,
                                              std::vector<slam::Landmark> stored,
                                              const std::vector<int>* only) const;
  void Run();

  std::unique_ptr<PgDatabase> db_;
  OutboxOptions options_;
  sqlite3* outbox_ = nullptr;
  mutable std::mutex mu_;  // the outbox file and the state below
  std::mutex replay_mu_;   // one replay pass at a time
  std::condition_variable wake_;
  bool stop_ = false;
  std::int64_t queued_ = 0;
  StoreHealth health_;
  std::thread thread_;
};

}  // namespace semnav::storage
