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
  return OkStatus();
}

namespace {
// Braking time (s) with both velocities ramping to zero together.
double BrakingTime(const Twist2& c, const UnicycleLimits& l) {
  return std::max(std::abs(c.linear) / l.max_linear_accel,
                  std::abs(c.angular) / l.max_angular_accel);
}
}  // namespace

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
  return v * options.reaction_time + 0.5 * v * BrakingTime(command, limits);
}

CollisionVerdict CheckCommand(const Twist2& command, const std::vector<Eigen::Vector2d>& obstacles,
                              const UnicycleLimits& limits, const CollisionCheckOptions& options) {
  CollisionVerdict out;
  const double r = options.robot_radius + options.margin;
  for (const auto& p : obstacles)
    if (p.allFinite()) out.clearance = std::min(out.clearance, p.norm() - options.robot_radius);
  const double v = std::abs(command.linear);
  out.stopping_length = StoppingLength(command, limits, options);
  if (!(v > 0) || !std::isfinite(command.angular)) return out;  // in place: footprint stays put

  // The obstacle points the stopping path can reach.
  const double reach = out.stopping_length + options.step + r;
  std::vector<Eigen::Vector2d> near;
  for (const auto& p : obstacles)
    if (p.allFinite() && p.norm() <= reach) near.push_back(p);
  if (near.empty()) return out;

  // A footprint position is a hit when it comes closer to the nearest return than the grown
  // footprint allows, or -- already inside the margin -- closer than the robot is now: the
  // clearance may not shrink, but the robot may move along a wall or a body inside the margin
  // (a per-point "closer to any return" rule refuses that: the returns ahead along a wall or a
  // body outline always come closer; measured, it held a go_to beside the user for good). The
  // same rule as DWA's (control/dwa.cpp), so the planner and the gate agree at the margin.
  // Returns already inside the bare footprint (a person's predicted outline, a track that jumped)
  // do not lower that limit for the others: the robot may move away from them but not towards
  // any other return closer than its bare footprint. Measured: with the limit taken from a
  // predicted outline close to the centre, the base could drive into a walker standing beside it.
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& p : near) nearest = std::min(nearest, p.norm());
  const double limit = std::min(r, std::max(nearest, options.robot_radius)) - 1e-9;

  // Unit-speed motion along the command's arc (backwards for v < 0): arc length = time.
  const Twist2 unit{command.linear > 0 ? 1.0 : -1.0, command.angular / v};
  const Pose2 origin{0.0, 0.0, 0.0};
  const int samples = static_cast<int>(std::ceil(out.stopping_length / options.step));
  double previous = 0.0;
  for (int k = 1; k <= samples; ++k) {
    const double u = std::min(out.stopping_length, k * options.step);
    const Pose2 c = IntegrateUnicycle(origin, unit, u);
    const Eigen::Vector2d centre(c.x, c.y);
    bool hit = false;
    for (const auto& p : near) {
      const double now = p.norm(), then = (p - centre).norm();
      if (now < options.robot_radius ? then < now - 1e-9 : then < limit) {
        hit = true;
        break;
      }
    }
    if (hit) {
      out.free_length = previous;
      break;
    }
    previous = u;
  }
  if (!std::isfinite(out.free_length)) return out;

  // The largest scale s whose stopping path s*v*t_r + s^2*v*t_b/2 fits in free_length.
  const double a = 0.5 * v * BrakingTime(command, limits);
  const double b = v * options.reaction_time;
  double s = 0.0;
  if (a > 0)
    s = (-b + std::sqrt(b * b + 4.0 * a * out.free_length)) / (2.0 * a);
  else if (b > 0)
    s = out.free_length / b;
  out.scale = std::clamp(s, 0.0, 1.0);
  return out;
}

}  // namespace semnav
