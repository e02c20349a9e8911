#include "semnav/core/follow/context_behaviors.h"

#include <gtest/gtest.h>

#include <cmath>

#include "grid_test_util.h"
#include "semnav/core/follow/follow_task.h"
#include "semnav/core/motion/unicycle.h"

namespace semnav::follow {
namespace {

people::Track User(double x, double y, double vx = 0, double vy = 0, double stamp = 0) {
  people::Track t;
  t.id = 1;
  t.state << x, y, vx, vy;
  t.stamp = t.last_update = stamp;
  t.confirmed = true;
  return t;
}

using testing::Occupy;

// 10 x 10 m free grid centred on the origin.
OccupancyGrid FreeGrid() { return testing::FreeMap(200, 200, {-5, -5}); }

// A table (1.2 x 0.6 m, centre (0, 1.5)) as an unlabeled horizontal landmark; the user stands
// 0.4 m south of it.
tasks::ContextLandmark Table(bool labeled = false) {
  tasks::ContextLandmark l;
  l.id = 7;
  l.labeled = labeled;
  l.horizontal = true;
  l.height = 0.75;
  l.hull = {{-0.6, 1.2}, {0.6, 1.2}, {0.6, 1.8}, {-0.6, 1.8}};
  l.centroid = {0, 1.5};
  return l;
}

struct Scene {
  OccupancyGrid grid = FreeGrid();
  tasks::SemanticContext semantic;
  Scene() { Occupy(&grid, -0.6, 0.6, 1.2, 1.8); }
  ContextInput In(double stamp, const people::Track& user, double heading,
                  Pose2 robot = {0, -0.4, M_PI / 2}) const {
    ContextInput in;
    in.stamp = stamp;
    in.robot_pose = robot;
    in.user = user;
    in.user.stamp = stamp;
    in.user_heading = heading;
    in.semantic = &semantic;
    in.map = &grid;
    return in;
  }
  // The user stands still (at `user`, facing `heading`) for one update at each stamp.
  void Stand(ContextMachine* m, std::initializer_list<double> stamps,
             const people::Track& user = User(0, 0.8), double heading = M_PI / 2) const {
    for (double t : stamps) m->Update(In(t, user, heading));
  }
};

std::vector<ContextPhase> Phases(const std::vector<ContextTransition>& ts) {
  std::vector<ContextPhase> out;
  for (const auto& t : ts) out.push_back(t.to);
  return out;
}

TEST(ContextScore, VisibilityCostAndScoreFollowThePaper) {
  const Eigen::Vector2d lm(0, 2), usr(0, 0);
  EXPECT_DOUBLE_EQ(VisibilityCost(lm, lm, usr), -1.0);       // at the landmark
  EXPECT_DOUBLE_EQ(VisibilityCost(usr, lm, usr), 1.0);       // at the user
  EXPECT_NEAR(VisibilityCost({3, 1}, lm, usr), 0.0, 1e-12);  // equidistant
  // (d(p,LM) - d(p,usr)) / d(usr,LM) at p = (0, 3): (1 - 3) / 2.
  EXPECT_DOUBLE_EQ(VisibilityCost({0, 3}, lm, usr), -1.0);
  const Eigen::Vector2d p(1, 0.5);
  const double cv = (std::hypot(1, 1.5) - std::hypot(1, 0.5)) / 2.0;
  EXPECT_NEAR(VisibilityCost(p, lm, usr), cv, 1e-12);
  EXPECT_NEAR(LabelingScore(p, lm, usr, 0.25), 1.0 - cv - 0.25, 1e-12);
  EXPECT_DOUBLE_EQ(VisibilityCost(p, usr, usr), 0.0);  // degenerate group
}

TEST(ContextScore, ObstacleCostIsTheInflationModel) {
  ObstacleCostOptions o;
  OccupancyGrid g = FreeGrid();
  Occupy(&g, 1.0, 1.05, -0.03, 0.03);  // the cells centred at (1.025, +-0.025)
  ObstacleCost cost(o, nullptr, {}, &g);
  EXPECT_DOUBLE_EQ(cost.CostOfDistance(0.1), 1.0);
  EXPECT_DOUBLE_EQ(cost.CostOfDistance(o.robot_radius), 1.0);
  EXPECT_DOUBLE_EQ(cost.CostOfDistance(o.inflation_radius + 0.01), 0.0);
  EXPECT_NEAR(cost.CostOfDistance(0.4), 252.0 / 253.0 * std::exp(-10.0 * 0.1), 1e-12);
  EXPECT_GT(cost.CostOfDistance(0.35), cost.CostOfDistance(0.45));
  EXPECT_DOUBLE_EQ(cost.Global({1.025, 0.0}), 1.0);
  EXPECT_DOUBLE_EQ(cost.Global({-2, 0}), 0.0);
  const double mid = cost.Global({1.025, 0.42});
  EXPECT_GT(mid, 0.0);
  EXPECT_LT(mid, 1.0);
  EXPECT_DOUBLE_EQ(cost.Local({1.0, 0.0}), 0.0);  // no scan
  // The laser: a wall 1 m ahead.
  LaserScan scan;
  scan.angle_min = -0.5;
  scan.angle_increment = 0.01;
  scan.range_min = 0.1;
  scan.range_max = 10;
  for (int i = 0; i <= 100; ++i) scan.ranges.push_back(1.0 / std::cos(scan.BeamAngle(i)));
  ObstacleCost local(o, &scan, {}, nullptr);
  EXPECT_DOUBLE_EQ(local.Local({1.0, 0.1}), 1.0);
  EXPECT_DOUBLE_EQ(local.Local({0.0, 0.0}), 0.0);
  EXPECT_DOUBLE_EQ(local.At({0.6, 0.0}), local.Local({0.6, 0.0}));
}

TEST(ContextScore, DistanceToHull) {
  const auto h = Table().hull;
  EXPECT_DOUBLE_EQ(DistanceToHull({0, 1.5}, h), 0.0);
  EXPECT_NEAR(DistanceToHull({0, 0.8}, h), 0.4, 1e-12);
  EXPECT_NEAR(DistanceToHull({1.6, 1.5}, h), 1.0, 1e-12);
  EXPECT_NEAR(DistanceToHull({0, 0}, {{3, 4}}), 5.0, 1e-12);
  EXPECT_TRUE(std::isinf(DistanceToHull({0, 0}, {})));
}

TEST(ContextOptions, Validate) {
  EXPECT_TRUE(ContextOptions{}.Validate());
  ContextOptions o;
  o.labeling.threshold = 0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.door.pointing_half_angle = 2.0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.cost.inflation_radius = 0.1;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.labeling.radial_samples = 0;
  EXPECT_FALSE(o.Validate());
  FollowTaskOptions f;
  f.context.approach_timeout = -1;
  EXPECT_FALSE(f.Validate());
}

TEST(LabelingStop, FullPhaseSequence) {
  Scene s;
  s.semantic.landmarks = {Table()};
  ContextMachine m;
  // Walking up to the table: no signal while moving.
  m.Update(s.In(0.0, User(0, 0.4, 0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  // Stopped 0.4 m from the hull, facing it: signal after still_time.
  m.Update(s.In(1.0, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  m.Update(s.In(1.6, User(0, 0.8), M_PI / 2));
  ASSERT_EQ(m.phase(), ContextPhase::kSignal);
  EXPECT_EQ(m.behavior(), ContextBehavior::kLabelingStop);
  EXPECT_EQ(m.target_id(), 7);
  ASSERT_TRUE(m.goal());
  EXPECT_FALSE(m.samples().empty());
  m.Update(s.In(1.7, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kApproach);
  m.ApproachArrived(5.0);
  EXPECT_EQ(m.phase(), ContextPhase::kExecution);
  // Pointing and labeling happen here; the user is still near: stays in Execution.
  m.Update(s.In(8.0, User(0.3, 0.5), 0.0));
  EXPECT_EQ(m.phase(), ContextPhase::kExecution);
  // The user walks away (> 1 m from the hull): Release, then plain following.
  m.Update(s.In(10.0, User(0, -0.2, 0, -1), -M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kRelease);
  m.Update(s.In(10.1, User(0, -0.3, 0, -1), -M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  EXPECT_EQ(m.behavior(), ContextBehavior::kNone);
  EXPECT_FALSE(m.goal());
  const auto ts = m.TakeTransitions();
  EXPECT_EQ(Phases(ts), (std::vector<ContextPhase>{ContextPhase::kSignal, ContextPhase::kApproach,
                                                   ContextPhase::kExecution, ContextPhase::kRelease,
                                                   ContextPhase::kFollowing}));
  EXPECT_EQ(ts[0].behavior, ContextBehavior::kLabelingStop);
  EXPECT_EQ(ts[0].from, ContextPhase::kFollowing);
  EXPECT_TRUE(m.TakeTransitions().empty());
}

// In Execution the user steps 0.9 m along the table and stands again: the pose chosen for where
// they stood is stale (the robot could end up beside them, too close to see the gesture), so the
// robot gets a new approach pose for where they are now; a small shuffle does not.
TEST(LabelingStop, AUserWhoStepsAlongTheLandmarkGetsANewApproachPose) {
  Scene s;
  s.semantic.landmarks = {Table()};
  ContextMachine m;
  for (double t : {0.0, 0.6, 0.7}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  ASSERT_EQ(m.phase(), ContextPhase::kApproach);
  const Pose2 first = *m.goal();
  m.ApproachArrived(3.0);
  ASSERT_EQ(m.phase(), ContextPhase::kExecution);
  for (double t : {4.0, 4.6}) m.Update(s.In(t, User(0.2, 0.7), M_PI / 2));  // 0.22 m
  EXPECT_EQ(m.phase(), ContextPhase::kExecution);
  for (double t : {6.0, 6.3, 6.6}) m.Update(s.In(t, User(0.9, 0.8), M_PI / 2));
  ASSERT_EQ(m.phase(), ContextPhase::kApproach);
  ASSERT_TRUE(m.goal());
  EXPECT_GT(std::hypot(m.goal()->x - first.x, m.goal()->y - first.y), 0.2);
  // Off: the robot holds its pose.
  ContextOptions o;
  o.labeling.reapproach_distance = 0;
  ContextMachine hold(o);
  for (double t : {0.0, 0.6, 0.7}) hold.Update(s.In(t, User(0, 0.8), M_PI / 2));
  hold.ApproachArrived(3.0);
  for (double t : {6.0, 6.3, 6.6}) hold.Update(s.In(t, User(0.9, 0.8), M_PI / 2));
  EXPECT_EQ(hold.phase(), ContextPhase::kExecution);
}

TEST(LabelingStop, ChosenGoalIsTheBestValidSampleFacingTheGroup) {
  Scene s;
  s.semantic.landmarks = {Table()};
  ContextMachine m;
  s.Stand(&m, {0.0, 1.0});
  ASSERT_TRUE(m.goal());
  const Pose2 g = *m.goal();
  double best = -1e9;
  int valid = 0;
  for (const auto& p : m.samples()) {
    const Eigen::Vector2d q(p.pose.x, p.pose.y);
    EXPECT_NEAR(p.score, 1.0 - p.cost_vis - p.cost_obs, 1e-12);
    EXPECT_NEAR(p.cost_vis, VisibilityCost(q, {0, 1.5}, {0, 0.8}), 1e-12);
    if (DistanceToHull(q, Table().hull) <= 0.3) {
      EXPECT_FALSE(p.valid);  // on / at the table
    }
    if ((q - Eigen::Vector2d(0, 0.8)).norm() < 0.8) {
      EXPECT_FALSE(p.valid);  // personal space
    }
    if (p.valid && p.score >= 0) {
      ++valid;
      best = std::max(best, p.score);
    }
    // Samples lie in the p-space circle: centre between user and centroid.
    EXPECT_LE((q - Eigen::Vector2d(0, 1.15)).norm(), 0.35 + 0.6 + 1e-9);
  }
  EXPECT_GT(valid, 0);
  bool found = false;
  for (const auto& p : m.samples())
    if (p.pose.x == g.x && p.pose.y == g.y) {
      found = true;
      EXPECT_DOUBLE_EQ(p.score, best);
    }
  EXPECT_TRUE(found);
  // Faces the group centre.
  EXPECT_NEAR(WrapAngle(g.theta - std::atan2(1.15 - g.y, 0.0 - g.x)), 0.0, 1e-9);
  // The formula prefers the landmark's side of the group (Cost_vis < 0 there).
  EXPECT_GT(g.y, 1.15);
}

TEST(LabelingStop, NoSignalWhenLabeledFacingAwayMovingOrAWall) {
  Scene s;
  ContextMachine m;
  s.semantic.landmarks = {Table(/*labeled=*/true)};
  for (double t : {0.0, 1.0, 2.0}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  s.semantic.landmarks = {Table()};
  for (double t : {3.0, 4.0, 5.0}) m.Update(s.In(t, User(0, 0.8), -M_PI / 2));  // back to it
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  for (double t : {6.0, 7.0}) m.Update(s.In(t, User(0, 0.8, 0.5, 0), M_PI / 2));  // walking
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  for (double t : {8.0, 9.0}) m.Update(s.In(t, User(0, -0.5), M_PI / 2));  // 1.7 m away
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  auto wall = Table();
  wall.horizontal = false;
  s.semantic.landmarks = {wall};
  for (double t : {10.0, 11.0, 12.0}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  ContextOptions o;
  o.labeling.walls = true;
  ContextMachine with_walls(o);
  for (double t : {10.0, 11.0}) with_walls.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(with_walls.phase(), ContextPhase::kSignal);
  // Nothing without a semantic context.
  ContextMachine none;
  ContextInput in = s.In(0, User(0, 0.8), M_PI / 2);
  in.semantic = nullptr;
  none.Update(in);
  in.stamp = 2;
  none.Update(in);
  EXPECT_EQ(none.phase(), ContextPhase::kFollowing);
}

// The camera maps the floor as a horizontal plane like any table top; the user always stands on
// it (distance 0 to its hull), so it must never signal a labeling stop.
TEST(LabelingStop, TheFloorIsNotASurfaceToLabel) {
  Scene s;
  tasks::ContextLandmark floor;
  floor.id = 3;
  floor.horizontal = true;
  floor.height = 0.004;
  floor.hull = {{-3, -3}, {3, -3}, {3, 3}, {-3, 3}};
  floor.centroid = {0, 0};
  s.semantic.landmarks = {floor};
  ContextMachine m;
  for (double t : {0.0, 1.0, 2.0}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  // The same plane as a (huge) table top 0.75 m up does signal: the height decides.
  floor.height = 0.75;
  s.semantic.landmarks = {floor};
  ContextMachine table;
  for (double t : {0.0, 1.0, 2.0}) table.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_NE(table.phase(), ContextPhase::kFollowing);
}

TEST(LabelingStop, NoApproachPoseReleasesAndSuppressesUntilTheUserLeaves) {
  Scene s;
  s.semantic.landmarks = {Table()};
  Occupy(&s.grid, -5, 5, -5, 5);  // everything occupied: no collision-free sample
  ContextMachine m;
  s.Stand(&m, {0.0, 1.0});
  ASSERT_EQ(m.phase(), ContextPhase::kSignal);
  EXPECT_FALSE(m.goal());
  m.Update(s.In(1.1, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kRelease);
  m.Update(s.In(1.2, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  for (double t : {2.0, 3.0, 4.0}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);       // suppressed
  m.Update(s.In(5.0, User(0, -1.0, 0, -1), M_PI / 2));  // leaves
  for (double t : {6.0, 7.0}) m.Update(s.In(t, User(0, 0.8), M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kSignal);  // re-armed
}

TEST(LabelingStop, ReleaseWhenTheUserLeavesDuringApproachAndTrackingLost) {
  Scene s;
  s.semantic.landmarks = {Table()};
  ContextMachine m;
  s.Stand(&m, {0.0, 1.0, 1.1});
  ASSERT_EQ(m.phase(), ContextPhase::kApproach);
  m.Update(s.In(2.0, User(0, -0.5, 0, -1), -M_PI / 2));
  EXPECT_EQ(m.phase(), ContextPhase::kRelease);
  m.TakeTransitions();

  ContextMachine lost;
  s.Stand(&lost, {0.0, 1.0, 1.1});
  lost.ApproachArrived(3.0);
  ASSERT_EQ(lost.phase(), ContextPhase::kExecution);
  lost.TakeTransitions();
  lost.TargetLost(4.0);
  EXPECT_EQ(lost.phase(), ContextPhase::kFollowing);
  const auto ts = lost.TakeTransitions();
  ASSERT_EQ(ts.size(), 1u);
  EXPECT_EQ(ts[0].reason, "tracking lost");
  EXPECT_EQ(ts[0].behavior, ContextBehavior::kLabelingStop);
  EXPECT_EQ(ts[0].from, ContextPhase::kExecution);
  lost.TargetLost(5.0);  // nothing active: no transition
  EXPECT_TRUE(lost.TakeTransitions().empty());

  ContextMachine failed;
  s.Stand(&failed, {0.0, 1.0, 1.1});
  failed.ApproachFailed(2.0, "no path");
  EXPECT_EQ(failed.phase(), ContextPhase::kRelease);
  ContextOptions o;
  o.approach_timeout = 5.0;
  ContextMachine slow(o);
  s.Stand(&slow, {0.0, 1.0, 1.1, 7.0});
  EXPECT_EQ(slow.phase(), ContextPhase::kRelease);
}

// A wall along y = 0 (0.1 m thick) with a 0.9 m gap x in [0, 0.9]; the sign on the south face
// (y = -0.05) at x = 1.45, facing south (-y). The user stands south of the door.
struct DoorScene {
  OccupancyGrid grid = FreeGrid();
  tasks::SemanticContext semantic;
  DoorScene() {
    Occupy(&grid, -5, -0.05, -0.05, 0.05);
    Occupy(&grid, 0.95, 5, -0.05, 0.05);
    tasks::ContextDoor d;
    d.id = 3;
    d.name = "211 Conference Room";
    d.position = {1.45, -0.05};
    d.normal = {0, -1};
    semantic.doors = {d};
  }
  void Point(double stamp, const Eigen::Vector2d& from, const Eigen::Vector3d& dir) {
    tasks::PointingObservation p;
    p.stamp = stamp;
    p.origin = {from.x(), from.y(), 1.3};
    p.direction = dir.normalized();
    semantic.pointing.push_back(p);
  }
  ContextInput In(double stamp, const people::Track& user,
                  Pose2 robot = {0.45, -2.0, M_PI / 2}) const {
    ContextInput in;
    in.stamp = stamp;
    in.robot_pose = robot;
    in.user = user;
    in.user.stamp = stamp;
    in.user_heading = M_PI / 2;
    in.semantic = &semantic;
    in.map = &grid;
    return in;
  }
  // One update at each stamp with the user where `user` is.
  void Stand(ContextMachine* m, std::initializer_list<double> stamps,
             const people::Track& user) const {
    for (double t : stamps) m->Update(In(t, user));
  }
};

TEST(DoorPassing, FindsTheOpeningInTheMap) {
  DoorScene s;
  ContextMachine m;
  auto op = m.FindOpening(s.semantic.doors[0], {1.2, 0}, &s.grid);
  ASSERT_TRUE(op);
  EXPECT_TRUE(op->from_map);
  EXPECT_NEAR(op->center.x(), 0.45, 0.06);
  EXPECT_NEAR(op->width, 0.9, 0.11);
  EXPECT_FALSE(m.FindOpening(s.semantic.doors[0], {1.2, 0}, nullptr));
  OccupancyGrid closed = s.grid;
  Occupy(&closed, -5, 5, -0.05, 0.05);
  EXPECT_FALSE(m.FindOpening(s.semantic.doors[0], {1.2, 0}, &closed));
}

TEST(DoorPassing, FullPhaseSequenceGoalBeyondTheDoorNotBlockingIt) {
  DoorScene s;
  ContextMachine m;
  const people::Track user = User(1.2, -0.5);
  s.Stand(&m, {0.0, 1.0}, user);
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);  // no gesture: no signal
  s.Point(1.5, {1.25, -0.45}, {-0.2, 1.0, -0.3});  // through the door, north
  m.Update(s.In(1.6, user));
  ASSERT_EQ(m.phase(), ContextPhase::kSignal);
  EXPECT_EQ(m.behavior(), ContextBehavior::kDoorPassing);
  EXPECT_EQ(m.target_id(), 3);
  ASSERT_TRUE(m.door_opening());
  EXPECT_NEAR(m.door_opening()->center.x(), 0.45, 0.06);
  ASSERT_TRUE(m.goal());
  const Pose2 g = *m.goal();
  EXPECT_GT(g.y, 0.5);  // on the other side of the wall
  // Not in the passage strip: |x - 0.45| >= 0.45 + 0.3 + 0.5 or deeper than 1.5 + 0.3.
  EXPECT_TRUE(std::abs(g.x - 0.45) >= 1.25 - 1e-9 || g.y >= 1.8 - 1e-9);
  // Faces the opening.
  const Eigen::Vector2d c = m.door_opening()->center;
  EXPECT_NEAR(WrapAngle(g.theta - std::atan2(c.y() - g.y, c.x() - g.x)), 0.0, 1e-9);
  double best = -1e9, goal_score = -2e9;
  for (const auto& p : m.samples()) {
    EXPECT_NEAR(p.score, 1.0 - p.cost_obs, 1e-12);
    if (p.valid) best = std::max(best, p.score);
    if (p.pose.x == g.x && p.pose.y == g.y) goal_score = p.score;
  }
  EXPECT_NEAR(goal_score, best, 1e-3);  // least obstacle cost
  m.Update(s.In(1.7, user));
  EXPECT_EQ(m.phase(), ContextPhase::kApproach);
  m.ApproachArrived(8.0);
  EXPECT_EQ(m.phase(), ContextPhase::kExecution);
  // The user holds the door, then walks through: Execution until passed and away.
  m.Update(s.In(9.0, user));
  EXPECT_FALSE(m.user_passed());
  m.Update(s.In(10.0, User(0.45, 0.5, 0, 1)));
  EXPECT_TRUE(m.user_passed());
  EXPECT_EQ(m.phase(), ContextPhase::kExecution);
  m.Update(s.In(12.0, User(0.2, 2.0, 0, 1)));
  EXPECT_EQ(m.phase(), ContextPhase::kRelease);
  m.Update(s.In(12.1, User(0.2, 2.1, 0, 1)));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  const auto ts = m.TakeTransitions();
  ASSERT_EQ(ts.size(), 5u);
  EXPECT_EQ(ts[3].reason, "user passed the door and moved away");
  // The same gesture does not signal again.
  s.Stand(&m, {12.2, 13.0}, user);
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
}

TEST(DoorPassing, NoSignalForAGestureAlongTheWallFarOrOld) {
  DoorScene s;
  ContextMachine m;
  const people::Track user = User(1.2, -0.5);
  s.Point(0.9, {1.25, -0.45}, {1.0, 0.0, -0.2});  // along the wall
  s.Stand(&m, {0.0, 1.0}, user);
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  s.semantic.pointing.clear();
  s.Point(1.0, {1.25, -0.45}, {0.0, 1.0, -0.2});
  m.Update(s.In(4.0, user));  // 3 s old
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  s.semantic.pointing.clear();
  s.Point(5.0, {3.25, -2.45}, {0.0, 1.0, -0.2});
  m.Update(s.In(5.0, User(3.2, -2.5)));  // 2.9 m from the sign
  m.Update(s.In(6.0, User(3.2, -2.5)));
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
  // Someone else's gesture (hand 2 m from the user).
  s.semantic.pointing.clear();
  s.Point(7.0, {3.0, -0.5}, {0.0, 1.0, -0.2});
  s.Stand(&m, {7.0, 7.5}, user);
  EXPECT_EQ(m.phase(), ContextPhase::kFollowing);
}

TEST(DoorPassing, UserLeavingWithoutPassingReleases) {
  DoorScene s;
  ContextMachine m;
  const people::Track user = User(1.2, -0.5);
  s.Point(0.5, {1.25, -0.45}, {-0.2, 1.0, -0.3});
  s.Stand(&m, {0.0, 1.0, 1.1}, user);
  m.ApproachArrived(5.0);
  ASSERT_EQ(m.phase(), ContextPhase::kExecution);
  m.TakeTransitions();
  m.Update(s.In(9.0, User(1.2, -2.5, 0, -1)));
  EXPECT_EQ(m.phase(), ContextPhase::kRelease);
  EXPECT_EQ(m.TakeTransitions().at(0).reason, "user moved away without passing the door");
}

// The follow task drives the approach with the navigation stack and reports phase notices.
TEST(FollowTaskContext, ApproachDrivesTheRobotAndReportsPhases) {
  Scene s;
  s.semantic.landmarks = {Table()};
  std::vector<people::Track> people = {User(0, 0.8)};
  tasks::TickContext ctx;
  ctx.robot_pose = {0, -0.4, M_PI / 2};
  ctx.map = &s.grid;
  ctx.people = &people;
  ctx.semantic = &s.semantic;
  for (bool aware : {true, false}) {
    FollowTaskOptions o;
    o.context_aware = aware;
    FollowTask task(o);
    ctx.stamp = 0;
    ASSERT_TRUE(task.Start(ctx));
    std::vector<std::string> seen;
    Twist2 last;
    for (int i = 0; i <= 20; ++i) {
      ctx.stamp = 0.1 * i;
      people[0].stamp = people[0].last_update = ctx.stamp;
      const auto step = task.Tick(ctx);
      ASSERT_FALSE(step.finished) << step.reason;
      for (const auto& n : step.notices) {
        EXPECT_EQ(n.kind, "phase");
        seen.push_back(n.fields.at("to"));
      }
      last = step.command;
    }
    const auto fb = task.Feedback();
    if (aware) {
      EXPECT_EQ(seen, (std::vector<std::string>{"signal", "approach"}));
      EXPECT_EQ(fb.strings.at("phase"), "approach");
      EXPECT_EQ(fb.strings.at("behavior"), "labeling_stop");
      EXPECT_FALSE(fb.scored_poses.empty());
      EXPECT_EQ(fb.paths.count("approach_goal"), 1u);
      EXPECT_EQ(fb.values.at("context_target_id"), 7);
    } else {
      EXPECT_TRUE(seen.empty());
      EXPECT_EQ(fb.strings.at("phase"), "following");
      EXPECT_TRUE(fb.scored_poses.empty());
    }
  }
  // Losing the user during the approach ends the event and tells why.
  FollowTask task;
  ctx.stamp = 0;
  people = {User(0, 0.8)};
  ASSERT_TRUE(task.Start(ctx));
  for (int i = 0; i <= 15; ++i) {
    ctx.stamp = 0.1 * i;
    people[0].stamp = people[0].last_update = ctx.stamp;
    task.Tick(ctx);
  }
  ASSERT_EQ(task.Feedback().strings.at("phase"), "approach");
  std::vector<people::Track> nobody;
  ctx.people = &nobody;
  ctx.stamp = 1.6;
  auto step = task.Tick(ctx);
  ASSERT_EQ(step.notices.size(), 1u);
  EXPECT_EQ(step.notices[0].fields.at("reason"), "tracking lost");
  EXPECT_EQ(task.Feedback().strings.at("phase"), "following");
  ctx.stamp = 1.6 + FollowTaskOptions{}.lost_timeout + 0.5;
  step = task.Tick(ctx);
  ASSERT_TRUE(step.finished);
  EXPECT_EQ(step.reason, "target lost during labeling_stop approach");
}

// Paper §6.2.2: in a door passing's Approach the robot "does not aim to keep fixed distance to
// the user anymore"; it drives to its goal beyond the door and waits there for the user. A user
// the laser loses meanwhile (the robot turns its back on them) does not end the event: the task
// goes on, waits facing the door, and adopts the user's new track when they come through.
TEST(FollowTaskContext, ADoorPassingGoesOnWhileTheUserIsUnseenAndAdoptsThemWhenTheyComeThrough) {
  struct Run {
    std::vector<std::string> reasons;  // transition reasons, in order
    std::optional<tasks::TaskStep> end;
    FollowTask task;
    tasks::TickContext ctx;
    std::vector<people::Track> people;
  };
  DoorScene s;
  auto start = [&](Run* r) {
    r->people = {User(1.2, -0.5)};
    r->ctx.robot_pose = {0.45, -2.0, M_PI / 2};
    r->ctx.map = &s.grid;
    r->ctx.people = &r->people;
    r->ctx.semantic = &s.semantic;
    r->ctx.stamp = 0;
    ASSERT_TRUE(r->task.Start(r->ctx));
  };
  // Ticks at 20 Hz until `until` (s), the robot moving by its commands within its limits.
  auto run = [&](Run* r, double until) {
    const double dt = 0.05;
    while (!r->end && r->ctx.stamp < until - 1e-9) {
      r->ctx.stamp += dt;
      for (auto& p : r->people) p.stamp = p.last_update = r->ctx.stamp;
      const tasks::TaskStep step = r->task.Tick(r->ctx);
      for (const auto& n : step.notices) r->reasons.push_back(n.fields.at("reason"));
      if (step.finished) r->end = step;
      r->ctx.robot_velocity = StepVelocity(r->ctx.robot_velocity, step.command, dt, {});
      r->ctx.robot_pose = IntegrateUnicycle(r->ctx.robot_pose, r->ctx.robot_velocity, dt);
    }
  };
  auto phase = [](const Run& r) { return r.task.Feedback().strings.at("phase"); };
  s.Point(0.5, {1.25, -0.45}, {-0.2, 1.0, -0.3});  // through the door, north

  Run a;
  start(&a);
  run(&a, 1.0);
  ASSERT_EQ(phase(a), "approach");
  a.people.clear();  // the laser loses the user
  const Pose2 lost_at = a.ctx.robot_pose;
  run(&a, 4.0);
  ASSERT_FALSE(a.end) << a.end->reason;
  EXPECT_EQ(phase(a), "approach");
  EXPECT_NE(a.task.Feedback().text.find("not tracked"), std::string::npos);
  EXPECT_GT(std::hypot(a.ctx.robot_pose.x - lost_at.x, a.ctx.robot_pose.y - lost_at.y), 0.5);
  for (int i = 0; i < 200 && phase(a) == "approach" && !a.end; ++i) run(&a, a.ctx.stamp + 0.1);
  ASSERT_FALSE(a.end) << a.end->reason;
  ASSERT_EQ(phase(a), "execution");
  EXPECT_GT(a.ctx.robot_pose.y, 0.3);  // beyond the door
  // It waits facing the door (the user's last position is on the far side of it).
  run(&a, a.ctx.stamp + 3.0);
  EXPECT_EQ(phase(a), "execution");
  const Eigen::Vector2d to_user =
      Eigen::Vector2d(1.2, -0.5) - Eigen::Vector2d(a.ctx.robot_pose.x, a.ctx.robot_pose.y);
  EXPECT_LT(std::abs(WrapAngle(std::atan2(to_user.y(), to_user.x()) - a.ctx.robot_pose.theta)),
            0.4);
  EXPECT_TRUE(std::find(a.reasons.begin(), a.reasons.end(), "tracking lost") == a.reasons.end());
  // The user comes through the door: a new track, adopted; then they pass and walk on.
  a.people = {User(0.45, -0.3, 0, 0.6)};
  a.people[0].id = 5;
  a.people[0].first_seen = a.ctx.stamp + 0.1;
  run(&a, a.ctx.stamp + 0.2);
  EXPECT_EQ(a.task.target_id(), 5);
  EXPECT_EQ(a.task.reacquisitions(), 1);
  for (double y : {0.4, 1.0, 1.6, 2.2}) {
    a.people[0].state.head<2>() << 0.2, y;
    run(&a, a.ctx.stamp + 0.5);
  }
  ASSERT_FALSE(a.end) << a.end->reason;
  EXPECT_TRUE(std::find(a.reasons.begin(), a.reasons.end(),
                        "user passed the door and moved away") != a.reasons.end());

  // Nobody comes: it waits door.unseen_wait, then the task aborts and says where.
  Run b;
  start(&b);
  run(&b, 1.0);
  ASSERT_EQ(phase(b), "approach");
  b.people.clear();
  const double unseen_wait = ContextOptions{}.door.unseen_wait;
  run(&b, 1.0 + unseen_wait - 0.5);
  ASSERT_FALSE(b.end) << b.end->reason;
  run(&b, 1.0 + unseen_wait + 1.0);
  ASSERT_TRUE(b.end);
  EXPECT_EQ(b.end->reason, "target lost during door_passing execution");

  // With unseen_wait = 0 the loss ends the event at once (as for a labeling stop).
  FollowTaskOptions o;
  o.context.door.unseen_wait = 0;
  Run c{{}, std::nullopt, FollowTask(o), {}, {}};
  start(&c);
  run(&c, 1.0);
  ASSERT_EQ(phase(c), "approach");
  c.people.clear();
  run(&c, 1.2);
  EXPECT_EQ(c.reasons.back(), "tracking lost");
  EXPECT_EQ(phase(c), "following");
}

}  // namespace
}  // namespace semnav::follow
