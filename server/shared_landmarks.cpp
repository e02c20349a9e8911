#include "shared_landmarks.h"

#include <unordered_set>
#include <utility>

namespace semnav::server {

Status SharedLandmarksOptions::Validate() const {
  if (auto s = gates.Validate(); !s) return s;
  return association.Validate();
}

Result<std::unique_ptr<SharedLandmarks>> SharedLandmarks::Create(
    storage::MapStore& store, std::string world, const SharedLandmarksOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  return std::unique_ptr<SharedLandmarks>(new SharedLandmarks(store, std::move(world), options));
}

void SharedLandmarks::AddRestored(const std::vector<slam::Landmark>& restored) {
  std::lock_guard lock(mu_);
  for (const auto& l : restored) {
    to_shared_[l.id] = l.id;
    to_local_[l.id] = l.id;
  }
}

Status SharedLandmarks::Save(const std::vector<slam::Landmark>& changed) {
  std::lock_guard lock(mu_);
  std::vector<slam::Landmark> mapped, fresh;
  for (slam::Landmark l : changed) {
    // The robot's label overlay is not the row's: labels travel through SetLabel only, so a save
    // never brings back a label another robot changed. A door sign's first label is its text.
    if (l.kind != slam::LandmarkKind::kDoorSign) l.label.clear();
    if (auto it = to_shared_.find(l.id); it != to_shared_.end()) {
      l.id = it->second;
      mapped.push_back(std::move(l));
    } else {
      fresh.push_back(std::move(l));
    }
  }
  Status merged = OkStatus();
  if (!mapped.empty()) merged = store_->MergeLandmarks(world_, mapped);
  Status added = fresh.empty() ? OkStatus() : AddLocked(fresh, /*match=*/true);
  return merged ? added : merged;
}

Status SharedLandmarks::SaveObject(const slam::Landmark& object) {
  std::lock_guard lock(mu_);
  return AddLocked({object}, /*match=*/false);
}

Status SharedLandmarks::AddLocked(const std::vector<slam::Landmark>& mine, bool match) {
  // Candidates: the stored landmarks no landmark of this robot stands for (two of its own
  // landmarks are two landmarks: its SLAM kept them apart).
  std::unordered_set<int> seen_stored;  // over every try of the transaction
  const storage::MapStore::LandmarkMatcher matcher =
      [this, &seen_stored](const slam::Landmark& l, const std::vector<slam::Landmark>& stored) {
        std::vector<slam::Landmark> free;
        std::vector<int> index;
        for (int k = 0; k < static_cast<int>(stored.size()); ++k) {
          seen_stored.insert(stored[k].id);
          if (to_local_.count(stored[k].id)) continue;
          free.push_back(stored[k]);
          index.push_back(k);
        }
        const int k = slam::AssociateStoredLandmark(l, free, options_.gates, options_.association);
        return k < 0 ? -1 : index[k];
      };
  auto ids = store_->AddLandmarks(world_, mine, match ? matcher : nullptr);
  if (!ids) return std::unexpected(ids.error());
  for (std::size_t k = 0; k < mine.size(); ++k) {
    to_shared_[mine[k].id] = (*ids)[k];
    to_local_[(*ids)[k]] = mine[k].id;
    // A row that was stored already (a new id never was): adopted, with whatever label it has.
    if (seen_stored.count((*ids)[k])) adopted_.push_back((*ids)[k]);
  }
  return OkStatus();
}

std::vector<int> SharedLandmarks::TakeAdopted() {
  std::lock_guard lock(mu_);
  return std::exchange(adopted_, {});
}

Status SharedLandmarks::SetLabel(int local, const std::optional<std::string>& label) {
  std::lock_guard lock(mu_);
  const auto it = to_shared_.find(local);
  if (it == to_shared_.end()) {
    return MakeError(ErrorCode::kNotFound,
                     "landmark " + std::to_string(local) + " is not stored yet");
  }
  return label ? store_->SetLandmarkLabel(world_, it->second, *label)
               : store_->ClearLandmarkLabel(world_, it->second);
}

std::optional<int> SharedLandmarks::LocalId(int shared) const {
  std::lock_guard lock(mu_);
  const auto it = to_local_.find(shared);
  return it == to_local_.end() ? std::nullopt : std::optional<int>(it->second);
}

std::optional<int> SharedLandmarks::SharedId(int local) const {
  std::lock_guard lock(mu_);
  const auto it = to_shared_.find(local);
  return it == to_shared_.end() ? std::nullopt : std::optional<int>(it->second);
}

}  // namespace semnav::server
