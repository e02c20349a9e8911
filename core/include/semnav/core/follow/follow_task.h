// The "follow" task: follows one tracked person with the PersonFollower planner (paper §4.1).
// Target: the given track id, or the confirmed track nearest in front of the robot at Start().
// When the target's track disappears, the task stops and waits up to `lost_timeout` for a track to
// reappear near where the person was predicted to be (re-initialized tracking) and adopts it --
// one moving as the person did (not someone passing them the other way), and only when no other
// track is about as likely; otherwise it aborts with reason "target lost". A seen target far
// behind the robot is faced by turning in place first (turn_around_*).
// Context-aware (paper §6.2, on by default): the ContextMachine (context_behaviors.h) watches the
// semantic context every tick; during an event's Approach the task drives to the approach pose
// with the navigation stack (GoToTask: human-aware A* + social forces + DWA), during Execution it
// holds the pose facing the group (labeling stop) or the door (door passing), and after Release
// plain following resumes. A door passing's Approach and Execution go on while the target is not
// tracked (the robot drives away from the user holding the door; ContextMachine::ContinuesUnseen,
// up to context.door.unseen_wait): the user counts as standing where last seen, and is adopted
// again by the re-acquisition rules when they come through. Each phase change is a TaskNotice (kind
// "phase"); the feedback carries strings behavior / phase, the approach goal (path
// "approach_goal"), the navigation path
// ("approach_path") and the sampled approach poses with their scores (scored_poses).
#pragma once

#include <optional>
#include <string>

#include "semnav/core/follow/context_behaviors.h"
#include "semnav/core/follow/follower.h"
#include "semnav/core/nav/go_to_task.h"
#include "semnav/core/tasks/task.h"

namespace semnav::follow {

struct FollowTaskOptions {
  std::optional<int> target_id;  // track to follow; default: nearest confirmed track in front
  // s, target absent this long -> abort "target lost". Room for the search (see search_after):
  // turning and driving through a doorway to see the user again takes ~4 s, after the tracker
  // has coasted the track for 2 s.
  double lost_timeout = 6.0;
  double start_max_distance = 4.0;  // m, farthest a default target may be at Start()
  double start_half_angle = 1.4;    // rad, default target within +-this of the robot heading
  // Re-acquisition (the tracker re-initializes a person it lost, e.g. behind a door frame or when
  // its detections went to another track): a freshly detected track within reacquire_radius +
  // search_speed * (time since the target's last detection), at most max_reacquire_radius, of
  // where the target was last detected becomes the target -- when the target's track is gone,
  // and already while it coasts undetected for coast_switch_age: in a doorway the user's
  // detections can go to a track born on the door frame while the user's own track coasts on
  // into the wall.
  double reacquire_radius = 1.0;      // m
  double search_speed = 1.3;          // m/s, how fast the person may have walked on unseen
  double max_reacquire_radius = 2.5;  // m
  // m, the cap for a track born after the target's last detection (the tracker re-initialized on
  // someone who came into view) that lies ahead of where the target was last detected, in its
  // walking direction: the person walked on unseen (e.g. through a door, out of the laser's
  // sight behind the frame, tracked again a few seconds later farther on than
  // max_reacquire_radius).
  double max_newcomer_radius = 4.0;
  double coast_switch_age = 0.4;  // s without a detection before another track may take over
  // A candidate must agree with the lost target's motion: when the target was walking at its
  // last detection (faster than reacquire_walking_speed) and the candidate walks too, the
  // candidate's direction must lie within reacquire_max_turn of the target's then. Someone who
  // passes the user head-on walks the other way (~pi); a user turning into a door turns ~pi/2.
  // Slower, the target may have been stopping to turn round (the corridor tour's far end: the
  // track's last estimate 0.4 m/s onward, the user walking back at 1 m/s a moment later).
  double reacquire_walking_speed = 0.6;  // m/s
  double reacquire_max_turn = 2.0;       // rad, in [0, pi]
  // The nearest candidate is adopted only when every other one that passes lies at least this
  // much farther from where the target was last detected; otherwise the choice is ambiguous and
  // re-acquisition waits (the robot searches) until it is not.
  double reacquire_ambiguity_margin = 0.3;  // m
  double fresh_age = 0.15;                  // s, a track detected this recently is "seen now"
  // A track's constant-velocity prediction is trusted this long past its last detection; the
  // planner then aims at that point with the person standing (for the target: the robot goes to
  // look where the person was last seen instead of stopping or chasing an extrapolation through a
  // wall; for others: a coasting phantom does not sweep the corridor as a moving obstacle).
  double coast_predict_max = 0.5;  // s
  // s, time constant of the low-pass on the target's speed that the planner's goal predicts the
  // person with (0 = the tracker's raw estimate; the direction stays the tracker's, from its last
  // estimate faster than follower.standing_speed: a standing person's is noise). The leg
  // tracker's speed swings with the gait (measured: by up to a fifth at the stride period for a
  // steady walker), and the planner would follow every swing; the walking speed, not the leg's,
  // is what the person will do next. Only the speed: low-passing the whole velocity lags a turn
  // into a door (the robot drives on past it).
  double velocity_smoothing = 0.5;
  // A track whose position is this close to an occupied cell of the static map is structure the
  // leg detector mistook for legs (a door frame's wall end, seen edge-on): not a person to yield
  // to or to re-acquire (its scan points stay obstacles).
  double structure_radius = 0.12;  // m
  // Search: once the target is unseen this long (track coasting or gone), the robot drives with
  // the navigation stack (`approach`: A* + DWA) to where the person was last seen, until a track
  // sees them again. The tree search alone cannot: its 1.8 s horizon and the goal behind the
  // person leave no gradient around a wall (it stands still beside a door the user has just gone
  // through).
  double search_after = 0.6;  // s
  // Detour: when the robot has stood (slower than detour_stall_speed for detour_stall_time)
  // while the target is seen but the straight line to them crosses the static map (a table, a
  // wall corner) and they are farther than detour_distance, it drives round with the navigation
  // stack towards where they are (replanned when they moved detour_replan from that goal) until
  // the line is clear; then the tree search follows again. Its 1.8 s horizon finds no way round
  // a table (e.g. a user walking round the table the robot stopped at). Only once stalled: the
  // tree search turns into doors better than the navigation stack does (a detour at once behind
  // a user just through a door can park the robot beside the frame).
  double detour_distance = 1.6;     // m
  double detour_replan = 0.8;       // m
  double detour_stall_speed = 0.1;  // m/s
  double detour_stall_time = 1.0;   // s
  FollowerOptions follower;
  bool context_aware = true;  // run the context behaviours (API: "context_aware")
  ContextOptions context;
  nav::GoToTaskOptions approach;  // the navigation stack driving to approach poses
  double face_gain = 1.5;         // 1/s, in-place turn rate per rad of heading error (Execution)
  double face_tolerance = 0.15;   // rad, heading error left alone during Execution
  // Turn-around: a seen target farther than turn_around_distance at a bearing beyond
  // turn_around_angle (behind the robot, e.g. after it braked for someone while the user walked
  // back past it) is faced by turning in place, until the bearing is within turn_around_done;
  // then the tree search follows again. Its 1.8 s horizon cannot see a half turn pay off: every
  // slice it prefers backing towards the person at the reverse speed limit (0.3 m/s), without
  // end, to turning away from them first. Not while another person is within
  // turn_around_clearance of the robot: the tree search yields to them (backs off, turns away),
  // which an in-place turn would not.
  double turn_around_distance = 2.0;   // m
  double turn_around_clearance = 1.5;  // m
  double turn_around_angle = 2.0;      // rad, in (turn_around_done, pi]
  double turn_around_done = 0.6;       // rad, in [face_tolerance, turn_around_angle)

  Status Validate() const;
};

class FollowTask : public tasks::Task {
 public:
  // `options` must be valid (see Create).
  explicit FollowTask(const FollowTaskOptions& options = {});
  static Result<std::unique_ptr<FollowTask>> Create(const FollowTaskOptions& options);

  std::string type() const override { return "follow"; }
  // kFailedPrecondition when no person to follow is tracked (or the given id is not).
  Status Start(const tasks::TickContext& ctx) override;
  tasks::TaskStep Tick(const tasks::TickContext& ctx) override;
  tasks::TaskFeedback Feedback() const override { return feedback_; }
  void OnCancel() override;

  int target_id() const { return target_id_; }
  int reacquisitions() const { return reacquisitions_; }  // times the target track was replaced
  const FollowPlan& last_plan() const { return plan_; }
  const ContextMachine& context() const { return context_; }

 private:
  const people::Track* FindTarget(const tasks::TickContext& ctx) const;
  // A freshly detected track (not `last`) where `last` was last detected and moving as it did,
  // or null (none, or no unambiguous one).
  const people::Track* Reacquire(const tasks::TickContext& ctx, const people::Track& last) const;
  bool OnStructure(const tasks::TickContext& ctx, const Eigen::Vector2d& p) const;
  // `t` as the planner should predict it at `stamp` (coasting limited to coast_predict_max).
  people::Track Coasted(const people::Track& t, double stamp) const;
  // Plans toward `target` and fills step/feedback; `searching` when the track is gone.
  void PlanFollow(const tasks::TickContext& ctx, const people::Track& target, bool searching,
                  tasks::TaskStep* step);
  // A navigation-stack drive to `p` (orientation free), or null (no map, no path).
  std::unique_ptr<nav::GoToTask> StartDrive(const tasks::TickContext& ctx, const Eigen::Vector2d& p,
                                            const std::string& description) const;
  // Ticks `drive`: its command and path into step / feedback; false (and reset) once it ended.
  bool TickDrive(const tasks::TickContext& ctx, std::unique_ptr<nav::GoToTask>* drive,
                 tasks::TaskStep* step);
  // Drives toward where `target` was last detected with the navigation stack; false when it
  // cannot (no map, unreachable, arrived): the caller plans with the follower instead.
  bool Search(const tasks::TickContext& ctx, const people::Track& target, tasks::TaskStep* step);
  // The detour (see FollowTaskOptions::detour_distance); false when not needed or impossible.
  bool Detour(const tasks::TickContext& ctx, const people::Track& target, tasks::TaskStep* step);
  // The turn-around (see FollowTaskOptions::turn_around_distance); false when not needed.
  bool TurnAround(const tasks::TickContext& ctx, const people::Track& target,
                  tasks::TaskStep* step);
  // An in-place turn of the robot at `r` towards `look` (face_gain, face_tolerance).
  Twist2 FaceCommand(const Pose2& r, const Eigen::Vector2d& look) const;
  // Runs the context machine; returns the command when a behaviour drives the robot.
  std::optional<Twist2> RunContext(const tasks::TickContext& ctx, const people::Track& target);
  // The target's track now (FindTarget, else a reacquired one); null when there is none.
  const people::Track* CurrentTarget(const tasks::TickContext& ctx);
  // A tick without a target track: the door passing goes on, else the search (or abort after
  // lost_timeout).
  void TickUnseen(const tasks::TickContext& ctx, tasks::TaskStep* step);
  // A door passing that goes on while the user is `missing` (s); true when it drives.
  bool TickDoorUnseen(const tasks::TickContext& ctx, double missing, tasks::TaskStep* step);
  // The context behaviours with the target seen; true when a behaviour drives the robot.
  bool TickBehaviour(const tasks::TickContext& ctx, const people::Track& target,
                     tasks::TaskStep* step);
  void DrainTransitions(tasks::TaskStep* step);
  void UpdateContextFeedback();

  FollowTaskOptions options_;
  PersonFollower follower_;
  int target_id_ = -1;
  people::Track last_target_;             // last seen state of the target
  double last_seen_ = 0.0;                // s
  double heading_ = 0.0;                  // rad, person heading kept while they stand
  double walk_speed_ = 0.0;               // m/s, low-passed target speed (velocity_smoothing)
  Eigen::Vector2d walk_direction_{1, 0};  // the target's last walking direction (unit)
  double walk_stamp_ = -1.0;              // s, last update of walk_speed_ (< 0: none yet)
  int reacquisitions_ = 0;
  FollowPlan plan_;
  tasks::TaskFeedback feedback_;
  ContextMachine context_;
  std::unique_ptr<nav::GoToTask> approach_;  // set while driving to an approach pose
  std::unique_ptr<nav::GoToTask> search_;    // set while driving to where the target was seen
  std::unique_ptr<nav::GoToTask> detour_;    // set while driving round to a seen target
  Eigen::Vector2d detour_goal_{0, 0};        // m, where detour_ drives to
  double slow_since_ = -1.0;                 // s, the robot slower than detour_stall_speed since
  bool search_failed_ = false;               // the search goal was unreachable / reached
  bool turning_around_ = false;              // turning in place to a target behind the robot
  std::string lost_during_;                  // behaviour + phase the target was lost in
};

}  // namespace semnav::follow
