// The "go_to" task: navigation by name (paper §6.1, Fig. 12). The goal pose comes from a semantic
// map landmark (landmark_goal.h) or the user; the human-aware global planner (static A* with
// safety and disturbance costs + Social Force refinement, human_aware_planner.h) plans the path
// with the tracked people; DWA (control/dwa.h) tracks it against the live laser. The task replans
// periodically (people move), and when DWA reports the path blocked it replans with the laser's
// hits as obstacles; stuck, it backs off, or escapes when there is no room behind (turns to the
// heading that gains most clearance and drives clear); it aborts with a reason when it has not
// got closer along the path for `blocked_timeout`.
//
// Feedback: values distance_remaining_m, eta_s, replans, blocked_s; paths "static_path",
// "dynamic_path" (the refined path DWA tracks), "local_trajectory" (DWA's chosen arc) and "goal".
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/control/dwa.h"
#include "semnav/core/nav/human_aware_planner.h"
#include "semnav/core/tasks/task.h"

namespace semnav::nav {

struct GoToGoal {
  Pose2 pose;                     // map frame
  bool orientation_free = false;  // true: arrive with any heading (regions, poses without theta)
  std::string description;        // e.g. "Table (landmark 4, plane_vertex)"
};

// The planners as the go_to task uses them: the paper's planner plus a clearance cost (so paths
// run through the middle of 0.9 m doors), and DWA with a 5 cm safety margin (0.3 m robot + 0.1 m
// left 3 cm in such doors: measured, the robot stalled at the lab door).
HumanAwarePlannerOptions GoToPlannerDefaults();
control::DwaOptions GoToDwaDefaults();

struct GoToTaskOptions {
  HumanAwarePlannerOptions planner = GoToPlannerDefaults();
  control::DwaOptions dwa = GoToDwaDefaults();
  double replan_period = 2.0;         // s, replan with the people's current states; > 0
  double blocked_replan_delay = 0.5;  // s DWA reports blocked before replanning around the laser
                                      // hits; >= 0
  // s without progress -> abort; > 0. Progress: the distance still to go along the path shrinks
  // by stall_distance below its record (a replan around obstacles starts a new record, without
  // counting as progress; the end of a back-off or escape restarts the clock). A tick DWA
  // reports "tracking" does not count as progress: a robot standing still while cycling
  // stall -> replan -> tracking would never time out.
  double blocked_timeout = 15.0;
  double scan_obstacle_range = 4.0;   // m, laser hits within this range become planning
                                      // obstacles on a blocked replan; > 0
  double map_obstacle_range = 1.5;    // m, occupied map cells within this range of the robot are
                                      // passed to DWA as obstacles (tables the ankle laser sees
                                      // only by their legs); >= 0
  // m, tracked people are bodies of this radius for DWA (the laser sees their legs as well);
  // >= 0. The command gate's body (CollisionCheckOptions::person_radius; RobotLoopOptions
  // refuses less): measured, with a smaller body DWA drove past a user standing in the corridor
  // inside the gate's body, and the gate held the robot there; with 0.35 m go_to tasks waited
  // beside the user.
  double person_radius = 0.3;
  double stall_distance = 0.1;  // m the distance to go must shrink within stall_time ...
  double stall_time = 8.0;      // s ... or the robot counts as blocked (e.g. turning in
                                // place or creeping along an obstacle forever); > 0
  // Recovery when blocked (the front laser and DWA cannot move a robot that crept too close to
  // a person or a jamb): back off straight at backoff_speed for up to backoff_distance, if the
  // static map and the tracked people leave that free, then replan. At most max_backoffs times.
  double backoff_delay = 2.0;       // s blocked before backing off; >= 0
  double backoff_speed = 0.15;      // m/s; > 0
  double backoff_distance = 0.3;    // m; > 0
  int max_backoffs = 3;             // >= 0
  // Recovery when blocked and no back-off is free: escape. Of escape_headings headings around
  // the robot, the one whose straight drive of escape_distance stays free (static map, tracked
  // people, the front laser's returns) and ends farthest from every obstacle -- at least
  // escape_min_gain farther than the robot is now -- with the least turn: turn in place to it
  // (a round base turns without sweeping anything), drive out at backoff_speed, replan. At most
  // max_escapes times. For example beside an open door leaf, facing past its tip with a wall
  // behind: DWA's carrot lies beyond the tip, no candidate makes progress, no back-off is free.
  int escape_headings = 16;         // >= 4
  double escape_distance = 0.3;     // m; > 0
  double escape_min_gain = 0.05;    // m; >= 0
  double turn_tolerance = 0.05;     // rad, the turn ends this close to the heading; > 0
  double turn_speed = 0.8;          // rad/s, top angular speed of the turn; > 0
  int max_escapes = 3;              // >= 0
  double blocked_memory = 10.0;     // s after a blocked replan during which periodic replans
                                    // still treat every laser hit (people included) as an
                                    // obstacle (else the next one returns the blocked path:
                                    // measured, the robot oscillated between two paths); >= 0
  double path_search_window = 3.0;  // m along the path searched for the robot's progress; > 0
  double eta_speed = 0.5;           // m/s assumed for the ETA; > 0

  Status Validate() const;
};

class GoToTask : public tasks::Task {
 public:
  // kInvalidArgument: invalid options, null map, non-finite goal.
  static Result<std::unique_ptr<GoToTask>> Create(std::shared_ptr<const OccupancyGrid> map,
                                                  const GoToGoal& goal,
                                                  const GoToTaskOptions& options = {});

  std::string type() const override { return "go_to"; }
  // Plans the first path; kNotFound (the task aborts with the reason) when there is none.
  Status Start(const tasks::TickContext& ctx) override;
  tasks::TaskStep Tick(const tasks::TickContext& ctx) override;
  tasks::TaskFeedback Feedback() const override { return feedback_; }

  const GoToGoal& goal() const { return goal_; }
  const std::optional<HumanAwarePlan>& plan() const { return plan_; }
  int replans() const { return replans_; }
  int backoffs() const { return backoffs_; }
  int escapes() const { return escapes_; }
  // True when the straight line `distance` (m) back from the robot is free of the static map and
  // the tracked people within their margins (robot radius + safety margin; for people plus
  // person_radius), except for points that leave the robot no closer to them than it is:
  // backing away from someone or something it crept up to is the recovery.
  bool RearIsFree(const tasks::TickContext& ctx, double distance) const;
  // The escape heading (rad, map frame; see GoToTaskOptions::escape_headings), if any.
  std::optional<double> EscapeHeading(const tasks::TickContext& ctx) const;

 private:
  GoToTask(HumanAwarePlanner planner, const GoToGoal& goal, const GoToTaskOptions& options);
  // The front laser's returns in the map frame (none without a scan).
  static std::vector<Eigen::Vector2d> ScanHits(const tasks::TickContext& ctx);
  // True when the footprint (+ the DWA margin) driven straight from the robot along `heading`
  // for `distance` stays clear of the static map, the laser returns `hits` (ScanHits) and the
  // tracked people (RearIsFree's rule for people).
  bool StraightIsFree(const tasks::TickContext& ctx, const std::vector<Eigen::Vector2d>& hits,
                      double heading, double distance) const;
  // The static map and the tracked people only (RearIsFree, StraightIsFree).
  bool LineIsFree(const tasks::TickContext& ctx, double heading, double distance) const;
  // The recovery turn to the escape heading: true while it turns (the command is in `step`);
  // at its end it starts the drive out.
  bool TickEscapeTurn(const tasks::TickContext& ctx, tasks::TaskStep* step);
  // The straight drive of a recovery: true while it drives (the command is in `step`); at its
  // end, AfterRecovery.
  bool TickRecoveryDrive(const tasks::TickContext& ctx, tasks::TaskStep* step);
  // DWA's input: the rest of the path, the goal heading, the laser, people and nearby map cells.
  control::DwaInput DwaInputFor(const tasks::TickContext& ctx,
                                const std::vector<Eigen::Vector2d>* remaining) const;
  // Updates the progress records from DWA's output; a stalled robot's output becomes kBlocked.
  void RecordProgress(const tasks::TickContext& ctx, control::DwaOutput* out);
  // A blocked tick: replans, starts a recovery when due; true when the task aborts (`step`).
  bool TickBlocked(const tasks::TickContext& ctx, tasks::TaskStep* step);
  // Replans around everything the laser sees and starts new progress records.
  void ReplanAroundScan(const tasks::TickContext& ctx);
  // Starts the straight drive of a recovery from the robot's pose (drive_).
  void StartDrive(const tasks::TickContext& ctx, double distance, bool forward);
  // Ends a recovery motion: ReplanAroundScan, and restart the clocks.
  void AfterRecovery(const tasks::TickContext& ctx);
  // Plans from the robot with the current people (and the laser hits when `around_scan`).
  Status Replan(const tasks::TickContext& ctx, bool around_scan);
  std::vector<Eigen::Vector2d> RemainingPath(const Pose2& robot);
  void UpdateFeedback(const tasks::TickContext& ctx, const control::DwaOutput* dwa,
                      double remaining);

  HumanAwarePlanner planner_;
  GoToGoal goal_;
  GoToTaskOptions options_;
  control::DwaPlanner dwa_;
  std::optional<HumanAwarePlan> plan_;
  std::size_t progress_ = 0;          // index into plan_->dynamic_path the robot has reached
  double last_plan_stamp_ = 0.0;      // s
  double last_progress_stamp_ = 0.0;  // s, last tick with a progress-making command
  double best_remaining_ = std::numeric_limits<double>::infinity();  // m, see stall_distance
  double stall_stamp_ = 0.0;  // s, when best_remaining_ last improved by stall_distance
  std::optional<double> blocked_since_;
  double around_scan_until_ = -1.0;  // s, see GoToTaskOptions::blocked_memory
  // Back-off recovery state.
  int backoffs_ = 0;
  // Escape recovery state.
  int escapes_ = 0;
  std::optional<double> turn_until_;  // s, set while turning to the escape heading
  double turn_heading_ = 0.0;         // rad, map frame
  // The straight drive of a recovery, set while it runs: back (a back-off) or forward (an
  // escape, after its turn), at backoff_speed.
  struct RecoveryDrive {
    double until = 0.0;             // s, it ends by then at the latest
    Eigen::Vector2d from{0, 0};     // map frame, where it started
    double distance = 0.0;          // m to drive
    bool forward = false;
  };
  std::optional<RecoveryDrive> drive_;
  // Progress record (see blocked_timeout); NaN: start a new record on the next tick.
  double progress_record_ = std::numeric_limits<double>::quiet_NaN();
  int replans_ = 0;
  std::string last_error_;
  tasks::TaskFeedback feedback_;
};

// People as the planner sees them: tracks with their heading (body facing is not observed; the
// direction of motion, held while standing, stands in) and constant-velocity predicted goals.
std::vector<Human> HumansFromTracks(const std::vector<people::Track>& tracks,
                                    double prediction_horizon = 3.0);

}  // namespace semnav::nav
