// Holds the semantic map's writes to the store while the robot's laser scans do not agree with
// the building's occupancy map (--map; localization/scan_agreement.h), so a robot that believes
// itself somewhere it is not never writes its misplaced landmarks into a map it shares with
// other robots. Held landmark geometry is kept (the latest of each landmark) and written, in the
// building frame, once the scans agree; a label write meanwhile is refused (kFailedPrecondition:
// the API's 409) with the reason. Without --map the gate stays open: every write goes through.
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::server {

class MapWriteGate {
 public:
  // Writes landmarks (building frame) to the store.
  using SaveFn = std::function<Status(const std::vector<slam::Landmark>&)>;
  // `restored`: the ids of the landmarks the store gave back at start (building frame, seeded
  // into the SLAM with the start pose).
  MapWriteGate(SaveFn save, std::set<int> restored = {});

  // Robot-loop thread: whether writes may go through (`open`), why not (`reason`), and the SLAM
  // frame's pose in the building frame (identity until the robot is placed anew). True when the
  // gate opened with landmarks held: the caller has Flush() run off its thread.
  bool Update(bool open, std::string reason, const Pose2& building_from_slam);
  // Mapper thread: landmarks the SLAM changed (its frame). Written now in the building frame
  // when open (with any still held), else held. After the robot was placed anew, restored
  // landmarks are not written again (their SLAM-frame geometry was placed with the start pose,
  // not the new one). A store error is reported on stderr.
  void Save(const std::vector<slam::Landmark>& changed);
  // Any thread but the loop's: writes what is held, if open. The store's error, if any (the
  // landmarks stay held then, and go with the next write).
  Status Flush();
  // OkStatus when label writes may go through, else kFailedPrecondition saying why.
  Status CheckLabelWrite() const;

  bool open() const;
  std::size_t held() const;  // landmarks waiting for agreement
  Pose2 building_from_slam() const;

 private:
  // Save and Flush: `changed` and the held landmarks written if open, else `changed` held.
  Status Write(const std::vector<slam::Landmark>& changed);
  // mutex_ held: `changed` with what this gate may write, in the building frame.
  std::vector<slam::Landmark> Writable(const std::vector<slam::Landmark>& changed) const;

  SaveFn save_;
  const std::set<int> restored_;
  mutable std::mutex mutex_;
  std::mutex write_mutex_;  // one store write at a time (mapper vs flush), in order
  bool open_ = true;
  std::string reason_;
  Pose2 building_from_slam_;
  bool replaced_ = false;               // building_from_slam_ is not the identity
  std::map<int, slam::Landmark> held_;  // SLAM frame, the latest of each id
};

}  // namespace semnav::server
