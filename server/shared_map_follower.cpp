#include "shared_map_follower.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <set>

namespace semnav::server {

Status SharedMapFollowerOptions::Validate() const {
  if (!std::isfinite(poll) || poll < 0.01 || poll > 5.0)
    return MakeError(ErrorCode::kInvalidArgument, "poll must be in [0.01, 5] s");
  if (!std::isfinite(reconnect) || reconnect < 0.05 || reconnect > 600.0)
    return MakeError(ErrorCode::kInvalidArgument, "reconnect must be in [0.05, 600] s");
  return OkStatus();
}

Result<std::unique_ptr<SharedMapFollower>> SharedMapFollower::Start(
    storage::MapStore& store, std::string world, MappingWorker& worker, SharedLandmarks& ids,
    const SharedMapFollowerOptions& o) {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  auto feed = store.WatchLandmarks();
  if (!feed) return std::unexpected(feed.error());
  if (*feed == nullptr) return nullptr;
  std::unique_ptr<SharedMapFollower> f(new SharedMapFollower());
  f->store_ = &store;
  f->world_ = std::move(world);
  f->worker_ = &worker;
  f->ids_ = &ids;
  f->options_ = o;
  f->feed_ = std::move(*feed);
  f->thread_ = std::thread([p = f.get()] { p->Run(); });
  return f;
}

SharedMapFollower::~SharedMapFollower() { Stop(); }

void SharedMapFollower::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

bool SharedMapFollower::Sleep(double s) {
  // In steps of the poll interval, so Stop() is not kept waiting longer than by a Wait.
  for (double left = s; left > 0.0 && !stop_; left -= options_.poll)
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left, options_.poll)));
  return !stop_;
}

void SharedMapFollower::Run() {
  while (!stop_) {
    if (feed_ == nullptr) {  // lost: watch again, then reload what changed meanwhile
      if (!Sleep(options_.reconnect)) return;
      auto feed = store_->WatchLandmarks();
      if (!feed || *feed == nullptr) continue;
      feed_ = std::move(*feed);
      auto stored = store_->LoadLandmarks(world_);
      if (!stored) {
        std::cerr << "semnav-server: shared map: cannot reload the labels: "
                  << stored.error().message << "\n";
        feed_.reset();
        continue;
      }
      std::cerr << "semnav-server: shared map: following other robots' labels again\n";
      Apply(*stored);
      continue;
    }
    auto changes = feed_->Wait(options_.poll);
    if (!changes) {  // the feed's connection is gone
      std::cerr << "semnav-server: shared map: " << changes.error().message
                << " (watching again every " << options_.reconnect << " s)\n";
      feed_.reset();
      continue;
    }
    std::set<int> ids;
    for (const auto& c : *changes)
      if (c.world == world_) ids.insert(c.id);
    for (int id : ids_->TakeAdopted()) ids.insert(id);  // rows this robot's saves adopted
    if (ids.empty()) continue;
    auto stored = store_->LoadLandmarksById(world_, std::vector<int>(ids.begin(), ids.end()));
    if (!stored) {
      std::cerr << "semnav-server: shared map: cannot read the changed landmarks: "
                << stored.error().message << "\n";
      continue;
    }
    Apply(*stored);  // a removed one is not among them: each robot's SLAM owns its geometry
  }
}

void SharedMapFollower::Apply(const std::vector<slam::Landmark>& stored) {
  const auto mine = worker_->Snapshot();
  for (const auto& s : stored) {
    const auto local = ids_->LocalId(s.id);
    if (!local) continue;  // a landmark this robot has not seen
    const auto m = std::find_if(mine->landmarks.begin(), mine->landmarks.end(),
                                [&](const slam::Landmark& l) { return l.id == *local; });
    // Not in the snapshot yet: the worker is publishing it (ApplyStoredLabel waits for that).
    if (m == mine->landmarks.end() ? s.label.empty() : m->label == s.label) continue;
    const auto label = s.label.empty() ? std::nullopt : std::optional<std::string>(s.label);
    (void)worker_->ApplyStoredLabel(*local, label);  // kNotFound if it went meanwhile
  }
}

}  // namespace semnav::server
