// Follows the labels other robots write to a shared database (PostgreSQL): each committed change
// of a landmark of this robot's world is read back from the store and its label published on
// this robot's landmark that stands for the row (SharedLandmarks::LocalId; rows it has none for
// are skipped) through MappingWorker::ApplyStoredLabel, so a label taught on robot A is on robot
// B's landmark for the same thing, its API and viewer, and B's go_to finds it. A landmark of B
// that was just associated with a labeled row gets the row's label the same way. Geometry stays
// each robot's own SLAM's. When the feed's connection is lost (the database restarts or is away)
// it watches again every `reconnect` s and, once it is back, reloads every label once (changes
// committed meanwhile are not replayed by the feed).
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "mapping_worker.h"
#include "semnav/storage/map_store.h"
#include "shared_landmarks.h"

namespace semnav::server {

struct SharedMapFollowerOptions {
  double poll = 0.2;       // s, longest wait for a change before the stop flag is checked (0.01..5)
  double reconnect = 1.0;  // s, between attempts to watch again after the feed was lost (0.05..600)
  Status Validate() const;
};

class SharedMapFollower {
 public:
  // nullptr when the store has no change feed (SQLite: one robot per file). The store, the
  // worker and the id map must outlive the follower.
  static Result<std::unique_ptr<SharedMapFollower>> Start(storage::MapStore& store,
                                                          std::string world, MappingWorker& worker,
                                                          SharedLandmarks& ids,
                                                          const SharedMapFollowerOptions& o = {});
  ~SharedMapFollower();  // Stop()
  SharedMapFollower(const SharedMapFollower&) = delete;
  SharedMapFollower& operator=(const SharedMapFollower&) = delete;
  void Stop();  // joins the thread; idempotent

 private:
  SharedMapFollower() = default;
  void Run();
  // Publishes the stored label of each of `stored` that differs from this robot's map.
  void Apply(const std::vector<slam::Landmark>& stored);
  // Sleeps up to `s` seconds, waking for Stop(); false when stopping.
  bool Sleep(double s);

  storage::MapStore* store_ = nullptr;
  std::string world_;
  MappingWorker* worker_ = nullptr;
  SharedLandmarks* ids_ = nullptr;
  SharedMapFollowerOptions options_;
  std::unique_ptr<storage::ChangeFeed> feed_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace semnav::server
