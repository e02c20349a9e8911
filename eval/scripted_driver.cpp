#include "eval/scripted_driver.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace semnav::eval {

namespace {
// True if the segment a-b keeps at least `clearance` from every occupied cell.
bool SegmentFree(const OccupancyGrid& g, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                 double clearance) {
  const double len = (b - a).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(len / (0.5 * g.resolution))));
  const int r = static_cast<int>(std::ceil(clearance / g.resolution));
  for (int i = 0; i <= steps; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / steps);
    const Eigen::Vector2i c = g.CellOf(p);
    for (int dr = -r; dr <= r; ++dr) {
      for (int dc = -r; dc <= r; ++dc) {
        const int col = c.x() + dc, row = c.y() + dr;
        if (!g.InBounds(col, row)) return false;
        if ((g.CellCenter(col, row) - p).norm() > clearance) continue;
        if (g.At(col, row) == OccupancyGrid::kOccupied) return false;
      }
    }
  }
  return true;
}
}  // namespace

Result<ScriptedDriver> ScriptedDriver::Create(std::vector<Eigen::Vector2d> loop,
                                              const OccupancyGrid& grid, double robot_radius,
                                              double cruise_speed) {
  if (loop.size() < 2) return MakeError(ErrorCode::kInvalidArgument, "loop needs >= 2 waypoints");
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const auto& a = loop[i];
    const auto& b = loop[(i + 1) % loop.size()];
    if (!SegmentFree(grid, a, b, robot_radius))
      return MakeError(ErrorCode::kFailedPrecondition,
                       "scripted loop segment " + std::to_string(i) + " (" + std::to_string(a.x()) +
                           "," + std::to_string(a.y()) + ") -> (" + std::to_string(b.x()) + "," +
                           std::to_string(b.y()) + ") is not collision-free");
  }
  ScriptedDriver d;
  d.loop_ = std::move(loop);
  d.target_ = 0;
  d.cruise_speed_ = cruise_speed;
  return d;
}

double ScriptedDriver::loop_length() const {
  double len = 0;
  for (std::size_t i = 0; i < loop_.size(); ++i) len += (loop_[(i + 1) % loop_.size()] - loop_[i]).norm();
  return len;
}

Twist2 ScriptedDriver::Command(const Pose2& pose, const Twist2& /*velocity*/, double /*dt*/) {
  const Eigen::Vector2d p(pose.x, pose.y);
  if ((loop_[target_] - p).norm() < 0.25) target_ = (target_ + 1) % loop_.size();
  const Eigen::Vector2d d = loop_[target_] - p;
  const double err = WrapAngle(std::atan2(d.y(), d.x()) - pose.theta);
  Twist2 cmd;
  cmd.angular = std::clamp(2.0 * err, -1.2, 1.2);
  // Turn in place when facing away; slow down near the waypoint.
  cmd.linear = std::abs(err) > 0.6 ? 0.0
                                   : cruise_speed_ * std::cos(err) *
                                         std::clamp(d.norm() / 0.6, 0.3, 1.0);
  return cmd;
}

std::vector<Eigen::Vector2d> SmokeLoop() {
  // In sim/worlds/office.json: from the robot's start, down the corridor past the user (Alice),
  // through door 212 into the meeting room, two laps around the room, and back to the start.
  // Timed so the corridor walker (Dana) is at the far end while the robot uses the corridor.
  const std::vector<Eigen::Vector2d> lap = {{9.8, 3.2}, {9.8, 6.2}, {6.2, 6.2}, {6.2, 3.2}};
  std::vector<Eigen::Vector2d> loop = {{2.0, -0.2}, {8.45, -0.2}, {8.45, 2.8}};
  for (int i = 0; i < 2; ++i) loop.insert(loop.end(), lap.begin(), lap.end());
  loop.push_back({8.45, 2.8});
  loop.push_back({8.45, -0.2});
  return loop;
}

}  // namespace semnav::eval
