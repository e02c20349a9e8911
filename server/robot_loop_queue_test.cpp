// The robot loop's command queue and event history when the loop falls behind: a robot whose
// step can be stalled on purpose holds the loop thread while commands queue up. A command whose
// client was told it failed never runs, a motion command never runs late, the queue is bounded
// (an e-stop always gets in), and a subscriber that missed events is told.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "robot_loop.h"
#include "robot_loop_testing.h"
#include "semnav/api/http_server.h"
#include "test_client.h"

namespace semnav::server {
namespace {

using Clock = std::chrono::steady_clock;

// Holds the loop thread inside Robot::Step while stalled.
class Stall {
 public:
  void Set(bool on) {
    {
      std::lock_guard lock(mutex_);
      on_ = on;
    }
    cv_.notify_all();
  }
  void WaitWhileStalled() {
    std::unique_lock lock(mutex_);
    waiting_ = true;
    cv_.notify_all();
    cv_.wait(lock, [this] { return !on_; });
    waiting_ = false;
  }
  // Blocks until the loop thread is held (bounded); true if it is.
  bool WaitUntilHeld() {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(30), [this] { return waiting_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool on_ = false;
  bool waiting_ = false;
};

// Releases the stall whatever the test's outcome, before the loop is destroyed (declare after
// the loop).
struct Unstall {
  std::shared_ptr<Stall> stall;
  ~Unstall() { stall->Set(false); }
};

// A still robot in free space without sensors: stepped at 20 Hz, counts the moving commands it
// is sent.
class StallableRobot final : public robot::Robot {
 public:
  // `live_clock`: the clock runs on while a step is held, as a live robot's does (the world
  // moves on while the loop is late); otherwise it is a simulator's, advanced by one period
  // per step whatever the wall time.
  StallableRobot(std::shared_ptr<Stall> stall, bool live_clock)
      : stall_(std::move(stall)), live_clock_(live_clock) {}
  std::string name() const override { return "stallable"; }
  double Now() const override { return now_.load(); }
  double period() const override { return 0.05; }
  bool stepped() const override { return true; }
  Odometry odometry() const override {
    Odometry o;
    o.stamp = Now();
    return o;
  }
  std::optional<LaserScan> TakeFrontScan() override { return std::nullopt; }
  void SetCommand(const Twist2& c) override {
    if (c.linear != 0.0 || c.angular != 0.0) moving_commands_.fetch_add(1);
  }
  void Step() override {
    const auto start = std::chrono::steady_clock::now();
    stall_->WaitWhileStalled();
    const double held =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    now_.store(now_.load() + (live_clock_ ? std::max(period(), held) : period()));
  }
  robot::RobotHealth Health() const override {
    robot::RobotHealth h;
    h.backend = "stallable";
    h.link = "test";
    return h;
  }
  int moving_commands() const { return moving_commands_.load(); }

 private:
  std::shared_ptr<Stall> stall_;
  bool live_clock_ = false;
  std::atomic<double> now_{0.0};
  std::atomic<int> moving_commands_{0};
};

PeoplePipeline MakePeople() {
  auto p = PeoplePipeline::Load(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(p.has_value()) << p.error().message;
  return std::move(*p);
}

struct Fixture {
  std::shared_ptr<Stall> stall = std::make_shared<Stall>();
  StallableRobot* robot = nullptr;
  std::unique_ptr<RobotLoop> loop;

  explicit Fixture(RobotLoopOptions opt = {}, bool live_clock = false) {
    auto r = std::make_unique<StallableRobot>(stall, live_clock);
    robot = r.get();
    opt.realtime_factor = 1.0;  // paced: 20 Hz
    loop = std::make_unique<RobotLoop>(std::move(r), MakePeople(), nullptr, opt);
    loop->Start();
  }
  ~Fixture() {
    stall->Set(false);
    loop->Stop();
  }
  // Holds the loop thread in its next robot step.
  void Hold() {
    stall->Set(true);
    ASSERT_TRUE(stall->WaitUntilHeld());
  }
};

// Through the API: a command answered 503 "did not answer in time" must never run afterwards.
TEST(RobotLoopQueue, CommandAnsweredNotInTimeNeverRunsLater) {
  Fixture f;
  api::ServerOptions o;
  o.host = "127.0.0.1";
  o.port = 0;
  o.command_timeout = 0.3;
  auto http = api::HttpServer::Start(*f.loop, o);
  ASSERT_TRUE(http) << http.error().message;
  struct StopHttp {
    api::HttpServer* s;
    ~StopHttp() { s->Stop(); }
  } stop_http{http->get()};
  api::testing::HttpClient client("127.0.0.1", (*http)->port());
  ASSERT_EQ(client.Request("POST", "/api/v1/estop").status, 200);

  f.Hold();
  const auto release = client.Request("DELETE", "/api/v1/estop");
  EXPECT_EQ(release.status, 503) << release.body;
  EXPECT_NE(release.body.find("did not answer in time"), std::string::npos) << release.body;
  f.stall->Set(false);
  testing::WaitSimTime(*f.loop, f.loop->Snapshot()->sim_time + 0.5);
  EXPECT_TRUE(f.loop->Snapshot()->estop_engaged)
      << "the e-stop release the client was told failed ran later";
  EXPECT_EQ(f.robot->moving_commands(), 0);
}

// Without any client timeout, a cmd_vel that waited longer than max_motion_command_age for the
// loop is refused, never executed: the robot does not move on a stale intent. The robot's clock
// is live: the world moved on for the 1 s the loop was late.
TEST(RobotLoopQueue, MotionCommandNeverRunsLate) {
  Fixture f({}, /*live_clock=*/true);  // max_motion_command_age 0.5 s
  f.Hold();
  auto drive = f.loop->Submit(api::CmdVel{{0.3, 0.0}});
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // > 0.5 s in the queue
  f.stall->Set(false);
  ASSERT_EQ(drive.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  const auto r = drive.get();
  ASSERT_FALSE(r.has_value()) << "a cmd_vel 1 s late was executed";
  EXPECT_EQ(r.error().code, ErrorCode::kUnavailable);
  testing::WaitSimTime(*f.loop, f.loop->Snapshot()->sim_time + 0.5);
  EXPECT_EQ(f.robot->moving_commands(), 0);
  // A fresh one runs.
  EXPECT_TRUE(f.loop->Submit(api::CmdVel{{0.3, 0.0}}).get().has_value());
}

// A simulator slowed down by a loaded machine: the loop is 1 s of wall time late, but the
// simulated world advanced by one period only, so the intent is not stale and the command runs.
TEST(RobotLoopQueue, MotionCommandOfASlowSimulatorRuns) {
  Fixture f;  // a simulator's clock: one period per step
  f.Hold();
  auto drive = f.loop->Submit(api::CmdVel{{0.3, 0.0}});
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // > 0.5 s of wall time
  f.stall->Set(false);
  ASSERT_EQ(drive.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const auto r = drive.get();
  EXPECT_TRUE(r.has_value()) << r.error().message;
}

// A stalled loop queues at most max_queued_commands; more are answered at once, and an e-stop
// is queued whatever the queue holds.
TEST(RobotLoopQueue, QueueIsBoundedButTheEstopGetsIn) {
  Fixture f;  // max_queued_commands 64
  f.Hold();
  std::vector<std::future<Result<api::CommandReply>>> futures;
  for (int i = 0; i < 100; ++i) futures.push_back(f.loop->Submit(api::TaskHeartbeat{999}));
  int refused_at_once = 0;
  for (auto& fu : futures) {
    if (fu.wait_for(std::chrono::seconds(0)) != std::future_status::ready) continue;
    const auto r = fu.get();
    if (!r && r.error().code == ErrorCode::kUnavailable) ++refused_at_once;
  }
  EXPECT_EQ(refused_at_once, 36);
  auto estop = f.loop->Submit(api::EngageEstop{});
  EXPECT_EQ(estop.wait_for(std::chrono::seconds(0)), std::future_status::timeout)
      << "the e-stop was refused by a full queue";
  f.stall->Set(false);
  ASSERT_EQ(estop.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_TRUE(estop.get().has_value());
  EXPECT_TRUE(f.loop->Snapshot()->estop_engaged);
}

// More events between two reads than the history keeps: the reader is told how many it missed.
TEST(RobotLoopEvents, SubscriberIsToldOfMissedEvents) {
  RobotLoopOptions opt;
  opt.event_history = 4;
  Fixture f(opt);
  const auto before = f.loop->EventsSince(0);
  ASSERT_FALSE(before.empty());
  const std::uint64_t seen = before.back().seq;
  for (int i = 0; i < 6; ++i) {  // 12 events (engaged, released)
    ASSERT_TRUE(f.loop->Submit(api::EngageEstop{}).get().has_value());
    ASSERT_TRUE(f.loop->Submit(api::ReleaseEstop{}).get().has_value());
  }
  const auto after = f.loop->EventsSince(seen);
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(after.front().type, "events_missed");
  EXPECT_NE(after.front().message.find("8 events"), std::string::npos) << after.front().message;
  EXPECT_GT(after.front().seq, seen);
  ASSERT_EQ(after.size(), 5u);  // the marker and the 4 kept
  for (std::size_t i = 1; i < after.size(); ++i) EXPECT_EQ(after[i].seq, after[i - 1].seq + 1);
  // Read up to date: nothing missed, no marker.
  EXPECT_TRUE(f.loop->EventsSince(after.back().seq).empty());
}

}  // namespace
}  // namespace semnav::server
