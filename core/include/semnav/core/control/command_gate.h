// The last stage before a velocity command leaves for the base (motion safety). Every
// command source goes through it: a fresh teleop command (0.5 s deadman) overrides the running
// task's command; then, in this order:
//   1. velocity limits, then acceleration limits from the gate's own last output (StepVelocity
//      over the time since the previous call), so no source can jerk the base;
//   2. latched emergency stop -> zero;
//   3. stale sensors -> zero: the newest front scan or odometry older than max_sensor_age (or
//      none yet);
//   4. the collision check (collision_check.h) against the newest front and back scans, moved
//      into the current base frame by odometry, and the tracked people's bodies, with the base's
//      stopping path simulated from its measured velocity: the command is scaled down (v and w
//      together) so the robot can stop before the grown footprint reaches a return; if it
//      cannot, the translation stops and the command's rotation is kept while turning brakes no
//      worse than braking straight (turning in place never moves the circular footprint).
// Stops 2-4 are applied at once, not rate-limited: the base brakes as hard as it can, which is
// what an emergency stop is for. The deadman lapse and a task ending are ordinary zero requests
// and ramp down at the deceleration limit. Time is passed in, never read.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/control/collision_check.h"
#include "semnav/core/motion/unicycle.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav {

struct CommandGateOptions {
  double deadman_timeout = 0.5;  // s; a teleop command older than this is dropped (robot stops)
  UnicycleLimits limits = BaseLimits();  // the base's velocity/acceleration limits, all commands
  // s, robot clock: the robot stops while the newest front scan or odometry is older than this.
  // 12 periods of the 40 Hz front laser (a late scan or two is no fault); a person walking at
  // 1.5 m/s moves 0.45 m in it, less than the 0.6 m the robot needs to stop from 1 m/s.
  double max_sensor_age = 0.3;
  CollisionCheckOptions collision;  // footprint, margin and reaction time of the last check

  Status Validate() const;
};

struct GatePerson {
  Eigen::Vector2d position{0, 0};  // m, odometry frame
  Eigen::Vector2d velocity{0, 0};  // m/s, odometry frame
};

// The robot's sensors as the gate sees them this tick. Pointers are valid for the call only.
struct GateSensors {
  const LaserScan* front_scan = nullptr;  // newest front scan (null: none yet)
  Pose2 front_scan_pose;                  // odometry-frame base pose when it was taken
  const LaserScan* back_scan = nullptr;   // newest back scan (obstacles only; may be null)
  Pose2 back_scan_pose;                   // odometry-frame base pose when it was taken
  // Tracked people (odometry frame; may be null): their bodies (person_radius) count as
  // obstacles too, beyond the legs the front laser sees, where they are now and where their
  // velocity takes them within the command's stopping time (a person stepping into the path).
  const std::vector<GatePerson>* people = nullptr;
  std::optional<double> odometry_stamp;  // s, newest odometry (nullopt: none yet)
  Pose2 odometry_pose;                   // odometry-frame base pose now
  // m/s, rad/s: the base's measured velocity now (odometry twist; nullopt: not measured). The
  // collision check starts the base's stopping path from it, or from the gate's last output
  // when that is faster (a base still speeding up to it): a base brakes at its limits, so a
  // command that drops faster than that is not where the base goes.
  std::optional<Twist2> odometry_twist;
};

// What a planner assumes about the base and the people when it forward-simulates its commands.
struct PlannerEnvelope {
  UnicycleLimits limits;       // velocity and acceleration limits it plans with
  double robot_radius = 0.3;   // m, footprint circle
  double margin = 0.0;         // m, clearance it keeps beyond the footprint (its hard limit)
  double person_radius = 0.0;  // m, body of a tracked person it plans around
};

// One source of truth for the robot's limits: OK when a planner plans within the gate, i.e.
// every command it can send passes the gate's velocity and acceleration limits unchanged, and it
// keeps at least the gate's clearance (robot_radius + margin) from laser returns and at least
// the gate's person_radius around each tracked person; else kInvalidArgument naming the first
// violation. A planner outside the gate has its commands rewritten or stopped by it without
// knowing why, and waits: measured, go_to planning people as 0.2 m bodies against the gate's
// 0.25 m drove up to the user and was held there for good.
Status CheckPlannerEnvelope(const PlannerEnvelope& planner, const CommandGateOptions& gate);

enum class SafetyStop { kNone, kEstop, kStaleLaser, kStaleOdometry, kCollision };
// "", "emergency stop", "stale laser", "stale odometry", "obstacle ahead".
const char* SafetyStopReason(SafetyStop stop);

// What the gate did to the last command (published in the robot state).
struct SafetyStatus {
  bool stopped = false;                 // the gate forced zero (e-stop, stale sensor, obstacle)
  SafetyStop stop = SafetyStop::kNone;  // why, when stopped
  // Why the gate changed the command ("" when it passed unchanged): the stop reason, or
  // "obstacle ahead" when the collision check slowed it down (scale < 1).
  std::string reason;
  double scale = 1.0;  // collision-check factor applied to (v, w)
  double clearance = std::numeric_limits<double>::infinity();  // m, footprint rim to nearest return
  double laser_age = std::numeric_limits<double>::infinity();  // s, newest front scan
  double odometry_age = std::numeric_limits<double>::infinity();  // s, newest odometry
};

class CommandGate {
 public:
  explicit CommandGate(const CommandGateOptions& options = {});

  // A teleop command received at `stamp` (s). Rejected while the e-stop is engaged.
  Status SetTeleop(const Twist2& command, double stamp);
  // Latches the emergency stop: output is zero until Release().
  void EngageEstop();
  void ReleaseEstop();
  bool estop_engaged() const { return estop_; }
  // True while a teleop command is fresh at time `now`.
  bool TeleopActive(double now) const;

  // The teleop request at time `now`: zero when e-stopped or the deadman has lapsed, otherwise
  // the latest teleop command clamped to the velocity limits (before rate limiting and checks).
  Twist2 Output(double now) const;
  // The command to send at `now` when an autonomous source (a task; zero when idle) wants
  // `autonomous` (non-finite values become zero): the full chain of the header comment.
  // Updates status(). Call once per control tick.
  Twist2 Filter(const Twist2& autonomous, double now, const GateSensors& sensors);
  // The same without the sensor rules (3, 4): limits, teleop and e-stop only. For offline
  // experiments that drive the simulator directly; the robot loop uses the checked overload.
  Twist2 Filter(const Twist2& autonomous, double now);

  const SafetyStatus& status() const { return status_; }
  const CommandGateOptions& options() const { return options_; }

 private:
  Twist2 Run(const Twist2& autonomous, double now, const GateSensors* sensors);

  CommandGateOptions options_;
  bool estop_ = false;
  std::optional<Twist2> teleop_;
  double teleop_stamp_ = 0.0;
  Twist2 last_;                       // the last command sent
  std::optional<double> last_stamp_;  // when it was sent
  SafetyStatus status_;
};

}  // namespace semnav
