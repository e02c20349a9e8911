// The robot's own landmark ids (its SLAM's and its objects': what its API and viewer show) and
// the ids the database keys the same landmarks by, which robots sharing one database share. A
// landmark this robot stores for the first time is associated in the shared map frame with the
// stored landmarks no landmark of this robot stands for yet (slam::AssociateStoredLandmark, the
// SLAM's gates): a match is the same landmark (its row, id and label are adopted), otherwise it
// gets a new id from the database (storage::MapStore::AddLandmarks). Later saves merge into the
// row (MergeLandmarks), so another robot's part of the landmark is kept. Landmarks restored from
// the database keep their ids.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/slam/shared_map.h"
#include "semnav/storage/map_store.h"

namespace semnav::server {

struct SharedLandmarksOptions {
  slam::SlamOptions gates;  // the SLAM's association gates (the mapping worker's slam options)
  slam::SharedAssociationOptions association;
  Status Validate() const;
};

class SharedLandmarks {
 public:
  // `store` must outlive the object.
  static Result<std::unique_ptr<SharedLandmarks>> Create(storage::MapStore& store,
                                                         std::string world,
                                                         const SharedLandmarksOptions& options);

  // Landmarks restored from the store: each stands for its own row (same id).
  void AddRestored(const std::vector<slam::Landmark>& restored);
  // Stores the robot's changed SLAM landmarks (the mapping worker's change sink): those already
  // standing for a row merged into it, the others added (associated, or new rows), in two
  // transactions. Labels are not written here (SetLabel): a stored label stays, a door sign's
  // label comes with its new row.
  Status Save(const std::vector<slam::Landmark>& changed);
  // A new object landmark (the object sink): always a new row.
  Status SaveObject(const slam::Landmark& object);
  // The label of the robot's landmark `local` on its row. kNotFound while it has none (not
  // stored yet).
  Status SetLabel(int local, const std::optional<std::string>& label);

  // The rows this robot's landmarks were associated with (adopted) since the last call: their
  // labels (another robot's) are for the follower to publish on this robot's map, as a change of
  // the row is (the change feed leaves this robot's own writes out).
  std::vector<int> TakeAdopted();

  std::optional<int> LocalId(int shared) const;
  std::optional<int> SharedId(int local) const;

 private:
  SharedLandmarks(storage::MapStore& store, std::string world, SharedLandmarksOptions options)
      : store_(&store), world_(std::move(world)), options_(std::move(options)) {}
  // Adds `mine` (none mapped yet) and maps each to its row; `match` whether to associate.
  Status AddLocked(const std::vector<slam::Landmark>& mine, bool match);

  storage::MapStore* store_;
  std::string world_;
  SharedLandmarksOptions options_;
  mutable std::mutex mu_;  // guards the maps; held across a save so saves run one at a time
  std::unordered_map<int, int> to_shared_, to_local_;
  std::vector<int> adopted_;  // TakeAdopted's
};

}  // namespace semnav::server
