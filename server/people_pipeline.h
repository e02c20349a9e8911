// The robot's people perception as the robot loop runs it (paper §4.1): the front (ankle) scan
// feeds the leg detector, the back (torso) scan the torso detector, and both feed one Kalman
// tracker in the map frame. Detector parameters come from the trained file that ships in the
// repo (config/people_detectors.txt, written by `semnav-eval train-detectors --out config`).
#pragma once

#include <string>
#include <vector>

#include "semnav/core/control/command_gate.h"
#include "semnav/core/people/laser_detectors.h"
#include "semnav/core/people/tracker.h"
#include "semnav/core/status.h"

namespace semnav::server {

class PeoplePipeline {
 public:
  // kIo / kInvalidArgument / kNotFound when the parameter file is missing or lacks a model.
  static Result<PeoplePipeline> Load(const std::string& detector_params_path,
                                     const people::TrackerOptions& tracker = {});

  void OnFrontScan(const LaserScan& scan, const Pose2& robot_pose);
  void OnBackScan(const LaserScan& scan, const Pose2& robot_pose);
  void Predict(double stamp) { tracker_.Predict(stamp); }
  std::vector<people::Track> Tracks() const { return tracker_.Tracks(); }

 private:
  PeoplePipeline(people::LegDetector legs, people::TorsoDetector torso,
                 const people::TrackerOptions& tracker)
      : legs_(std::move(legs)), torso_(std::move(torso)), tracker_(tracker) {}

  people::LegDetector legs_;
  people::TorsoDetector torso_;
  people::PeopleTracker tracker_;
};

// The tracked people as the command gate checks them (position and velocity, the tracks' frame).
std::vector<GatePerson> GatePeople(const std::vector<people::Track>& tracks);

}  // namespace semnav::server
