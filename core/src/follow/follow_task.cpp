#include "semnav/core/follow/follow_task.h"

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
  if (!(std::isfinite(reacquire_radius) && reacquire_radius >= 0))
    return bad("reacquire_radius must be >= 0");
  return follower.Validate();
}

FollowTask::FollowTask(const FollowTaskOptions& options)
    : options_(options), follower_(options.follower) {}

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
  feedback_ = {};
  feedback_.target_person = target_id_;
  return OkStatus();
}

tasks::TaskStep FollowTask::Tick(const tasks::TickContext& ctx) {
  tasks::TaskStep step;
  const people::Track* target = FindTarget(ctx);
  if (!target && ctx.people) {
    // Tracking may have been re-initialized: adopt a new track where the person should be.
    const Eigen::Vector2d expect = last_target_.PredictPosition(
        std::min(ctx.stamp - last_target_.stamp, options_.lost_timeout));
    double best = options_.reacquire_radius;
    for (const auto& t : *ctx.people) {
      if (!t.state.allFinite() || t.last_update < last_seen_) continue;
      const double d = (t.PredictPosition(ctx.stamp - t.stamp) - expect).norm();
      if (d <= best) {
        best = d;
        target = &t;
      }
    }
    if (target) {
      target_id_ = target->id;
      ++reacquisitions_;
    }
  }
  feedback_.target_person = target_id_;
  feedback_.values["reacquisitions"] = reacquisitions_;
  if (!target) {
    const double missing = ctx.stamp - last_seen_;
    feedback_.values["lost_s"] = missing;
    if (missing > options_.lost_timeout) {
      step.finished = tasks::TaskState::kAborted;
      step.reason = "target lost";
      feedback_.text = "target lost: person " + std::to_string(target_id_) + " not tracked for " +
                       std::to_string(missing) + " s";
      return step;
    }
    feedback_.text = "person " + std::to_string(target_id_) + " not tracked; waiting";
    step.command = {};  // stop and wait for the tracker
    return step;
  }
  last_target_ = *target;
  last_seen_ = ctx.stamp;
  feedback_.values["lost_s"] = 0.0;

  FollowInput in;
  in.stamp = ctx.stamp;
  in.robot_pose = ctx.robot_pose;
  in.robot_velocity = ctx.robot_velocity;
  in.target = *target;
  in.target_heading = heading_;
  if (ctx.people)
    for (const auto& t : *ctx.people)
      if (t.id != target_id_) in.others.push_back(t);
  in.scan = ctx.front_scan;
  in.map = ctx.map;
  auto plan = follower_.Plan(in);
  if (!plan) {
    step.finished = tasks::TaskState::kAborted;
    step.reason = "planning failed: " + plan.error().message;
    return step;
  }
  plan_ = std::move(*plan);
  heading_ = plan_.person_heading;
  step.command = plan_.command;

  const Eigen::Vector2d p = target->PredictPosition(ctx.stamp - target->stamp);
  const double dist = std::hypot(p.x() - ctx.robot_pose.x, p.y() - ctx.robot_pose.y);
  const double speed = target->velocity().norm();
  feedback_.values["distance_m"] = dist;
  feedback_.values["target_speed_mps"] = speed;
  feedback_.values["utility"] = plan_.utility;
  feedback_.paths["planned_trajectory"] = plan_.trajectory;
  char buf[160];
  std::snprintf(buf, sizeof buf, "following person %d at %.2f m (person %.2f m/s)%s", target_id_,
                dist, speed, plan_.blocked ? "; path blocked, braking" : "");
  feedback_.text = buf;
  return step;
}

}  // namespace semnav::follow
