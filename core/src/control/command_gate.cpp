#include "semnav/core/control/command_gate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "semnav/core/scan_points.h"

namespace semnav {

Status CommandGateOptions::Validate() const {
  if (!(std::isfinite(deadman_timeout) && deadman_timeout > 0))
    return MakeError(ErrorCode::kInvalidArgument, "deadman_timeout must be > 0");
  if (!(std::isfinite(max_sensor_age) && max_sensor_age > 0))
    return MakeError(ErrorCode::kInvalidArgument, "max_sensor_age must be > 0");
  if (auto s = collision.Validate(); !s) return s;
  return limits.Validate();
}

Status CheckPlannerEnvelope(const PlannerEnvelope& planner, const CommandGateOptions& gate) {
  const UnicycleLimits& p = planner.limits;
  const UnicycleLimits& g = gate.limits;
  auto bad = [](const std::string& what, double planned, double gated) {
    char buf[64];
    std::snprintf(buf, sizeof buf, " (planner %.3g, gate %.3g)", planned, gated);
    return MakeError(ErrorCode::kInvalidArgument, what + buf);
  };
  if (p.max_linear > g.max_linear)
    return bad("plans a higher forward speed than the gate lets through", p.max_linear,
               g.max_linear);
  if (p.min_linear < g.min_linear)
    return bad("plans a faster reverse than the gate lets through", p.min_linear, g.min_linear);
  if (p.max_angular > g.max_angular)
    return bad("plans a higher turn rate than the gate lets through", p.max_angular, g.max_angular);
  if (p.max_linear_accel > g.max_linear_accel)
    return bad("plans a higher linear acceleration than the gate lets through", p.max_linear_accel,
               g.max_linear_accel);
  if (p.max_angular_accel > g.max_angular_accel)
    return bad("plans a higher angular acceleration than the gate lets through",
               p.max_angular_accel, g.max_angular_accel);
  const double planned = planner.robot_radius + planner.margin;
  const double gated = gate.collision.robot_radius + gate.collision.margin;
  if (planned < gated)
    return bad("keeps less clearance (footprint + margin) than the gate checks", planned, gated);
  if (planner.person_radius < gate.collision.person_radius)
    return bad("plans around smaller people than the gate's bodies", planner.person_radius,
               gate.collision.person_radius);
  return OkStatus();
}

const char* SafetyStopReason(SafetyStop stop) {
  switch (stop) {
    case SafetyStop::kNone:
      return "";
    case SafetyStop::kEstop:
      return "emergency stop";
    case SafetyStop::kStaleLaser:
      return "stale laser";
    case SafetyStop::kStaleOdometry:
      return "stale odometry";
    case SafetyStop::kCollision:
      return "obstacle ahead";
  }
  return "";
}

CommandGate::CommandGate(const CommandGateOptions& options) : options_(options) {
  assert(options_.Validate().has_value());
}

Status CommandGate::SetTeleop(const Twist2& command, double stamp) {
  if (!std::isfinite(command.linear) || !std::isfinite(command.angular))
    return MakeError(ErrorCode::kInvalidArgument, "velocity command must be finite");
  if (estop_)
    return MakeError(ErrorCode::kFailedPrecondition,
                     "emergency stop is engaged; release it before driving");
  teleop_ = ClampVelocity(command, options_.limits);
  teleop_stamp_ = stamp;
  return OkStatus();
}

void CommandGate::EngageEstop() {
  estop_ = true;
  teleop_.reset();
}

void CommandGate::ReleaseEstop() { estop_ = false; }

bool CommandGate::TeleopActive(double now) const {
  return teleop_.has_value() && !estop_ && now - teleop_stamp_ <= options_.deadman_timeout;
}

Twist2 CommandGate::Output(double now) const {
  if (!TeleopActive(now)) return {};
  return *teleop_;
}

Twist2 CommandGate::Filter(const Twist2& autonomous, double now, const GateSensors& sensors) {
  return Run(autonomous, now, &sensors);
}

Twist2 CommandGate::Filter(const Twist2& autonomous, double now) {
  return Run(autonomous, now, nullptr);
}

Twist2 CommandGate::Run(const Twist2& autonomous, double now, const GateSensors* sensors) {
  SafetyStatus st;
  // 1. The request, within the velocity limits, rate-limited from the last output.
  const Twist2 desired = TeleopActive(now) ? *teleop_ : ClampVelocity(autonomous, options_.limits);
  const double dt = last_stamp_ ? std::max(0.0, now - *last_stamp_) : 0.0;
  Twist2 out = StepVelocity(last_, desired, dt, options_.limits);
  auto stop = [&](SafetyStop why) {
    st.stopped = true;
    st.stop = why;
    st.reason = SafetyStopReason(why);
    out = {};
  };
  if (sensors) {
    if (sensors->front_scan) st.laser_age = now - sensors->front_scan->stamp;
    if (sensors->odometry_stamp) st.odometry_age = now - *sensors->odometry_stamp;
  }
  // 2-3. E-stop, stale sensors.
  if (estop_) {
    stop(SafetyStop::kEstop);
  } else if (sensors && !(st.laser_age <= options_.max_sensor_age)) {
    stop(SafetyStop::kStaleLaser);
  } else if (sensors && !(st.odometry_age <= options_.max_sensor_age)) {
    stop(SafetyStop::kStaleOdometry);
  }
  // 4. The collision check against the newest scans, in the current base frame.
  if (sensors && sensors->front_scan) {
    // Where the base's stopping path starts: its measured velocity, or the last output where
    // that is faster (per component; the base may still be speeding up to it).
    Twist2 current = last_;
    if (sensors->odometry_twist && std::isfinite(sensors->odometry_twist->linear) &&
        std::isfinite(sensors->odometry_twist->angular)) {
      if (std::abs(sensors->odometry_twist->linear) > std::abs(current.linear))
        current.linear = sensors->odometry_twist->linear;
      if (std::abs(sensors->odometry_twist->angular) > std::abs(current.angular))
        current.angular = sensors->odometry_twist->angular;
    }
    std::vector<Eigen::Vector2d> points;
    const Pose2 base_from_odom = Inverse(sensors->odometry_pose);
    AppendScanPoints(*sensors->front_scan, Compose(base_from_odom, sensors->front_scan_pose),
                     &points);
    if (sensors->back_scan)
      AppendScanPoints(*sensors->back_scan, Compose(base_from_odom, sensors->back_scan_pose),
                       &points);
    if (sensors->people) {
      // Where each person is and will be while the command stops: now, halfway, at rest (and,
      // walking, where they may have stopped).
      const double t_stop = options_.collision.reaction_time +
                            std::max(std::abs(out.linear), std::abs(current.linear)) /
                                options_.limits.max_linear_accel;
      const Eigen::Matrix2d r = Eigen::Rotation2Dd(base_from_odom.theta).toRotationMatrix();
      for (const GatePerson& p : *sensors->people) {
        const Eigen::Vector2d c = TransformPoint(base_from_odom, p.position);
        const bool walking = p.velocity.allFinite() &&
                             p.velocity.norm() > options_.collision.person_predict_min_speed;
        const Eigen::Vector2d v =
            walking ? Eigen::Vector2d(r * p.velocity) : Eigen::Vector2d::Zero();
        for (double f : {0.0, 0.5, 1.0})
          AppendPersonOutline(c + f * t_stop * v, options_.collision, &points);
        if (walking)  // where a walker who just stopped stands: the track runs on past them
          AppendPersonOutline(c - options_.collision.person_lag_time * v, options_.collision,
                              &points);
      }
    }
    const CollisionVerdict v =
        CheckCommand(out, current, points, options_.limits, options_.collision);
    st.clearance = v.clearance;
    if (!st.stopped && v.scale < 1.0) {
      st.scale = v.scale;
      if (v.scale <= 0.0) {
        // The translation stops; the rotation stays (turning in place never moves the circular
        // footprint), so a planner whose arc is refused can still turn away: a robot pressed
        // against a wall (odometry drift) whose planner finds its arcs free would otherwise
        // stand there for good.
        // A base still rolling straightens or bends its braking path by turning: the turn is
        // kept only where that path is no worse than braking straight.
        const double turn = out.angular;
        stop(SafetyStop::kCollision);
        if (turn != 0.0) {
          const auto turning =
              CheckCommand({0.0, turn}, current, points, options_.limits, options_.collision);
          if (turning.free_length >= v.braking_free_length) out.angular = turn;
        }
        st.scale = 0.0;
      } else {
        out = {out.linear * v.scale, out.angular * v.scale};
        st.reason = SafetyStopReason(SafetyStop::kCollision);
      }
    }
  }
  last_ = out;
  last_stamp_ = now;
  status_ = std::move(st);
  return out;
}

}  // namespace semnav
