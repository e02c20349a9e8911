#include "semnav/core/follow/follow_task.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "grid_test_util.h"

namespace semnav::follow {
namespace {

people::Track Track(int id, double x, double y, double vx, double vy, double stamp) {
  people::Track t;
  t.id = id;
  t.state << x, y, vx, vy;
  t.stamp = t.last_update = stamp;
  t.confirmed = true;
  return t;
}

tasks::TickContext Ctx(double stamp, const Pose2& pose, const std::vector<people::Track>* people) {
  tasks::TickContext c;
  c.stamp = stamp;
  c.robot_pose = pose;
  c.people = people;
  return c;
}

using testing::FreeMap;
using testing::Occupy;

TEST(FollowTaskOptions, Validate) {
  EXPECT_TRUE(FollowTaskOptions{}.Validate());
  FollowTaskOptions o;
  o.lost_timeout = 0;
  EXPECT_FALSE(o.Validate());
  EXPECT_FALSE(FollowTask::Create(o));
  o = {};
  o.follower.depth = 0;
  EXPECT_FALSE(FollowTask::Create(o));
  o = {};
  o.reacquire_max_turn = 4.0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.reacquire_walking_speed = -0.1;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.reacquire_ambiguity_margin = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(o.Validate());
  o = {};
  o.turn_around_done = o.turn_around_angle;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.turn_around_done = 0.5 * o.face_tolerance;
  EXPECT_FALSE(o.Validate());
}

TEST(FollowTask, StartFailsWithoutAPersonInFront) {
  FollowTask task;
  EXPECT_EQ(task.type(), "follow");
  auto s = task.Start(Ctx(0, {}, nullptr));
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kFailedPrecondition);
  const std::vector<people::Track> behind = {Track(3, -2, 0, 0, 0, 0)};
  s = task.Start(Ctx(0, {}, &behind));
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("in front"), std::string::npos);

  FollowTaskOptions o;
  o.target_id = 9;
  FollowTask by_id(o);
  auto s2 = by_id.Start(Ctx(0, {}, &behind));
  ASSERT_FALSE(s2);
  EXPECT_NE(s2.error().message.find("9"), std::string::npos);
}

TEST(FollowTask, DefaultTargetIsTheNearestTrackInFront) {
  const std::vector<people::Track> people = {Track(1, -1.0, 0, 0, 0, 0),     // behind, nearest
                                             Track(2, 3.0, 0.5, 0, 0, 0),    // in front, far
                                             Track(5, 1.5, -0.3, 0, 0, 0)};  // in front, near
  FollowTask task;
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  EXPECT_EQ(task.target_id(), 5);
  FollowTaskOptions o;
  o.target_id = 2;
  FollowTask chosen(o);
  ASSERT_TRUE(chosen.Start(Ctx(0, {}, &people)));
  EXPECT_EQ(chosen.target_id(), 2);
}

TEST(FollowTask, TickPlansAndPublishesFeedback) {
  const std::vector<people::Track> people = {Track(4, 2.5, 0, 0.8, 0, 0.0)};
  FollowTask task;
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  const auto step = task.Tick(Ctx(0.0, {}, &people));
  EXPECT_FALSE(step.finished);
  EXPECT_GT(step.command.linear, 0.2);
  const auto fb = task.Feedback();
  EXPECT_EQ(fb.target_person, 4);
  EXPECT_NEAR(fb.values.at("distance_m"), 2.5, 1e-9);
  EXPECT_NEAR(fb.values.at("target_speed_mps"), 0.8, 1e-9);
  ASSERT_TRUE(fb.paths.count("planned_trajectory"));
  EXPECT_GE(fb.paths.at("planned_trajectory").size(), 2u);
  EXPECT_NE(fb.text.find("following person 4"), std::string::npos);
}

TEST(FollowTask, AbortsWithTargetLostThroughTheTaskManager) {
  tasks::TaskManager manager;
  FollowTaskOptions o;
  o.lost_timeout = 1.0;
  const auto id = manager.Submit(std::make_unique<FollowTask>(o), 0.0);
  std::vector<people::Track> people = {Track(7, 2.0, 0, 0, 0, 0.0)};
  manager.Tick(Ctx(0.0, {}, &people));
  ASSERT_EQ(manager.Get(id)->state, tasks::TaskState::kExecuting);
  people.clear();  // the track is gone
  manager.Tick(Ctx(0.5, {}, &people));
  EXPECT_EQ(manager.Get(id)->state, tasks::TaskState::kExecuting);
  EXPECT_NE(manager.Get(id)->feedback.text.find("searching where last seen"), std::string::npos);
  manager.Tick(Ctx(1.2, {}, &people));
  const auto rec = manager.Get(id);
  EXPECT_EQ(rec->state, tasks::TaskState::kAborted);
  EXPECT_EQ(rec->reason, "target lost");
  EXPECT_NE(rec->feedback.text.find("target lost"), std::string::npos);
}

TEST(FollowTask, AdoptsAReinitializedTrackWhereThePersonShouldBe) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 0.5, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  // Track 1 vanishes; 0.4 s later track 8 appears where person 1 should be (2.2, 0), and a
  // stranger (track 9) appears elsewhere.
  people = {};
  task.Tick(Ctx(0.2, {}, &people));
  people = {Track(9, 1.0, 2.5, 0, 0, 0.4), Track(8, 2.25, 0.05, 0, 0, 0.4)};
  const auto step = task.Tick(Ctx(0.4, {}, &people));
  EXPECT_FALSE(step.finished);
  EXPECT_EQ(task.target_id(), 8);
  EXPECT_EQ(task.reacquisitions(), 1);
  EXPECT_EQ(task.Feedback().target_person, 8);
}

// The person walks on out of sight (through a door, behind its frame) and the tracker picks them
// up again 3 s later with a new track 3 m further on: farther than a coasting person is trusted
// to be (max_reacquire_radius), but born after the target was last seen and ahead of where it
// was walking, so it is the person. A stranger as far away behind, or one tracked all along, is
// not.
TEST(FollowTask, AdoptsANewTrackFartherOnWhereThePersonWalkedUnseen) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 1.0, 0, 0.0),
                                       Track(5, 5.4, 0.2, 0, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  for (double t = 0.0; t <= 0.6; t += 0.1) {  // walking east at 1 m/s
    people[0] = Track(1, 2.0 + t, 0, 1.0, 0, t);
    people[1] = Track(5, 5.4, 0.2, 0, 0, t);
    task.Tick(Ctx(t, {}, &people));
  }
  ASSERT_EQ(task.target_id(), 1);
  // Lost at t = 0.6 (last detected at (2.6, 0)); 3 s later: track 5 (a stranger tracked since
  // t = 0, 2.8 m ahead) and track 7 behind (born at 3.4, 2.9 m back) are not the person ...
  people.clear();
  for (double t = 0.8; t < 3.6; t += 0.2) {
    people = {Track(5, 5.4, 0.2, 0, 0, t)};
    people::Track back = Track(7, -0.3, 0.1, 0, 0, t);
    back.first_seen = 3.4;
    if (t >= 3.4) people.push_back(back);
    task.Tick(Ctx(t, {}, &people));
  }
  EXPECT_EQ(task.reacquisitions(), 0);
  // ... track 8, born at 3.6 3.0 m on ahead of the walk, is.
  people::Track ahead = Track(8, 5.6, -0.3, 0, 0, 3.6);
  ahead.first_seen = 3.6;
  people = {Track(5, 5.4, 0.2, 0, 0, 3.6), ahead};
  const auto step = task.Tick(Ctx(3.6, {}, &people));
  EXPECT_FALSE(step.finished);
  EXPECT_EQ(task.target_id(), 8);
  EXPECT_EQ(task.reacquisitions(), 1);
}

// The person disappears (e.g. through a door, behind its frame): the robot does not stop where it
// lost sight but drives on toward where they were last seen, standing there -- not along the
// constant-velocity extrapolation, which the tracker coasts on into the wall.
TEST(FollowTask, SearchesWhereTheTargetWasLastSeen) {
  FollowTask task;
  // Person 1 walked north-east at 1 m/s, last detected at (2.5, 0.5) at t = 0; the tracker
  // coasts the track on (at t = 1.2 it is predicted at (3.35, 1.35)), then drops it.
  people::Track last = Track(1, 2.5, 0.5, 0.7, 0.7, 0.0);
  std::vector<people::Track> people = {last};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  people::Track coast = last;
  coast.state.head<2>() += 1.2 * coast.velocity();
  coast.stamp = 1.2;
  people = {coast};
  auto step = task.Tick(Ctx(1.2, {}, &people));
  // The planner aims at the last detection + coast_predict_max of motion, standing.
  ASSERT_EQ(task.last_plan().person_prediction.size(), 4u);
  const Eigen::Vector2d aim(2.5 + 0.7 * 0.5, 0.5 + 0.7 * 0.5);
  EXPECT_LT((task.last_plan().person_prediction.back() - aim).norm(), 1e-9);
  people.clear();
  step = task.Tick(Ctx(1.4, {}, &people));
  EXPECT_FALSE(step.finished);
  EXPECT_GT(step.command.linear, 0.0);  // drives on (an accelerating first action), no stop
  EXPECT_NE(task.Feedback().text.find("searching"), std::string::npos);
  EXPECT_LT((task.last_plan().person_prediction.back() - aim).norm(), 1e-9);
}

// The target's track coasts undetected while a fresh track picks up the person where they were
// last detected (the tracker gave the detections to another track): the fresh track is adopted
// before the stale one dies; a fresh track far away is not.
TEST(FollowTask, SwitchesFromACoastingTrackToTheOneThatSeesThePerson) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 1.0, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  people::Track stale = people[0];
  stale.state.head<2>() += 0.3 * stale.velocity();
  stale.stamp = 0.3;
  people = {stale, Track(4, 2.3, 0.3, 0, 1.0, 0.3), Track(9, 5.0, 3.0, 0, 0, 0.3)};
  task.Tick(Ctx(0.3, {}, &people));
  EXPECT_EQ(task.target_id(), 1);  // 0.3 s unseen: still its own track
  stale.state.head<2>() += 0.3 * stale.velocity();
  stale.stamp = 0.6;
  people = {stale, Track(4, 2.4, 0.6, 0, 1.0, 0.6), Track(9, 5.0, 3.0, 0, 0, 0.6)};
  task.Tick(Ctx(0.6, {}, &people));
  EXPECT_EQ(task.target_id(), 4);
  EXPECT_EQ(task.reacquisitions(), 1);
}

// Someone walking the other way passes the user close by and hides them from the robot for a
// moment: the user's track coasts on its prediction while the passer-by's track is seen right
// where the user was last detected. The coasting target is kept (it is the user, seen again
// where predicted), not replaced by the passer-by, whose motion contradicts the user's.
TEST(FollowTask, KeepsACoastingTargetWhenSomeoneWalkingTheOtherWayPassesIt) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 5.0, -0.7, -1.0, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {7.0, -0.5, M_PI}, &people)));
  task.Tick(Ctx(0.0, {7.0, -0.5, M_PI}, &people));
  people::Track user = people[0];
  for (double t = 0.1; t < 1.25; t += 0.1) {
    // The user's track coasts from t = 0 to t = 0.9 (hidden by the passer-by), then is seen again.
    people::Track u = user;
    u.state.head<2>() += t * u.velocity();
    u.stamp = t;
    if (t > 0.85) u.last_update = t;
    people::Track passer = Track(3, 4.3 + 1.1 * t, -0.4, 1.1, 0, t);
    passer.first_seen = 0.0;
    people = {u, passer};
    task.Tick(Ctx(t, {7.0, -0.5, M_PI}, &people));
    EXPECT_EQ(task.target_id(), 1) << "at t = " << t;
  }
  EXPECT_EQ(task.reacquisitions(), 0);
}

// The target's track is gone; a fresh track where the person was last detected but walking the
// other way (a passer-by heading back where the user came from) is not the person, a fresh one
// walking on as the person did is.
TEST(FollowTask, ReacquisitionRefusesATrackWalkingTheOtherWay) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 1.0, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  people.clear();
  task.Tick(Ctx(0.2, {}, &people));
  people = {Track(7, 2.3, -0.3, -1.1, 0.0, 0.4)};
  task.Tick(Ctx(0.4, {}, &people));
  EXPECT_EQ(task.target_id(), 1);
  EXPECT_EQ(task.reacquisitions(), 0);
  people = {Track(7, 2.1, -0.3, -1.1, 0.0, 0.6), Track(8, 2.55, 0.05, 0.9, 0.1, 0.6)};
  const auto step = task.Tick(Ctx(0.6, {}, &people));
  EXPECT_FALSE(step.finished);
  EXPECT_EQ(task.target_id(), 8);
  EXPECT_EQ(task.reacquisitions(), 1);
}

// The person was stopping to turn round when the track lost them (its last estimate: 0.4 m/s
// onward); a fresh track where they were, walking back, is them.
TEST(FollowTask, ReacquiresAPersonWhoTurnedRoundAfterStopping) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 0.4, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  people = {Track(8, 1.7, -0.2, -1.0, 0.0, 0.5)};
  task.Tick(Ctx(0.5, {}, &people));
  EXPECT_EQ(task.target_id(), 8);
  EXPECT_EQ(task.reacquisitions(), 1);
}

// Two fresh tracks are about as near where the lost person was last detected: either could be
// them, so neither is taken; once one of them is gone the other is.
TEST(FollowTask, ReacquisitionWaitsWhileTheChoiceIsAmbiguous) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0, 0.0, 0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {}, &people)));
  task.Tick(Ctx(0.0, {}, &people));
  people = {Track(8, 2.3, 0.1, 0, 0, 0.3), Track(9, 1.8, -0.3, 0, 0, 0.3)};
  task.Tick(Ctx(0.3, {}, &people));
  EXPECT_EQ(task.target_id(), 1);
  EXPECT_EQ(task.reacquisitions(), 0);
  people = {Track(8, 2.3, 0.1, 0, 0, 0.5)};
  task.Tick(Ctx(0.5, {}, &people));
  EXPECT_EQ(task.target_id(), 8);
  EXPECT_EQ(task.reacquisitions(), 1);
}

// The user walked back past the robot while it braked for someone: now they are 3 m behind it,
// walking away. The robot turns round to them in place (backing after them at the reverse speed
// limit would never catch up), and follows with the tree search once it faces them.
TEST(FollowTask, TurnsRoundToATargetFarBehindIt) {
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 1.5, 0.2, 0.0, 0, 0.0)};
  Pose2 robot{0, 0, 0};
  ASSERT_TRUE(task.Start(Ctx(0, robot, &people)));
  double t = 0.0;
  people = {Track(1, -3.0, 0.2, -1.0, 0, t)};
  auto step = task.Tick(Ctx(t, robot, &people));
  EXPECT_EQ(step.command.linear, 0.0);
  EXPECT_GT(std::abs(step.command.angular), 1.0);
  EXPECT_NE(task.Feedback().text.find("turning round"), std::string::npos);
  // The robot turns as commanded; the task hands back to the tree search once it faces them.
  bool followed = false;
  for (int k = 0; k < 40 && !followed; ++k) {
    robot.theta = WrapAngle(robot.theta + 0.1 * step.command.angular);
    t += 0.1;
    people = {Track(1, -3.0 - t, 0.2, -1.0, 0, t)};
    step = task.Tick(Ctx(t, robot, &people));
    followed = task.Feedback().text.find("following person 1") != std::string::npos;
    if (!followed) EXPECT_EQ(step.command.linear, 0.0);
  }
  EXPECT_TRUE(followed);
  EXPECT_LT(std::abs(WrapAngle(std::atan2(0.2, -3.0 - t) - robot.theta)), 0.6 + 1e-9);
  EXPECT_GE(step.command.linear, 0.0);
  // With someone else beside the robot it leaves the moves to the tree search (which yields).
  FollowTask crowded;
  people = {Track(1, 1.5, 0.2, 0.0, 0, 0.0), Track(2, 0.8, -0.9, 0.0, 0, 0.0)};
  ASSERT_TRUE(crowded.Start(Ctx(0, {0, 0, 0}, &people)));
  people = {Track(1, -3.0, 0.2, -1.0, 0, 0.0), Track(2, 0.8, -0.9, 0.0, 0, 0.0)};
  crowded.Tick(Ctx(0.0, {0, 0, 0}, &people));
  EXPECT_EQ(crowded.Feedback().text.find("turning round"), std::string::npos);
}

// The user, seen, stands 2.5 m away on the far side of a table (on the map): the straight line
// to them crosses it, so the robot drives round it with the navigation stack (the tree search
// alone stands behind the table); once the line is clear it follows again.
TEST(FollowTask, GoesRoundATableBetweenItAndTheSeenPerson) {
  OccupancyGrid map = FreeMap(120, 120, {-2.0, -3.0});
  Occupy(&map, 0.7, 1.5, -0.8, 0.8);  // the table, between robot (0, 0) and user (2.5, 0)
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 1.5, 0, 0, 0, 0.0)};
  tasks::TickContext ctx = Ctx(0, {}, &people);
  ctx.map = &map;
  ASSERT_TRUE(task.Start(ctx));
  people = {Track(1, 2.5, 0, 0, 0, 0.1)};
  ctx = Ctx(0.1, {}, &people);
  ctx.map = &map;
  task.Tick(ctx);  // the robot stands: stalled from now
  EXPECT_EQ(task.Feedback().text.find("going round"), std::string::npos) << task.Feedback().text;
  people = {Track(1, 2.5, 0, 0, 0, 1.2)};
  ctx = Ctx(1.2, {}, &people);
  ctx.map = &map;
  task.Tick(ctx);  // stood 1.1 s
  EXPECT_NE(task.Feedback().text.find("going round"), std::string::npos) << task.Feedback().text;
  // Beside the table, the line clear: plain following again.
  ctx = Ctx(1.3, {0.9, 1.4, 0.0}, &people);
  ctx.map = &map;
  task.Tick(ctx);
  EXPECT_EQ(task.Feedback().text.find("going round"), std::string::npos) << task.Feedback().text;
  // Without the table the tree search follows from the start.
  FollowTask open;
  OccupancyGrid free = map;
  std::fill(free.cells.begin(), free.cells.end(), OccupancyGrid::kFree);
  people = {Track(1, 1.5, 0, 0, 0, 0.0)};
  ctx = Ctx(0, {}, &people);
  ctx.map = &free;
  ASSERT_TRUE(open.Start(ctx));
  for (double s : {0.1, 1.2}) {
    people = {Track(1, 2.5, 0, 0, 0, s)};
    ctx = Ctx(s, {}, &people);
    ctx.map = &free;
    open.Tick(ctx);
  }
  EXPECT_EQ(open.Feedback().text.find("going round"), std::string::npos) << open.Feedback().text;
}

// A "person" on a wall of the static map (the leg detector's false positive on a door frame seen
// edge-on) is neither re-acquired as the target nor kept clear of as a person.
TEST(FollowTask, TracksOnTheMapsWallsAreNotPeople) {
  OccupancyGrid map = FreeMap(120, 80, {-1.0, -2.0});
  // A wall end at x = 2.5, y in [1.2, 1.3] (a door frame), to the map's east edge.
  Occupy(&map, 2.5, std::numeric_limits<double>::infinity(), 1.2, 1.3);
  FollowTask task;
  std::vector<people::Track> people = {Track(1, 2.0, 0.5, 0, 0.5, 0.0)};
  tasks::TickContext ctx = Ctx(0, {}, &people);
  ctx.map = &map;
  ASSERT_TRUE(task.Start(ctx));
  task.Tick(ctx);
  // Person 1's track dies; the only fresh track sits on the wall end (2.55, 1.25).
  people = {Track(6, 2.55, 1.25, 0, 0, 0.5)};
  ctx = Ctx(0.5, {}, &people);
  ctx.map = &map;
  task.Tick(ctx);
  EXPECT_EQ(task.target_id(), 1);
  EXPECT_EQ(task.reacquisitions(), 0);
  // A real person one step off the wall is.
  people = {Track(7, 2.4, 0.9, 0, 0.5, 0.6)};
  ctx = Ctx(0.6, {}, &people);
  ctx.map = &map;
  task.Tick(ctx);
  EXPECT_EQ(task.target_id(), 7);
}

// A walker who stops: the tracker's estimate of a standing person is noise of a few cm/s in any
// direction. The heading the robot keeps for them (the goal 1 m behind, the context behaviours'
// "faces the landmark") stays the walking direction: the low-passed speed is still above
// standing_speed when the walker stops, and taking the noise's direction would turn it round.
TEST(FollowTask, AStoppedWalkerKeepsTheWalkingHeading) {
  FollowTask task;
  const double dt = 0.075;
  std::vector<people::Track> people = {Track(1, 0.0, 0.0, 0.0, 1.0, 0.0)};
  ASSERT_TRUE(task.Start(Ctx(0, {0, -1.2, M_PI / 2}, &people)));
  double t = 0, y = 0;
  for (; t < 2.0; t += dt, y += dt * 1.0) {  // walking north at 1 m/s
    people = {Track(1, 0.0, y, 0.0, 1.0, t)};
    task.Tick(Ctx(t, {0, y - 1.2, M_PI / 2}, &people));
  }
  EXPECT_NEAR(task.last_plan().person_heading, M_PI / 2, 1e-6);
  for (int i = 0; t < 4.0; t += dt, ++i) {  // standing; the estimate jitters, mostly backwards
    const double a = -2.2 + 0.8 * std::sin(i);
    people = {Track(1, 0.0, y, 0.02 * std::cos(a), 0.02 * std::sin(a), t)};
    task.Tick(Ctx(t, {0, y - 1.0, M_PI / 2}, &people));
    ASSERT_NEAR(task.last_plan().person_heading, M_PI / 2, 1e-6) << "t = " << t;
  }
  // Walking off east: the new direction once the low-passed speed passes standing_speed (0.3 s).
  for (int i = 0; i < 4; ++i, t += dt) {
    people = {Track(1, 0.9 * i * dt, y, 0.9, 0.0, t)};
    task.Tick(Ctx(t, {0, y - 1.0, M_PI / 2}, &people));
  }
  EXPECT_NEAR(task.last_plan().person_heading, 0.0, 1e-6);
}

}  // namespace
}  // namespace semnav::follow
