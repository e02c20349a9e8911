#include "map_write_gate.h"

#include <iostream>
#include <utility>

#include "semnav/core/slam/landmark_frame.h"

namespace semnav::server {

MapWriteGate::MapWriteGate(SaveFn save, std::set<int> restored)
    : save_(std::move(save)), restored_(std::move(restored)) {}

bool MapWriteGate::Update(bool open, std::string reason, const Pose2& building_from_slam) {
  std::lock_guard lock(mutex_);
  const bool opened = open && !open_;
  open_ = open;
  reason_ = std::move(reason);
  building_from_slam_ = building_from_slam;
  replaced_ =
      building_from_slam.x != 0.0 || building_from_slam.y != 0.0 || building_from_slam.theta != 0.0;
  return opened && !held_.empty();
}

std::vector<slam::Landmark> MapWriteGate::Writable(
    const std::vector<slam::Landmark>& changed) const {
  std::vector<slam::Landmark> out;
  for (const auto& l : changed) {
    if (replaced_ && restored_.count(l.id)) continue;
    out.push_back(replaced_ ? slam::TransformLandmark(building_from_slam_, l) : l);
  }
  return out;
}

void MapWriteGate::Save(const std::vector<slam::Landmark>& changed) {
  if (auto s = Write(changed); !s)
    std::cerr << "semnav-server: cannot store landmarks: " << s.error().message << "\n";
}

Status MapWriteGate::Flush() { return Write({}); }

Status MapWriteGate::Write(const std::vector<slam::Landmark>& changed) {
  std::lock_guard writing(write_mutex_);  // before mutex_, always
  std::map<int, slam::Landmark> held;
  std::vector<slam::Landmark> write;
  {
    std::lock_guard lock(mutex_);
    if (!open_) {
      for (const auto& l : changed) held_[l.id] = l;
      return OkStatus();
    }
    // The held landmarks go with these (a held older version of one of these is dropped).
    for (const auto& l : changed) held_.erase(l.id);
    held.swap(held_);
    std::vector<slam::Landmark> all = changed;
    for (const auto& [id, l] : held) all.push_back(l);
    write = Writable(all);
  }
  if (write.empty()) return OkStatus();
  Status s = save_(write);
  if (!s) {  // the held ones stay held (a newer change wins), to go with the next write
    std::lock_guard lock(mutex_);
    for (auto& [id, l] : held) held_.emplace(id, std::move(l));
  }
  return s;
}

Status MapWriteGate::CheckLabelWrite() const {
  std::lock_guard lock(mutex_);
  if (open_) return OkStatus();
  return MakeError(ErrorCode::kFailedPrecondition,
                   "the robot's laser scans do not agree with the building's map (" + reason_ +
                       "), so it may be misplaced: nothing is written to the shared map until "
                       "they do; set the robot's pose with POST /api/v1/initial_pose");
}

bool MapWriteGate::open() const {
  std::lock_guard lock(mutex_);
  return open_;
}

std::size_t MapWriteGate::held() const {
  std::lock_guard lock(mutex_);
  return held_.size();
}

Pose2 MapWriteGate::building_from_slam() const {
  std::lock_guard lock(mutex_);
  return building_from_slam_;
}

}  // namespace semnav::server
