#include "semnav/core/control/command_gate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "../people/synthetic_scan_test_util.h"

namespace semnav {
namespace {

TEST(CommandGate, DeadmanStopsAfterTimeout) {
  CommandGate gate;  // 0.5 s deadman
  ASSERT_TRUE(gate.SetTeleop({0.5, 0.2}, 10.0).has_value());
  EXPECT_DOUBLE_EQ(gate.Output(10.0).linear, 0.5);
  EXPECT_DOUBLE_EQ(gate.Output(10.49).angular, 0.2);
  EXPECT_TRUE(gate.TeleopActive(10.5));
  EXPECT_FALSE(gate.TeleopActive(10.51));
  EXPECT_DOUBLE_EQ(gate.Output(10.51).linear, 0.0);
  EXPECT_DOUBLE_EQ(gate.Output(10.51).angular, 0.0);
  // A fresh command re-arms it.
  ASSERT_TRUE(gate.SetTeleop({0.3, 0.0}, 11.0).has_value());
  EXPECT_DOUBLE_EQ(gate.Output(11.2).linear, 0.3);
}

TEST(CommandGate, LimitsAreEnforced) {
  CommandGateOptions opt;
  opt.limits.max_linear = 0.7;
  CommandGate gate(opt);
  ASSERT_TRUE(gate.SetTeleop({3.0, 0.0}, 0.0).has_value());
  EXPECT_DOUBLE_EQ(gate.Output(0.1).linear, 0.7);
}

TEST(CommandGate, EstopLatchesUntilReleased) {
  CommandGate gate;
  ASSERT_TRUE(gate.SetTeleop({0.5, 0.0}, 0.0).has_value());
  gate.EngageEstop();
  EXPECT_DOUBLE_EQ(gate.Output(0.1).linear, 0.0);
  EXPECT_FALSE(gate.SetTeleop({0.5, 0.0}, 0.2).has_value());
  EXPECT_DOUBLE_EQ(gate.Output(0.2).linear, 0.0);
  gate.ReleaseEstop();
  // The old command does not resume by itself after the release.
  EXPECT_DOUBLE_EQ(gate.Output(0.3).linear, 0.0);
  ASSERT_TRUE(gate.SetTeleop({0.5, 0.0}, 0.4).has_value());
  EXPECT_DOUBLE_EQ(gate.Output(0.5).linear, 0.5);
}

TEST(CommandGate, FilterPrioritizesEstopThenTeleopThenAutonomous) {
  CommandGateOptions opt;
  opt.limits.max_linear = 0.8;
  opt.limits.max_linear_accel = 100.0;  // no ramp: this test is about the sources
  opt.limits.max_angular_accel = 100.0;
  CommandGate gate(opt);
  gate.Filter({}, -0.1);
  EXPECT_DOUBLE_EQ(gate.Filter({2.0, 0.1}, 0.0).linear, 0.8);  // clamped autonomous
  EXPECT_DOUBLE_EQ(gate.Filter({NAN, 0.1}, 0.1).linear, 0.0);
  ASSERT_TRUE(gate.SetTeleop({-0.1, 0.0}, 1.0).has_value());
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 1.2).linear, -0.1);  // teleop overrides
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 2.0).linear, 0.5);   // deadman lapsed
  gate.EngageEstop();
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 2.1).linear, 0.0);
  EXPECT_TRUE(gate.status().stopped);
  EXPECT_EQ(gate.status().reason, "emergency stop");
}

// Acceleration limits hold for every source: the output ramps from the gate's last output.
TEST(CommandGate, AccelerationIsLimitedForTasksAndTeleop) {
  CommandGate gate;  // 1 m/s^2, 3 rad/s^2
  const double dt = 0.025;
  double t = 0.0;
  gate.Filter({}, t);
  Twist2 out;
  for (int i = 1; i <= 8; ++i) {
    t += dt;
    out = gate.Filter({1.0, 1.5}, t);  // a task asks for full speed at once
    EXPECT_NEAR(out.linear, i * 0.025, 1e-12);
    EXPECT_NEAR(out.angular, i * 0.075, 1e-12);
  }
  // Teleop reverses: the output decelerates through zero at the limit.
  ASSERT_TRUE(gate.SetTeleop({-0.3, 0.0}, t).has_value());
  t += dt;
  out = gate.Filter({1.0, 1.5}, t);
  EXPECT_NEAR(out.linear, 0.2 - 0.025, 1e-12);
  EXPECT_NEAR(out.angular, 0.6 - 0.075, 1e-12);
  for (int i = 0; i < 40; ++i) {
    t += dt;
    ASSERT_TRUE(gate.SetTeleop({-0.3, 0.0}, t).has_value());  // the app keeps sending
    out = gate.Filter({}, t);
  }
  EXPECT_NEAR(out.linear, -0.3, 1e-12);
  EXPECT_NEAR(out.angular, 0.0, 1e-12);
  // The deadman lapses: an ordinary stop, ramped at the deceleration limit.
  t += 0.6;
  out = gate.Filter({}, t);
  EXPECT_NEAR(out.linear, 0.0, 1e-12);  // 0.5 s at 1 m/s^2 covers 0.3 m/s
  EXPECT_FALSE(gate.status().stopped);
}

// A full-circle scan at the base origin: a wall across x = wall_x (none if <= 0), and circles;
// no return (infinity) beyond 30 m.
LaserScan ScanOf(double stamp, double wall_x,
                 std::vector<std::pair<Eigen::Vector2d, double>> circles = {}) {
  people::testing::SyntheticScanGeometry g;
  g.angle_min = -M_PI;
  g.angle_increment = 2 * M_PI / 720;
  g.beams = 720;
  g.range_min = 0.05;
  g.range_max = 30.0;
  g.stamp = stamp;
  std::vector<people::testing::WallSegment> walls;
  if (wall_x > 0) walls.push_back({{wall_x, -1e4}, {wall_x, 1e4}});
  LaserScan s = people::testing::RayCastScan(g, circles, walls, INFINITY);
  for (float& r : s.ranges)
    if (r > 30.0f) r = INFINITY;
  return s;
}

CommandGateOptions FastRamp() {
  CommandGateOptions o;
  o.limits.max_linear_accel = 1000.0;  // immediate: these tests are about the sensor rules
  o.limits.max_angular_accel = 1000.0;
  return o;
}

TEST(CommandGate, StaleLaserOrOdometryStopsTheRobot) {
  CommandGate gate(FastRamp());  // 0.3 s max sensor age
  GateSensors in;
  in.odometry_stamp = 0.0;
  // No scan yet.
  EXPECT_EQ(gate.Filter({0.5, 0.0}, 0.0, in).linear, 0.0);
  EXPECT_TRUE(gate.status().stopped);
  EXPECT_EQ(gate.status().reason, "stale laser");
  const LaserScan scan = ScanOf(1.0, 0.0);
  in.front_scan = &scan;
  in.odometry_stamp = 1.0;
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 1.0, in).linear, 0.5);
  EXPECT_FALSE(gate.status().stopped);
  EXPECT_EQ(gate.status().reason, "");
  in.odometry_stamp = 1.29;
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 1.29, in).linear, 0.5);  // just inside the limit
  EXPECT_NEAR(gate.status().laser_age, 0.29, 1e-12);
  in.odometry_stamp = 1.31;
  EXPECT_EQ(gate.Filter({0.5, 0.0}, 1.31, in).linear, 0.0);
  EXPECT_EQ(gate.status().reason, "stale laser");
  EXPECT_EQ(gate.status().stop, SafetyStop::kStaleLaser);
  // Teleop is stopped too.
  ASSERT_TRUE(gate.SetTeleop({0.3, 0.0}, 1.31).has_value());
  EXPECT_EQ(gate.Filter({}, 1.32, in).linear, 0.0);
  // Fresh laser, stale odometry.
  const LaserScan fresh = ScanOf(1.4, 0.0);
  in.front_scan = &fresh;
  in.odometry_stamp = 1.0;
  EXPECT_EQ(gate.Filter({0.5, 0.0}, 1.4, in).linear, 0.0);
  EXPECT_EQ(gate.status().reason, "stale odometry");
  in.odometry_stamp.reset();
  EXPECT_EQ(gate.Filter({0.5, 0.0}, 1.4, in).linear, 0.0);
  EXPECT_EQ(gate.status().reason, "stale odometry");
  // Both fresh again: driving resumes (no latch; the task decides what to do meanwhile).
  in.odometry_stamp = 1.45;
  EXPECT_DOUBLE_EQ(gate.Filter({0.5, 0.0}, 1.45, in).linear, 0.3);  // teleop still fresh
}

// Ramps the gate (default limits) up to `cmd` with a clear view, 25 ms ticks from *t.
void RampTo(CommandGate& gate, const Twist2& cmd, double* t, GateSensors in, LaserScan clear) {
  for (int i = 0; i < 60; ++i) {
    *t += 0.025;
    clear.stamp = *t;
    in.front_scan = &clear;
    in.odometry_stamp = *t;
    gate.Filter(cmd, *t, in);
  }
  ASSERT_FALSE(gate.status().stopped) << gate.status().reason;
}

// The geometry of the collision tests below is laid out for a 5 cm margin (the default is 2 cm).
CommandGateOptions FiveCentimetreMargin() {
  CommandGateOptions o;
  o.collision.margin = 0.05;
  return o;
}

TEST(CommandGate, PersonSteppingInFrontStopsTheCommand) {
  CommandGate gate(FiveCentimetreMargin());  // default limits: stopping from 0.8 m/s takes 0.36 m
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {0.8, 0.0}, &t, in, ScanOf(0.0, 5.0));
  EXPECT_NEAR(gate.status().clearance, 4.7, 0.01);
  EXPECT_EQ(gate.status().scale, 1.0);
  // A person (two legs) steps in 0.74 m ahead of the base centre: braking at once still fits.
  t += 0.025;
  const LaserScan person = ScanOf(t, 5.0, {{{0.74, 0.1}, 0.06}, {{0.74, -0.1}, 0.06}});
  in.front_scan = &person;
  in.odometry_stamp = t;
  const Twist2 out = gate.Filter({0.8, 0.0}, t, in);
  EXPECT_LT(out.linear, 0.8);
  EXPECT_GT(out.linear, 0.0);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
  EXPECT_FALSE(gate.status().stopped);
  EXPECT_LT(gate.status().scale, 1.0);
  // Closer still: a full stop, reported as one; the command's rotation stays while the base
  // still rolls (turning away brakes no worse than straight), and turning away in place is
  // allowed.
  t += 0.025;
  const LaserScan closer = ScanOf(t, 5.0, {{{0.40, 0.1}, 0.06}, {{0.40, -0.1}, 0.06}});
  in.front_scan = &closer;
  in.odometry_stamp = t;
  const Twist2 refused = gate.Filter({0.8, 0.3}, t, in);
  EXPECT_EQ(refused.linear, 0.0);
  EXPECT_NEAR(refused.angular, 0.075, 1e-12);  // ramping towards 0.3 at the limit
  EXPECT_TRUE(gate.status().stopped);
  EXPECT_EQ(gate.status().stop, SafetyStop::kCollision);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
  t += 0.025;
  in.odometry_stamp = t;
  in.odometry_twist = Twist2{0.0, 0.075};                            // the base has come to rest
  EXPECT_NEAR(gate.Filter({0.0, 1.0}, t, in).angular, 0.15, 1e-12);  // ramping, not blocked
  EXPECT_FALSE(gate.status().stopped);
}

// The stopping path starts at the base's measured velocity. After a stop the gate's own output
// is zero while the base still rolls at 0.6 m/s: a slow command that would stop in time from
// the gate's output is refused, because the base is not there (measured in the randomized
// scenario test: the base drove into a person standing beside its path this way).
TEST(CommandGate, TheBaseBrakesFromItsMeasuredVelocity) {
  CommandGate gate;
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {0.0, 0.0}, &t, in, ScanOf(0.0, 5.0));
  const std::vector<GatePerson> people = {{{0.76, 0.0}, {0.0, 0.0}}};  // 0.14 m beyond the rim
  in.people = &people;
  const LaserScan scan = ScanOf(t, 5.0);
  in.front_scan = &scan;
  t += 0.025;
  in.odometry_stamp = t;
  in.odometry_twist = Twist2{0.0, 0.0};
  EXPECT_GT(gate.Filter({0.3, 0.0}, t, in).linear, 0.0);  // at rest: 0.3 m/s is fine
  EXPECT_EQ(gate.status().scale, 1.0);
  in.odometry_twist = Twist2{0.6, 0.0};  // the base still rolls at 0.6 m/s (0.21 m to stop)
  t += 0.025;
  in.odometry_stamp = t;
  EXPECT_EQ(gate.Filter({0.3, 0.0}, t, in).linear, 0.0);
  EXPECT_TRUE(gate.status().stopped);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
}

// The newest scan is moved into the current base frame by odometry: a wall 2 m ahead seen from
// where the robot was 1.3 m ago is 0.7 m ahead now.
TEST(CommandGate, CollisionCheckUsesOdometrySinceTheScan) {
  CommandGate gate;
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {1.0, 0.0}, &t, in, ScanOf(0.0, 2.0));
  EXPECT_EQ(gate.status().scale, 1.0);
  const LaserScan scan = ScanOf(t, 2.0);  // seen from the odometry origin
  in.front_scan = &scan;
  in.front_scan_pose = {0.0, 0.0, 0.0};
  in.odometry_pose = {1.3, 0.0, 0.0};
  t += 0.025;
  in.odometry_stamp = t;
  EXPECT_LT(gate.Filter({1.0, 0.0}, t, in).linear, 0.95);
  EXPECT_NEAR(gate.status().clearance, 0.4, 0.01);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
  // Turned away from the wall (facing +y): free again.
  in.odometry_pose = {1.3, 0.0, M_PI / 2};
  t += 0.025;
  in.odometry_stamp = t;
  gate.Filter({1.0, 0.0}, t, in);
  EXPECT_EQ(gate.status().scale, 1.0);
  EXPECT_EQ(gate.status().reason, "");
}

// A tracked person counts with their body (person_radius around the track), not just the legs the
// ankle-height laser sees: the legs 0.55 m ahead leave room, the body does not.
TEST(CommandGate, TrackedPeopleCountWithTheirBody) {
  CommandGate gate(FiveCentimetreMargin());
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {0.8, 0.0}, &t, in, ScanOf(0.0, 5.0));
  // Legs seen side by side (walking across), 0.12 m either side of the centre at x = 0.75.
  t += 0.025;
  const LaserScan legs = ScanOf(t, 5.0, {{{0.75, 0.12}, 0.05}, {{0.75, -0.12}, 0.05}});
  in.front_scan = &legs;
  in.odometry_stamp = t;
  gate.Filter({0.8, 0.0}, t, in);
  EXPECT_EQ(gate.status().scale, 1.0);  // the legs alone: 0.36 m stopping path fits
  const std::vector<GatePerson> people = {{{0.75, 0.0}, {0.0, 0.0}}};
  in.people = &people;
  t += 0.025;
  in.odometry_stamp = t;
  const Twist2 out = gate.Filter({0.8, 0.0}, t, in);
  EXPECT_LT(out.linear, 0.5);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
  EXPECT_NEAR(gate.status().clearance, 0.75 - gate.options().collision.person_radius - 0.3, 0.01);
}

// A person about to step into the path counts where they will be while the robot stops.
TEST(CommandGate, APersonSteppingInIsAnticipated) {
  CommandGate gate;
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {0.8, 0.0}, &t, in, ScanOf(0.0, 5.0));
  // 0.9 m ahead, 0.9 m to the left: clear of the path now.
  std::vector<GatePerson> people = {{{0.9, 0.9}, {0.0, 0.0}}};
  in.people = &people;
  const LaserScan clear = ScanOf(t + 0.05, 5.0);
  in.front_scan = &clear;
  t += 0.025;
  in.odometry_stamp = t;
  gate.Filter({0.8, 0.0}, t, in);
  EXPECT_EQ(gate.status().scale, 1.0);
  EXPECT_FALSE(gate.status().stopped) << gate.status().reason;
  // Walking across at 1.2 m/s towards the path: within the 0.85 s stop they reach y ~ -0.1.
  people[0].velocity = {0.0, -1.2};
  t += 0.025;
  in.odometry_stamp = t;
  gate.Filter({0.8, 0.0}, t, in);
  EXPECT_LT(gate.status().scale, 1.0);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
}

// A walking track also counts a little behind itself: the tracker runs on past a person who
// stops. Walking away ahead at 0.7 m/s, 0.80 m ahead: the body 0.07 m back leaves 0.11 m, less
// than the 0.15 m the base needs to stop from 0.5 m/s.
TEST(CommandGate, AWalkerWhoStoppedBehindTheTrackIsAnticipated) {
  CommandGate gate;
  GateSensors in;
  double t = 0.0;
  RampTo(gate, {0.5, 0.0}, &t, in, ScanOf(0.0, 5.0));
  std::vector<GatePerson> people = {{{0.80, 0.0}, {0.0, 0.0}}};  // standing: 0.18 m free
  in.people = &people;
  const LaserScan clear = ScanOf(t + 0.05, 5.0);
  in.front_scan = &clear;
  t += 0.025;
  in.odometry_stamp = t;
  gate.Filter({0.5, 0.0}, t, in);
  EXPECT_EQ(gate.status().scale, 1.0);
  people[0].velocity = {0.7, 0.0};
  t += 0.025;
  in.odometry_stamp = t;
  gate.Filter({0.5, 0.0}, t, in);
  EXPECT_LT(gate.status().scale, 1.0);
  EXPECT_EQ(gate.status().reason, "obstacle ahead");
}

TEST(CommandGate, OptionsValidate) {
  CommandGateOptions o;
  EXPECT_TRUE(o.Validate().has_value());
  o.max_sensor_age = 0.0;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.collision.person_lag_time = -1.0;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.collision.margin = -1;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.limits.max_linear_accel = 0;
  EXPECT_FALSE(o.Validate().has_value());
}

// One source of truth for the limits: a planner may plan slower, gentler and wider than the gate,
// never faster, harder or narrower.
TEST(CommandGate, PlannerEnvelopeMustLieWithinTheGate) {
  const CommandGateOptions gate;
  PlannerEnvelope p;
  p.limits = gate.limits;
  p.robot_radius = gate.collision.robot_radius;
  p.margin = gate.collision.margin;
  p.person_radius = gate.collision.person_radius;
  EXPECT_TRUE(CheckPlannerEnvelope(p, gate).has_value());
  PlannerEnvelope slower = p;
  slower.limits.max_linear = 0.5 * gate.limits.max_linear;
  slower.limits.max_linear_accel = 0.5 * gate.limits.max_linear_accel;
  slower.margin += 0.1;
  slower.person_radius += 0.1;
  EXPECT_TRUE(CheckPlannerEnvelope(slower, gate).has_value());
  auto refused = [&](PlannerEnvelope q, const std::string& what) {
    const Status s = CheckPlannerEnvelope(q, gate);
    ASSERT_FALSE(s.has_value()) << what;
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(s.error().message.find(what), std::string::npos) << s.error().message;
  };
  PlannerEnvelope q = p;
  q.limits.max_linear += 0.1;
  refused(q, "forward speed");
  q = p;
  q.limits.min_linear -= 0.1;
  refused(q, "reverse");
  q = p;
  q.limits.max_angular += 0.1;
  refused(q, "turn rate");
  q = p;
  q.limits.max_linear_accel += 0.1;
  refused(q, "linear acceleration");
  q = p;
  q.limits.max_angular_accel += 0.1;
  refused(q, "angular acceleration");
  q = p;
  q.margin -= 0.01;
  refused(q, "clearance");
  q = p;
  q.person_radius = 0.2;
  refused(q, "smaller people");
}

TEST(CommandGate, RejectsNonFiniteCommands) {
  CommandGate gate;
  auto s = gate.SetTeleop({NAN, 0.0}, 0.0);
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace semnav
