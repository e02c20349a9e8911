// The robot loop on a robot that is not the simulator: a scripted stand-in for a real robot
// (robot::Robot), stepped or running on its own clock. No simulator controls, no ground truth,
// the command gate's stale-sensor stop, the health robot block.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include "robot_loop.h"
#include "robot_loop_testing.h"

namespace semnav::server {
namespace {

// A still robot in free space with one laser: a wall 3 m ahead, scans at 20 Hz until
// `scans_until` (robot s). Stepped (the loop drives its clock) or live (steady clock).
class ScriptedRobot final : public robot::Robot {
 public:
  explicit ScriptedRobot(bool stepped) : stepped_(stepped), epoch_(Clock::now()) {}

  std::string name() const override { return "scripted"; }
  double Now() const override {
    if (stepped_) return now_;
    return std::chrono::duration<double>(Clock::now() - epoch_).count();
  }
  double period() const override { return 0.05; }
  bool stepped() const override { return stepped_; }
  Odometry odometry() const override {
    Odometry o;
    o.stamp = Now();
    return o;
  }
  std::optional<LaserScan> TakeFrontScan() override {
    const double now = Now();
    if (now > scans_until.load() || now - last_scan_ < 0.05 - 1e-6) return std::nullopt;
    last_scan_ = now;
    LaserScan s;
    s.stamp = now;
    s.height = 0.1;
    s.angle_min = -1.0;
    s.angle_increment = 0.01;
    s.range_max = 10.0;
    s.ranges.assign(201, 3.0f);
    std::lock_guard lock(mutex_);
    front_.Add(now);
    return s;
  }
  void SetCommand(const Twist2& c) override {
    std::lock_guard lock(mutex_);
    command_ = c;
    if (c.linear != 0.0) ++moving_commands_;
  }
  void Step() override {
    if (stepped_) now_ += period();
  }
  robot::RobotHealth Health() const override {
    robot::RobotHealth h;
    h.backend = "scripted";
    h.link = "test";
    h.commands_executed = false;
    h.pose_source = "fixed";
    std::lock_guard lock(mutex_);
    h.streams.push_back(front_.Health(Now()));
    return h;
  }

  Twist2 command() const {
    std::lock_guard lock(mutex_);
    return command_;
  }
  int moving_commands() const {
    std::lock_guard lock(mutex_);
    return moving_commands_;
  }
  std::atomic<double> scans_until{std::numeric_limits<double>::infinity()};

 private:
  using Clock = std::chrono::steady_clock;
  bool stepped_;
  Clock::time_point epoch_;
  double now_ = 0.0;
  double last_scan_ = -1.0;
  mutable std::mutex mutex_;
  robot::StreamStats front_{"front_scan", "/scan"};
  Twist2 command_;
  int moving_commands_ = 0;
};

PeoplePipeline MakePeople() {
  auto p = PeoplePipeline::Load(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(p.has_value()) << p.error().message;
  return std::move(*p);
}

TEST(RobotLoopOnARobot, NoSimulatorNoTruthNoMapAndTheHealthRobotBlock) {
  auto robot = std::make_unique<ScriptedRobot>(/*stepped=*/true);
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(std::move(robot), MakePeople(), nullptr, opt);
  EXPECT_EQ(loop.Map(), nullptr);  // the robot has no static map and no --map was given
  loop.Start();
  testing::WaitSimTime(loop, 1.0);
  const auto s = loop.Snapshot();
  EXPECT_FALSE(s->simulated);
  EXPECT_EQ(s->sim, nullptr);
  EXPECT_FALSE(s->camera);
  EXPECT_EQ(s->robot.backend, "scripted");
  EXPECT_FALSE(s->robot.commands_executed);
  EXPECT_EQ(s->robot.pose_source, "fixed");
  ASSERT_TRUE(s->front_scan);
  EXPECT_EQ(s->front_scan->ranges.size(), 201u);

  const auto point = loop.Submit(api::SimUserPoint{{1, 1, 1}, 2.0}).get();
  ASSERT_FALSE(point);
  EXPECT_EQ(point.error().code, ErrorCode::kNotFound);
  EXPECT_NE(point.error().message.find("no simulator"), std::string::npos);
  const auto walk = loop.Submit(api::SimUserWalk{{1, 1}}).get();
  ASSERT_FALSE(walk);
  EXPECT_EQ(walk.error().code, ErrorCode::kNotFound);

  api::TaskRequest go;
  go.type = "go_to";
  go.pose = Pose2{1, 0, 0};
  const auto task = loop.Submit(api::StartTask{go}).get();
  ASSERT_FALSE(task);
  EXPECT_EQ(task.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(task.error().message.find("--map"), std::string::npos);
  EXPECT_FALSE(loop.SocialCosts());

  const api::HealthInfo h = loop.Health();
  EXPECT_EQ(h.robot.view.backend, "scripted");
  ASSERT_EQ(h.robot.streams.size(), 1u);
  EXPECT_EQ(h.robot.streams[0].name, "front_scan");
  EXPECT_NEAR(h.robot.streams[0].rate_hz, 20.0, 2.0);
  EXPECT_GE(h.robot.streams[0].age_s, 0.0);
  EXPECT_EQ(h.loop_period_nominal_ms, 0.0);  // unpaced
  loop.Stop();
}

TEST(RobotLoopOnARobot, ALiveRobotTicksOnItsOwnClockAndStaleScansStopIt) {
  auto owned = std::make_unique<ScriptedRobot>(/*stepped=*/false);
  ScriptedRobot* robot = owned.get();
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;  // ignored: a live robot is paced by its own period
  RobotLoop loop(std::move(owned), MakePeople(), nullptr, opt);
  EXPECT_DOUBLE_EQ(loop.Health().loop_period_nominal_ms, 50.0);
  loop.Start();
  testing::WaitSimTime(loop, 0.5);
  const std::uint64_t ticks0 = loop.Snapshot()->tick;
  const double t0 = loop.Snapshot()->sim_time;
  testing::WaitSimTime(loop, t0 + 1.0);
  // About 20 ticks per robot second (fewer on a starved machine), not thousands: the loop
  // waits for the robot's clock.
  const double ticks = static_cast<double>(loop.Snapshot()->tick - ticks0);
  EXPECT_GT(ticks, 0.0);
  EXPECT_LT(ticks, 30.0);

  // Driving while the scans arrive: the command reaches the robot.
  ASSERT_TRUE(loop.Submit(api::CmdVel{{0.2, 0.0}}).get().has_value());
  testing::WaitSimTime(loop, loop.Snapshot()->sim_time + 0.2);
  EXPECT_GT(robot->moving_commands(), 0);
  // The scans stop: within the gate's laser age the command is zero and the state says why.
  robot->scans_until = loop.Snapshot()->sim_time;
  const double stopped_at = loop.Snapshot()->sim_time;
  bool stale = false;
  while (!stale && loop.Snapshot()->sim_time < stopped_at + 10.0) {
    ASSERT_TRUE(loop.Submit(api::CmdVel{{0.2, 0.0}}).get().has_value());  // keep asking
    const auto s = loop.Snapshot();
    stale = s->safety.stopped && s->safety.reason.find("stale laser") != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(stale);
  EXPECT_EQ(robot->command().linear, 0.0);
  loop.Stop();
}

}  // namespace
}  // namespace semnav::server
