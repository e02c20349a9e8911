#include "semnav/core/control/collision_check.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav {
namespace {

// A wall across the path at x = `x`, points every 1 cm for |y| <= 1 m (base frame).
std::vector<Eigen::Vector2d> WallAt(double x) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = -100; i <= 100; ++i) pts.emplace_back(x, 0.01 * i);
  return pts;
}

// A person's two legs (radius 6 cm, 10 cm each side of the centre), as points on the circles.
std::vector<Eigen::Vector2d> PersonAt(const Eigen::Vector2d& c) {
  std::vector<Eigen::Vector2d> pts;
  for (double side : {-0.1, 0.1})
    for (int k = 0; k < 24; ++k) {
      const double a = 2 * M_PI * k / 24;
      pts.push_back(c + Eigen::Vector2d(0, side) +
                    0.06 * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
  return pts;
}

TEST(CollisionCheck, OptionsValidate) {
  CollisionCheckOptions o;
  EXPECT_TRUE(o.Validate().has_value());
  o.robot_radius = 0;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.margin = -0.1;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.reaction_time = NAN;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.step = 0.5;
  EXPECT_FALSE(o.Validate().has_value());
}

TEST(CollisionCheck, StoppingLengthIsReactionPlusBraking) {
  UnicycleLimits l;  // 1 m/s^2, 3 rad/s^2
  CollisionCheckOptions o;
  o.reaction_time = 0.1;
  EXPECT_NEAR(StoppingLength({1.0, 0.0}, l, o), 0.1 + 0.5, 1e-12);
  EXPECT_NEAR(StoppingLength({-0.3, 0.0}, l, o), 0.03 + 0.045, 1e-12);
  // The rotation brakes at its own limit: a fast turn does not lengthen the path.
  EXPECT_NEAR(StoppingLength({0.2, 1.5}, l, o), 0.02 + 0.02, 1e-12);
  EXPECT_EQ(StoppingLength({0.0, 1.0}, l, o), 0.0);
  // The simulated path of a steady base is that length.
  EXPECT_NEAR(CheckCommand({1.0, 0.0}, WallAt(0.8), l, o).stopping_length, 0.6, 0.006);
  EXPECT_NEAR(CheckCommand({0.2, 1.5}, WallAt(0.8), l, o).stopping_length, 0.04, 0.002);
}

TEST(CollisionCheck, FreePathPassesUnchanged) {
  const auto v = CheckCommand({1.0, 0.0}, WallAt(3.0), {}, {});
  EXPECT_EQ(v.scale, 1.0);
  EXPECT_FALSE(std::isfinite(v.free_length));
  EXPECT_NEAR(v.clearance, 2.7, 1e-9);
  EXPECT_EQ(CheckCommand({1.0, 0.0}, {}, {}, {}).scale, 1.0);  // nothing seen
}

TEST(CollisionCheck, WallAheadScalesToTheLargestSafeStop) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  o.margin = 0.05;  // the geometry below is laid out for 5 cm (default 2 cm)
  // At 1 m/s, holding the command stops in 0.05 + 0.5 = 0.55 m, braking at once in 0.5 m; the
  // grown footprint (0.35 m) has ~0.52 m: the command is slowed, and the base brakes.
  const auto v = CheckCommand({1.0, 0.0}, WallAt(0.875), l, o);
  ASSERT_LT(v.scale, 1.0);
  EXPECT_GT(v.scale, 0.0);
  EXPECT_NEAR(v.free_length, 0.52, 0.021);
  EXPECT_NEAR(v.stopping_length, 0.55, 0.006);
  // The scaled command's stopping path (from 1 m/s) is free; a slightly faster one's is not.
  EXPECT_FALSE(
      std::isfinite(CheckCommand({v.scale, 0.0}, {1.0, 0.0}, WallAt(0.875), l, o).free_length));
  EXPECT_TRUE(std::isfinite(
      CheckCommand({v.scale + 0.05, 0.0}, {1.0, 0.0}, WallAt(0.875), l, o).free_length));
  // Closer, the base cannot stop in time even braking now: a stop.
  EXPECT_EQ(CheckCommand({1.0, 0.2}, WallAt(0.8), l, o).scale, 0.0);
  // A slow command that can stop in time passes unchanged.
  EXPECT_EQ(CheckCommand({0.3, 0.0}, WallAt(0.8), l, o).scale, 1.0);
}

// The stopping path starts at the base's velocity, not at the command's: a command that drops
// faster than the base can brake is checked where the base really goes.
TEST(CollisionCheck, TheBaseBrakesFromItsOwnVelocity) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  // A body 0.30 m beyond the grown footprint's rim, straight ahead.
  std::vector<Eigen::Vector2d> body;
  AppendPersonOutline(Eigen::Vector2d(0.92, 0.0), o, &body);
  // Steady at 0.3 m/s: 0.015 + 0.045 m to stop, free.
  EXPECT_EQ(CheckCommand({0.3, 0.0}, body, l, o).scale, 1.0);
  // The same command while the base still drives 0.8 m/s: 0.32 m of braking, not free.
  const auto late = CheckCommand({0.3, 0.0}, {0.8, 0.0}, body, l, o);
  EXPECT_LT(late.scale, 1.0);
  EXPECT_NEAR(late.stopping_length, 0.039 + 0.75 * 0.75 / 2, 0.005);  // 0.05 s ramping to 0.75
  // Speeding up from 0.3 m/s to 0.8: the base is not there yet, 0.06 m to stop.
  EXPECT_EQ(CheckCommand({0.8, 0.0}, {0.3, 0.0}, body, l, o).scale, 1.0);
}

TEST(CollisionCheck, PersonSteppingInFrontStopsTheRobot) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  o.margin = 0.05;  // the geometry below is laid out for 5 cm (default 2 cm)
  // Far ahead: full speed is fine.
  EXPECT_EQ(CheckCommand({0.8, 0.0}, PersonAt({2.5, 0.0}), l, o).scale, 1.0);
  // Legs 0.68 m ahead: holding 0.8 m/s stops in 0.36 m, braking at once in 0.32 m; the
  // footprint + margin has 0.34 m: slowed.
  const auto near = CheckCommand({0.8, 0.0}, PersonAt({0.74, 0.0}), l, o);
  EXPECT_GT(near.scale, 0.0);
  EXPECT_LT(near.scale, 1.0);
  EXPECT_NEAR(near.free_length, 0.34, 0.021);
  EXPECT_NEAR(near.clearance, std::hypot(0.74, 0.1) - 0.06 - 0.3, 0.01);
  // The person steps in 0.5 m ahead (legs 0.44 m): 0.09 m left, a stop.
  EXPECT_EQ(CheckCommand({0.8, 0.0}, PersonAt({0.5, 0.0}), l, o).scale, 0.0);
  // At 0.3 m/s the same person leaves room: 0.015 + 0.045 m to stop.
  EXPECT_EQ(CheckCommand({0.3, 0.0}, PersonAt({0.5, 0.0}), l, o).scale, 1.0);
  // Ahead to the left, beside the path: the straight command passes; turning into them does not.
  EXPECT_EQ(CheckCommand({0.8, 0.0}, PersonAt({0.45, 0.55}), l, o).scale, 1.0);
  EXPECT_LT(CheckCommand({0.8, 1.5}, PersonAt({0.45, 0.55}), l, o).scale, 1.0);
  EXPECT_EQ(CheckCommand({0.8, -1.5}, PersonAt({0.45, 0.55}), l, o).scale, 1.0);
}

TEST(CollisionCheck, MovingAwayAndTurningInPlaceAlwaysPass) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  o.margin = 0.05;                    // the geometry below is laid out for 5 cm (default 2 cm)
  const auto behind = WallAt(-0.32);  // inside the margin, behind the robot
  EXPECT_EQ(CheckCommand({0.5, 0.0}, behind, l, o).scale, 1.0);
  EXPECT_EQ(CheckCommand({-0.2, 0.0}, behind, l, o).scale, 0.0);  // reversing into it
  EXPECT_EQ(CheckCommand({0.0, 1.5}, WallAt(0.31), l, o).scale, 1.0);
  EXPECT_LT(CheckCommand({0.0, 1.5}, WallAt(0.31), l, o).clearance, 0.02);
}

// Inside the margin the clearance may not shrink, but the robot may move along what it is close
// to: a wall beside it, or a standing person's body it is passing (the returns ahead along the
// wall or the outline come closer; the nearest one does not).
TEST(CollisionCheck, InsideTheMarginMovingAlongPassesApproachingDoesNot) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  o.margin = 0.05;                    // the geometry below is laid out for 5 cm (default 2 cm)
  std::vector<Eigen::Vector2d> wall;  // along the robot's left, 0.33 m from its centre
  for (int i = -100; i <= 100; ++i) wall.emplace_back(0.01 * i, 0.33);
  const auto along = CheckCommand({0.5, 0.0}, wall, l, o);
  EXPECT_EQ(along.scale, 1.0);
  EXPECT_NEAR(along.clearance, 0.03, 1e-9);
  EXPECT_EQ(CheckCommand({0.5, -0.3}, wall, l, o).scale, 1.0);  // veering away
  EXPECT_EQ(CheckCommand({0.5, 0.5}, wall, l, o).scale, 0.0);   // veering into it
  // A person's body (0.25 m outline) 0.59 m to the left-front, the robot passing it: inside the
  // 0.6 m the margin wants, so it may not come closer, but driving past on a tangent is fine.
  std::vector<Eigen::Vector2d> body;
  const Eigen::Vector2d c(0.0, 0.59);
  AppendPersonOutline(c, o, &body);
  EXPECT_EQ(CheckCommand({0.4, 0.0}, body, l, o).scale, 1.0);
  EXPECT_EQ(CheckCommand({0.4, -0.5}, body, l, o).scale, 1.0);
  EXPECT_LT(CheckCommand({0.4, 1.5}, body, l, o).scale, 1.0);  // curving in: slowed
  // Body ahead-left: a straight command closes in on it.
  std::vector<Eigen::Vector2d> ahead;
  AppendPersonOutline(Eigen::Vector2d(0.3, 0.5), o, &ahead);
  EXPECT_EQ(CheckCommand({0.4, 0.0}, ahead, l, o).scale, 0.0);
}

TEST(CollisionCheck, ReverseChecksBehind) {
  UnicycleLimits l;
  CollisionCheckOptions o;
  o.margin = 0.05;  // the geometry below is laid out for 5 cm (default 2 cm)
  EXPECT_EQ(CheckCommand({-0.3, 0.0}, WallAt(-1.0), l, o).scale, 1.0);
  const auto v = CheckCommand({-0.3, 0.0}, WallAt(-0.40), l, o);
  EXPECT_GT(v.scale, 0.0);
  EXPECT_LT(v.scale, 1.0);
}

TEST(CollisionCheck, IgnoresNonFinitePoints) {
  std::vector<Eigen::Vector2d> pts = {{NAN, 0.0}, {INFINITY, 0.0}};
  const auto v = CheckCommand({1.0, 0.0}, pts, {}, {});
  EXPECT_EQ(v.scale, 1.0);
  EXPECT_FALSE(std::isfinite(v.clearance));
}

}  // namespace
}  // namespace semnav
