// The last collision check on a velocity command before it leaves for the base (motion safety).
// The base is forward-simulated as it moves: from its velocity now (measured), towards the
// command for reaction_time, then braked to rest -- v and w each ramping at its own acceleration
// limit, as the base does (StepVelocity), so a command that drops faster than the base can brake,
// or that straightens an arc, is checked where the base really goes, not along the command's own
// arc. If the footprint circle grown by `margin` would come closer to an obstacle point than it is
// now on that stopping path, the command is scaled down (v and w together) to the largest factor
// whose stopping path is still free (zero when braking at once is not free either). Inside the
// margin the path is free while the clearance (to the nearest return) does not shrink: moving
// away, or along a wall or a body, passes; coming closer does not (DWA's rule, so planner and gate
// agree at the margin). A return already inside the bare footprint may not come closer, and does
// not lower the limit for the others below the bare footprint (the gate only; DWA keeps the plain
// rule). A base at rest turning in place never moves the circular footprint and always passes.
// Measured: checking the command's own arc from the command's speed let the base (at 0.5 m/s,
// commanded 0.3 m/s and then straight) drive into a person standing beside its path.
// Pure: obstacle points come in the base frame (x forward, y left), from the newest scans.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "semnav/core/motion/unicycle.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav {

struct CollisionCheckOptions {
  double robot_radius = 0.3;  // m, base footprint circle (the world's base, the planners' 0.3 m)
  // m, clearance kept beyond the footprint. Inside the planners' own margins (go_to's DWA:
  // 0.05 m), so the check acts only when the planner's envelope is broken (a person steps in
  // front, a stale or wrong plan), not on every pass by a wall or a person. The planners' view
  // differs from the gate's by a few cm (DWA places the last scan at the current pose, up to
  // 1.75 cm off at 0.7 m/s; its body outlines are polygons in another frame, 5 mm): measured,
  // with 0.05 m here too the gate held a go_to beside a standing user for good.
  double margin = 0.02;
  // s, the command is held this long before braking starts: one 25 ms control period of the
  // robot loop plus one of the base (the command sent now is applied at the next base step).
  double reaction_time = 0.05;
  double step = 0.02;  // m, spacing of the footprint samples along the path (< margin / 2)
  // m, body radius around a tracked person's centre. The ankle-height front laser sees only the
  // legs (<= ~0.16 m from the centre), but shoulders, arms and a swinging stride reach further:
  // measured in the randomized scenario test, a check on leg returns alone let the base touch a
  // person crossing its path (the simulator's person collision radius is 0.25 m). The 0.05 m
  // beyond that is the tracker's error: its constant-velocity model overshoots a person who stops
  // (0.1 m past the stop, coming back) and lags one who crosses (0.08 m at 1.2 m/s); measured,
  // with 0.25 m the randomized scenario test now and then touched a person, with 0.3 m (and the
  // follower's wider clearances) not.
  double person_radius = 0.3;
  // m/s: a tracked person moving faster than this also counts where their velocity takes them
  // while the robot stops. Below it the track's velocity is mostly jitter of a standing person's
  // legs: measured, predicting it too (0.1-0.3 m/s of noise) blocked go_to tasks beside a user
  // standing in the corridor.
  double person_predict_min_speed = 0.3;
  // s: such a walking person also counts this far behind their track along its velocity. The
  // tracker's constant-velocity filter runs on past a person who stops: measured in the
  // randomized scenario test, a walker tracked at 0.69 m/s had stopped 0.06 m behind the track
  // (more than person_radius leaves for it), and the base, turning towards where they stood,
  // came within 1 cm (0 s); 0.1 s kept 4-14 cm there. 0.15 s held the follower back at door 214
  // while a walker crossed until it lost its user (FollowThroughDoors, seed 5).
  double person_lag_time = 0.1;

  Status Validate() const;
};

struct CollisionVerdict {
  double scale = 1.0;  // factor applied to (v, w): 1 unchanged, 0 stopped
  // m, path length along the unscaled command's stopping path that stays free (infinity: all of
  // it).
  double free_length = std::numeric_limits<double>::infinity();
  double stopping_length = 0.0;  // m, the unscaled command's stopping path (reaction + brake)
  // m, path length that stays free when the base brakes at once (a zero command); set when the
  // unscaled command's path is not free (infinity: free, or not needed).
  double braking_free_length = std::numeric_limits<double>::infinity();
  // m, distance from the footprint rim to the nearest obstacle point now (negative: inside).
  double clearance = std::numeric_limits<double>::infinity();
};

// Path length (m) that a base driving `command` steadily needs to come to rest: |v| *
// reaction_time, then braking at max_linear_accel (the rotation brakes at its own limit and does
// not lengthen the path).
double StoppingLength(const Twist2& command, const UnicycleLimits& limits,
                      const CollisionCheckOptions& options);

// Appends the outline of a person's body (person_radius around `centre`, base frame) as points,
// 5 mm from the true circle at most.
void AppendPersonOutline(const Eigen::Vector2d& centre, const CollisionCheckOptions& options,
                         std::vector<Eigen::Vector2d>* out);

// Checks `command` (already within the velocity limits) against `obstacles` (base frame, m) for
// a base moving at `current` now (its measured velocity). Non-finite points are ignored.
CollisionVerdict CheckCommand(const Twist2& command, const Twist2& current,
                              const std::vector<Eigen::Vector2d>& obstacles,
                              const UnicycleLimits& limits, const CollisionCheckOptions& options);
// The same for a base already driving `command` steadily.
CollisionVerdict CheckCommand(const Twist2& command, const std::vector<Eigen::Vector2d>& obstacles,
                              const UnicycleLimits& limits, const CollisionCheckOptions& options);

}  // namespace semnav
