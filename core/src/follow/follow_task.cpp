#include "semnav/core/follow/follow_task.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace semnav::follow {

Status FollowTaskOptions::Validate() const {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(lost_timeout)) return bad("lost_timeout must be > 0");
  if (!pos(start_max_distance)) return bad("start_max_distance must be > 0");
  if (!(pos(start_half_angle) && start_half_angle <= M_PI))
    return bad("start_half_angle must be in (0, pi]");
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!nonneg(reacquire_radius)) return bad("reacquire_radius must be >= 0");
  if (!nonneg(search_speed)) return bad("search_speed must be >= 0");
  if (!(nonneg(max_reacquire_radius) && max_reacquire_radius >= reacquire_radius))
    return bad("max_reacquire_radius must be >= reacquire_radius");
  if (!(nonneg(detour_distance) && detour_replan > 0 && std::isfinite(detour_replan) &&
        nonneg(detour_stall_speed) && nonneg(detour_stall_time)))
    return bad(
        "detour_distance, detour_stall_speed and detour_stall_time must be >= 0, "
        "detour_replan > 0");
  if (!(nonneg(max_newcomer_radius) && max_newcomer_radius >= max_reacquire_radius))
    return bad("max_newcomer_radius must be >= max_reacquire_radius");
  if (!pos(coast_switch_age)) return bad("coast_switch_age must be > 0");
  if (!nonneg(reacquire_walking_speed)) return bad("reacquire_walking_speed must be >= 0");
  if (!(nonneg(reacquire_max_turn) && reacquire_max_turn <= M_PI))
    return bad("reacquire_max_turn must be in [0, pi]");
  if (!nonneg(reacquire_ambiguity_margin)) return bad("reacquire_ambiguity_margin must be >= 0");
  if (!nonneg(fresh_age)) return bad("fresh_age must be >= 0");
  if (!nonneg(coast_predict_max)) return bad("coast_predict_max must be >= 0");
  if (!nonneg(velocity_smoothing)) return bad("velocity_smoothing must be >= 0");
  if (!nonneg(structure_radius)) return bad("structure_radius must be >= 0");
  if (!pos(search_after)) return bad("search_after must be > 0");
  if (!(std::isfinite(face_gain) && face_gain > 0)) return bad("face_gain must be > 0");
  if (!(std::isfinite(face_tolerance) && face_tolerance >= 0))
    return bad("face_tolerance must be >= 0");
  if (!nonneg(turn_around_distance)) return bad("turn_around_distance must be >= 0");
  if (!nonneg(turn_around_clearance)) return bad("turn_around_clearance must be >= 0");
  if (!(std::isfinite(turn_around_done) && std::isfinite(turn_around_angle) &&
        face_tolerance <= turn_around_done && turn_around_done < turn_around_angle &&
        turn_around_angle <= M_PI))
    return bad("need face_tolerance <= turn_around_done < turn_around_angle <= pi");
  if (auto s = context.Validate(); !s) return s;
  if (auto s = approach.Validate(); !s) return s;
  return follower.Validate();
}

FollowTask::FollowTask(const FollowTaskOptions& options)
    : options_(options), follower_(options.follower), context_(options.context) {}

void FollowTask::OnCancel() {
  if (approach_) approach_->OnCancel();
  approach_.reset();
  if (search_) search_->OnCancel();
  search_.reset();
  if (detour_) detour_->OnCancel();
  detour_.reset();
}

std::unique_ptr<nav::GoToTask> FollowTask::StartDrive(const tasks::TickContext& ctx,
                                                      const Eigen::Vector2d& p,
                                                      const std::string& description) const {
  if (!ctx.map) return nullptr;
  nav::GoToGoal goal;
  goal.pose = {p.x(), p.y(), std::atan2(p.y() - ctx.robot_pose.y, p.x() - ctx.robot_pose.x)};
  goal.orientation_free = true;
  goal.description = description;
  auto task = nav::GoToTask::Create(std::make_shared<const OccupancyGrid>(*ctx.map), goal,
                                    options_.approach);
  if (!task || !(*task)->Start(ctx)) return nullptr;
  return std::move(*task);
}

bool FollowTask::TickDrive(const tasks::TickContext& ctx, std::unique_ptr<nav::GoToTask>* drive,
                           tasks::TaskStep* step) {
  const tasks::TaskStep s = (*drive)->Tick(ctx);
  if (s.finished) {
    drive->reset();
    return false;
  }
  step->command = s.command;
  feedback_.paths.erase("planned_trajectory");
  const auto& paths = (*drive)->Feedback().paths;
  if (auto it = paths.find("dynamic_path"); it != paths.end())
    feedback_.paths["planned_trajectory"] = it->second;
  return true;
}

bool FollowTask::Search(const tasks::TickContext& ctx, const people::Track& target,
                        tasks::TaskStep* step) {
  if (search_failed_ || !ctx.map) return false;
  if (!search_) {
    search_ = StartDrive(ctx, Coasted(target, ctx.stamp).position(),
                         "where person " + std::to_string(target_id_) + " was last seen");
    if (!search_) {
      search_failed_ = true;
      return false;
    }
  }
  if (!TickDrive(ctx, &search_, step)) {
    search_failed_ = true;
    return false;
  }
  feedback_.text = "driving to where person " + std::to_string(target_id_) + " was last seen";
  return true;
}

bool FollowTask::Detour(const tasks::TickContext& ctx, const people::Track& target,
                        tasks::TaskStep* step) {
  const Eigen::Vector2d p = target.PredictPosition(ctx.stamp - target.stamp);
  const Eigen::Vector2d r(ctx.robot_pose.x, ctx.robot_pose.y);
  const bool stalled = slow_since_ >= 0.0 && ctx.stamp - slow_since_ >= options_.detour_stall_time;
  const bool needed = ctx.map && p.allFinite() && (detour_ || stalled) &&
                      (p - r).norm() > options_.detour_distance && !LineOfSight(ctx.map, r, p);
  if (detour_ && (!needed || (p - detour_goal_).norm() > options_.detour_replan)) {
    detour_->OnCancel();
    detour_.reset();
  }
  if (!needed) return false;
  if (!detour_) {
    detour_ = StartDrive(ctx, p, "round to person " + std::to_string(target_id_));
    if (!detour_) return false;
    detour_goal_ = p;
  }
  if (!TickDrive(ctx, &detour_, step)) return false;
  char buf[160];
  std::snprintf(buf, sizeof buf, "going round to person %d at %.2f m (no line of sight)",
                target_id_, (p - r).norm());
  feedback_.text = buf;
  return true;
}

void FollowTask::DrainTransitions(tasks::TaskStep* step) {
  for (const ContextTransition& t : context_.TakeTransitions()) {
    tasks::TaskNotice n;
    n.kind = "phase";
    n.fields["behavior"] = ContextBehaviorName(t.behavior);
    n.fields["from"] = ContextPhaseName(t.from);
    n.fields["to"] = ContextPhaseName(t.to);
    n.fields["reason"] = t.reason;
    n.message = std::string(ContextBehaviorName(t.behavior)) + ": " + ContextPhaseName(t.from) +
                " -> " + ContextPhaseName(t.to) + (t.reason.empty() ? "" : " (" + t.reason + ")");
    step->notices.push_back(std::move(n));
  }
}

void FollowTask::UpdateContextFeedback() {
  feedback_.strings["behavior"] = ContextBehaviorName(context_.behavior());
  feedback_.strings["phase"] = ContextPhaseName(context_.phase());
  feedback_.values["context_aware"] = options_.context_aware ? 1.0 : 0.0;
  feedback_.values["context_target_id"] = context_.target_id();
  feedback_.scored_poses.clear();
  for (const ScoredPose& s : context_.samples())
    feedback_.scored_poses.push_back({s.pose, s.score, s.valid});
  feedback_.paths.erase("approach_goal");
  feedback_.paths.erase("approach_path");
  if (context_.goal()) feedback_.paths["approach_goal"] = {*context_.goal()};
  if (approach_) {
    const auto& f = approach_->Feedback();
    if (auto it = f.paths.find("dynamic_path"); it != f.paths.end())
      feedback_.paths["approach_path"] = it->second;
  }
}

std::optional<Twist2> FollowTask::RunContext(const tasks::TickContext& ctx,
                                             const people::Track& target) {
  ContextInput in;
  in.stamp = ctx.stamp;
  in.robot_pose = ctx.robot_pose;
  in.user = target;
  in.user_heading = PersonHeading(target, heading_, options_.follower.standing_speed);
  in.semantic = ctx.semantic;
  in.scan = ctx.front_scan;
  in.map = ctx.map;
  context_.Update(in);
  if (context_.phase() != ContextPhase::kApproach && approach_) {
    approach_->OnCancel();
    approach_.reset();
  }
  if (context_.phase() == ContextPhase::kApproach) {
    if (!approach_) {
      if (!ctx.map) {
        context_.ApproachFailed(ctx.stamp, "no map to navigate in");
        return std::nullopt;
      }
      nav::GoToGoal goal;
      goal.pose = *context_.goal();
      goal.description = std::string(ContextBehaviorName(context_.behavior())) + " approach pose";
      auto task = nav::GoToTask::Create(std::make_shared<const OccupancyGrid>(*ctx.map), goal,
                                        options_.approach);
      if (!task) {
        context_.ApproachFailed(ctx.stamp, task.error().message);
        return std::nullopt;
      }
      if (auto s = (*task)->Start(ctx); !s) {
        context_.ApproachFailed(ctx.stamp, s.error().message);
        return std::nullopt;
      }
      approach_ = std::move(*task);
    }
    const tasks::TaskStep s = approach_->Tick(ctx);
    if (s.finished) {
      if (*s.finished == tasks::TaskState::kSucceeded)
        context_.ApproachArrived(ctx.stamp);
      else
        context_.ApproachFailed(ctx.stamp, s.reason);
      UpdateContextFeedback();
      approach_.reset();
      return Twist2{};
    }
    return s.command;
  }
  if (context_.phase() == ContextPhase::kExecution && context_.goal()) {
    // Hold the pose; keep facing the group centre (labeling) or the user (door passing).
    const Eigen::Vector2d u = target.PredictPosition(ctx.stamp - target.stamp);
    const Pose2& r = ctx.robot_pose;
    Eigen::Vector2d look = u;
    if (context_.behavior() == ContextBehavior::kLabelingStop) {
      const Pose2& g = *context_.goal();
      // The goal heading looks at the group centre; re-aim it at the user's current position.
      const double d = std::hypot(u.x() - g.x, u.y() - g.y);
      look = Eigen::Vector2d(g.x, g.y) +
             0.5 * d * Eigen::Vector2d(std::cos(g.theta), std::sin(g.theta));
    }
    return FaceCommand(r, look);
  }
  return std::nullopt;
}

Twist2 FollowTask::FaceCommand(const Pose2& r, const Eigen::Vector2d& look) const {
  const double err = WrapAngle(std::atan2(look.y() - r.y, look.x() - r.x) - r.theta);
  Twist2 cmd;
  if (std::abs(err) > options_.face_tolerance)
    cmd.angular = std::clamp(options_.face_gain * err, -options_.follower.limits.max_angular,
                             options_.follower.limits.max_angular);
  return cmd;
}

bool FollowTask::TurnAround(const tasks::TickContext& ctx, const people::Track& target,
                            tasks::TaskStep* step) {
  const Eigen::Vector2d p = target.PredictPosition(ctx.stamp - target.stamp);
  const Pose2& r = ctx.robot_pose;
  const double dist = std::hypot(p.x() - r.x, p.y() - r.y);
  const double bearing = std::abs(WrapAngle(std::atan2(p.y() - r.y, p.x() - r.x) - r.theta));
  bool crowded = false;  // someone else near the robot: the tree search yields to them
  if (ctx.people)
    for (const auto& t : *ctx.people) {
      if (t.id == target.id || !t.state.allFinite()) continue;
      const Eigen::Vector2d q = t.PredictPosition(ctx.stamp - t.stamp);
      crowded = crowded || (std::hypot(q.x() - r.x, q.y() - r.y) < options_.turn_around_clearance &&
                            !OnStructure(ctx, q));
    }
  if (!p.allFinite() || crowded)
    turning_around_ = false;
  else if (turning_around_)
    turning_around_ = bearing > options_.turn_around_done;
  else
    turning_around_ = dist > options_.turn_around_distance && bearing > options_.turn_around_angle;
  if (!turning_around_) return false;
  step->command = FaceCommand(r, p);
  feedback_.values["distance_m"] = dist;
  feedback_.values["target_speed_mps"] = target.velocity().norm();
  feedback_.paths.erase("planned_trajectory");
  char buf[120];
  std::snprintf(buf, sizeof buf, "turning round to person %d at %.2f m behind", target_id_, dist);
  feedback_.text = buf;
  return true;
}

Result<std::unique_ptr<FollowTask>> FollowTask::Create(const FollowTaskOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return std::make_unique<FollowTask>(options);
}

const people::Track* FollowTask::FindTarget(const tasks::TickContext& ctx) const {
  if (!ctx.people) return nullptr;
  for (const auto& t : *ctx.people)
    if (t.id == target_id_ && t.state.allFinite()) return &t;
  return nullptr;
}

bool FollowTask::OnStructure(const tasks::TickContext& ctx, const Eigen::Vector2d& p) const {
  const OccupancyGrid* g = ctx.map;
  if (!g || options_.structure_radius <= 0 || g->width <= 0 || g->height <= 0 ||
      !(g->resolution > 0) || g->cells.size() != static_cast<size_t>(g->width) * g->height)
    return false;
  const double r = options_.structure_radius;
  const Eigen::Vector2i lo = g->CellOf(p - Eigen::Vector2d::Constant(r));
  const Eigen::Vector2i hi = g->CellOf(p + Eigen::Vector2d::Constant(r));
  for (int row = std::max(lo.y(), 0); row <= std::min(hi.y(), g->height - 1); ++row)
    for (int col = std::max(lo.x(), 0); col <= std::min(hi.x(), g->width - 1); ++col)
      if (g->At(col, row) == OccupancyGrid::kOccupied &&
          (g->CellCenter(col, row) - p).norm() <= r + 0.5 * g->resolution)
        return true;
  return false;
}

people::Track FollowTask::Coasted(const people::Track& t, double stamp) const {
  people::Track c = t;
  const double unseen = stamp - t.last_update;
  if (unseen <= options_.coast_predict_max) return c;
  // Where it was last detected (the state is the CV prediction from there), plus the trusted
  // part of the prediction; standing from then on.
  const Eigen::Vector2d at_detection = t.position() - (t.stamp - t.last_update) * t.velocity();
  c.state.head<2>() = at_detection + options_.coast_predict_max * t.velocity();
  c.state.tail<2>().setZero();
  c.stamp = stamp;
  return c;
}

const people::Track* FollowTask::Reacquire(const tasks::TickContext& ctx,
                                           const people::Track& last) const {
  if (!ctx.people) return nullptr;
  const double unseen = std::max(0.0, ctx.stamp - last.last_update);
  const Eigen::Vector2d at_detection =
      last.position() - (last.stamp - last.last_update) * last.velocity();
  const double reach = options_.reacquire_radius + options_.search_speed * unseen;
  const double radius = std::min(options_.max_reacquire_radius, reach);
  const double newcomer_radius = std::min(options_.max_newcomer_radius, reach);
  // The target's walking velocity at its last detection (the state's velocity is not changed by
  // the tracker's prediction); none when it stood.
  const Eigen::Vector2d v_last = last.velocity().allFinite() ? last.velocity() : Eigen::Vector2d{};
  const bool walked = v_last.norm() > options_.reacquire_walking_speed;
  const double min_cos = std::cos(options_.reacquire_max_turn);
  double best = std::numeric_limits<double>::infinity(), second = best;
  const people::Track* found = nullptr;
  for (const auto& t : *ctx.people) {
    if (t.id == last.id || !t.state.allFinite()) continue;
    if (ctx.stamp - t.last_update > options_.fresh_age) continue;  // not seen now
    const Eigen::Vector2d p = t.PredictPosition(ctx.stamp - t.stamp);
    if (OnStructure(ctx, p)) continue;
    const double d = (p - at_detection).norm();
    // Beyond the usual radius only a track born after the target was last seen, ahead of it.
    const bool newcomer =
        t.first_seen >= last.last_update && (p - at_detection).dot(walk_direction_) > 0.0;
    if (d > (newcomer ? newcomer_radius : radius)) continue;
    // Walking the other way (e.g. someone passing the user head-on): not the person.
    const double speed = t.velocity().norm();
    if (walked && speed > options_.reacquire_walking_speed &&
        t.velocity().dot(v_last) < min_cos * speed * v_last.norm())
      continue;
    if (d < best) {
      second = best;
      best = d;
      found = &t;
    } else {
      second = std::min(second, d);
    }
  }
  if (second - best < options_.reacquire_ambiguity_margin) return nullptr;  // ambiguous
  return found;
}

Status FollowTask::Start(const tasks::TickContext& ctx) {
  if (!ctx.people || ctx.people->empty())
    return MakeError(ErrorCode::kFailedPrecondition, "no person is tracked: nobody to follow");
  const Pose2& r = ctx.robot_pose;
  const people::Track* chosen = nullptr;
  if (options_.target_id) {
    for (const auto& t : *ctx.people)
      if (t.id == *options_.target_id && t.state.allFinite()) chosen = &t;
    if (!chosen)
      return MakeError(ErrorCode::kFailedPrecondition,
                       "person " + std::to_string(*options_.target_id) + " is not tracked");
  } else {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& t : *ctx.people) {
      if (!t.state.allFinite()) continue;
      const Eigen::Vector2d p = t.PredictPosition(ctx.stamp - t.stamp);
      const double d = std::hypot(p.x() - r.x, p.y() - r.y);
      const double bearing = WrapAngle(std::atan2(p.y() - r.y, p.x() - r.x) - r.theta);
      if (d <= options_.start_max_distance && std::abs(bearing) <= options_.start_half_angle &&
          d < best) {
        best = d;
        chosen = &t;
      }
    }
    if (!chosen)
      return MakeError(ErrorCode::kFailedPrecondition,
                       "no tracked person in front of the robot within " +
                           std::to_string(options_.start_max_distance) + " m");
  }
  target_id_ = chosen->id;
  last_target_ = *chosen;
  last_seen_ = ctx.stamp;
  const Eigen::Vector2d p = chosen->PredictPosition(ctx.stamp - chosen->stamp);
  // A person who is not walking faces away from the robot that is to follow them.
  heading_ = PersonHeading(*chosen, std::atan2(p.y() - r.y, p.x() - r.x),
                           options_.follower.standing_speed);
  const Eigen::Vector2d v0 =
      chosen->velocity().allFinite() ? chosen->velocity() : Eigen::Vector2d::Zero();
  walk_speed_ = v0.norm();
  walk_direction_ = walk_speed_ > options_.follower.standing_speed
                        ? Eigen::Vector2d(v0 / walk_speed_)
                        : Eigen::Vector2d(std::cos(heading_), std::sin(heading_));
  walk_stamp_ = ctx.stamp;
  feedback_ = {};
  feedback_.target_person = target_id_;
  return OkStatus();
}

tasks::TaskStep FollowTask::Tick(const tasks::TickContext& ctx) {
  tasks::TaskStep step;
  // The detour runs only while Detour() is ticked (plain following of a seen target); anything
  // else this tick drops it, so a later one plans afresh.
  std::unique_ptr<nav::GoToTask> detour = std::move(detour_);
  if (std::abs(ctx.robot_velocity.linear) >= options_.detour_stall_speed)
    slow_since_ = -1.0;
  else if (slow_since_ < 0.0)
    slow_since_ = ctx.stamp;
  const people::Track* target = CurrentTarget(ctx);
  const bool seen_now = target && ctx.stamp - target->last_update <= options_.search_after;
  if (seen_now || (target && ctx.stamp - target->last_update <= options_.fresh_age)) {
    if (search_) search_->OnCancel();
    search_.reset();
    search_failed_ = false;
  }
  if (!target) {
    TickUnseen(ctx, &step);
    return step;
  }
  last_target_ = *target;
  last_seen_ = ctx.stamp;
  lost_during_.clear();
  feedback_.values["lost_s"] = 0.0;

  if (TickBehaviour(ctx, *target, &step)) return step;
  if (!seen_now && Search(ctx, *target, &step)) return step;
  if (!seen_now) turning_around_ = false;
  if (seen_now && TurnAround(ctx, *target, &step)) return step;
  detour_ = std::move(detour);
  if (seen_now && Detour(ctx, *target, &step)) return step;
  PlanFollow(ctx, *target, /*searching=*/false, &step);
  return step;
}

const people::Track* FollowTask::CurrentTarget(const tasks::TickContext& ctx) {
  const people::Track* target = FindTarget(ctx);
  // Tracking may have been re-initialized (the target's track is gone, or coasts undetected
  // while another track picks up the person): adopt a track seen now where the person was.
  const bool coasting = target && ctx.stamp - target->last_update > options_.coast_switch_age;
  if (!target || coasting) {
    if (const people::Track* t = Reacquire(ctx, target ? *target : last_target_)) {
      target = t;
      target_id_ = t->id;
      ++reacquisitions_;
    }
  }
  feedback_.target_person = target_id_;
  feedback_.values["reacquisitions"] = reacquisitions_;
  return target;
}

void FollowTask::TickUnseen(const tasks::TickContext& ctx, tasks::TaskStep* step) {
  const double missing = ctx.stamp - last_seen_;
  feedback_.values["lost_s"] = missing;
  if (TickDoorUnseen(ctx, missing, step)) return;
  if (options_.context_aware && context_.active()) {
    const std::string was = std::string(ContextBehaviorName(context_.behavior())) + " " +
                            ContextPhaseName(context_.phase());
    context_.TargetLost(ctx.stamp);
    if (approach_) approach_->OnCancel();
    approach_.reset();
    DrainTransitions(step);
    UpdateContextFeedback();
    lost_during_ = was;
  }
  if (missing > options_.lost_timeout) {
    step->finished = tasks::TaskState::kAborted;
    step->reason = lost_during_.empty() ? "target lost" : "target lost during " + lost_during_;
    feedback_.text = "target lost: person " + std::to_string(target_id_) + " not tracked for " +
                     std::to_string(missing) + " s";
    return;
  }
  // Go and look where the person was last seen (standing there), e.g. through the doorway
  // they disappeared in; stopping would keep the door frame between robot and person.
  if (Search(ctx, last_target_, step)) return;
  PlanFollow(ctx, last_target_, /*searching=*/true, step);
  if (!step->finished)
    feedback_.text = "person " + std::to_string(target_id_) +
                     " not tracked; searching where last seen (" + feedback_.text + ")";
}

bool FollowTask::TickDoorUnseen(const tasks::TickContext& ctx, double missing,
                                tasks::TaskStep* step) {
  // A door passing goes on to its goal beyond the door and waits there for the user to come
  // through (ContextMachine::ContinuesUnseen): the user stands where last seen, at the door.
  if (!options_.context_aware || !context_.ContinuesUnseen() ||
      missing > options_.context.door.unseen_wait)
    return false;
  const std::optional<Twist2> cmd = RunContext(ctx, Coasted(last_target_, ctx.stamp));
  DrainTransitions(step);
  UpdateContextFeedback();
  if (!cmd) return false;
  step->command = *cmd;
  feedback_.paths.erase("planned_trajectory");
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s %s: person %d not tracked for %.1f s; %s",
                ContextBehaviorName(context_.behavior()), ContextPhaseName(context_.phase()),
                target_id_, missing,
                context_.phase() == ContextPhase::kApproach
                    ? "going on to the goal beyond the door"
                    : "waiting beyond the door for them to come through");
  feedback_.text = buf;
  return true;
}

bool FollowTask::TickBehaviour(const tasks::TickContext& ctx, const people::Track& target,
                               tasks::TaskStep* step) {
  if (!options_.context_aware) {
    feedback_.strings["behavior"] = "none";
    feedback_.strings["phase"] = "following";
    feedback_.values["context_aware"] = 0.0;
    return false;
  }
  const std::optional<Twist2> cmd = RunContext(ctx, target);
  DrainTransitions(step);
  UpdateContextFeedback();
  if (!cmd) return false;
  step->command = *cmd;
  const Eigen::Vector2d p = target.PredictPosition(ctx.stamp - target.stamp);
  const double dist = std::hypot(p.x() - ctx.robot_pose.x, p.y() - ctx.robot_pose.y);
  feedback_.values["distance_m"] = dist;
  feedback_.values["target_speed_mps"] = target.velocity().norm();
  feedback_.paths.erase("planned_trajectory");
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s %s: person %d at %.2f m",
                ContextBehaviorName(context_.behavior()), ContextPhaseName(context_.phase()),
                target_id_, dist);
  feedback_.text = buf;
  if (approach_) feedback_.text += "; " + approach_->Feedback().text;
  return true;
}

void FollowTask::PlanFollow(const tasks::TickContext& ctx, const people::Track& target_track,
                            bool searching, tasks::TaskStep* step) {
  const people::Track target = Coasted(target_track, ctx.stamp);
  FollowInput in;
  if (!searching && ctx.stamp - target_track.last_update <= options_.coast_predict_max) {
    // The goal follows the walking velocity: the tracker's direction (a turn into a door is
    // followed at once) at its speed low-passed over the gait (the leg's fore-aft swing).
    const Eigen::Vector2d v = target_track.velocity();
    const double speed = v.norm();
    if (walk_stamp_ < 0 || options_.velocity_smoothing <= 0) {
      walk_speed_ = speed;
    } else if (ctx.stamp > walk_stamp_) {
      const double a = 1.0 - std::exp(-(ctx.stamp - walk_stamp_) / options_.velocity_smoothing);
      walk_speed_ += a * (speed - walk_speed_);
    }
    walk_stamp_ = ctx.stamp;
    // The direction only while the tracker sees the person walk: a standing person's estimate is
    // noise of a few cm/s pointing anywhere, and with the speed still decaying through
    // standing_speed it would turn the kept heading around (a user who stops at a table would
    // seem to face away from it, and the robot drive round to the far side).
    if (speed > options_.follower.standing_speed) walk_direction_ = v / speed;
    in.target_walk_velocity = walk_speed_ * walk_direction_;
  }
  in.stamp = ctx.stamp;
  in.robot_pose = ctx.robot_pose;
  in.robot_velocity = ctx.robot_velocity;
  in.target = target;
  in.target_heading = heading_;
  if (ctx.people)
    for (const auto& t : *ctx.people) {
      if (t.id == target_track.id || !t.state.allFinite()) continue;
      if (OnStructure(ctx, t.PredictPosition(ctx.stamp - t.stamp))) continue;  // not a person
      in.others.push_back(Coasted(t, ctx.stamp));
    }
  in.scan = ctx.front_scan;
  in.map = ctx.map;
  auto plan = follower_.Plan(in);
  if (!plan) {
    step->finished = tasks::TaskState::kAborted;
    step->reason = "planning failed: " + plan.error().message;
    return;
  }
  plan_ = std::move(*plan);
  if (!searching) heading_ = plan_.person_heading;
  step->command = plan_.command;

  const Eigen::Vector2d p = target.PredictPosition(ctx.stamp - target.stamp);
  const double dist = std::hypot(p.x() - ctx.robot_pose.x, p.y() - ctx.robot_pose.y);
  const double speed =
      in.target_walk_velocity ? in.target_walk_velocity->norm() : target.velocity().norm();
  feedback_.values["distance_m"] = dist;
  feedback_.values["target_speed_mps"] = speed;
  feedback_.values["utility"] = plan_.utility;
  feedback_.paths["planned_trajectory"] = plan_.trajectory;
  char buf[160];
  if (searching)
    std::snprintf(buf, sizeof buf, "last seen %.2f m away%s", dist,
                  plan_.blocked ? "; path blocked, braking" : "");
  else
    std::snprintf(buf, sizeof buf, "following person %d at %.2f m (person %.2f m/s)%s", target_id_,
                  dist, speed, plan_.blocked ? "; path blocked, braking" : "");
  feedback_.text = buf;
}

}  // namespace semnav::follow
