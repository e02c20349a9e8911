// A scripted test driver for evaluation runs: steers the simulated base around a closed loop of
// waypoints using the TRUE pose (it plays the role of an operator, not of the robot's autonomy).
#pragma once

#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::eval {

class ScriptedDriver {
 public:
  // Fails if a loop segment passes within `robot_radius` of an occupied cell.
  static Result<ScriptedDriver> Create(std::vector<Eigen::Vector2d> loop, const OccupancyGrid& grid,
                                       double robot_radius, double cruise_speed = 0.6);
  // The velocity command for the current true pose; cycles through the loop forever.
  Twist2 Command(const Pose2& pose, const Twist2& velocity, double dt);
  double cruise_speed() const { return cruise_speed_; }
  double loop_length() const;

 private:
  std::vector<Eigen::Vector2d> loop_;
  std::size_t target_ = 0;
  double cruise_speed_ = 0.6;  // m/s
};

// The smoke experiment's closed loop of waypoints in the default office world (map frame, m).
std::vector<Eigen::Vector2d> SmokeLoop();

}  // namespace semnav::eval
