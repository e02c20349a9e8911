// Scenario: the robot follows its user from the office corridor through an open door into a room
// (the browser Fig. 3 flow without the browser). The robot perceives with the server's
// own people pipeline (front leg + back torso lasers -> Kalman tracker, pose = noisy wheel
// odometry), the FollowTask (context-aware, as the server creates it) drives it through the
// command gate with its collision check on the newest scans and tracks (as the robot loop does;
// before, the test's gate had no sensors, and a doorway stall the gate caused never showed). The
// user walks like the web client's simulated-user drag does: an A* route on the static occupancy
// grid kept 0.3 m from walls, string-pulled, one straight walk per waypoint at the simulator's
// user_walk_speed. Each run starts the walk after a seed-dependent delay, so the office's other
// walker (Dana, who loops along the corridor) meets the pair at different places. Measured (ground
// truth): the task ends "target lost" or follows someone else, and doorway stalls (the robot is not
// through the door `kThroughTimeout` s after the user arrived).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "semnav/core/control/command_gate.h"
#include "semnav/core/follow/follow_task.h"
#include "semnav/core/nav/grid_astar.h"
#include "semnav/core/tasks/task.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"
#include "sim_task_inputs.h"

namespace semnav::server {
namespace {

constexpr double kThroughTimeout = 12.0;  // s after the user's arrival for the robot to be in

struct DoorCase {
  const char* door;
  Eigen::Vector2d in_room;  // first stop, just inside the room (like fig3's IN_LAB)
  Eigen::Vector2d at;       // final stop further in (like fig3's AT_TABLE)
  double wall_y;            // y of the door's wall
  double inside_sign;       // +1: the room is at y > wall_y
};

// Doors of sim/worlds/office.json that stay open (211 is a spring door: door passing covers it).
const DoorCase kDoors[] = {
    {"door_214", {13.8, 2.6}, {13.7, 4.0}, 1.2, +1},
    {"door_212", {8.8, 2.6}, {8.6, 4.0}, 1.2, +1},
    {"door_210", {3.8, 2.6}, {3.6, 4.0}, 1.2, +1},
};

// The web client's router (web_client/sim.js Router.route): A* on the grid inflated by the
// clearance, then string pulling.
std::vector<Eigen::Vector2d> Route(const OccupancyGrid& grid, const Eigen::Vector2d& from,
                                   const Eigen::Vector2d& to) {
  nav::OccupancyPlanOptions po;
  po.inflation_radius = 0.3;
  auto path = nav::PlanOnOccupancyGrid(grid, from, to, po);
  if (!path) return {};
  const nav::TraversabilityGrid tg = nav::InflateOccupancy(grid, 0.3);
  auto clear = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (grid.resolution / 2))));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector2i c = grid.CellOf(a + (b - a) * (static_cast<double>(k) / n));
      if (!tg.InBounds(c) || tg.Blocked(c)) return false;
    }
    return true;
  };
  std::vector<Eigen::Vector2d> pts;
  for (const auto& c : path->cells) pts.push_back(grid.CellCenter(c.x(), c.y()));
  pts.front() = from;
  pts.back() = to;
  std::vector<Eigen::Vector2d> out;
  Eigen::Vector2d anchor = pts[0];
  for (size_t k = 1; k < pts.size(); ++k)
    if (k == pts.size() - 1 || !clear(anchor, pts[k + 1])) {
      out.push_back(pts[k]);
      anchor = pts[k];
    }
  return out;
}

struct RunOutcome {
  bool lost = false;     // the task aborted (target lost) or followed someone else
  bool stalled = false;  // not through the door in time
  bool contact = false;
  std::string reason;
  std::string contact_what;  // where the first contact happened
  double min_user_distance = 1e9;
  double through_after = -1;  // s after the user's arrival the robot was through the door
};

RunOutcome RunOnce(const sim::World& world, const DoorCase& dc, std::uint64_t seed) {
  RunOutcome out;
  const bool trace = std::getenv("SEMNAV_FOLLOW_DOOR_TRACE") != nullptr;
  sim::SimulatorOptions so;
  so.seed = seed;
  so.enable_camera = false;
  so.enable_skeletons = false;
  auto simr = sim::Simulator::Create(world, so);
  EXPECT_TRUE(simr.has_value());
  sim::Simulator& sim = **simr;
  const OccupancyGrid grid = sim.StaticOccupancy();
  auto inputs = SimTaskInputs::Load();
  EXPECT_TRUE(inputs.has_value()) << inputs.error().message;
  if (!inputs) return out;
  tasks::TaskManager manager;
  CommandGate gate;
  std::mt19937_64 rng(seed);
  const double start_walk = 2.0 + std::uniform_real_distribution<double>(0.0, 60.0)(rng);
  std::optional<std::uint64_t> task_id;
  std::vector<Eigen::Vector2d> legs = {dc.in_room, dc.at};
  std::vector<Eigen::Vector2d> route;
  size_t leg = 0, wp = 0;
  bool walking = false;
  double arrived = -1;
  auto user = [&] {
    for (const auto& p : sim.people())
      if (p.is_user) return p;
    return sim::PersonTruth{};
  };
  while (sim.time() < start_walk + 90.0) {
    sim.Step();
    const double now = sim.time();
    const tasks::TickContext& ctx = inputs->Update(sim, &grid);
    const Odometry& odom = inputs->odometry();
    const std::vector<people::Track>& tracks = inputs->tracks();
    const sim::PersonTruth u = user();
    // Follow me, pressed a second before the walk starts (the user stands in front of the robot).
    if (!task_id && now >= start_walk - 1.0) {
      follow::FollowTaskOptions fo;
      task_id = manager.Submit(std::make_unique<follow::FollowTask>(fo), now);
    }
    if (now >= start_walk && leg < legs.size()) {
      const Eigen::Vector2d up(u.pose.x, u.pose.y);
      if (!walking) {
        route = Route(grid, up, legs[leg]);
        EXPECT_FALSE(route.empty()) << "no route to leg " << leg;
        wp = 0;
        walking = true;
        sim.SetUserGoal(route[wp]);
      } else if ((up - route[wp]).norm() < 0.3 ||
                 (!u.walking && wp + 1 == route.size() && (up - route[wp]).norm() < 0.5)) {
        if (++wp < route.size()) {
          sim.SetUserGoal(route[wp]);
        } else {
          walking = false;
          ++leg;
          if (leg == legs.size()) arrived = now;
        }
      }
    }
    sim.SetCommand(gate.Filter(manager.Tick(ctx), now, inputs->gate_sensors()));

    const Pose2 r = sim.true_pose();
    if (now >= start_walk) {
      out.min_user_distance =
          std::min(out.min_user_distance, std::hypot(u.pose.x - r.x, u.pose.y - r.y));
    }
    if (task_id) {
      const auto rec = manager.Get(*task_id);
      if (rec && (rec->state == tasks::TaskState::kAborted ||
                  rec->state == tasks::TaskState::kSucceeded)) {
        out.lost = true;
        out.reason = rec->reason + " at t=" + std::to_string(now - start_walk) +
                     " s into the walk, user (" + std::to_string(u.pose.x) + ", " +
                     std::to_string(u.pose.y) + "), robot (" + std::to_string(r.x) + ", " +
                     std::to_string(r.y) + ")";
        break;
      }
      // The followed track must be the user (the tracker runs in the odometry frame).
      if (rec && rec->feedback.target_person >= 0 && now > start_walk + 1.0) {
        for (const auto& t : tracks)
          if (t.id == rec->feedback.target_person) {
            const Eigen::Vector2d tp =
                TransformPoint(Compose(r, Inverse(odom.pose)), t.PredictPosition(now - t.stamp));
            if ((tp - Eigen::Vector2d(u.pose.x, u.pose.y)).norm() > 1.2) {
              out.lost = true;
              out.reason = "following track " + std::to_string(t.id) + " at (" +
                           std::to_string(tp.x()) + ", " + std::to_string(tp.y()) +
                           "), not the user at (" + std::to_string(u.pose.x) + ", " +
                           std::to_string(u.pose.y) + ") at t=" + std::to_string(now - start_walk);
            }
          }
        if (out.lost) break;
      }
    }
    if (trace && now >= start_walk - 1.0 && sim.step_count() % 10 == 0) {
      std::string tr;
      const Pose2 m_from_o = Compose(r, Inverse(odom.pose));
      for (const auto& t : tracks) {
        const Eigen::Vector2d tp = TransformPoint(m_from_o, t.PredictPosition(now - t.stamp));
        char b[120];
        std::snprintf(b, sizeof b, " T%d(%.2f,%.2f v%.2f age%.2f)", t.id, tp.x(), tp.y(),
                      t.velocity().norm(), now - t.last_update);
        tr += b;
      }
      const auto rec = task_id ? manager.Get(*task_id) : std::nullopt;
      std::printf("t=%6.2f user(%.2f,%.2f) robot(%.2f,%.2f,%.2f v%.2f)%s | %s\n", now - start_walk,
                  u.pose.x, u.pose.y, r.x, r.y, r.theta, odom.twist.linear, tr.c_str(),
                  rec ? rec->feedback.text.c_str() : "");
    }
    if (sim.contact_count() > 0 && !out.contact) {
      out.contact = true;
      char b[200];
      std::snprintf(
          b, sizeof b,
          "contact at t=%.2f s into the walk: robot (%.3f, %.3f, %.2f) v %.2f, user (%.2f, %.2f)",
          now - start_walk, r.x, r.y, r.theta, sim.true_velocity().linear, u.pose.x, u.pose.y);
      out.contact_what = b;
    }
    const bool through = dc.inside_sign * (r.y - dc.wall_y) > 0.5;
    if (through && out.through_after < 0 && arrived >= 0) out.through_after = now - arrived;
    if (through && arrived >= 0) {
      out.through_after = std::max(0.0, out.through_after);
      break;
    }
    if (arrived >= 0 && now > arrived + kThroughTimeout) {
      out.stalled = true;
      out.reason = "robot at (" + std::to_string(r.x) + ", " + std::to_string(r.y) +
                   ") not through " + dc.door + " " + std::to_string(kThroughTimeout) +
                   " s after the user arrived";
      break;
    }
  }
  if (arrived < 0 && !out.lost && !out.stalled) {
    out.stalled = true;
    out.reason = "the user never arrived";
  }
  return out;
}

int Runs() {
  const char* e = std::getenv("SEMNAV_FOLLOW_DOOR_RUNS");
  return e ? std::max(1, std::atoi(e)) : 6;
}

// Runs `runs` seeds through one door; returns the failures.
int RunDoor(const DoorCase& dc) {
  auto world = sim::LoadWorldFile(SEMNAV_SOURCE_ROOT "/sim/worlds/office.json");
  EXPECT_TRUE(world.has_value()) << world.error().message;
  if (!world) return 1;
  const int runs = Runs();
  int lost = 0, stalled = 0, contacts = 0, failures = 0;
  for (int s = 1; s <= runs; ++s) {
    const RunOutcome o = RunOnce(*world, dc, 1000 * s + 7);
    lost += o.lost;
    stalled += o.stalled;
    contacts += o.contact;
    failures += o.lost || o.stalled || o.contact;
    EXPECT_FALSE(o.lost) << dc.door << " seed " << s << ": " << o.reason;
    EXPECT_FALSE(o.stalled) << dc.door << " seed " << s << ": " << o.reason;
    EXPECT_FALSE(o.contact) << dc.door << " seed " << s << ": " << o.contact_what;
  }
  std::printf("%s: %d runs, %d lost, %d stalled, %d with contact\n", dc.door, runs, lost, stalled,
              contacts);
  return failures;
}

TEST(FollowThroughDoors, OneRunOnRequest) {
  const char* one = std::getenv("SEMNAV_FOLLOW_DOOR_ONLY");  // e.g. "door_212:4", with TRACE
  if (!one) GTEST_SKIP() << "set SEMNAV_FOLLOW_DOOR_ONLY=door_NNN:seed";
  auto world = sim::LoadWorldFile(SEMNAV_SOURCE_ROOT "/sim/worlds/office.json");
  ASSERT_TRUE(world.has_value());
  const std::string spec(one);
  for (const DoorCase& dc : kDoors)
    if (spec.rfind(dc.door, 0) == 0) {
      const int s = std::atoi(spec.c_str() + spec.find(':') + 1);
      const RunOutcome o = RunOnce(*world, dc, 1000 * s + 7);
      std::printf("%s seed %d: %s %s\n", dc.door, s, o.reason.c_str(), o.contact_what.c_str());
    }
}

// The browser Fig. 3 door (lab 214). Before the fixes 1 of 4 seeds lost the user to a track born
// on the door frame, then 2 of 4 froze in the doorway, then seed 6 touched the frame. With the
// base at 1.2 m/s, people braking like people and the speed-only low-pass: 6/6, 6/6 and 3/3.
TEST(FollowThroughDoors, Door214ToTheLabTable) { EXPECT_EQ(RunDoor(kDoors[0]), 0); }
TEST(FollowThroughDoors, Door210) { EXPECT_EQ(RunDoor(kDoors[2]), 0); }
// Door 212 (before the fix: 2 of 4 seeds lost the user at the frame). Seed 4 then swung 0.5 m
// past the opening at 1.46 m/s, lost sight of the user at the frame corner and stood turning
// beside it until "target lost": the gate zeroed every command whose arc came closer to the
// frame, rotation included. With the gate keeping the rotation of a refused command: 6/6 and
// 10/10 seeds.
TEST(FollowThroughDoors, Door212) { EXPECT_EQ(RunDoor(kDoors[1]), 0); }

// The robot starts in door 214's opening, 1-3 cm from a frame post (the gate's 2 cm margin), the
// user standing 2.9 m ahead at the lab table; it must drive through. Why: a follower that checks
// contact on its 5 cm grid can plan a heading 0.08 rad towards the post that the gate, checking
// the exact returns, refuses every tick (the clearance would shrink inside its margin), and the
// robot then stands in the doorway for good while "following".
TEST(FollowThroughDoors, StartingAgainstAFramePostItDrivesThrough) {
  auto world = sim::LoadWorldFile(SEMNAV_SOURCE_ROOT "/sim/worlds/office.json");
  ASSERT_TRUE(world.has_value()) << world.error().message;
  // Posts: x in [12.95, 13.0] and [13.9, 13.95], y in [1.13, 1.27]; the robot's radius 0.3 m.
  for (const double x : {13.33, 13.57, 13.585})
    for (const double theta : {1.3, 1.49, 1.7}) {
      sim::World w = *world;
      w.robot.start = Pose2{x, 1.12, theta};
      for (auto& p : w.people)
        if (p.is_user) p.start = Pose2{13.7, 4.0, M_PI / 2};
      sim::SimulatorOptions so;
      so.enable_camera = false;
      so.enable_skeletons = false;
      auto simr = sim::Simulator::Create(w, so);
      ASSERT_TRUE(simr.has_value()) << simr.error().message;
      sim::Simulator& sim = **simr;
      const OccupancyGrid grid = sim.StaticOccupancy();
      auto in = SimTaskInputs::Load();
      ASSERT_TRUE(in.has_value()) << in.error().message;
      tasks::TaskManager manager;
      CommandGate gate;
      std::optional<std::uint64_t> id;
      double through = -1;
      while (sim.time() < 15.0 && through < 0) {
        sim.Step();
        const double now = sim.time();
        const tasks::TickContext& ctx = in->Update(sim, &grid);
        if (!id && now >= 1.0) id = manager.Submit(std::make_unique<follow::FollowTask>(), now);
        sim.SetCommand(gate.Filter(manager.Tick(ctx), now, in->gate_sensors()));
        if (id && sim.true_pose().y > 2.0) through = now - 1.0;
      }
      const Pose2 r = sim.true_pose();
      EXPECT_GE(through, 0) << "start (" << x << ", 1.12, " << theta << "): still at (" << r.x
                            << ", " << r.y << ") after 14 s of following";
      EXPECT_EQ(sim.contact_count(), 0) << "start (" << x << ", 1.12, " << theta << ")";
      std::printf("start (%.3f, 1.12, %.2f): through after %.2f s\n", x, theta, through);
    }
}

}  // namespace
}  // namespace semnav::server
