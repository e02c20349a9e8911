#include "semnav/core/nav/go_to_task.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <numbers>

#include "semnav/core/motion/unicycle.h"

namespace semnav::nav {
namespace {

// A 12 m x 4 m room (0.05 m cells) with walls on its border.
std::shared_ptr<const OccupancyGrid> Room() {
  auto g = std::make_shared<OccupancyGrid>();
  g->resolution = 0.05;
  g->origin = {0.0, 0.0};
  g->width = 240;
  g->height = 80;
  g->cells.assign(static_cast<size_t>(g->width) * g->height, OccupancyGrid::kFree);
  for (int c = 0; c < g->width; ++c)
    for (int r = 0; r < g->height; ++r)
      if (c < 2 || r < 2 || c >= g->width - 2 || r >= g->height - 2)
        g->cells[static_cast<size_t>(r) * g->width + c] = OccupancyGrid::kOccupied;
  return g;
}

// A 270° scan from the robot centre hitting the room's walls and round obstacles the map does not
// have (exact ray casting).
LaserScan Scan(const Pose2& robot, const std::vector<std::pair<Eigen::Vector2d, double>>& circles) {
  LaserScan s;
  s.angle_min = -3 * std::numbers::pi / 4;
  s.angle_increment = std::numbers::pi / 720;
  s.range_min = 0.05;
  s.range_max = 20.0;
  for (int i = 0; i < 1081; ++i) {
    const double a = robot.theta + s.BeamAngle(i);
    const Eigen::Vector2d o(robot.x, robot.y), d(std::cos(a), std::sin(a));
    double best = s.range_max;
    // Walls: the inner faces of the border at x = 0.1, 11.9 and y = 0.1, 3.9.
    for (double wx : {0.1, 11.9})
      if (std::abs(d.x()) > 1e-9) {
        const double t = (wx - o.x()) / d.x();
        if (t > 0) best = std::min(best, t);
      }
    for (double wy : {0.1, 3.9})
      if (std::abs(d.y()) > 1e-9) {
        const double t = (wy - o.y()) / d.y();
        if (t > 0) best = std::min(best, t);
      }
    for (const auto& [c, r] : circles) {
      const Eigen::Vector2d oc = o - c;
      const double b = oc.dot(d), disc = b * b - (oc.squaredNorm() - r * r);
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 0) best = std::min(best, t);
    }
    s.ranges.push_back(best >= s.range_max ? std::numeric_limits<float>::infinity()
                                           : static_cast<float>(best));
  }
  return s;
}

struct RunResult {
  tasks::TaskState state = tasks::TaskState::kExecuting;
  std::string reason;
  Pose2 pose;
  double min_clearance = 1e9;  // m, robot centre to the obstacles' surface minus robot radius
  int replans = 0;
  double time = 0.0;
};

RunResult Drive(GoToTask& task, Pose2 pose,
                const std::vector<std::pair<Eigen::Vector2d, double>>& circles, double max_time) {
  RunResult out;
  const auto map = Room();
  Twist2 vel;
  UnicycleLimits limits;
  tasks::TickContext ctx;
  ctx.map = map.get();
  const double dt = 0.025;
  bool started = false;
  for (double t = 0; t < max_time; t += dt) {
    const LaserScan scan = Scan(pose, circles);
    ctx.stamp = t;
    ctx.robot_pose = pose;
    ctx.robot_velocity = vel;
    ctx.front_scan = &scan;
    if (!started) {
      started = true;
      if (auto s = task.Start(ctx); !s) {
        out.state = tasks::TaskState::kAborted;
        out.reason = s.error().message;
        return out;
      }
    }
    const tasks::TaskStep step = task.Tick(ctx);
    if (step.finished) {
      out.state = *step.finished;
      out.reason = step.reason;
      break;
    }
    if (std::getenv("SEMNAV_DEBUG_GOTO") && static_cast<int>(std::lround(t / dt)) % 40 == 0)
      std::cout << "t=" << t << " pose " << pose.x << "," << pose.y << "," << pose.theta << " cmd "
                << step.command.linear << "," << step.command.angular << " "
                << task.Feedback().text << "\n";
    vel = StepVelocity(vel, step.command, dt, limits);
    pose = IntegrateUnicycle(pose, vel, dt);
    for (const auto& [c, r] : circles)
      out.min_clearance = std::min(out.min_clearance, (Eigen::Vector2d(pose.x, pose.y) - c).norm() - r - 0.3);
    out.time = t;
  }
  out.pose = pose;
  out.replans = task.replans();
  return out;
}

TEST(GoToTask, ArrivesAtAPoseWithItsHeading) {
  GoToGoal goal{{10.0, 2.0, std::numbers::pi / 2}, false, "pose"};
  auto task = GoToTask::Create(Room(), goal);
  ASSERT_TRUE(task) << task.error().message;
  const RunResult r = Drive(**task, {1.0, 2.0, 0.0}, {}, 60.0);
  EXPECT_EQ(r.state, tasks::TaskState::kSucceeded) << r.reason;
  EXPECT_EQ(r.reason, "arrived");
  EXPECT_LT(std::hypot(r.pose.x - 10.0, r.pose.y - 2.0), 0.2);
  EXPECT_LT(std::abs(WrapAngle(r.pose.theta - std::numbers::pi / 2)), 0.1);
  const auto fb = (*task)->Feedback();
  EXPECT_TRUE(fb.paths.count("static_path"));
  EXPECT_TRUE(fb.paths.count("dynamic_path"));
  EXPECT_EQ(fb.values.at("distance_remaining_m"), 0.0);
}

// An obstacle the map does not have stands on the straight path: DWA reports blocked or steers
// around; either way the task must get past it without touching it and arrive.
TEST(GoToTask, GoesAroundAnUnmappedObstacle) {
  GoToGoal goal{{10.0, 2.0, 0.0}, true, "pose"};
  auto task = GoToTask::Create(Room(), goal);
  ASSERT_TRUE(task);
  const RunResult r = Drive(**task, {1.0, 2.0, 0.0}, {{{5.5, 2.0}, 0.5}}, 90.0);
  EXPECT_EQ(r.state, tasks::TaskState::kSucceeded) << r.reason;
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_LT(std::hypot(r.pose.x - 10.0, r.pose.y - 2.0), 0.2);
}

// A wall of obstacles across the room: no way through; the task aborts with a reason.
TEST(GoToTask, AbortsWhenTheWayIsBlocked) {
  GoToGoal goal{{10.0, 2.0, 0.0}, true, "pose"};
  GoToTaskOptions o;
  o.blocked_timeout = 5.0;
  o.max_backoffs = 1;  // each back-off and creep back takes ~14 s here
  auto task = GoToTask::Create(Room(), goal, o);
  ASSERT_TRUE(task);
  std::vector<std::pair<Eigen::Vector2d, double>> wall;
  for (double y = 0.1; y < 4.0; y += 0.3) wall.push_back({{5.0, y}, 0.2});
  const RunResult r = Drive(**task, {1.0, 2.0, 0.0}, wall, 60.0);
  EXPECT_EQ(r.state, tasks::TaskState::kAborted);
  EXPECT_NE(r.reason.find("blocked"), std::string::npos) << r.reason;
  EXPECT_EQ((*task)->backoffs(), 1);
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_LT(r.pose.x, 5.0);
}

// The back-off recovery is allowed away from a person the robot crept up to (inside their
// margin), never towards one. Measured (browser door scenario): the approach go_to stood
// "blocked" 0.56-0.59 m from the user for 15 s, no back-off, because every point behind was
// still within 0.7 m of them.
TEST(GoToTask, BacksOffAwayFromAPersonButNotIntoOne) {
  GoToGoal goal{{10.0, 2.0, 0.0}, true, "pose"};
  auto task = GoToTask::Create(Room(), goal);
  ASSERT_TRUE(task);
  tasks::TickContext ctx;
  ctx.robot_pose = {4.0, 2.0, 0.0};
  auto person = [](double x, double y) {
    people::Track t;
    t.id = 1;
    t.state << x, y, 0, 0;
    t.confirmed = true;
    return std::vector<people::Track>{t};
  };
  std::vector<people::Track> ahead = person(4.55, 2.0), beside = person(4.1, 2.55),
                             behind = person(3.45, 2.0), nobody;
  ctx.people = &nobody;
  EXPECT_TRUE((*task)->RearIsFree(ctx, 0.3));
  ctx.people = &ahead;  // 0.55 m in front: backing away
  EXPECT_TRUE((*task)->RearIsFree(ctx, 0.3));
  ctx.people = &beside;  // 0.56 m to the side, a little ahead: backing away too
  EXPECT_TRUE((*task)->RearIsFree(ctx, 0.3));
  ctx.people = &behind;  // 0.55 m behind: backing into them
  EXPECT_FALSE((*task)->RearIsFree(ctx, 0.3));
  ctx.robot_pose = {0.5, 2.0, 0.0};  // the wall 0.4 m behind
  ctx.people = &nobody;
  EXPECT_FALSE((*task)->RearIsFree(ctx, 0.3));
}

TEST(GoToTask, RefusesBadInput) {
  GoToGoal goal{{std::nan(""), 2.0, 0.0}, true, "pose"};
  EXPECT_FALSE(GoToTask::Create(Room(), goal));
  goal.pose.x = 3.0;
  EXPECT_FALSE(GoToTask::Create(nullptr, goal));
  GoToTaskOptions o;
  o.replan_period = 0.0;
  EXPECT_EQ(GoToTask::Create(Room(), goal, o).error().code, ErrorCode::kInvalidArgument);
  // A goal inside the wall: Start fails (kNotFound), so the task aborts with the planner's reason.
  goal.pose = {0.02, 2.0, 0.0};
  auto task = GoToTask::Create(Room(), goal);
  ASSERT_TRUE(task);
  const RunResult r = Drive(**task, {1.0, 2.0, 0.0}, {}, 1.0);
  EXPECT_EQ(r.state, tasks::TaskState::kAborted);
  EXPECT_NE(r.reason.find("blocked"), std::string::npos) << r.reason;
}

TEST(GoToTask, HumansFromTracksUseHeadingAndPrediction) {
  people::Track t;
  t.id = 4;
  t.state << 1.0, 2.0, 0.5, 0.0;
  t.heading = 0.3;
  const auto h = HumansFromTracks({t}, 2.0);
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].id, 4);
  EXPECT_DOUBLE_EQ(h[0].orientation, 0.3);
  ASSERT_TRUE(h[0].goal.has_value());
  EXPECT_DOUBLE_EQ(h[0].goal->x(), 2.0);
}

}  // namespace
}  // namespace semnav::nav
