// The robot loop end to end on the simulator: commands go through the gate, the deadman stops the
// robot, the e-stop latches, events are emitted in order.
#include "robot_loop.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "semnav/sim/world.h"

namespace semnav::server {
namespace {

std::unique_ptr<sim::Simulator> MakeSim() {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  EXPECT_TRUE(world.has_value());
  sim::SimulatorOptions opt;
  opt.enable_camera = false;
  auto s = sim::Simulator::Create(std::move(*world), opt);
  EXPECT_TRUE(s.has_value());
  return std::move(*s);
}

server::PeoplePipeline MakePeople() {
  auto p = PeoplePipeline::Load(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(p.has_value()) << p.error().message;
  return std::move(*p);
}

// Waits (wall clock, bounded) until the loop's sim time passes `t`.
void WaitSimTime(const RobotLoop& loop, double t) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (loop.Snapshot()->sim_time < t && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_GE(loop.Snapshot()->sim_time, t);
}

TEST(RobotLoop, DeadmanStopsTheRobotAndEmitsAnEvent) {
  RobotLoopOptions opt;
  opt.realtime_factor = 2.0;  // slow enough that the 0.2 s sim margins below are 100 ms of wall time
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  const Pose2 start = loop.Snapshot()->robot_pose;
  ASSERT_TRUE(loop.Submit(api::CmdVel{{0.4, 0.0}}).get().has_value());
  const double t0 = loop.Snapshot()->sim_time;
  WaitSimTime(loop, t0 + 0.3);
  const auto mid = loop.Snapshot();
  if (mid->sim_time < t0 + 0.5) {  // still inside the deadman window (always, unless starved)
    EXPECT_TRUE(mid->teleop_active);
    EXPECT_GT(mid->command.linear, 0.0);
  }
  WaitSimTime(loop, t0 + 2.0);
  const auto s = loop.Snapshot();
  EXPECT_FALSE(s->teleop_active);
  EXPECT_EQ(s->command.linear, 0.0);
  EXPECT_NEAR(s->robot_velocity.linear, 0.0, 1e-3);
  const double moved = std::hypot(s->robot_pose.x - start.x, s->robot_pose.y - start.y);
  EXPECT_GT(moved, 0.05);  // it drove for ~0.5 s
  EXPECT_LT(moved, 0.4);   // and no longer than the deadman allows
  bool timeout_event = false;
  for (const auto& e : loop.EventsSince(0)) timeout_event |= e.type == "teleop_timeout";
  EXPECT_TRUE(timeout_event);
  loop.Stop();
}

TEST(RobotLoop, EstopLatchesAndRejectsDriving) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;  // as fast as possible
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  ASSERT_TRUE(loop.Submit(api::EngageEstop{}).get().has_value());
  auto drive = loop.Submit(api::CmdVel{{0.4, 0.0}}).get();
  ASSERT_FALSE(drive.has_value());
  EXPECT_EQ(drive.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_TRUE(loop.Snapshot()->estop_engaged);
  ASSERT_TRUE(loop.Submit(api::ReleaseEstop{}).get().has_value());
  EXPECT_TRUE(loop.Submit(api::CmdVel{{0.4, 0.0}}).get().has_value());
  const auto events = loop.EventsSince(0);
  std::vector<std::string> types;
  for (const auto& e : events) types.push_back(e.type);
  ASSERT_GE(types.size(), 3u);
  EXPECT_EQ(types[0], "server_started");
  EXPECT_EQ(types[1], "estop_engaged");
  EXPECT_EQ(types[2], "estop_released");
  for (size_t i = 1; i < events.size(); ++i) EXPECT_GT(events[i].seq, events[i - 1].seq);
  EXPECT_TRUE(loop.EventsSince(events.back().seq).empty());
  loop.Stop();
  // After Stop, submissions are answered, not left hanging.
  EXPECT_EQ(loop.Submit(api::EngageEstop{}).get().error().code, ErrorCode::kUnavailable);
}

TEST(RobotLoop, PacesToTheRealtimeFactor) {
  RobotLoopOptions opt;
  opt.realtime_factor = 5.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const double t = loop.Snapshot()->sim_time;
  loop.Stop();
  // 0.4 s wall at 5x is 2 s of sim time; generous bounds (this is pacing, not speed).
  EXPECT_GT(t, 0.5);
  EXPECT_LT(t, 3.0);
}

}  // namespace
}  // namespace semnav::server
