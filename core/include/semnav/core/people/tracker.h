// Multi-person tracking (paper §4.1): one linear Kalman filter per person with a constant-velocity
// model, state (x, y, vx, vy) in the MAP frame. Leg detections (front laser) and torso detections
// (back laser) arrive in the robot base frame together with the robot pose estimate at their stamp;
// both feed the same tracks. Data association is global nearest neighbour under a Mahalanobis
// (chi-square) gate. A track is born (confirmed) after `birth_hits` associated detections within
// `birth_window` of its first detection (otherwise it is dropped as clutter) and dies
// after a timeout without detections; between detections it lives on the prediction alone, which
// carries it through short occlusions.
#pragma once

#include <vector>

#include "semnav/core/people/track.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::people {

struct TrackerOptions {
  double accel_sigma = 1.5;             // m/s^2, white-acceleration process noise (std dev)
  double gate_chi2 = 9.21;              // Mahalanobis^2 gate, chi-square 2 dof (99 %)
  int birth_hits = 4;                   // associated detections before a track is confirmed
  double birth_window = 0.5;            // s, ... within this time of the first detection
  double tentative_timeout = 0.2;       // s, an unconfirmed track dies this long without a hit
  double confirmed_timeout = 2.0;       // s, a confirmed track dies this long without a hit
  double initial_velocity_sigma = 1.0;  // m/s, prior std dev of a new track's velocity
  double min_measurement_sigma = 0.03;  // m, floor on the detection position std dev
  double spawn_separation = 0.5;        // m, no new track this close to an existing one
  double max_position_sigma = 1.5;      // m, a track this uncertain (per axis) dies
  double heading_min_speed = 0.25;      // m/s, heading follows velocity above this speed

  Status Validate() const;
};

class PeopleTracker {
 public:
  // `options` must be valid (see Create).
  explicit PeopleTracker(const TrackerOptions& options = {});
  static Result<PeopleTracker> Create(const TrackerOptions& options);

  // Advances every track to `stamp` (s) on the motion model and removes dead tracks. Stamps older
  // than a track's are ignored for that track; non-finite stamps are ignored.
  void Predict(double stamp);
  // Predicts to `stamp`, transforms the base-frame detections to the map frame with `robot_pose`
  // (position and covariance), associates and corrects. Detections with non-finite positions or
  // covariances are dropped. Returns the number of detections associated to existing tracks.
  int Update(double stamp, const Pose2& robot_pose, const std::vector<Detection>& detections);

  // Confirmed tracks only, ordered by id.
  std::vector<Track> Tracks() const;
  // Every track, tentative ones included.
  const std::vector<Track>& AllTracks() const { return tracks_; }
  // A confirmed track by id, or nullptr.
  const Track* Find(int id) const;
  void Clear() { tracks_.clear(); }

  const TrackerOptions& options() const { return options_; }

 private:
  void PredictTrack(Track& t, double stamp) const;

  TrackerOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
};

}  // namespace semnav::people
