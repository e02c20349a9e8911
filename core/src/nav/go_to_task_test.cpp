#include "semnav/core/nav/go_to_task.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <vector>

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

// A 270° scan from the robot centre without ranges: `beams` beams, range_max m.
LaserScan ScanGeometry(int beams, double range_max) {
  LaserScan s;
  s.angle_min = -3 * std::numbers::pi / 4;
  s.angle_increment = 1.5 * std::numbers::pi / (beams - 1);
  s.range_min = 0.05;
  s.range_max = range_max;
  return s;
}

// The room's walls and round obstacles the map does not have (exact ray casting).
LaserScan Scan(const Pose2& robot, const std::vector<std::pair<Eigen::Vector2d, double>>& circles) {
  LaserScan s = ScanGeometry(1081, 20.0);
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
                const std::vector<std::pair<Eigen::Vector2d, double>>& circles, double max_time,
                const std::vector<people::Track>* people = nullptr) {
  RunResult out;
  const auto map = Room();
  Twist2 vel;
  UnicycleLimits limits;
  tasks::TickContext ctx;
  ctx.map = map.get();
  ctx.people = people;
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

// A goal the robot cannot reach although it stands within 0.3 m of it (a person stands on it, a
// soft cost for the planner, an obstacle for DWA): blocked_timeout must still end the task.
// (Counting every tick near the goal as progress, as the heading alignment there needs, blocked
// ticks included, kept it running until "out of recoveries".)
TEST(GoToTask, AbortsWhenAGoalCloseByCannotBeReached) {
  GoToGoal goal{{5.25, 2.0, 0.0}, true, "pose"};
  GoToTaskOptions o;
  o.max_backoffs = o.max_escapes = 0;  // only the timeout can end it ...
  o.backoff_delay = 40.0;              // ... before "out of recoveries" (2 x 40 s blocked)
  auto task = GoToTask::Create(Room(), goal, o);
  ASSERT_TRUE(task);
  people::Track person;
  person.id = 1;
  person.state << 5.45, 2.0, 0, 0;
  person.confirmed = true;
  const std::vector<people::Track> people{person};
  const RunResult r = Drive(**task, {5.0, 2.0, 0.0}, {{{5.45, 2.0}, 0.15}}, 240.0, &people);
  std::cout << "close-by goal: " << r.reason << " after " << r.time << " s, " << (*task)->backoffs()
            << " back-offs, " << (*task)->escapes() << " escapes\n";
  EXPECT_EQ(r.state, tasks::TaskState::kAborted) << "still running after " << r.time << " s";
  EXPECT_NE(r.reason.find("no collision-free way forward for 15 s"), std::string::npos) << r.reason;
  EXPECT_LT(r.time, 30.0);
  EXPECT_GT(r.min_clearance, 0.0);
}

// The back-off recovery is allowed away from a person the robot crept up to (inside their
// margin), never towards one: 0.56-0.59 m from the user, every point behind the robot is still
// within their 0.7 m margin.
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

// The lab beside door 214 (sim/worlds/office.json): the corridor's north wall at y = 1.2 with the
// door gap x 12.95-13.95, the room's west wall at x = 11.0, the door's leaf open into the room
// along x = 13.0 from its hinge (13.0, 1.2) to its tip (13.0, 2.1). As on the robot, the map
// has no door leaves (they move); the laser sees it (the scan ray-marched through a grid that
// has it, 1 cm cells, 1 deg beams).
std::shared_ptr<OccupancyGrid> LabBesideDoorLeaf(bool leaf, bool cabinet, double resolution) {
  auto g = std::make_shared<OccupancyGrid>();
  g->resolution = resolution;
  g->origin = {10.5, 0.5};
  g->width = static_cast<int>(std::lround(7.0 / resolution));   // to x = 17.5
  g->height = static_cast<int>(std::lround(5.0 / resolution));  // to y = 5.5
  g->cells.assign(static_cast<size_t>(g->width) * g->height, OccupancyGrid::kFree);
  // Cells whose centre lies within thickness / 2 of the segment (the world's walls are 0.1 m
  // thick, door leaves 0.04 m: sim/include/semnav/sim/world.h).
  auto wall = [&](Eigen::Vector2d a, Eigen::Vector2d b, double thickness) {
    for (int r = 0; r < g->height; ++r)
      for (int c = 0; c < g->width; ++c) {
        const Eigen::Vector2d p = g->CellCenter(c, r), e = b - a;
        const double t = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
        if ((p - (a + t * e)).norm() <= thickness / 2)
          g->cells[static_cast<size_t>(r) * g->width + c] = OccupancyGrid::kOccupied;
      }
  };
  wall({11.0, 1.2}, {12.95, 1.2}, 0.1);
  wall({13.95, 1.2}, {17.5, 1.2}, 0.1);
  wall({11.0, 1.2}, {11.0, 5.5}, 0.1);
  if (leaf) wall({13.0, 1.2}, {13.0, 2.1}, 0.04);
  if (cabinet) wall({11.9, 1.45}, {12.45, 1.45}, 0.4);  // against the wall, behind the robot
  return g;
}

LaserScan GridScan(const OccupancyGrid& g, const Pose2& robot) {
  LaserScan s = ScanGeometry(271, 6.0);
  for (int i = 0; i < 271; ++i) {
    const Eigen::Vector2d o(robot.x, robot.y);
    const Eigen::Vector2d d(std::cos(robot.theta + s.BeamAngle(i)),
                            std::sin(robot.theta + s.BeamAngle(i)));
    float range = std::numeric_limits<float>::infinity();
    for (double t = 0.02; t < s.range_max; t += 0.005) {
      const Eigen::Vector2i c = g.CellOf(o + t * d);
      if (!g.InBounds(c.x(), c.y())) break;
      if (g.At(c.x(), c.y()) == OccupancyGrid::kOccupied) {
        range = static_cast<float>(t);
        break;
      }
    }
    s.ranges.push_back(range);
  }
  return s;
}

// The robot stands 0.4 m beside a door's open leaf, facing past its tip; the go_to plans along
// the leaf and round its tip, and DWA finds no candidate making progress. It must get out, and a
// robot that cannot move must not count as making progress. With a cabinet behind the robot no
// back-off is free, and the escape recovery gets it out.
TEST(GoToTask, GetsOutFromBesideADoorLeaf) {
  int turned = 0;
  for (bool cabinet : {false, true})
    for (double theta : {0.97, 0.8, 0.6, -2.0}) {
      const auto map = LabBesideDoorLeaf(false, cabinet, 0.05);
      const auto world = LabBesideDoorLeaf(true, cabinet, 0.01);
      GoToGoal goal{{14.5, 3.9, std::numbers::pi / 2}, false, "pose"};
      GoToTaskOptions options;
      if (std::getenv("SEMNAV_GOTO_NO_ESCAPES")) options.max_escapes = 0;
      auto task = GoToTask::Create(map, goal, options);
      ASSERT_TRUE(task) << task.error().message;
      Pose2 pose{12.61, 1.82, theta};
      Twist2 vel;
      UnicycleLimits limits;
      tasks::TickContext ctx;
      ctx.map = map.get();
      std::optional<tasks::TaskStep> end;
      double min_gap = 1e9, t = 0.0;
      const LaserScan first = GridScan(*world, pose);
      ctx.robot_pose = pose;
      ctx.front_scan = &first;
      auto started = (*task)->Start(ctx);
      ASSERT_TRUE(started) << started.error().message;
      for (; t < 40.0 && !end; t += 0.025) {
        const LaserScan scan = GridScan(*world, pose);
        ctx.stamp = t;
        ctx.robot_pose = pose;
        ctx.robot_velocity = vel;
        ctx.front_scan = &scan;
        const tasks::TaskStep step = (*task)->Tick(ctx);
        if (step.finished) end = step;
        if (std::getenv("SEMNAV_DEBUG_GOTO") && static_cast<int>(std::lround(t / 0.025)) % 40 == 0)
          std::cout << "t=" << t << " pose " << pose.x << "," << pose.y << "," << pose.theta
                    << " cmd " << step.command.linear << "," << step.command.angular << " "
                    << (*task)->Feedback().text << "\n";
        vel = StepVelocity(vel, step.command, 0.025, limits);
        pose = IntegrateUnicycle(pose, vel, 0.025);
        // The leaf is the nearest obstacle here: gap between the footprint and the leaf segment.
        const double dy = std::clamp(pose.y, 1.2, 2.1);
        const double gap = std::hypot(pose.x - 13.0, pose.y - dy) - 0.02 - 0.3;
        min_gap = std::min(min_gap, gap);
      }
      ASSERT_TRUE(end.has_value()) << "heading " << theta << ": still running at " << t << " s at "
                                   << pose.x << ", " << pose.y;
      EXPECT_EQ(*end->finished, tasks::TaskState::kSucceeded)
          << "heading " << theta << ": " << end->reason << " after " << t << " s at " << pose.x
          << ", " << pose.y;
      // No contact, to the world grid's resolution (1 cm cells: the leaf's faces are known to 5
      // mm).
      EXPECT_GT(min_gap, -0.005) << "heading " << theta;
      if (cabinet) turned += (*task)->escapes() > 0;
      if (std::getenv("SEMNAV_DEBUG_GOTO"))
        std::cout << "cabinet " << cabinet << " heading " << theta << ": " << t << " s, "
                  << (*task)->backoffs() << " back-offs, " << (*task)->escapes() << " escapes\n";
    }
  EXPECT_GT(turned, 0) << "the cabinet never left the robot without a back-off";
}

TEST(GoToTask, RefusesBadInput) {
  GoToGoal goal{{std::nan(""), 2.0, 0.0}, true, "pose"};
  EXPECT_FALSE(GoToTask::Create(Room(), goal));
  goal.pose.x = 3.0;
  EXPECT_FALSE(GoToTask::Create(nullptr, goal));
  GoToTaskOptions o;
  o.replan_period = 0.0;
  EXPECT_EQ(GoToTask::Create(Room(), goal, o).error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(GoToTaskOptions{}.Validate());
  for (auto bad : std::vector<void (*)(GoToTaskOptions&)>{
           [](GoToTaskOptions& x) { x.escape_headings = 3; },
           [](GoToTaskOptions& x) { x.escape_distance = 0; },
           [](GoToTaskOptions& x) { x.escape_min_gain = -0.1; },
           [](GoToTaskOptions& x) { x.turn_tolerance = 0; },
           [](GoToTaskOptions& x) { x.turn_speed = std::numeric_limits<double>::infinity(); },
           [](GoToTaskOptions& x) { x.max_escapes = -1; }}) {
    GoToTaskOptions x;
    bad(x);
    EXPECT_FALSE(x.Validate());
  }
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
