#include "semnav/core/control/collision_check.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace semnav {

Status CollisionCheckOptions::Validate() const {
  auto bad = [](const char* m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (!(std::isfinite(robot_radius) && robot_radius > 0)) return bad("robot_radius must be > 0");
  if (!(std::isfinite(margin) && margin >= 0)) return bad("margin must be >= 0");
  if (!(std::isfinite(reaction_time) && reaction_time >= 0))
    return bad("reaction_time must be >= 0");
  if (!(std::isfinite(step) && step > 0 && step <= 0.1)) return bad("step must be in (0, 0.1] m");
  if (!(std::isfinite(person_radius) && person_radius >= 0))
    return bad("person_radius must be >= 0");
  if (!(std::isfinite(person_predict_min_speed) && person_predict_min_speed >= 0))
    return bad("person_predict_min_speed must be >= 0");
  if (!(std::isfinite(person_lag_time) && person_lag_time >= 0))
    return bad("person_lag_time must be >= 0");
  return OkStatus();
}

void AppendPersonOutline(const Eigen::Vector2d& centre, const CollisionCheckOptions& options,
                         std::vector<Eigen::Vector2d>* out) {
  if (!centre.allFinite()) return;
  constexpr int kPoints = 16;  // sagitta 0.25 m * (1 - cos(pi / 16)) = 5 mm
  for (int k = 0; k < kPoints; ++k) {
    const double a = 2.0 * M_PI * k / kPoints;
    out->push_back(centre + options.person_radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
}

double StoppingLength(const Twist2& command, const UnicycleLimits& limits,
                      const CollisionCheckOptions& options) {
  const double v = std::abs(command.linear);
  return v * options.reaction_time + 0.5 * v * v / limits.max_linear_accel;
}

namespace {

constexpr double kSimDt = 0.005;  // s, forward-simulation step of the base

// The base's centre (base frame now) every `step` of travel, and its path length, from rest pose
// and velocity `current`: towards `command` for reaction_time, then braked to rest.
struct BasePath {
  std::vector<Eigen::Vector2d> centres;  // the last one is where it comes to rest
  std::vector<double> lengths;           // path length (m) at each centre
  double length = 0.0;
};

BasePath SimulateBase(const Twist2& command, const Twist2& current, const UnicycleLimits& limits,
                      const CollisionCheckOptions& options) {
  BasePath path;
  Twist2 vel = current;
  Pose2 pose{0.0, 0.0, 0.0};
  double sampled = 0.0;
  // Bounded: braking from any velocity within the limits takes max/accel seconds per component.
  const double t_max =
      options.reaction_time +
      std::max(std::abs(current.linear), std::abs(command.linear)) / limits.max_linear_accel +
      std::max(std::abs(current.angular), std::abs(command.angular)) / limits.max_angular_accel +
      1.0;
  for (double t = 0.0; t < t_max; t += kSimDt) {
    const bool reacting = t < options.reaction_time;
    if (!reacting && vel.linear == 0.0 && vel.angular == 0.0) break;
    vel = StepVelocity(vel, reacting ? command : Twist2{}, kSimDt, limits);
    pose = IntegrateUnicycle(pose, vel, kSimDt);
    path.length += std::abs(vel.linear) * kSimDt;
    if (path.length - sampled >= options.step) {
      path.centres.emplace_back(pose.x, pose.y);
      path.lengths.push_back(path.length);
      sampled = path.length;
    }
  }
  if (path.length > sampled) {
    path.centres.emplace_back(pose.x, pose.y);
    path.lengths.push_back(path.length);
  }
  return path;
}

// Path length up to the first footprint position that comes too close (infinity: none). A
// position is a hit when it comes closer to the nearest return than the grown footprint allows,
// or -- already inside the margin -- closer than the robot is now: the clearance may not shrink,
// but the robot may move along a wall or a body inside the margin (a per-point "closer to any
// return" rule refuses that: the returns ahead along a wall or a body outline always come closer;
// measured, it held a go_to beside the user for good). The same rule as DWA's (control/dwa.cpp),
// so the planner and the gate agree at the margin. Returns already inside the bare footprint (a
// person's predicted outline, a track that jumped) do not lower that limit for the others: the
// robot may move away from them but not towards any other return closer than its bare footprint.
// Measured: with the limit taken from a predicted outline close to the centre, the base could
// drive into a walker standing beside it.
double FreeLength(const BasePath& path, const std::vector<Eigen::Vector2d>& near, double limit,
                  const CollisionCheckOptions& options) {
  double previous = 0.0;
  for (size_t k = 0; k < path.centres.size(); ++k) {
    const Eigen::Vector2d& centre = path.centres[k];
    for (const auto& p : near) {
      const double now = p.norm(), then = (p - centre).norm();
      if (now < options.robot_radius ? then < now - 1e-9 : then < limit) return previous;
    }
    previous = path.lengths[k];
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace

CollisionVerdict CheckCommand(const Twist2& command, const Twist2& current,
                              const std::vector<Eigen::Vector2d>& obstacles,
                              const UnicycleLimits& limits, const CollisionCheckOptions& options) {
  CollisionVerdict out;
  const double r = options.robot_radius + options.margin;
  for (const auto& p : obstacles)
    if (p.allFinite()) out.clearance = std::min(out.clearance, p.norm() - options.robot_radius);
  if (!std::isfinite(command.linear) || !std::isfinite(command.angular) ||
      !std::isfinite(current.linear) || !std::isfinite(current.angular))
    return out;
  const BasePath full = SimulateBase(command, current, limits, options);
  out.stopping_length = full.length;
  if (!(full.length > 0)) return out;  // at rest, in place: the footprint stays put

  // The obstacle points a stopping path can reach (braking at once is the shortest, the unscaled
  // command's the longest of the scaled ones; reacting to a slower command never goes further).
  const double reach =
      std::max(full.length, StoppingLength(current, limits, options)) + options.step + r;
  std::vector<Eigen::Vector2d> near;
  for (const auto& p : obstacles)
    if (p.allFinite() && p.norm() <= reach) near.push_back(p);
  if (near.empty()) return out;
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& p : near) nearest = std::min(nearest, p.norm());
  const double limit = std::min(r, std::max(nearest, options.robot_radius)) - 1e-9;

  out.free_length = FreeLength(full, near, limit, options);
  if (!std::isfinite(out.free_length)) return out;
  auto free_length = [&](double s) {
    const Twist2 scaled{s * command.linear, s * command.angular};
    return FreeLength(SimulateBase(scaled, current, limits, options), near, limit, options);
  };
  auto free = [&](double s) { return !std::isfinite(free_length(s)); };
  // The largest free scale, by bisection (1 % of the command's speed).
  out.braking_free_length = free_length(0.0);
  if (std::isfinite(out.braking_free_length)) {
    out.scale = 0.0;
    return out;
  }
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 7; ++i) {
    const double mid = 0.5 * (lo + hi);
    (free(mid) ? lo : hi) = mid;
  }
  out.scale = lo;
  return out;
}

CollisionVerdict CheckCommand(const Twist2& command, const std::vector<Eigen::Vector2d>& obstacles,
                              const UnicycleLimits& limits, const CollisionCheckOptions& options) {
  return CheckCommand(command, command, obstacles, limits, options);
}

}  // namespace semnav
