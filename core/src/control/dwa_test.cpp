#include "semnav/core/control/dwa.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

namespace semnav::control {
namespace {

using Segment = std::pair<Eigen::Vector2d, Eigen::Vector2d>;
constexpr float kNoReturn = std::numeric_limits<float>::infinity();

// A world of wall segments, seen by a 1081-beam, 270 degree front laser mounted 0.2 m ahead of
// the base centre.
struct World {
  std::vector<Segment> walls;
  double range_sigma = 0.0;  // m, Gaussian range noise of the scan
  mutable std::mt19937 rng{7};

  void AddBox(double cx, double cy, double hx, double hy) {
    const Eigen::Vector2d a(cx - hx, cy - hy), b(cx + hx, cy - hy), c(cx + hx, cy + hy),
        d(cx - hx, cy + hy);
    walls.insert(walls.end(), {{a, b}, {b, c}, {c, d}, {d, a}});
  }

  LaserScan Scan(const Pose2& robot) const {
    LaserScan s;
    s.mount = {0.2, 0.0, 0.0};
    s.angle_min = -0.75 * M_PI;
    s.angle_increment = 1.5 * M_PI / 1080;
    s.range_min = 0.05;
    s.range_max = 20.0;
    s.ranges.assign(1081, kNoReturn);
    const Pose2 sensor = Compose(robot, s.mount);
    const Eigen::Vector2d o(sensor.x, sensor.y);
    for (size_t i = 0; i < s.ranges.size(); ++i) {
      const double ang = sensor.theta + s.BeamAngle(i);
      const Eigen::Vector2d dir(std::cos(ang), std::sin(ang));
      double best = kNoReturn;
      for (const auto& [a, b] : walls) {
        // o + t dir = a + u (b - a)
        const Eigen::Vector2d e = b - a;
        const double den = dir.x() * (-e.y()) - dir.y() * (-e.x());
        if (std::abs(den) < 1e-12) continue;
        const Eigen::Vector2d r = a - o;
        const double t = (r.x() * (-e.y()) - r.y() * (-e.x())) / den;
        const double u = (dir.x() * r.y() - dir.y() * r.x()) / den;
        if (t > 0 && u >= 0 && u <= 1) best = std::min(best, t);
      }
      if (range_sigma > 0 && std::isfinite(best))
        best += std::normal_distribution<double>(0.0, range_sigma)(rng);
      if (best <= s.range_max) s.ranges[i] = static_cast<float>(best);
    }
    return s;
  }

  double Distance(const Eigen::Vector2d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [a, b] : walls) {
      const Eigen::Vector2d e = b - a;
      const double t = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
      best = std::min(best, (p - (a + t * e)).norm());
    }
    return best;
  }
};

// A path through the given corners, sampled every 5 cm (as the grid planner delivers it).
std::vector<Eigen::Vector2d> Path(const std::vector<Eigen::Vector2d>& corners) {
  std::vector<Eigen::Vector2d> out{corners.front()};
  for (size_t i = 1; i < corners.size(); ++i) {
    const Eigen::Vector2d d = corners[i] - corners[i - 1];
    const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / 0.05)));
    for (int k = 1; k <= n; ++k) out.push_back(corners[i - 1] + d * (static_cast<double>(k) / n));
  }
  return out;
}

struct RunResult {
  DwaOutput::State state = DwaOutput::State::kTracking;
  Pose2 pose;
  Twist2 velocity;
  double min_obstacle_distance = std::numeric_limits<double>::infinity();
  double max_speed = 0.0;
  double min_y = 0.0, max_y = 0.0;
  int cycles = 0;
  int limit_violations = 0;
  bool blocked_seen = false;
  std::vector<DwaOutput> outputs;
};

// Closed loop at the control period: the base follows each command with StepVelocity (as the
// simulator's base does) and moves by IntegrateUnicycle. Stops at kGoalReached (or kBlocked when
// stop_on_blocked), or after max_time. `vel`: the initial velocity.
RunResult RunLoop(DwaPlanner& planner, const World& world, const std::vector<Eigen::Vector2d>& path,
                  Pose2 pose, std::optional<double> goal_theta, double max_time,
                  bool stop_on_blocked = true, bool keep_outputs = false, Twist2 vel = {}) {
  const DwaOptions& o = planner.options();
  const double T = o.control_period;
  RunResult r;
  for (double t = 0; t < max_time; t += T) {
    const LaserScan scan = world.Scan(pose);
    DwaInput in;
    in.pose = pose;
    in.velocity = vel;
    in.path = &path;
    in.goal_theta = goal_theta;
    in.scan = &scan;
    auto res = planner.Compute(in);
    EXPECT_TRUE(res.has_value());
    if (!res) break;
    const DwaOutput& out = *res;
    ++r.cycles;
    const Twist2 c = out.command;
    const double tol = 1e-9;
    if (c.linear > o.limits.max_linear + tol || c.linear < o.limits.min_linear - tol ||
        std::abs(c.angular) > o.limits.max_angular + tol ||
        std::abs(c.linear - vel.linear) > o.limits.max_linear_accel * T + tol ||
        std::abs(c.angular - vel.angular) > o.limits.max_angular_accel * T + tol)
      ++r.limit_violations;
    if (keep_outputs) r.outputs.push_back(out);
    r.state = out.state;
    if (out.state == DwaOutput::State::kBlocked) r.blocked_seen = true;
    vel = StepVelocity(vel, c, T, o.limits);
    pose = IntegrateUnicycle(pose, vel, T);
    if (out.state == DwaOutput::State::kGoalReached) break;
    if (stop_on_blocked && out.state == DwaOutput::State::kBlocked) break;
    r.min_obstacle_distance = std::min(r.min_obstacle_distance, world.Distance({pose.x, pose.y}));
    r.max_speed = std::max(r.max_speed, vel.linear);
    r.min_y = std::min(r.min_y, pose.y);
    r.max_y = std::max(r.max_y, pose.y);
  }
  r.pose = pose;
  r.velocity = vel;
  return r;
}

double DistanceTo(const Pose2& p, const Eigen::Vector2d& q) {
  return (Eigen::Vector2d(p.x, p.y) - q).norm();
}

// Reached `goal` and stands there, within the limits, never closer than the robot radius to an
// obstacle, never blocked.
void ExpectReachedSafely(const RunResult& r, const DwaOptions& o, const Eigen::Vector2d& goal) {
  EXPECT_EQ(r.state, DwaOutput::State::kGoalReached);
  EXPECT_LE(DistanceTo(r.pose, goal), o.goal_tolerance);
  EXPECT_EQ(r.limit_violations, 0);
  EXPECT_GE(r.min_obstacle_distance, o.robot_radius);
  EXPECT_FALSE(r.blocked_seen);
}

TEST(DwaOptions, Validate) {
  EXPECT_TRUE(DwaOptions{}.Validate());
  EXPECT_TRUE(DwaPlanner::Create({}));
  auto rejects = [](auto mutate) {
    DwaOptions o;
    mutate(o);
    EXPECT_FALSE(o.Validate());
    auto p = DwaPlanner::Create(o);
    ASSERT_FALSE(p);
    EXPECT_EQ(p.error().code, ErrorCode::kInvalidArgument);
  };
  rejects([](DwaOptions& o) { o.control_period = 0; });
  rejects([](DwaOptions& o) { o.sim_dt = std::numeric_limits<double>::quiet_NaN(); });
  rejects([](DwaOptions& o) { o.sim_time = 0.3; });  // cannot see its own stopping distance
  rejects([](DwaOptions& o) { o.linear_samples = 0; });
  rejects([](DwaOptions& o) { o.angular_samples = 0; });
  rejects([](DwaOptions& o) { o.robot_radius = -0.1; });
  rejects([](DwaOptions& o) { o.safety_margin = -0.01; });
  rejects([](DwaOptions& o) { o.lookahead = 0; });
  rejects([](DwaOptions& o) { o.heading_weight = -1; });
  rejects([](DwaOptions& o) {
    o.heading_weight = o.clearance_weight = o.velocity_weight = o.path_weight = 0;
  });
  rejects([](DwaOptions& o) { o.rotate_in_place_angle = 4.0; });
  rejects([](DwaOptions& o) { o.goal_decel = 2.0; });  // above max_linear_accel
  rejects([](DwaOptions& o) { o.grid_resolution = 0.0001; });
  rejects([](DwaOptions& o) { o.goal_tolerance = 0; });
  rejects([](DwaOptions& o) { o.yaw_tolerance = std::numeric_limits<double>::infinity(); });
  rejects([](DwaOptions& o) { o.goal_turn_min_angle = -0.1; });
  rejects([](DwaOptions& o) { o.limits.max_linear_accel = 0; });
}

TEST(DwaPlanner, RejectsInvalidInput) {
  DwaPlanner planner;
  const std::vector<Eigen::Vector2d> path{{0, 0}, {1, 0}};
  const std::vector<Eigen::Vector2d> empty;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto code = [&](DwaInput in) {
    auto r = planner.Compute(in);
    return r ? std::optional<ErrorCode>() : std::optional<ErrorCode>(r.error().code);
  };
  DwaInput ok;
  ok.path = &path;
  EXPECT_TRUE(planner.Compute(ok));
  DwaInput in = ok;
  in.path = nullptr;
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
  in.path = &empty;
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
  in = ok;
  in.pose.theta = nan;
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
  in = ok;
  in.velocity.linear = std::numeric_limits<double>::infinity();
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
  in = ok;
  in.goal_theta = nan;
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
  const std::vector<Eigen::Vector2d> bad_path{{0, 0}, {nan, 1}};
  in = ok;
  in.path = &bad_path;
  EXPECT_EQ(code(in), ErrorCode::kInvalidArgument);
}

TEST(DwaPlanner, FollowsStraightPathInCorridor) {
  World world;
  world.walls = {{{-1, -1.2}, {8, -1.2}}, {{-1, 1.2}, {8, 1.2}}, {{7.5, -1.2}, {7.5, 1.2}}};
  const auto path = Path({{0, 0}, {6, 0}});
  DwaPlanner planner;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 30.0);
  ExpectReachedSafely(r, planner.options(), {6.0, 0.0});
  EXPECT_GT(r.max_speed, 0.9);                  // it drives, not creeps
  EXPECT_LT(std::max(-r.min_y, r.max_y), 0.1);  // and stays on the path
  EXPECT_NEAR(r.velocity.linear, 0.0, 1e-12);   // reached = standing
  EXPECT_NEAR(r.velocity.angular, 0.0, planner.options().limits.max_angular_accel * 0.025);
}

TEST(DwaPlanner, FollowsLShapedPath) {
  // A 2 m wide corridor: east along y = 0, then north along x = 4.
  World world;
  world.walls = {{{-1, -1}, {5, -1}},
                 {{5, -1}, {5, 5}},  // outer
                 {{-1, 1}, {3, 1}},
                 {{3, 1}, {3, 5}},  // inner
                 {{-1, -1}, {-1, 1}}};
  const auto path = Path({{0, 0}, {4, 0}, {4, 4}});
  DwaPlanner planner;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 40.0);
  ExpectReachedSafely(r, planner.options(), {4.0, 4.0});
}

TEST(DwaPlanner, StopsInFrontOfObstacleOnPath) {
  // A wall across the corridor at x = 3.
  World world;
  world.walls = {{{-1, -1}, {8, -1}}, {{-1, 1}, {8, 1}}, {{3, -1}, {3, 1}}};
  const auto path = Path({{0, 0}, {6, 0}});
  DwaPlanner planner;
  // Keep running after kBlocked (commands brake): the robot must come to rest before the wall.
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 30.0,
                              /*stop_on_blocked=*/false);
  EXPECT_TRUE(r.blocked_seen);
  EXPECT_EQ(r.state, DwaOutput::State::kBlocked);
  EXPECT_EQ(r.limit_violations, 0);
  EXPECT_GE(r.min_obstacle_distance, planner.options().robot_radius);
  EXPECT_LT(r.pose.x, 3.0 - planner.options().robot_radius);
  EXPECT_GT(r.pose.x, 2.0);  // it did drive up to the obstacle
  EXPECT_NEAR(r.velocity.linear, 0.0, 1e-9);
}

TEST(DwaPlanner, ExtraObstaclePointsBlockLikeScanReturns) {
  // No scan, the obstacle comes as map-frame points (e.g. a tracked person) just beyond the
  // footprint margin.
  DwaPlanner planner;
  const auto path = Path({{0, 0}, {4, 0}});
  DwaInput in;
  in.path = &path;
  in.pose = {0, 0, 0};
  auto free_run = planner.Compute(in);
  ASSERT_TRUE(free_run);
  EXPECT_EQ(free_run->state, DwaOutput::State::kTracking);
  EXPECT_GT(free_run->command.linear, 0.0);
  for (double y = -1.5; y <= 1.5; y += 0.05) in.obstacles.emplace_back(0.405, y);
  auto blocked = planner.Compute(in);
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->state, DwaOutput::State::kBlocked);
  EXPECT_EQ(blocked->command.linear, 0.0);
  EXPECT_EQ(blocked->command.angular, 0.0);
  EXPECT_NEAR(blocked->clearance, 0.405, 1e-9);
}

TEST(DwaPlanner, InadmissibleWhenItCannotStopInTime) {
  // Driving at full speed towards a wall 0.45 m beyond the footprint margin: braking needs
  // 0.5 m plus a period of latency, so no velocity of the window is admissible.
  DwaPlanner planner;
  const DwaOptions& o = planner.options();
  const auto path = Path({{0, 0}, {6, 0}});
  DwaInput in;
  in.path = &path;
  in.velocity = {1.0, 0.0};
  const double wall = o.robot_radius + o.safety_margin + 0.45;
  for (double y = -2; y <= 2; y += 0.02) in.obstacles.emplace_back(wall, y);
  auto r = planner.Compute(in);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->admissible, 0);
  EXPECT_EQ(r->state, DwaOutput::State::kBlocked);
  EXPECT_NEAR(r->command.linear, 1.0 - o.limits.max_linear_accel * o.control_period, 1e-12);
  // With the wall 0.6 m beyond the margin it can still stop: the fastest admissible velocity
  // satisfies v T + v^2 / (2 a) <= 0.6.
  in.obstacles.clear();
  for (double y = -2; y <= 2; y += 0.02)
    in.obstacles.emplace_back(o.robot_radius + o.safety_margin + 0.6, y);
  r = planner.Compute(in);
  ASSERT_TRUE(r);
  EXPECT_GT(r->admissible, 0);
  EXPECT_EQ(r->state, DwaOutput::State::kTracking);
  const double v = r->command.linear;
  EXPECT_LE(v * o.control_period + v * v / (2 * o.limits.max_linear_accel), 0.6 + 1e-9);
}

TEST(DwaPlanner, StopsForAnObstacleAppearingAhead) {
  // Cruising at full speed when a wall shows up 0.6 m beyond the footprint margin: braking at the
  // limit takes 0.5 m (plus a period of latency), so the robot can and must stop short of it.
  DwaPlanner planner;
  const DwaOptions& o = planner.options();
  World world;
  const double wall = o.robot_radius + o.safety_margin + 0.6;
  world.walls = {{{wall, -3}, {wall, 3}}};
  const auto path = Path({{0, 0}, {6, 0}});
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 10.0,
                              /*stop_on_blocked=*/false, false, Twist2{1.0, 0.0});
  EXPECT_TRUE(r.blocked_seen);
  EXPECT_EQ(r.limit_violations, 0);
  EXPECT_GE(r.min_obstacle_distance, o.robot_radius);
  EXPECT_NEAR(r.velocity.linear, 0.0, 1e-9);
}

TEST(DwaPlanner, AvoidsSmallObstacleBesideThePath) {
  // A 0.2 m box whose edge is 0.2 m from the path line: following the line would touch it.
  World world;
  world.AddBox(3.0, 0.3, 0.1, 0.1);
  const auto path = Path({{0, 0}, {6, 0}});
  DwaPlanner planner;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 30.0);
  ExpectReachedSafely(r, planner.options(), {6.0, 0.0});
  EXPECT_LT(r.min_y, -0.1);  // it swerved away from the box
}

TEST(DwaPlanner, PassesObstacleInCorridorWithRangeNoise) {
  // A box beside the path in a corridor (1.2 m between box and wall) seen with 2 cm range noise:
  // the robot passes with clearance to spare instead of at the hard limit, where the noise would
  // make every candidate inadmissible mid-pass.
  World world;
  world.AddBox(3.0, 0.3, 0.1, 0.1);
  world.walls.push_back({{-1, -1.0}, {8, -1.0}});
  world.walls.push_back({{-1, 1.2}, {8, 1.2}});
  world.range_sigma = 0.02;
  const auto path = Path({{0, 0}, {6, 0}});
  DwaPlanner planner;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 30.0);
  ExpectReachedSafely(r, planner.options(), {6.0, 0.0});
  EXPECT_GE(r.min_obstacle_distance,
            planner.options().robot_radius + planner.options().safety_margin);
}

TEST(DwaPlanner, RespectsGoalTheta) {
  World world;
  const auto path = Path({{0, 0}, {3, 0}});
  DwaPlanner planner;
  const double yaw = M_PI / 2;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, yaw, 30.0);
  EXPECT_EQ(r.state, DwaOutput::State::kGoalReached);
  EXPECT_LE(DistanceTo(r.pose, {3, 0}), planner.options().goal_tolerance);
  EXPECT_LE(std::abs(WrapAngle(r.pose.theta - yaw)), planner.options().yaw_tolerance);
  EXPECT_EQ(r.limit_violations, 0);
  // Orientation free: it stops without turning.
  DwaPlanner free_planner;
  const RunResult f = RunLoop(free_planner, world, path, {0, 0, 0}, std::nullopt, 30.0);
  EXPECT_EQ(f.state, DwaOutput::State::kGoalReached);
  EXPECT_LT(std::abs(f.pose.theta), 0.2);
}

TEST(DwaPlanner, RotatesInPlaceWhenPathIsBehind) {
  World world;
  const auto path = Path({{0, 0}, {-3, 0}});
  DwaPlanner planner;
  const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 30.0, true,
                              /*keep_outputs=*/true);
  EXPECT_EQ(r.state, DwaOutput::State::kGoalReached);
  EXPECT_LE(DistanceTo(r.pose, {-3, 0}), planner.options().goal_tolerance);
  EXPECT_EQ(r.limit_violations, 0);
  ASSERT_FALSE(r.outputs.empty());
  EXPECT_TRUE(r.outputs.front().rotating);
  // While rotating in place the robot does not drive.
  int rotating = 0;
  for (const auto& out : r.outputs)
    if (out.rotating) {
      ++rotating;
      EXPECT_EQ(out.command.linear, 0.0);
    }
  EXPECT_GT(rotating, 10);
}

// Near the goal the approach speed cap still leaves the base too fast to turn onto a goal that
// lies beside it: it must turn first instead of circling the goal 0.1-0.15 m away for good.
TEST(DwaPlanner, TurnsOntoAGoalBesideItInsteadOfCirclingIt) {
  World world;
  for (double side : {0.12, 0.2, 0.35}) {
    for (double bearing : {1.2, 1.45}) {
      // The path came from behind the robot and ends at the goal, `bearing` rad to its left.
      const Eigen::Vector2d goal(side * std::cos(bearing), side * std::sin(bearing));
      const auto path = Path({{-1.0, 0.0}, {0.0, 0.0}, goal});
      DwaPlanner planner;
      const RunResult r = RunLoop(planner, world, path, {0, 0, 0}, std::nullopt, 15.0, true, false,
                                  Twist2{0.3, 0.0});
      EXPECT_EQ(r.state, DwaOutput::State::kGoalReached)
          << "goal " << side << " m at " << bearing << " rad; ended at " << r.pose.x << ", "
          << r.pose.y;
      EXPECT_EQ(r.limit_violations, 0);
    }
  }
}

TEST(DwaPlanner, IgnoresNanAndInfBeams) {
  World world;
  world.walls = {{{1.5, -2}, {1.5, 2}}};
  const Pose2 pose{0, 0, 0.3};
  const auto path = Path({{0, 0}, {1.0, 1.0}});
  const LaserScan clean = world.Scan(pose);
  // Same returns; beams without a return become NaN, a few others fall below range_min.
  LaserScan noisy = clean;
  int replaced = 0;
  for (size_t i = 0; i < noisy.ranges.size(); ++i)
    if (!std::isfinite(noisy.ranges[i])) {
      noisy.ranges[i] = (i % 3 == 0) ? 0.01f : std::numeric_limits<float>::quiet_NaN();
      ++replaced;
    }
  ASSERT_GT(replaced, 100);
  DwaPlanner planner;
  DwaInput in;
  in.pose = pose;
  in.velocity = {0.3, 0.1};
  in.path = &path;
  in.scan = &clean;
  auto a = planner.Compute(in);
  in.scan = &noisy;
  auto b = planner.Compute(in);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->command.linear, b->command.linear);
  EXPECT_EQ(a->command.angular, b->command.angular);
  EXPECT_EQ(a->admissible, b->admissible);
  EXPECT_TRUE(std::isfinite(b->clearance));
  // A scan of nothing but NaN is no scan at all.
  LaserScan all_nan = clean;
  std::fill(all_nan.ranges.begin(), all_nan.ranges.end(), std::numeric_limits<float>::quiet_NaN());
  in.scan = &all_nan;
  auto c = planner.Compute(in);
  in.scan = nullptr;
  auto d = planner.Compute(in);
  ASSERT_TRUE(c && d);
  EXPECT_EQ(c->command.linear, d->command.linear);
  EXPECT_EQ(c->command.angular, d->command.angular);
  EXPECT_EQ(c->clearance, std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace semnav::control
