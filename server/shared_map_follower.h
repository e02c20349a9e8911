// Follows the labels other robots write to a shared database (PostgreSQL): each committed change
// of a landmark of this robot's world is read back from the store and its label published on
// this robot's landmark that stands for the row (SharedLandmarks::LocalId; rows it has none for
// are skipped) through MappingWorker::ApplyStoredLabel, so a label taught on robot A is on robot
// B's landmark for the same thing, its API and viewer, and B's go_to finds it. A landmark of B
// that was just associated with a labeled row gets the row's label the same way (B's own save
// of the row is a change too). Geometry stays each robot's own SLAM's.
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
  double poll = 0.2;  // s, longest wait for a change before the stop flag is checked (0.01..5)
  Status Validate() const;
};

class SharedMapFollower {
 public:
  // nullptr when the store has no change feed (SQLite: one robot per file). The store, the
  // worker and the id map must outlive the follower.
  static Result<std::unique_ptr<SharedMapFollower>> Start(storage::MapStore& store,
                                                          std::string world, MappingWorker& worker,
                                                          const SharedLandmarks& ids,
                                                          const SharedMapFollowerOptions& o = {});
  ~SharedMapFollower();  // Stop()
  SharedMapFollower(const SharedMapFollower&) = delete;
  SharedMapFollower& operator=(const SharedMapFollower&) = delete;
  void Stop();  // joins the thread; idempotent

 private:
  SharedMapFollower() = default;
  void Run();

  storage::MapStore* store_ = nullptr;
  std::string world_;
  MappingWorker* worker_ = nullptr;
  const SharedLandmarks* ids_ = nullptr;
  SharedMapFollowerOptions options_;
  std::unique_ptr<storage::ChangeFeed> feed_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace semnav::server
