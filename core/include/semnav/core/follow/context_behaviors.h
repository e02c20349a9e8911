// Context-aware person following (paper §6.2, Tables 3 and 4): a state machine of four phases on
// top of plain following --
//   Signal:    the robot detects an event from perceptual cues and the semantic map;
//   Approach:  it drives (navigation stack) to a pose better suited to the task;
//   Execution: the robot and/or the user execute the task while the robot holds its pose;
//   Release:   the end of the event is detected and plain following resumes.
// Two behaviours use it:
//  * Labeling stop (§6.2.1, Table 3). Signal: the user is within `threshold` of the floor hull of
//    an unlabeled landmark, nearly still, and roughly facing it. Approach: positions are sampled
//    in the p-space of the group {user, landmark centroid} -- a circle containing both -- and
//    scored Score(p) = 1 - Cost_vis(p) - Cost_obs(p), Cost_vis = (d(p,LM) - d(p,usr)) / d(usr,LM),
//    Cost_obs = max(local, global normalized costmap cost at p); the highest non-negative score
//    wins and the robot faces the centre of the group. Execution: the user points and labels.
//    Release: the user is farther than `threshold` from the hull.
//  * Door passing (§6.2.2, Table 4). Doors come from door signs (floor projection of the sign
//    centroid). Signal: the user is within `threshold` of a door, nearly still, and points toward
//    the passage (through the wall). Approach: goals are sampled on the other side of the door
//    along the pointing ray; a collision-free one with the least obstacle cost that does not
//    block the doorway is chosen (the robot stops keeping its following distance). Execution: the
//    robot waits at the goal until the user has passed the door; Release: the user is farther
//    than `threshold` from the door.
// Losing the target's track ends the event with a "tracking lost" transition (the task tells the
// user, so following can be restarted) -- except in a door passing's Approach and Execution,
// where the robot "does not aim to keep fixed distance to the user anymore" (§6.2.2): it goes on
// to its goal beyond the door and waits there, facing the door, for up to `door.unseen_wait`
// for the user to come through and be tracked again (ContinuesUnseen()).
//
// Pure: the caller (FollowTask) passes stamps, the user's track, the semantic context, the laser
// scan and the static map, drives the approach goal with the navigation stack and reports
// arrival / failure back.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/people/track.h"
#include "semnav/core/status.h"
#include "semnav/core/tasks/semantic_context.h"
#include "semnav/core/types.h"

namespace semnav::follow {

enum class ContextPhase { kFollowing, kSignal, kApproach, kExecution, kRelease };
const char* ContextPhaseName(ContextPhase p);  // "following", "signal", "approach", ...

enum class ContextBehavior { kNone, kLabelingStop, kDoorPassing };
const char* ContextBehaviorName(ContextBehavior b);  // "none", "labeling_stop", "door_passing"

// The normalized obstacle cost the paper reads from the local (laser) and global (static map)
// costmaps: the ROS costmap_2d inflation model with its default parameters. 1 at or inside the
// robot's inscribed radius of an obstacle (collision), exp(-cost_scaling * (d - robot_radius))
// * (252/253) up to inflation_radius, 0 beyond.
struct ObstacleCostOptions {
  double robot_radius = 0.3;       // m, inscribed radius
  double inflation_radius = 0.55;  // m (costmap_2d default)
  double cost_scaling = 10.0;      // 1/m (costmap_2d default cost_scaling_factor)
  double scan_range = 6.0;         // m, laser returns farther than this are not in the local map

  Status Validate() const;
};

// True when no occupied cell of `map` lies on the segment a-b (no map: true).
bool LineOfSight(const OccupancyGrid* map, const Eigen::Vector2d& a, const Eigen::Vector2d& b);

struct LabelingStopOptions {
  bool enabled = true;
  // Table 3's threshold on dist(user, convex hull(landmark)) for Signal and Release; the paper
  // gives no value. 1 m: a user labeling a table stands within arm's reach of it.
  double threshold = 1.0;             // m
  double still_speed = 0.15;          // m/s, "speed(user) ~ 0"
  double still_time = 0.5;            // s the user must stay below still_speed
  double facing_half_angle = 1.0472;  // rad (60 deg), "person roughly facing landmark": the
                                      // user's heading within this of the nearest hull point
  // Vertical landmarks (walls) trigger too. Off: in a corridor every stop is within 1 m of an
  // unlabeled wall, so following would keep breaking off.
  bool walls = false;
  // Horizontal landmarks lower than this are the floor (a plane the camera maps like any other),
  // not a surface to label: the user always stands on it, so without this every stop signalled.
  double min_surface_height = 0.2;  // m
  // p-space: circle centred between the user and the landmark centroid, radius half their
  // distance plus this margin (so both lie inside it).
  double p_space_margin = 0.6;     // m
  int radial_samples = 6;          // rings, linearly spaced in (0, radius]
  int angular_samples = 24;        // samples per ring
  double min_user_distance = 0.8;  // m, samples closer to the user are dropped (personal space)
  // Samples from which the user and the landmark centroid are more than this apart (angle at
  // the sample) are dropped: facing the group centre, both must fit in the camera's field of
  // view (58 deg; 50 leaves the arm and the table's extent room). 0 = off (the paper's sampler).
  // Measured: without it the best-scoring pose can stand beside the user with user and table too
  // far apart for both to stay in view, and the skeleton tracker loses the user.
  double max_group_angle = 0.87;  // rad (50 deg)
  // Execution: a user who steps this far from where they stood when the approach pose was
  // chosen, and stands still again near the landmark, gets a new approach pose (Approach again):
  // the pose was good for where they were (a user who steps along the table to point at its
  // middle can end up too close for the camera to see them from head to hand). 0 = off.
  double reapproach_distance = 0.5;  // m

  Status Validate() const;
};

struct DoorPassingOptions {
  bool enabled = true;
  // Table 4's dist(user, door) threshold (door = sign on the floor; the paper gives no value).
  // 2 m: office signs hang 0.8 m beside the opening's centre, so a user waiting on the far side
  // of the opening stands ~1.7 m from the sign.
  double threshold = 2.0;               // m
  double still_speed = 0.15;            // m/s
  double still_time = 0.5;              // s
  double pointing_max_age = 2.0;        // s, a gesture older than this does not signal
  double pointing_user_radius = 0.8;    // m, the gesture's hand within this of the user
  double pointing_half_angle = 1.0472;  // rad (60 deg), ray (floor) to the wall normal through
                                        // the passage
  // Door size assumption (paper §6.2.2): the opening lies within this of the sign along the
  // wall and is at least min_door_width wide (found as a free run in the metric map).
  double max_door_offset = 1.6;     // m
  double min_door_width = 0.6;      // m
  double default_door_width = 0.9;  // m, assumed when no map is given
  // Goal samples: along the pointing ray from the opening, lateral offsets across it.
  double min_along = 1.0, max_along = 3.0, along_step = 0.25;  // m
  double max_lateral = 2.0, lateral_step = 0.4;                // m
  // "Not blocking the doorway": the robot's footprint stays `passage_clearance` clear of the
  // passage strip (the opening's width, from the wall to `passage_depth` beyond it).
  double passage_depth = 1.5;      // m
  double passage_clearance = 0.5;  // m
  double passed_margin = 0.3;      // m beyond the wall (robot's side) = the user has passed
  // The goal must see the user through the opening (static map free along the line): behind
  // the wall the laser loses the user's track and following ends (measured in the office).
  bool require_line_of_sight = true;
  // s, how long the robot goes on with Approach and Execution while the user is not tracked:
  // it drives away from the user holding the door and may turn its laser from them on the way
  // (the goal lies beyond the door along the pointing ray); it waits at the goal facing the door
  // for them to come through. The path to the goal can turn the robot's back on the user and the
  // track dies; ending the event then would send the robot searching back to the wall. 20 s:
  // the user holds a spring door while the robot passes (~8 s) and then walks in. 0 = end the
  // event as soon as the track is lost.
  double unseen_wait = 20.0;  // s

  Status Validate() const;
};

struct ContextOptions {
  LabelingStopOptions labeling;
  DoorPassingOptions door;
  ObstacleCostOptions cost;
  double approach_timeout = 30.0;  // s in Approach without arriving -> Release

  Status Validate() const;
};

// One sampled approach pose with its score (and the parts of the score).
struct ScoredPose {
  Pose2 pose;
  double score = 0.0;
  double cost_vis = 0.0;  // labeling stop only
  double cost_obs = 0.0;
  bool valid = false;  // collision-free and admissible (e.g. not blocking the doorway)
};

struct ContextTransition {
  double stamp = 0.0;
  ContextBehavior behavior = ContextBehavior::kNone;
  ContextPhase from = ContextPhase::kFollowing, to = ContextPhase::kFollowing;
  std::string reason;
};

// What the machine needs each cycle (map frame).
struct ContextInput {
  double stamp = 0.0;
  Pose2 robot_pose;
  people::Track user;         // the followed person (predicted from its stamp to `stamp`)
  double user_heading = 0.0;  // rad, the person's facing (direction of motion, held standing)
  const tasks::SemanticContext* semantic = nullptr;  // may be null: no behaviour can trigger
  const LaserScan* scan = nullptr;                   // local costmap (may be null)
  const OccupancyGrid* map = nullptr;                // global costmap (may be null)
};

// Cost_vis(p) = (d(p, LM) - d(p, usr)) / d(usr, LM), in [-1, 1]; 0 when usr == LM.
double VisibilityCost(const Eigen::Vector2d& p, const Eigen::Vector2d& landmark,
                      const Eigen::Vector2d& user);
// Score(p) = 1 - Cost_vis(p) - Cost_obs(p).
double LabelingScore(const Eigen::Vector2d& p, const Eigen::Vector2d& landmark,
                     const Eigen::Vector2d& user, double cost_obs);
// Distance (m) from `p` to the convex polygon `hull` (0 inside; a point/segment hull works too).
double DistanceToHull(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& hull);

// The normalized obstacle cost at points, from scan returns and occupied map cells.
class ObstacleCost {
 public:
  ObstacleCost(const ObstacleCostOptions& o, const LaserScan* scan, const Pose2& robot,
               const OccupancyGrid* map);
  double Local(const Eigen::Vector2d& p) const;   // laser
  double Global(const Eigen::Vector2d& p) const;  // static map
  double At(const Eigen::Vector2d& p) const { return std::max(Local(p), Global(p)); }
  double CostOfDistance(double d) const;
  const OccupancyGrid* map() const { return map_; }

 private:
  ObstacleCostOptions o_;
  std::vector<Eigen::Vector2d> scan_points_;
  const OccupancyGrid* map_;
};

// A door opening found next to a sign: the centre of the free gap in the wall and its width.
struct DoorOpening {
  Eigen::Vector2d center{0, 0};
  double width = 0.9;
  Eigen::Vector2d along{0, 1};   // unit, the wall direction
  Eigen::Vector2d normal{1, 0};  // unit, the door's wall normal
  bool from_map = false;         // found in the map (else assumed at the ray's crossing)
};

// The four-phase machine with the two behaviours.
class ContextMachine {
 public:
  // `options` must be valid (see ContextOptions::Validate).
  explicit ContextMachine(const ContextOptions& options = {});

  // Advances the phase machine one cycle.
  void Update(const ContextInput& in);
  // The caller's navigation reached the approach goal / gave up.
  void ApproachArrived(double stamp);
  void ApproachFailed(double stamp, const std::string& reason);
  // The followed person's track is lost: an active event ends ("tracking lost").
  void TargetLost(double stamp);
  // True while a door passing is in Approach or Execution (and door.unseen_wait > 0): the event
  // goes on without the user tracked; the caller feeds Update() the user where last seen.
  bool ContinuesUnseen() const;

  ContextPhase phase() const { return phase_; }
  ContextBehavior behavior() const { return behavior_; }
  bool active() const { return phase_ != ContextPhase::kFollowing; }
  // The approach goal (valid from Signal on while an event runs).
  const std::optional<Pose2>& goal() const { return goal_; }
  // The samples scored at the last Signal (kept for the viewer until the next event).
  const std::vector<ScoredPose>& samples() const { return samples_; }
  int target_id() const { return target_id_; }  // landmark / door id of the event, -1 none
  const std::optional<DoorOpening>& door_opening() const { return door_; }
  bool user_passed() const { return user_passed_; }
  // Transitions made since the last TakeTransitions (by Update, Approach*, TargetLost).
  std::vector<ContextTransition> TakeTransitions();
  const ContextOptions& options() const { return options_; }

  // The labeling-stop sampler (exposed for tests): samples of the p-space of {user, landmark}.
  // Samples inside `hull` grown by the robot radius are invalid (the robot cannot stand on it).
  std::vector<ScoredPose> SampleLabelingPoses(const Eigen::Vector2d& user,
                                              const Eigen::Vector2d& landmark,
                                              const std::vector<Eigen::Vector2d>& hull,
                                              const ObstacleCost& cost) const;
  // The door-passing sampler: goals beyond `door` along `ray` (unit, floor), from the user's
  // side `user`.
  std::vector<ScoredPose> SampleDoorPoses(const DoorOpening& door, const Eigen::Vector2d& ray,
                                          const Eigen::Vector2d& user,
                                          const ObstacleCost& cost) const;
  // Finds the opening of `door` in `map` nearest to `near` (on the wall line); nullopt when the
  // map has no free run of min_door_width within max_door_offset of the sign.
  std::optional<DoorOpening> FindOpening(const tasks::ContextDoor& door,
                                         const Eigen::Vector2d& near,
                                         const OccupancyGrid* map) const;

 private:
  void SetPhase(double stamp, ContextPhase to, const std::string& reason);
  bool UserStill(const ContextInput& in);
  bool TrySignalDoor(const ContextInput& in, const ObstacleCost* cost);
  bool TrySignalLabeling(const ContextInput& in, const ObstacleCost* cost);
  // The highest non-negative valid sample (Score(p), paper Table 3), or null.
  static const ScoredPose* BestLabelingPose(const std::vector<ScoredPose>& samples);
  bool ReleaseCondition(const ContextInput& in) const;
  double UserToTarget(const ContextInput& in) const;  // m, to the hull / door; inf if gone
  const tasks::ContextLandmark* FindLandmark(const ContextInput& in, int id) const;
  const tasks::ContextDoor* FindDoor(const ContextInput& in, int id) const;

  ContextOptions options_;
  ContextPhase phase_ = ContextPhase::kFollowing;
  ContextBehavior behavior_ = ContextBehavior::kNone;
  std::optional<Pose2> goal_;
  std::vector<ScoredPose> samples_;
  int target_id_ = -1;
  std::vector<Eigen::Vector2d> target_hull_;  // labeling: the landmark's hull at the signal
  Eigen::Vector2d approach_user_{0, 0};       // labeling: where the user stood for the pose
  std::optional<DoorOpening> door_;
  Eigen::Vector2d door_sign_{0, 0};
  int robot_side_ = 0;  // door: +1 / -1 side of the wall the goal is on
  bool user_passed_ = false;
  double phase_since_ = 0.0;
  std::optional<double> still_since_;
  // Events that found no approach pose are not signalled again until the user leaves them.
  ContextBehavior suppressed_behavior_ = ContextBehavior::kNone;
  int suppressed_id_ = -1;
  double last_pointing_used_ = -1e9;  // stamp of the gesture that signalled the last door event
  std::vector<ContextTransition> transitions_;
};

}  // namespace semnav::follow
