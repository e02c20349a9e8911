// People as the robot perceives them: detections from the laser detectors and the Kalman tracks
// built from them (paper §4.1). Shared by people/, follow/, nav/, behaviours/.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace semnav::people {

// One detected person (a leg pair or a torso) in the robot base frame at `stamp`.
struct Detection {
  enum class Source { kLegs, kTorso };
  double stamp = 0.0;                          // s
  Source source = Source::kLegs;
  Eigen::Vector2d position{0.0, 0.0};          // m, base frame
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity() * 0.01;  // m^2, base frame
  double score = 0.0;                          // detector distance score (lower = more person-like)
};

// A tracked person: constant-velocity Kalman state in the map frame.
struct Track {
  int id = 0;                                  // stable for the life of the track
  Eigen::Vector4d state{0, 0, 0, 0};           // x, y (m), vx, vy (m/s), map frame
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
  double last_update = 0.0;                    // s, last detection associated
  double stamp = 0.0;                          // s, time the state refers to
  double first_seen = 0.0;                     // s, first detection (track creation)
  int hits = 0;                                // detections associated so far
  bool confirmed = false;                      // born (enough repeated detections)
  double heading = 0.0;                        // rad, map frame: direction of motion, held
                                               // while the person stands (tracker-maintained)

  Eigen::Vector2d position() const { return state.head<2>(); }
  Eigen::Vector2d velocity() const { return state.tail<2>(); }
  // Constant-velocity prediction `dt` seconds ahead (no covariance).
  Eigen::Vector2d PredictPosition(double dt) const { return position() + dt * velocity(); }
};

}  // namespace semnav::people
