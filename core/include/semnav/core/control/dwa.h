// Dynamic Window Approach local planner (Fox, Burgard, Thrun 1997, "The dynamic window approach
// to collision avoidance"), the local trajectory planner of Cosgun & Christensen §6.1.2 ("We use
// DWA as the local trajectory planner"; Fig. 12: it follows the static/dynamic path).
//
// Each cycle: (1) the dynamic window -- the (v, w) the acceleration limits reach within
// window_time from the measured velocity, intersected with the velocity limits -- is sampled;
// (2) every candidate is forward-simulated for sim_time, its velocity ramping from the measured
// one to (v, w) at the acceleration limits (as the base does; the forward speed also follows the
// goal-approach profile, so trajectories stop at the goal) and then held; (3) the footprint
// circle (robot_radius + safety_margin) is checked against the scan returns and the extra
// obstacle points along it; (4) Fox et al.'s admissibility keeps only the candidates on which the
// robot can still stop before the first collision: with c the command actually sent (the first
// control period of the ramp), |c| * control_period + c^2 / (2 * max_linear_accel) <= dist, the
// free length of the trajectory, and -- since the robot brakes along the curve it is on, not
// along the candidate's -- the braking trajectory (c for one period, then both velocities ramping
// to zero at the limits) must be collision-free too (a backstop: with the 0.3 m footprint at
// the default limits no test scenario was found where it rejects a candidate Fox's test
// admits); (5) among the admissible candidates that make progress, those that keep out of the
// comfort zone (safety_margin + comfort_margin) over the whole horizon come first, then those
// free of collisions over it (ROS dwa_local_planner rejects the others outright; Fox et al. keep
// them -- they are the last resort here: measured, without this order the robot swung back
// towards the path into a box it was passing), and within a tier the one maximizing
//   heading_weight * heading + clearance_weight * clearance + velocity_weight * velocity
//   + path_weight * path
// is chosen; its first control period is sent. heading (Fox et al.'s target heading):
// 1 - |angle from the trajectory's end heading to the carrot| / pi, the carrot lying `lookahead`
// along the path beyond the end's projection; clearance (Fox et al.'s dist): the free length of
// the candidate's circular arc (curvature w / v) before the footprint enters the comfort zone, over
// clearance_length, clipped to [0, 1] -- speed-independent, so that slowing down never looks
// safer than steering clear (measured: a "smallest clearance along the simulated trajectory"
// term made the robot crawl up to an obstacle beside the path and get stuck); velocity:
// v / max_linear; path (ROS dwa_local_planner's path distance): 1 - distance of the end to the
// path over path_distance_scale, clipped. Terms use fixed scales rather than Fox et al.'s
// normalization over the window (which turns small differences between similar candidates into
// full-range score differences).
//
// Window: Fox et al. take the velocities reachable within the next interval. Taking only one
// 25 ms control period (+-2.5 cm/s, +-0.075 rad/s) makes every candidate almost the current
// command held for sim_time: measured, the robot then creeps around a corner (it cannot "see" a
// turn it could make over the next half second). So candidates span window_time, their
// trajectories carry the acceleration ramp, and the command is the first control period of the
// ramp towards the chosen one -- always reachable by the base within one period.
//
// Around the candidates: the robot rotates in place (braking its linear velocity) when the path
// direction is more than rotate_in_place_angle off its heading; the linear velocity is capped to
// sqrt(2 * goal_decel * distance_to_goal) near the goal; within goal_tolerance of the goal the
// robot brakes and then turns to goal_theta when one is given (and before that, near the goal, it
// turns in place onto a goal it could not turn onto at speed); kGoalReached once it stands
// there. kBlocked when no admissible candidate advances along the path by min_progress or turns
// towards the path direction (the caller replans); the command is then the hardest braking step
// the limits allow.
//
// Pure algorithm: no clocks, threads or I/O; deterministic.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "semnav/core/motion/unicycle.h"
#include "semnav/core/scan_points.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::control {

struct DwaOptions {
  UnicycleLimits limits;  // velocity / acceleration bounds of the base
  // s, the planner's cycle: the command sent is what the acceleration limits reach within one
  // period towards the chosen candidate, so the base reaches every command before the next.
  double control_period = 0.025;
  double window_time = 0.5;    // s, the dynamic window: velocities reachable within this time
                               // (see the header comment for why not one control period)
  double sim_time = 1.5;       // s, forward-simulation horizon of each (v, w) candidate; must
                               // cover stopping from max_linear (Validate checks)
  double sim_dt = 0.05;        // s, simulation step (collision check spacing: 5 cm at 1 m/s)
  int linear_samples = 7;      // samples of the window's linear range (+ 0 when inside)
  int angular_samples = 15;    // samples of the window's angular range (+ 0 when inside)
  double robot_radius = 0.3;   // m, footprint circle
  double safety_margin = 0.1;  // m, extra clearance counted as collision (two 5 cm grid cells)
  // m, beyond safety_margin: trajectories keeping this much more clearance are preferred (first
  // tier) and the clearance term measures free arcs to it. Measured on the closed-loop scenarios
  // with 1-2 cm Gaussian range noise: 0 let the robot pass obstacles right at the hard limit,
  // where the noise made every candidate inadmissible (kBlocked mid-pass); 0.05 passed them all,
  // 0.03, 0.1 and 0.15 failed some.
  double comfort_margin = 0.05;
  double lookahead = 1.0;  // m, carrot distance along the path
  // Objective weights (dimensionless), tuned on closed-loop runs (straight, L-shaped and 1.5 m
  // wide L corridors, door, boxes beside and on the path, U-turn, path behind, off the path):
  // velocity_weight below heading_weight made the robot crawl up to an obstacle beside the path
  // rather than drive around it, a large path_weight pulled it back into the obstacle; with range
  // noise path_weight 0.1 passed all runs, 0.2-0.3 did not; heading, velocity 20 % off failed some.
  double heading_weight = 1.0;       // alignment of the trajectory's end heading with the carrot
  double clearance_weight = 0.5;     // free arc length (Fox et al.'s dist)
  double velocity_weight = 1.5;      // forward speed
  double path_weight = 0.1;          // closeness of the trajectory's end to the path
  double clearance_length = 2.0;     // m, free arc length at which the clearance term saturates
  double path_distance_scale = 0.5;  // m, path distance at which the path term reaches 0
  double rotate_in_place_angle = M_PI / 2;  // rad, rotate in place beyond this heading error
  double goal_decel = 0.5;        // m/s^2, deceleration of the approach profile near the goal
  double min_progress = 0.01;     // m, along-path advance a candidate needs to count as progress
  double grid_resolution = 0.05;  // m, local obstacle distance grid
  double goal_tolerance = 0.1;    // m
  double yaw_tolerance = 0.05;    // rad, used when a goal heading is given
  // rad: within lookahead of the goal, a goal more than this off the heading that the window's
  // fastest speed cannot turn onto (curvature 2 sin(err) / distance at max_angular) is turned to
  // in place; otherwise the robot can circle a goal 0.1-0.15 m away and never arrive. Smaller
  // errors are left to the candidates' arcs.
  double goal_turn_min_angle = 0.5;

  Status Validate() const;
};

struct DwaInput {
  Pose2 pose;                                          // robot, map frame
  Twist2 velocity;                                     // measured body velocity
  const std::vector<Eigen::Vector2d>* path = nullptr;  // map frame, from near the robot to the
                                                       // goal (last point = goal)
  std::optional<double> goal_theta;                    // rad, map frame; none = orientation free
  const LaserScan* scan = nullptr;         // live front scan taken at `pose` (may be null)
  std::vector<Eigen::Vector2d> obstacles;  // extra obstacle points, map frame (e.g. tracked
                                           // people, static map cells near the robot)
};

struct DwaOutput {
  enum class State { kTracking, kGoalReached, kBlocked };
  State state = State::kTracking;
  // The chosen velocity. Zero when reached; when blocked, the hardest braking step towards zero
  // the acceleration limits allow (zero once the base stands).
  Twist2 command;
  std::vector<Pose2> trajectory;  // predicted trajectory of the chosen command, map frame,
                                  // starting at the current pose
  double distance_to_goal = 0.0;  // m, along the remaining path (from the robot's projection)
  int candidates = 0, admissible = 0;
  double score = 0.0;
  bool rotating = false;   // rotate-in-place (path behind, or turning to goal_theta)
  double clearance = 0.0;  // m, distance from the robot centre to the nearest obstacle
                           // point (+inf when none is within the local window)
};

class DwaPlanner {
 public:
  // kInvalidArgument for invalid options.
  static Result<DwaPlanner> Create(const DwaOptions& options);
  // `options` must be valid (see Create).
  explicit DwaPlanner(const DwaOptions& options = {});

  // One control cycle. kInvalidArgument: non-finite pose/velocity, null or empty path, a
  // non-finite path point or goal_theta.
  Result<DwaOutput> Compute(const DwaInput& input);

  const DwaOptions& options() const { return options_; }

 private:
  // Local obstacle field around the robot (reused between cycles): for every cell the distance
  // of its centre to the nearest occupied cell centre, and the obstacle points bucketed per cell
  // for exact distances close to obstacles.
  struct Field {
    Eigen::Vector2d origin{0, 0};          // m, lower-left corner of cell (0, 0)
    double resolution = 0.05;              // m
    int n = 0;                             // cells per side
    std::vector<float> dist;               // m, n*n, row-major
    PointBuckets buckets;                  // the obstacle points, by cell
    std::vector<Eigen::Vector2d> scratch;  // input points of the current cycle

    void Build(const Eigen::Vector2d& centre, double half_size, double resolution);
    // Distance (m) from q to the nearest obstacle point: exact when below `exact_below`,
    // otherwise a value >= exact_below (the grid estimate); +inf outside the field.
    double Distance(const Eigen::Vector2d& q, double exact_below) const;
  };

  DwaOptions options_;
  Field field_;
};

}  // namespace semnav::control
