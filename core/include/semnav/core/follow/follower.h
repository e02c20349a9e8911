// Person following by a time-extended tree search (paper §4.1). A DWA-style planner with time as
// an extra dimension: from the robot configuration q = (x, y, theta, v, omega) it samples velocity
// commands reachable within the acceleration limits, holds each for a time slice, and grows a tree
// of depth D over future slices (unicycle model). The person is projected along the tracker's
// constant-velocity model to every slice. Nodes are scored by a goal function 0 <= g(q, p) <= 1
// with two maxima -- 1 m behind the person, and 1 m behind and 0.8 m to their right -- and pruned
// by collision checks against the laser scan and the occupancy grid (robot radius) and against the
// predicted people at every check point along each slice: the robot keeps a clearance it may not
// move into, and always keeps the distance it needs to brake short of a person who stops dead.
// Contact (robot_radius + contact_margin) is checked with exact distances to
// the obstacle points wherever the 5 cm grid's estimate is within its quantization error of it,
// so the follower and the gate agree at the margin.
// Within a slice the velocity ramps from the parent's to the action's at the acceleration limits
// (as the base does). Depth-limited
// breadth-first search finds the path of maximum (discounted) utility; its first action is sent.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "semnav/core/motion/unicycle.h"
#include "semnav/core/people/track.h"
#include "semnav/core/scan_points.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::follow {

struct FollowerOptions {
  // Velocity / acceleration bounds of sampled actions: the base's own (motion/unicycle.h), so the
  // robot can close the gap on a subject walking at up to 1.0 m/s.
  UnicycleLimits limits = BaseLimits();
  double slice = 0.6;            // s, duration an action is held (one tree level)
  int depth = 3;                 // tree depth (time slices searched): horizon 1.8 s
  int root_linear_samples = 5;   // linear velocities sampled at the root
  int root_angular_samples = 9;  // angular velocities sampled at the root
  int linear_samples = 3;        // ... at deeper levels
  int angular_samples = 5;       // ... at deeper levels
  double discount = 0.9;         // utility = sum_k discount^k * g(q_k, p_k)
  // Goal function (paper: "1 m behind the human" and "1 m behind and 0.8 m to the right").
  double behind_distance = 1.0;    // m
  double right_offset = 0.8;       // m, second maximum to the person's right
  double goal_sigma = 0.45;        // m, spatial width of each maximum (Gaussian)
  double side_goal_weight = 0.95;  // peak value of the side maximum (1 = equal maxima)
  double facing_weight = 0.3;      // share of g that rewards facing the person (0..1)
  double standing_speed = 0.2;     // m/s, below this the person's last heading is kept
  // Collision checking.
  double robot_radius = 0.3;         // m
  double safety_margin = 0.08;       // m, extra clearance to scan points and occupied cells
                                     // (nodes inside it score less)
  // m, beyond robot_radius: the hard limit -- a node closer than this to an obstacle point, and
  // closer than its parent, is a contact. Outside the command gate's margin (0.02 m), so what the
  // follower plans the gate lets through, with room for the 1 cm laser noise both see: measured,
  // with the gate's 0.02 m and exact distances the robot now and then touched a door frame post;
  // with 0.04 m not.
  double contact_margin = 0.04;
  double person_clearance = 0.75;  // m, inside this centre distance to a (predicted) person
                                   // the distance may not shrink, whoever moves: the robot
                                   // yields (backs off, turns away) to an approaching person.
                                   // 0.65 m let it touch a walker who had just stopped at
                                   // 0.5 m centre distance (the track overshoots a stop by
                                   // 0.1 m, moving away)
  // Braking safety: at every check point the robot must be able to stop -- after reacting for
  // `reaction_time` at its current speed, then braking at limits.max_linear_accel -- at least
  // `stop_clearance` (centre distance) short of where the person stops if they brake there as
  // hard as a walker can (`person_decel`; the constant-velocity prediction alone would let the
  // robot tailgate them). Assuming people stop dead (person_decel = infinity) would keep the
  // robot 0.65 + 0.1 v + v^2 / 2 m behind a walker at v (1.25 m at 1.0 m/s, 1.49 m at 1.2 m/s),
  // beyond Table 1's 1.0-1.3 m.
  // m: contact at person 0.25 + robot radius 0.3, plus the gate's allowance for tracker error
  // (CollisionCheckOptions::person_radius 0.3) and margin (0.62 m), so the gate does not brake
  // it first.
  double stop_clearance = 0.65;
  // m, the same for the other people: strangers get more room than the person followed (who
  // expects the robot behind them). Measured: with 0.65 m the follower could touch a walker who
  // had just stopped beside its path.
  double bystander_stop_clearance = 0.75;
  double reaction_time = 0.1;  // s, perception/tracking lag before braking starts
  // m/s^2, the hardest stop assumed of a walking person: one step (~0.5 s) from 1.0-1.3 m/s.
  // Pedestrians need two to three steps at the fastest (gait-termination studies); the
  // simulator's walkers slow at 1.0 m/s^2 (sim PeopleOptions::walk_decel). 0 = stop dead.
  double person_decel = 2.0;
  // m/s^2, the same for the other people; 0: they may stop dead. The target walks ahead and is
  // seen all along; a stranger crosses or passes close by, and the tracker's estimate of one who
  // stops lags (the track walks on for a few tenths of a second, ~0.1 m beyond the stop): with
  // person_decel for them too, the stop that estimate implies lies further away still, and the
  // follower creeps into contact.
  double bystander_decel = 0.0;
  double person_scan_radius = 0.45;  // m, scan points this close to a tracked person are that
                                     // person (checked by prediction, not as static obstacles)
  double window = 8.0;               // m, side of the local obstacle window around the robot
  double cell = 0.05;                // m, resolution of the local obstacle window
  double check_step = 0.15;          // m, max spacing of collision checks along a slice

  Status Validate() const;
};

// What the planner needs for one cycle. All poses in the map frame.
struct FollowInput {
  double stamp = 0.0;  // s, planning time
  Pose2 robot_pose;
  Twist2 robot_velocity;  // current (measured) body velocity
  people::Track target;   // the person to follow (predicted from its stamp)
  // m/s, map frame: the person's walking velocity (the tracker's, low-passed over the gait) that
  // the goal and the heading follow; the collision and braking checks keep the tracker's own
  // estimate (a person who slows down is seen at once). Unset: the target's velocity throughout.
  std::optional<Eigen::Vector2d> target_walk_velocity;
  double target_heading = 0.0;         // rad, person heading to use when standing
  std::vector<people::Track> others;   // other people (dynamic obstacles)
  const LaserScan* scan = nullptr;     // obstacles (may be null)
  const OccupancyGrid* map = nullptr;  // static obstacles (may be null)
};

struct FollowPlan {
  Twist2 command;                 // first action of the best trajectory
  std::vector<Pose2> trajectory;  // robot poses at slice ends, starting with the current pose
  std::vector<Eigen::Vector2d> person_prediction;  // person at each slice end
  double utility = 0.0;
  double person_heading = 0.0;  // rad, heading used for the goal
  bool blocked = false;         // every first action collides: the command is a brake
  bool map_ignored = false;     // the grid disagreed with the current pose and was skipped
  std::int64_t nodes = 0;       // tree nodes generated
};

// The goal function g(q, p) in [0, 1]: robot pose `q`, person position `p` with heading
// `person_heading` (rad).
double GoalValue(const FollowerOptions& o, const Pose2& q, const Eigen::Vector2d& p,
                 double person_heading);

// The person's heading: from velocity when moving faster than `standing_speed`, else `last`.
double PersonHeading(const people::Track& t, double last, double standing_speed);

class PersonFollower {
 public:
  // `options` must be valid (see Create).
  explicit PersonFollower(const FollowerOptions& options = {});
  static Result<PersonFollower> Create(const FollowerOptions& options);

  // One planning cycle. kInvalidArgument for a non-finite pose, velocity or target state.
  Result<FollowPlan> Plan(const FollowInput& input);

  const FollowerOptions& options() const { return options_; }

 private:
  struct Node {
    Pose2 pose;
    Twist2 vel;
    double utility;
    int parent;
    int root_action;
  };
  void BuildObstacles(const FollowInput& in, const std::vector<Eigen::Vector2d>& people_now);
  float ClearanceAt(double x, double y) const;  // m to the nearest obstacle (up to the margin)
  // The clearance the contact rule uses: exact (to the nearest obstacle point) where the grid
  // estimate is within its quantization error of the contact radius, the grid's elsewhere.
  float ContactClearanceAt(double x, double y) const;

  FollowerOptions options_;
  // Local obstacle window (robot-centred): per cell the distance (m) between its centre and the
  // centre of the nearest obstacle point's cell, within robot radius + margin (and at least the
  // contact radius plus the grid's quantization error), else a large value.
  Eigen::Vector2d win_origin_{0, 0};
  int win_n_ = 0;
  std::vector<float> clearance_;
  // The obstacle points (scan returns, occupied cell centres) bucketed per window cell.
  PointBuckets buckets_;
  std::vector<Eigen::Vector2d> scratch_;
  bool last_map_ignored_ = false;
  std::vector<Node> nodes_;
};

}  // namespace semnav::follow
