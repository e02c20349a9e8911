// The corridor tour of the viewer's "Map the corridor" scenario, in process: the user walks to
// x = 12, to x = 19, turns back past the robot and walks to x = 4 while the robot follows; Dana
// walks the same corridor in a loop. The page starts the tour after a wall-clock delay, which
// fixes where Dana is when the user turns back; here the tour starts at chosen sim times over
// Dana's loop (or a sweep of them), so the crossings are tried. The robot must end following the
// user.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "robot_loop.h"
#include "robot_loop_testing.h"
#include "semnav/sim/world.h"

namespace semnav::server {
namespace {

using testing::WaitSimTime;

std::unique_ptr<sim::Simulator> MakeSim() {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  EXPECT_TRUE(world.has_value());
  sim::SimulatorOptions opt;
  opt.enable_camera = false;
  auto s = sim::Simulator::Create(std::move(*world), opt);
  EXPECT_TRUE(s.has_value());
  return std::move(*s);
}

const api::SimPersonTruth* Person(const api::StateSnapshot& s, const std::string& name) {
  for (const auto& p : s.sim->people)
    if (p.name == name) return &p;
  return nullptr;
}

double UserGap(const api::StateSnapshot& s) {
  const auto* u = Person(s, "Alice");
  return std::hypot(u->x - s.sim->robot_pose.x, u->y - s.sim->robot_pose.y);
}

struct TourOutcome {
  std::string state;       // the follow task's state at the end
  double gap = 0.0;        // m, robot to user at the end
  double dana_gap = 0.0;   // m, robot to Dana at the end
  int reacquisitions = 0;  // the follow task's re-acquisitions of its target
};

// Runs the tour starting `delay` s of sim time after the tracker has the user.
TourOutcome RunTour(double delay) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  auto people = PeoplePipeline::Load(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(people.has_value());
  RobotLoop loop(MakeSim(), std::move(*people), nullptr, opt);
  loop.Start();
  WaitSimTime(loop, 1.5 + delay);
  api::TaskRequest req;
  req.type = "follow";
  auto reply = loop.Submit(api::StartTask{req}).get();
  EXPECT_TRUE(reply.has_value()) << reply.error().message;
  TourOutcome out;
  if (!reply.has_value()) return out;
  const std::uint64_t id = reply->task->id;
  // Waits (pinging the task as the app does) until `done` or `bound` s of sim time passed.
  const auto wait = [&](double bound, auto done) {
    const double t0 = loop.Snapshot()->sim_time;
    for (;;) {
      auto s = loop.Snapshot();
      if (done(*s) || s->sim_time > t0 + bound) return;
      loop.Submit(api::TaskHeartbeat{id}).get();
      WaitSimTime(loop, s->sim_time + 0.25);
    }
  };
  for (const Eigen::Vector2d to :
       {Eigen::Vector2d(12, 0), Eigen::Vector2d(19, 0), Eigen::Vector2d(4, 0)}) {
    loop.Submit(api::SimUserWalk{to}).get();
    wait(60.0, [&](const api::StateSnapshot& s) {
      const auto* u = Person(s, "Alice");
      return std::hypot(u->x - to.x(), u->y - to.y()) < 0.1;
    });
  }
  wait(15.0, [](const api::StateSnapshot& s) { return UserGap(s) < 2.0; });
  auto s = loop.Snapshot();
  for (const auto& t : s->tasks)
    if (t.id == id) {
      out.state = tasks::TaskStateName(t.state);
      out.reacquisitions = t.feedback.values.count("reacquisitions")
                               ? static_cast<int>(t.feedback.values.at("reacquisitions"))
                               : -1;
    }
  out.gap = UserGap(*s);
  const auto* d = Person(*s, "Dana");
  out.dana_gap = std::hypot(d->x - s->sim->robot_pose.x, d->y - s->sim->robot_pose.y);
  loop.Stop();
  return out;
}

TEST(FollowTour, TheRobotEndsBehindTheUserWhereverDanaCrosses) {
  // Dana's loop (sim/worlds/office.json) takes ~63 s. By default: three tours spread over it and
  // three where she passes the user head-on on the way back, hiding them from the robot, just
  // after it turned (tours starting at 54.5-55.5 s). TOUR_DELAY=D TOUR_SPAN=S [TOUR_STEP=T]
  // sweep [D, D + S) in steps of T (0.5 s); TOUR_DELAY=0 TOUR_SPAN=63 TOUR_STEP=3 is the whole
  // loop.
  std::vector<double> delays = {0.0, 21.0, 42.0, 54.5, 55.0, 55.5};
  if (const char* only = std::getenv("TOUR_DELAY")) {
    const char* span = std::getenv("TOUR_SPAN");
    const char* step = std::getenv("TOUR_STEP");
    const double first = std::atof(only), dt = step ? std::atof(step) : 0.5;
    ASSERT_GT(dt, 0.0) << "TOUR_STEP";
    delays.clear();
    for (double d = first; d < first + (span ? std::atof(span) : dt); d += dt) delays.push_back(d);
  }
  int lost = 0;
  for (const double delay : delays) {
    const TourOutcome o = RunTour(delay);
    std::cout << "tour after " << delay << " s: " << o.state << ", " << o.gap
              << " m from the user, " << o.dana_gap << " m from Dana, " << o.reacquisitions
              << " re-acquisitions" << std::endl;
    EXPECT_EQ(o.state, "executing") << "tour after " << delay << " s";
    EXPECT_LT(o.gap, 2.0) << "tour after " << delay << " s: the robot is " << o.gap
                          << " m from the user (" << o.dana_gap << " m from Dana)";
    lost += o.gap >= 2.0;
  }
  std::cout << lost << " tours of " << delays.size() << " ended away from the user" << std::endl;
}

}  // namespace
}  // namespace semnav::server
