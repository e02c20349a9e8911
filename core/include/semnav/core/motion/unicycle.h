// Unicycle (differential-drive) base model: exact arc integration and velocity/acceleration
// limits. Used by the simulator's base, by teleop and by every planner that forward-simulates
// the robot (paper §4.1: "We assume a unicycle kinematics model for trajectory sampling").
#pragma once

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav {

struct UnicycleLimits {
  double max_linear = 1.0;         // m/s, forward speed limit
  double min_linear = -0.3;        // m/s, reverse speed limit (<= 0)
  double max_angular = 1.5;        // rad/s, |angular| limit
  double max_linear_accel = 1.0;   // m/s^2, |d linear / dt| limit
  double max_angular_accel = 3.0;  // rad/s^2, |d angular / dt| limit

  Status Validate() const;
};

// The robot base's own limits (what the platform can do, the simulated base's default and the
// command gate's clamp): a 1.2 m/s top speed, "slightly lower than regular walking speed" (paper
// §5.1; people walk 1.3-1.4 m/s). Planners that should drive slower set their own (GoToTask:
// 0.7 m/s). Why 1.2 (not the generic 1.0 above): followed people cruise 0.75-1.0 m/s, some
// faster in bursts; a base capped at 1.0 m/s can only hold the gap on a 1.0 m/s walker, never
// close it, and falls behind Table 1's 1.0-1.3 m. 1.5 m/s overshoots a 180-degree turnaround
// (the robot brakes late at the far wall).
UnicycleLimits BaseLimits();

// Pose after driving `twist` for `dt` seconds from `start` (exact circular arc; straight line
// when angular is ~0).
Pose2 IntegrateUnicycle(const Pose2& start, const Twist2& twist, double dt);

// Clamps `desired` to the velocity limits.
Twist2 ClampVelocity(const Twist2& desired, const UnicycleLimits& limits);

// The velocity reachable from `current` within `dt` seconds towards `desired` (clamped to the
// velocity limits, then rate-limited by the acceleration limits).
Twist2 StepVelocity(const Twist2& current, const Twist2& desired, double dt,
                    const UnicycleLimits& limits);

}  // namespace semnav
