#include "semnav/core/nav/go_to_task.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "semnav/core/control/collision_check.h"
#include "semnav/core/scan_points.h"

namespace semnav::nav {
namespace {

bool Finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// Returns of a scan within `range` of the robot, map frame.
std::vector<Eigen::Vector2d> ScanPoints(const LaserScan& scan, const Pose2& robot, double range) {
  std::vector<Eigen::Vector2d> all, out;
  AppendScanPoints(scan, robot, &all);
  const Eigen::Vector2d r(robot.x, robot.y);
  for (const auto& p : all)
    if ((p - r).norm() <= range) out.push_back(p);
  return out;
}

bool NearPerson(const Eigen::Vector2d& p, const std::vector<people::Track>* people, double radius) {
  if (!people) return false;
  for (const auto& t : *people)
    if ((t.position() - p).norm() < radius) return true;
  return false;
}

// Each tracked person as the command gate sees them (control/collision_check.h): the position and
// the body outline of person_radius, 5 mm from the circle at most, so DWA never plans into the
// gate's check.
void AppendPeopleBodies(const std::vector<people::Track>& people, double person_radius,
                        std::vector<Eigen::Vector2d>* obstacles) {
  CollisionCheckOptions body;
  body.person_radius = person_radius;
  for (const auto& t : people) {
    obstacles->push_back(t.position());
    if (person_radius > 0) AppendPersonOutline(t.position(), body, obstacles);
  }
}

// The centres of the occupied map cells within `range` of the robot.
void AppendMapObstacles(const OccupancyGrid& map, const Pose2& robot, double range,
                        std::vector<Eigen::Vector2d>* obstacles) {
  const Eigen::Vector2i c = map.CellOf({robot.x, robot.y});
  const int n = static_cast<int>(std::ceil(range / map.resolution));
  const Eigen::Vector2d centre(robot.x, robot.y);
  for (int row = c.y() - n; row <= c.y() + n; ++row) {
    for (int col = c.x() - n; col <= c.x() + n; ++col) {
      if (!map.InBounds(col, row) || map.At(col, row) != OccupancyGrid::kOccupied) continue;
      const Eigen::Vector2d p = map.CellCenter(col, row);
      if ((p - centre).norm() <= range) obstacles->push_back(p);
    }
  }
}

}  // namespace

HumanAwarePlannerOptions GoToPlannerDefaults() {
  HumanAwarePlannerOptions o;
  o.clearance_weight = 1.0;
  o.clearance_distance = 0.5;
  return o;
}

control::DwaOptions GoToDwaDefaults() {
  control::DwaOptions o;
  o.safety_margin = 0.05;
  o.limits.max_linear = 0.7;
  return o;
}

Status GoToTaskOptions::Validate() const {
  if (auto s = planner.Validate(); !s) return s;
  if (auto s = dwa.Validate(); !s) return s;
  auto bad = [](const char* what) { return MakeError(ErrorCode::kInvalidArgument, what); };
  if (!(replan_period > 0)) return bad("replan_period must be > 0");
  if (!(blocked_replan_delay >= 0)) return bad("blocked_replan_delay must be >= 0");
  if (!(blocked_timeout > 0)) return bad("blocked_timeout must be > 0");
  if (!(scan_obstacle_range > 0)) return bad("scan_obstacle_range must be > 0");
  if (!(map_obstacle_range >= 0)) return bad("map_obstacle_range must be >= 0");
  if (!(person_radius >= 0)) return bad("person_radius must be >= 0");
  if (!(path_search_window > 0)) return bad("path_search_window must be > 0");
  if (!(eta_speed > 0)) return bad("eta_speed must be > 0");
  if (!(stall_distance > 0) || !(stall_time > 0))
    return bad("stall_distance and stall_time must be > 0");
  if (!(blocked_memory >= 0)) return bad("blocked_memory must be >= 0");
  if (!(backoff_delay >= 0) || !(backoff_speed > 0) || !(backoff_distance > 0) || max_backoffs < 0)
    return bad("backoff_delay >= 0, backoff_speed > 0, backoff_distance > 0, max_backoffs >= 0");
  if (escape_headings < 4 || !(escape_distance > 0) || !(escape_min_gain >= 0) ||
      !(turn_tolerance > 0) || !(turn_speed > 0) || !std::isfinite(turn_speed) ||
      !std::isfinite(escape_distance) || max_escapes < 0)
    return bad(
        "escape_headings >= 4, escape_distance, turn_tolerance, turn_speed > 0, "
        "escape_min_gain >= 0, max_escapes >= 0");
  return OkStatus();
}

std::vector<Human> HumansFromTracks(const std::vector<people::Track>& tracks,
                                    double prediction_horizon) {
  std::vector<Human> out;
  out.reserve(tracks.size());
  for (const auto& t : tracks) {
    Human h;
    h.id = t.id;
    h.position = t.position();
    h.velocity = t.velocity();
    h.orientation = t.heading;
    h.goal = t.PredictPosition(prediction_horizon);
    out.push_back(h);
  }
  return out;
}

Result<std::unique_ptr<GoToTask>> GoToTask::Create(std::shared_ptr<const OccupancyGrid> map,
                                                   const GoToGoal& goal,
                                                   const GoToTaskOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (!Finite(goal.pose)) return MakeError(ErrorCode::kInvalidArgument, "goal pose is not finite");
  auto planner = HumanAwarePlanner::Create(std::move(map), options.planner);
  if (!planner) return std::unexpected(planner.error());
  return std::unique_ptr<GoToTask>(new GoToTask(std::move(*planner), goal, options));
}

GoToTask::GoToTask(HumanAwarePlanner planner, const GoToGoal& goal, const GoToTaskOptions& options)
    : planner_(std::move(planner)), goal_(goal), options_(options), dwa_(options.dwa) {
  feedback_.paths["goal"] = {goal_.pose};
}

Status GoToTask::Start(const tasks::TickContext& ctx) {
  last_progress_stamp_ = ctx.stamp;
  stall_stamp_ = ctx.stamp;
  if (auto s = Replan(ctx, false); !s) return s;
  UpdateFeedback(ctx, nullptr, plan_->length);
  return OkStatus();
}

Status GoToTask::Replan(const tasks::TickContext& ctx, bool around_scan) {
  last_plan_stamp_ = ctx.stamp;
  const std::vector<Human> people =
      ctx.people ? HumansFromTracks(*ctx.people) : std::vector<Human>{};
  // Laser hits the static map does not explain are obstacles (a cart, a closed door); hits on
  // tracked people are not (people are soft costs) unless the path is blocked.
  std::vector<Eigen::Vector2d> obstacles;
  if (ctx.front_scan) {
    const OccupancyGrid& map = planner_.map();
    for (const auto& p :
         ScanPoints(*ctx.front_scan, ctx.robot_pose, options_.scan_obstacle_range)) {
      const Eigen::Vector2i c = map.CellOf(p);
      if (map.InBounds(c.x(), c.y()) && map.At(c.x(), c.y()) != OccupancyGrid::kFree) continue;
      if (!around_scan && NearPerson(p, ctx.people, options_.person_radius + 0.3)) continue;
      obstacles.push_back(p);
    }
  }
  if (around_scan && ctx.people) {
    // Blocked: the path must leave DWA room around each person's body (its hard limit), or DWA
    // stays blocked on a path that passes the person closer than it may drive (measured: a go_to
    // started beside the user standing in the corridor replanned for good).
    CollisionCheckOptions body;
    body.person_radius = options_.person_radius + options_.dwa.safety_margin;
    for (const auto& t : *ctx.people) AppendPersonOutline(t.position(), body, &obstacles);
  }
  auto plan = planner_.Plan({ctx.robot_pose.x, ctx.robot_pose.y}, {goal_.pose.x, goal_.pose.y},
                            people, obstacles);
  if (!plan) {
    last_error_ = plan.error().message;
    return std::unexpected(plan.error());
  }
  if (plan_) ++replans_;
  plan_ = std::move(*plan);
  progress_ = 0;
  last_error_.clear();
  return OkStatus();
}

std::vector<Eigen::Vector2d> GoToTask::RemainingPath(const Pose2& robot) {
  const auto& path = plan_->dynamic_path;
  const Eigen::Vector2d r(robot.x, robot.y);
  // The closest path point within a window ahead of the last progress (never moves backwards,
  // so a path that passes near itself cannot make the robot skip a loop).
  double best = (path[progress_] - r).norm(), along = 0.0;
  std::size_t best_i = progress_;
  for (std::size_t i = progress_ + 1; i < path.size(); ++i) {
    along += (path[i] - path[i - 1]).norm();
    if (along > options_.path_search_window) break;
    const double d = (path[i] - r).norm();
    if (d < best) best = d, best_i = i;
  }
  progress_ = best_i;
  return {path.begin() + static_cast<std::ptrdiff_t>(progress_), path.end()};
}

tasks::TaskStep GoToTask::Tick(const tasks::TickContext& ctx) {
  tasks::TaskStep step;
  if (!Finite(ctx.robot_pose)) {
    step.finished = tasks::TaskState::kAborted;
    step.reason = "robot pose is not finite";
    return step;
  }
  if (!plan_ || ctx.stamp - last_plan_stamp_ >= options_.replan_period) {
    // On failure the previous path stays in use.
    (void)Replan(ctx, ctx.stamp < around_scan_until_);
  }
  if (!plan_) {
    if (ctx.stamp - last_progress_stamp_ > options_.blocked_timeout) {
      step.finished = tasks::TaskState::kAborted;
      step.reason = "no path to the goal: " + last_error_;
    }
    feedback_.text = "no path: " + last_error_;
    return step;
  }
  if (TickEscapeTurn(ctx, &step) || TickRecoveryDrive(ctx, &step)) return step;

  const std::vector<Eigen::Vector2d> remaining = RemainingPath(ctx.robot_pose);
  auto out = dwa_.Compute(DwaInputFor(ctx, &remaining));
  if (!out) {
    step.finished = tasks::TaskState::kAborted;
    step.reason = "local planner: " + out.error().message;
    return step;
  }
  RecordProgress(ctx, &*out);
  switch (out->state) {
    case control::DwaOutput::State::kGoalReached:
      step.finished = tasks::TaskState::kSucceeded;
      step.reason = "arrived";
      UpdateFeedback(ctx, &*out, 0.0);
      return step;
    case control::DwaOutput::State::kTracking:
      blocked_since_.reset();
      break;
    case control::DwaOutput::State::kBlocked:
      if (TickBlocked(ctx, &step)) return step;
      break;
  }
  step.command = out->command;
  UpdateFeedback(ctx, &*out, out->distance_to_goal);
  return step;
}

bool GoToTask::TickEscapeTurn(const tasks::TickContext& ctx, tasks::TaskStep* step) {
  if (!turn_until_) return false;
  const double err = WrapAngle(turn_heading_ - ctx.robot_pose.theta);
  if (ctx.stamp >= *turn_until_ || std::abs(err) <= options_.turn_tolerance) {
    turn_until_.reset();
    StartDrive(ctx, options_.escape_distance, true);
    return false;
  }
  step->command = {0.0, std::clamp(2.0 * err, -options_.turn_speed, options_.turn_speed)};
  feedback_.text = "going to " + goal_.description + " (blocked: turning to get clear)";
  return true;
}

bool GoToTask::TickRecoveryDrive(const tasks::TickContext& ctx, tasks::TaskStep* step) {
  if (!drive_) return false;
  const Eigen::Vector2d here(ctx.robot_pose.x, ctx.robot_pose.y);
  // The rest of the drive must stay free, not a whole drive beyond where the robot is now
  // (measured: that stopped a back-off from the user after 5 cm, with the wall 0.6 m behind).
  const double travelled = (here - drive_->from).norm();
  const double rest = drive_->distance - travelled;
  auto rest_is_free = [&] {
    return drive_->forward ? StraightIsFree(ctx, ScanHits(ctx), ctx.robot_pose.theta, rest)
                           : RearIsFree(ctx, rest);
  };
  if (ctx.stamp >= drive_->until || travelled >= drive_->distance || !rest_is_free()) {
    drive_.reset();
    AfterRecovery(ctx);
    return false;
  }
  step->command = {drive_->forward ? options_.backoff_speed : -options_.backoff_speed, 0.0};
  feedback_.text = "going to " + goal_.description +
                   (drive_->forward ? " (blocked: driving clear)" : " (backing off, blocked)");
  return true;
}

control::DwaInput GoToTask::DwaInputFor(const tasks::TickContext& ctx,
                                        const std::vector<Eigen::Vector2d>* remaining) const {
  control::DwaInput in;
  in.pose = ctx.robot_pose;
  in.velocity = ctx.robot_velocity;
  in.path = remaining;
  if (!goal_.orientation_free) in.goal_theta = goal_.pose.theta;
  in.scan = ctx.front_scan;
  if (ctx.people) AppendPeopleBodies(*ctx.people, options_.person_radius, &in.obstacles);
  if (options_.map_obstacle_range > 0)
    AppendMapObstacles(planner_.map(), ctx.robot_pose, options_.map_obstacle_range, &in.obstacles);
  return in;
}

void GoToTask::RecordProgress(const tasks::TickContext& ctx, control::DwaOutput* out) {
  // Progress is the distance still to go along the path (periodic replans keep the record; a
  // replan around obstacles, an explicit detour, resets it).
  if (out->distance_to_goal < best_remaining_ - options_.stall_distance) {
    best_remaining_ = out->distance_to_goal;
    stall_stamp_ = ctx.stamp;
  }
  if (std::isnan(progress_record_)) {
    progress_record_ = out->distance_to_goal;
  } else if (out->distance_to_goal < progress_record_ - options_.stall_distance ||
             (out->state != control::DwaOutput::State::kBlocked &&
              out->distance_to_goal <= 3 * options_.dwa.goal_tolerance)) {
    progress_record_ = std::min(progress_record_, out->distance_to_goal);
    last_progress_stamp_ = ctx.stamp;  // (at the goal: aligning with its heading)
  }
  // A robot that does not get anywhere is blocked, whatever DWA says (it may keep turning in
  // place towards a path it cannot take); not while aligning with the goal heading at the goal.
  const bool stalled = ctx.stamp - stall_stamp_ > options_.stall_time &&
                       out->distance_to_goal > 3 * options_.dwa.goal_tolerance;
  if (stalled && out->state == control::DwaOutput::State::kTracking)
    out->state = control::DwaOutput::State::kBlocked;
}

bool GoToTask::TickBlocked(const tasks::TickContext& ctx, tasks::TaskStep* step) {
  if (!blocked_since_) blocked_since_ = ctx.stamp;
  if (ctx.stamp - *blocked_since_ >= options_.blocked_replan_delay &&
      ctx.stamp - last_plan_stamp_ >= options_.blocked_replan_delay) {
    ReplanAroundScan(ctx);
  }
  bool escape_none = false;
  if (ctx.stamp - *blocked_since_ >= options_.backoff_delay) {
    if (backoffs_ < options_.max_backoffs && RearIsFree(ctx, options_.backoff_distance)) {
      ++backoffs_;
      StartDrive(ctx, options_.backoff_distance, false);
    } else if (escapes_ < options_.max_escapes) {
      if (const auto heading = EscapeHeading(ctx)) {
        ++escapes_;
        turn_heading_ = *heading;
        turn_until_ = ctx.stamp + M_PI / options_.turn_speed + 2.0;
      } else {
        escape_none = true;  // nowhere to go now
      }
    }
  }
  const bool out_of_recoveries = backoffs_ >= options_.max_backoffs && !turn_until_ && !drive_ &&
                                 (escapes_ >= options_.max_escapes || escape_none) &&
                                 ctx.stamp - *blocked_since_ > 2 * options_.backoff_delay;
  // (A recovery started this tick runs first.)
  const bool timed_out =
      ctx.stamp - last_progress_stamp_ > options_.blocked_timeout && !turn_until_ && !drive_;
  if (!timed_out && !out_of_recoveries) return false;
  step->finished = tasks::TaskState::kAborted;
  step->reason = out_of_recoveries
                     ? "blocked: still no collision-free way forward after " +
                           std::to_string(backoffs_) + " back-offs, " + std::to_string(escapes_) +
                           " escapes and replans"
                     : "blocked: no collision-free way forward for " +
                           std::to_string(static_cast<int>(options_.blocked_timeout)) + " s";
  if (!last_error_.empty()) step->reason += " (" + last_error_ + ")";
  return true;
}

void GoToTask::ReplanAroundScan(const tasks::TickContext& ctx) {
  (void)Replan(ctx, true);
  around_scan_until_ = ctx.stamp + options_.blocked_memory;
  best_remaining_ = std::numeric_limits<double>::infinity();
  progress_record_ = std::numeric_limits<double>::quiet_NaN();
  stall_stamp_ = ctx.stamp;
}

void GoToTask::StartDrive(const tasks::TickContext& ctx, double distance, bool forward) {
  drive_ = RecoveryDrive{ctx.stamp + distance / options_.backoff_speed + 1.0,
                         Eigen::Vector2d(ctx.robot_pose.x, ctx.robot_pose.y), distance, forward};
}

void GoToTask::AfterRecovery(const tasks::TickContext& ctx) {
  // The recovery's own time does not count against blocked_timeout (bounded: each kind of
  // recovery has its maximum count).
  last_progress_stamp_ = ctx.stamp;
  ReplanAroundScan(ctx);
  blocked_since_ = ctx.stamp;  // give the new path its delay before the next recovery
}

std::vector<Eigen::Vector2d> GoToTask::ScanHits(const tasks::TickContext& ctx) {
  std::vector<Eigen::Vector2d> hits;
  if (ctx.front_scan) AppendScanPoints(*ctx.front_scan, ctx.robot_pose, &hits);
  return hits;
}

bool GoToTask::StraightIsFree(const tasks::TickContext& ctx,
                              const std::vector<Eigen::Vector2d>& hits, double heading,
                              double distance) const {
  const double radius = options_.dwa.robot_radius + options_.dwa.safety_margin;
  const Eigen::Vector2d here(ctx.robot_pose.x, ctx.robot_pose.y);
  const Eigen::Vector2d e = distance * Eigen::Vector2d(std::cos(heading), std::sin(heading));
  double here_clear = std::numeric_limits<double>::infinity();
  for (const auto& p : hits) here_clear = std::min(here_clear, (p - here).norm());
  for (const auto& p : hits) {
    const double t =
        e.squaredNorm() > 0 ? std::clamp((p - here).dot(e) / e.squaredNorm(), 0.0, 1.0) : 0.0;
    // Inside the margin already: no closer than now (driving away from it is the point).
    if ((p - (here + t * e)).norm() < std::min(radius, here_clear - 1e-6)) return false;
  }
  return LineIsFree(ctx, heading, distance);
}

std::optional<double> GoToTask::EscapeHeading(const tasks::TickContext& ctx) const {
  const std::vector<Eigen::Vector2d> hits = ScanHits(ctx);
  std::vector<Eigen::Vector2d> obstacles = hits;
  const OccupancyGrid& map = planner_.map();
  const Eigen::Vector2d here(ctx.robot_pose.x, ctx.robot_pose.y);
  const double reach = options_.escape_distance + 1.0;
  const Eigen::Vector2i c = map.CellOf(here);
  const int n = static_cast<int>(std::ceil(reach / map.resolution));
  for (int row = c.y() - n; row <= c.y() + n; ++row)
    for (int col = c.x() - n; col <= c.x() + n; ++col)
      if (!map.InBounds(col, row) || map.At(col, row) != OccupancyGrid::kFree)
        obstacles.push_back(map.CellCenter(col, row));
  if (ctx.people)
    for (const auto& t : *ctx.people) obstacles.push_back(t.position());
  auto clearance = [&](const Eigen::Vector2d& q) {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& p : obstacles) d = std::min(d, (p - q).norm());
    return d;
  };
  const double now = clearance(here);
  // The free headings and their gains; then the least turn among those within 2 cm of the best
  // gain (map cells make gains differ by millimetres; a half turn costs ~4 s).
  constexpr double kGainTie = 0.02;             // m
  std::vector<std::pair<double, double>> free;  // (heading, gain)
  double top = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < options_.escape_headings; ++k) {
    const double heading = WrapAngle(2.0 * M_PI * k / options_.escape_headings);
    const Eigen::Vector2d end =
        here + options_.escape_distance * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    const double gain = clearance(end) - now;
    if (gain < options_.escape_min_gain) continue;
    if (!StraightIsFree(ctx, hits, heading, options_.escape_distance)) continue;
    free.emplace_back(heading, gain);
    top = std::max(top, gain);
  }
  std::optional<double> best;
  double best_turn = std::numeric_limits<double>::infinity();
  for (const auto& [heading, gain] : free) {
    const double turn = std::abs(WrapAngle(heading - ctx.robot_pose.theta));
    if (gain >= top - kGainTie && turn < best_turn) best = heading, best_turn = turn;
  }
  return best;
}

bool GoToTask::RearIsFree(const tasks::TickContext& ctx, double distance) const {
  // The front laser does not see behind: the static map and the tracked people only.
  return LineIsFree(ctx, ctx.robot_pose.theta + M_PI, distance);
}

bool GoToTask::LineIsFree(const tasks::TickContext& ctx, double heading, double distance) const {
  // Along the straight line from the robot (robot radius + the task's DWA margin around it).
  const OccupancyGrid& map = planner_.map();
  const double radius = options_.dwa.robot_radius + options_.dwa.safety_margin;
  const Eigen::Vector2d dir(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d here(ctx.robot_pose.x, ctx.robot_pose.y);
  const int n = static_cast<int>(std::ceil(radius / map.resolution));
  for (double s = map.resolution; s <= distance + 1e-9; s += map.resolution) {
    const Eigen::Vector2d q = here + s * dir;
    // Within a margin only when it leaves the robot no closer than it is (moving away from
    // someone or something it crept up to is the recovery itself).
    if (ctx.people)
      for (const auto& t : *ctx.people) {
        const double d = (t.position() - q).norm();
        if (d < options_.person_radius + radius && d < (t.position() - here).norm()) return false;
      }
    const Eigen::Vector2i c = map.CellOf(q);
    for (int dr = -n; dr <= n; ++dr)
      for (int dc = -n; dc <= n; ++dc) {
        if (!map.InBounds(c.x() + dc, c.y() + dr)) return false;
        if (map.At(c.x() + dc, c.y() + dr) == OccupancyGrid::kFree) continue;
        const Eigen::Vector2d cell = map.CellCenter(c.x() + dc, c.y() + dr);
        const double d = (cell - q).norm();
        if (d < radius && d < (cell - here).norm()) return false;
      }
  }
  return true;
}

void GoToTask::UpdateFeedback(const tasks::TickContext& ctx, const control::DwaOutput* dwa,
                              double remaining) {
  auto to_poses = [](const std::vector<Eigen::Vector2d>& pts) {
    // Each pose faces along the path (the last one along the final segment).
    std::vector<Pose2> out;
    out.reserve(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::size_t a = i + 1 < pts.size() ? i : (i > 0 ? i - 1 : i);
      const std::size_t b = std::min(a + 1, pts.size() - 1);
      const Eigen::Vector2d d = pts[b] - pts[a];
      out.push_back({pts[i].x(), pts[i].y(), std::atan2(d.y(), d.x())});
    }
    return out;
  };
  if (plan_) {
    feedback_.paths["static_path"] = to_poses(plan_->static_path);
    feedback_.paths["dynamic_path"] = to_poses(plan_->dynamic_path);
    feedback_.values["path_length_m"] = plan_->length;
    feedback_.values["refined"] = plan_->refined ? 1.0 : 0.0;
  }
  if (dwa) feedback_.paths["local_trajectory"] = dwa->trajectory;
  feedback_.values["distance_remaining_m"] = remaining;
  feedback_.values["eta_s"] = remaining / options_.eta_speed;
  feedback_.values["replans"] = replans_;
  feedback_.values["blocked_s"] = blocked_since_ ? ctx.stamp - *blocked_since_ : 0.0;
  feedback_.text = "going to " + goal_.description;
  if (blocked_since_) feedback_.text += " (blocked, replanning)";
}

}  // namespace semnav::nav
