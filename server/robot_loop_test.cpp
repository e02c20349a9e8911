// The robot loop end to end on the simulator: commands go through the gate, the deadman stops the
// robot, the e-stop latches, events are emitted in order.
#include "robot_loop.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <new>
#include <optional>
#include <thread>

#include "robot_loop_testing.h"
#include "semnav/sim/world.h"

namespace semnav::server {
namespace {

std::unique_ptr<sim::Simulator> MakeSim(sim::SimulatorOptions opt = {}) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  EXPECT_TRUE(world.has_value());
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

using testing::kHangTimeout;
using testing::WaitSimTime;

TEST(RobotLoop, DeadmanStopsTheRobotAndEmitsAnEvent) {
  RobotLoopOptions opt;
  opt.realtime_factor =
      2.0;  // slow enough that the 0.2 s sim margins below are 100 ms of wall time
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

TEST(RobotLoopOptions, MappingLockstepLagMustBeFiniteAndNonNegative) {
  RobotLoopOptions o;
  EXPECT_TRUE(o.Validate().has_value());  // off by default
  EXPECT_EQ(o.sim_mapping_max_lag, 0.0);
  o.sim_mapping_max_lag = 0.5;
  EXPECT_TRUE(o.Validate().has_value());
  for (double bad : {-0.1, std::nan(""), HUGE_VAL}) {
    o.sim_mapping_max_lag = bad;
    EXPECT_FALSE(o.Validate().has_value()) << bad;
  }
}

// Paced at 5x, the loop never runs ahead of 5 sim seconds per wall second: a slow machine only
// makes it slower, so the bound is on the wall time 5 s of simulated time take at least (1 s,
// less the 0.2 s the loop may catch up in a burst after falling behind, less slack), never on
// how fast it gets there.
TEST(RobotLoop, PacesToTheRealtimeFactor) {
  RobotLoopOptions opt;
  opt.realtime_factor = 5.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  const auto start = std::chrono::steady_clock::now();
  loop.Start();
  WaitSimTime(loop, 5.0);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const api::HealthInfo h = loop.Health();
  loop.Stop();
  EXPECT_GE(wall, 0.7) << "5 s of simulated time in " << wall << " s of wall time: faster than 5x";
  EXPECT_NEAR(h.loop_period_nominal_ms, 25.0 / 5.0, 1e-9);  // the 25 ms tick, paced at 5x
}

// Camera frames rendered by the camera-driver thread reach the semantic mapper in both delivery
// modes: next_tick (unpaced, deterministic: every exposure's frame at the following tick, none
// dropped) and when_ready (paced: whatever is finished, the loop never waits for a render).
TEST(RobotLoop, CameraDriverFramesReachTheMapper) {
  for (const FrameDelivery delivery : {FrameDelivery::kAuto, FrameDelivery::kWhenReady}) {
    SCOPED_TRACE(delivery == FrameDelivery::kAuto ? "auto (unpaced: next_tick)" : "when_ready");
    auto world = sim::ParseWorld(sim::DefaultWorldJson());
    ASSERT_TRUE(world.has_value());
    sim::SimulatorOptions so;
    so.camera_exposures = true;
    auto sim = sim::Simulator::Create(std::move(*world), so);
    ASSERT_TRUE(sim.has_value());
    MappingWorkerOptions mo;
    mo.sign_model.clear();  // planes and lines are enough here
    auto mapper = MappingWorker::Create(mo, nullptr);
    ASSERT_TRUE(mapper.has_value()) << mapper.error().message;
    MappingWorker* mapping = mapper->get();
    RobotLoopOptions opt;
    opt.realtime_factor = delivery == FrameDelivery::kAuto ? 0.0 : 2.0;
    opt.camera_delivery = delivery;
    RobotLoop loop(std::move(*sim), MakePeople(), std::move(*mapper), opt);
    loop.Start();
    WaitSimTime(loop, 1.05);
    if (delivery == FrameDelivery::kWhenReady) {
      // The loop does not wait for the renderer (a niced thread on a busy machine may not have
      // finished a frame yet): wait for a frame to reach the mapper (the safety net only
      // catches a hang; the check below fails without one).
      const auto deadline = std::chrono::steady_clock::now() + kHangTimeout;
      while (mapping->Snapshot()->keyframes == 0 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const api::HealthInfo h = loop.Health();
    loop.Stop();
    EXPECT_EQ(h.camera_delivery, delivery == FrameDelivery::kAuto ? "next_tick" : "when_ready");
    EXPECT_GE(h.camera_frames_rendered, 1u);
    if (delivery == FrameDelivery::kAuto) {
      // Unpaced: every exposure of the 10 Hz camera rendered and delivered, in its own tick.
      EXPECT_GE(h.camera_frames_rendered, static_cast<std::uint64_t>(h.sim_time * 10.0) - 2);
      EXPECT_EQ(h.camera_frames_dropped, 0u);
      EXPECT_EQ(h.camera_frame_age_p99_ms, 0.0);  // taken in the step's own tick
    }
    EXPECT_GT(h.camera_render_max_ms, 0.0);
    EXPECT_GE(mapping->Snapshot()->keyframes, 1u);  // the first frame makes the first keyframe
    ASSERT_EQ(h.loop_stages.size(), 7u);
    EXPECT_EQ(h.loop_stages.front().name, "commands");
    EXPECT_EQ(h.loop_stages.back().name, "publish");
    EXPECT_GT(h.loop_cpu_max_ms, 0.0);
  }
}

// A stage that throws (here the change sink, with std::bad_alloc, as the mapper once did in a
// browser run) costs the worker that frame, not the server: it is counted, and the next
// keyframes are mapped and published as before.
TEST(MappingWorker, AFrameWhoseStageThrowsIsSkippedAndMappingGoesOn) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  sim::SimulatorOptions so;
  so.enable_skeletons = false;
  auto sim = sim::Simulator::Create(std::move(*world), so);
  ASSERT_TRUE(sim.has_value());
  MappingWorkerOptions mo;
  mo.sign_model.clear();
  std::atomic<int> sink_calls{0};
  auto mapper = MappingWorker::Create(mo, [&](const std::vector<slam::Landmark>&, double) {
    if (sink_calls.fetch_add(1) == 0) throw std::bad_alloc();
  });
  ASSERT_TRUE(mapper.has_value()) << mapper.error().message;
  MappingWorker& w = **mapper;
  w.Start();
  const auto deadline = std::chrono::steady_clock::now() + kHangTimeout;
  while ((*sim)->time() < 8.0 && std::chrono::steady_clock::now() < deadline) {
    (*sim)->SetCommand({0.0, 0.5});  // turning in place (the user stands in front): a keyframe
                                     // every 0.5 s
    (*sim)->Step();
    w.PushOdometry((*sim)->odometry());
    if (auto f = (*sim)->TakeRgbd()) {
      w.OfferFrame(std::make_shared<const RgbdFrame>(std::move(*f)), nullptr);
      while (std::isfinite(w.BusyFrameStamp())) std::this_thread::yield();  // lockstep
    }
  }
  w.Stop();
  ASSERT_GE((*sim)->time(), 8.0) << "the lockstep mapping hangs (wall-clock safety net)";
  EXPECT_EQ(w.FailedFrames(), 1u);
  EXPECT_GE(sink_calls.load(), 2);
  EXPECT_GE(w.Snapshot()->keyframes, 3u);
  EXPECT_FALSE(w.Snapshot()->landmarks.empty());
}

// Navigation by name end to end on the simulator (paper §6.1): a go_to task from the corridor start
// past the user standing in front of the robot and the corridor walker, through the lab door, to a
// pose in the lab. It must arrive, without touching anything, with the feedback the API shows.
TEST(RobotLoop, GoToPoseDrivesIntoTheLabWithoutContact) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;  // as fast as the machine allows
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  api::TaskRequest go;
  go.type = "go_to";
  const char* dbg = std::getenv("SEMNAV_DEBUG_GOAL");
  go.pose = Pose2{16.0, 3.6, 1.5708};
  go.pose_has_theta = true;
  if (dbg) {
    std::sscanf(dbg, "%lf,%lf", &go.pose->x, &go.pose->y);
    go.pose_has_theta = false;
  }
  auto reply = loop.Submit(api::StartTask{go}).get();
  ASSERT_TRUE(reply.has_value()) << reply.error().message;
  ASSERT_TRUE(reply->task.has_value());
  const std::uint64_t id = reply->task->id;
  std::optional<tasks::TaskRecord> last;
  bool saw_paths = false;
  // Bounded at 150 s of simulated time; the wall-clock safety net only catches a hung loop.
  const auto deadline = std::chrono::steady_clock::now() + kHangTimeout;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto snap = loop.Snapshot();
    if (snap->sim_time > 150.0) break;
    for (const auto& t : snap->tasks) {
      if (t.id != id) continue;
      last = t;
      if (t.feedback.paths.count("static_path") && t.feedback.paths.count("dynamic_path") &&
          t.feedback.values.count("distance_remaining_m") && t.feedback.values.count("eta_s"))
        saw_paths = true;
    }
    if (last && tasks::IsTerminal(last->state)) break;
    if (std::getenv("SEMNAV_DEBUG_GOTO") && snap->sim && last) {
      static double next_print = 0;
      if (snap->sim_time >= next_print) {
        next_print = snap->sim_time + 1.0;
        for (const auto& p : snap->sim->people)
          if (p.is_user) std::cout << "user " << p.x << "," << p.y << " ";
        std::cout << "t=" << snap->sim_time << " truth " << snap->sim->robot_pose.x << ","
                  << snap->sim->robot_pose.y << "," << snap->sim->robot_pose.theta << " cmd "
                  << snap->command.linear << "," << snap->command.angular << " "
                  << last->feedback.text << " rem " << last->feedback.values["distance_remaining_m"]
                  << "\n";
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_LT(std::chrono::steady_clock::now(), deadline)
      << "the go_to neither ended nor ran out of simulated time within the wall-clock safety net: "
         "the loop hangs";
  const auto snap = loop.Snapshot();
  loop.Stop();
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(tasks::TaskStateName(last->state), std::string("succeeded")) << last->reason;
  EXPECT_TRUE(saw_paths);
  ASSERT_TRUE(snap->sim);
  EXPECT_EQ(snap->sim->contacts, 0);
  const Pose2 truth = snap->sim->robot_pose;
  EXPECT_LT(std::hypot(truth.x - 16.0, truth.y - 3.6), 0.35) << truth.x << ", " << truth.y;
  EXPECT_LT(std::abs(WrapAngle(truth.theta - 1.5708)), 0.35);
  std::cout << "go_to: arrived at sim t=" << snap->sim_time << " s, replans "
            << last->feedback.values["replans"] << ", path "
            << last->feedback.values["path_length_m"] << " m\n";
}

TEST(RobotLoop, FollowTaskContextFlagAndFeedback) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  WaitSimTime(loop, 1.5);  // the tracker confirms the user standing in front
  for (bool aware : {false, true}) {
    api::TaskRequest req;
    req.type = "follow";
    req.context_aware = aware;
    auto reply = loop.Submit(api::StartTask{req}).get();
    ASSERT_TRUE(reply.has_value()) << reply.error().message;
    const std::uint64_t id = reply->task->id;
    WaitSimTime(loop, loop.Snapshot()->sim_time + 1.0);
    std::optional<tasks::TaskRecord> rec;
    for (const auto& t : loop.Snapshot()->tasks)
      if (t.id == id) rec = t;
    ASSERT_TRUE(rec.has_value());
    ASSERT_EQ(tasks::TaskStateName(rec->state), std::string("executing")) << rec->reason;
    EXPECT_EQ(rec->feedback.values.at("context_aware"), aware ? 1.0 : 0.0);
    EXPECT_EQ(rec->feedback.strings.at("phase"), "following");
    EXPECT_EQ(rec->feedback.strings.at("behavior"), "none");
  }
  loop.Stop();
}

TEST(RobotLoop, SemanticContextFromTheMap) {
  std::vector<slam::Landmark> lms(4);
  lms[0].id = 1;  // a table top, unlabeled
  lms[0].kind = slam::LandmarkKind::kPlane;
  lms[0].plane = {0, 0, 1, -0.75};
  lms[0].hull = {{0, 0, 0.75}, {1, 0, 0.75}, {1, 1, 0.75}, {0, 1, 0.75}};
  lms[1].id = 2;  // a wall plane, labeled
  lms[1].kind = slam::LandmarkKind::kPlane;
  lms[1].plane = {0, 1, 0, -2};
  lms[1].hull = {{0, 2, 0}, {3, 2, 0}, {3, 2, 2}, {0, 2, 2}};
  lms[1].label = "north wall";
  lms[2].id = 3;  // a wall line along y = -1.2, its free side (left of from -> to) north
  lms[2].kind = slam::LandmarkKind::kLine;
  lms[2].line_from = {0, -1.2};
  lms[2].line_to = {10, -1.2};
  lms[3].id = 4;  // a door sign on it
  lms[3].kind = slam::LandmarkKind::kDoorSign;
  lms[3].point = {5, -1.15, 1.5};
  lms[3].text = "211 Conference Room";
  auto c = SemanticContextFromMap(lms);
  ASSERT_EQ(c.landmarks.size(), 2u);
  EXPECT_TRUE(c.landmarks[0].horizontal);
  EXPECT_NEAR(c.landmarks[0].height, 0.75, 1e-12);
  EXPECT_FALSE(c.landmarks[0].labeled);
  EXPECT_NEAR(c.landmarks[0].centroid.x(), 0.5, 1e-12);
  EXPECT_FALSE(c.landmarks[1].horizontal);
  EXPECT_TRUE(c.landmarks[1].labeled);
  ASSERT_EQ(c.doors.size(), 1u);
  EXPECT_EQ(c.doors[0].id, 4);
  EXPECT_EQ(c.doors[0].name, "211 Conference Room");
  EXPECT_NEAR(c.doors[0].normal.y(), 1.0, 1e-12);
  EXPECT_NEAR(c.doors[0].position.x(), 5.0, 1e-12);
  lms[3].point = {5, 1.0, 1.5};  // no wall line near: left out
  EXPECT_TRUE(SemanticContextFromMap(lms).doors.empty());
}

// go_to's names: labels (case-insensitive; several landmarks = a region) and door-sign texts,
// also of a sign whose label was cleared (the web client offers the text as a goal).
TEST(RobotLoop, GoToNamesLabelsRegionsAndDoorSignTexts) {
  std::vector<slam::Landmark> lms(4);
  lms[0].id = 1;
  lms[0].label = "Hallway";
  lms[1].id = 2;
  lms[1].label = "Hallway";
  lms[2].id = 3;
  lms[2].kind = slam::LandmarkKind::kDoorSign;
  lms[2].text = lms[2].label = "214 Robotics Lab";
  lms[3].id = 4;
  lms[3].kind = slam::LandmarkKind::kDoorSign;
  lms[3].text = "211 Conference Room";  // its label cleared
  auto ids = [&](const std::string& label) {
    std::vector<int> out;
    if (auto r = LandmarksNamed(lms, label))
      for (const auto& l : *r) out.push_back(l.id);
    return out;
  };
  EXPECT_EQ(ids("hallway"), (std::vector<int>{1, 2}));
  EXPECT_EQ(ids("214"), (std::vector<int>{3}));
  EXPECT_EQ(ids("Robotics Lab"), (std::vector<int>{3}));
  EXPECT_EQ(ids("211"), (std::vector<int>{4}));
  EXPECT_EQ(ids("Conference Room"), (std::vector<int>{4}));
  auto none = LandmarksNamed(lms, "Kitchen");
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
  EXPECT_NE(none.error().message.find("211 Conference Room"), std::string::npos);
  EXPECT_NE(none.error().message.find("Hallway"), std::string::npos);
  EXPECT_FALSE(LandmarksNamed({}, "Table"));
}

TEST(RobotLoop, GoToRefusesUnknownLabelsAndUnreachableGoals) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  api::TaskRequest go;
  go.type = "go_to";
  go.label = "Table";
  auto r = loop.Submit(api::StartTask{go}).get();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("known labels"), std::string::npos) << r.error().message;
  go.label.reset();
  go.landmark_id = 3;
  r = loop.Submit(api::StartTask{go}).get();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  // Inside a wall: accepted, then aborted with the planner's reason.
  go.landmark_id.reset();
  go.pose = Pose2{5.0, 4.0, 0.0};
  r = loop.Submit(api::StartTask{go}).get();
  ASSERT_TRUE(r.has_value()) << r.error().message;
  const auto id = r->task->id;
  WaitSimTime(loop, loop.Snapshot()->sim_time + 0.5);
  const auto snap = loop.Snapshot();
  loop.Stop();
  bool found = false;
  for (const auto& t : snap->tasks) {
    if (t.id != id) continue;
    found = true;
    EXPECT_EQ(tasks::TaskStateName(t.state), std::string("aborted"));
    EXPECT_FALSE(t.reason.empty());
  }
  EXPECT_TRUE(found);
}

// browser_viewer's "Go to a labeled region" without the mapper: the page drives the robot toward
// the user (Alice, standing 1.2 m ahead) at 0.5 m/s, then go_to "Hallway" sends it to the
// corridor's centroid (4.14, -0.12), past her. The planners plan within the gate's envelope
// (CheckPlannerEnvelope): with go_to planning people as 0.2 m bodies, DWA drove to 0.62 m of her
// centre, inside the gate's 0.6 m + rate of approach, the gate zeroed every command and the task
// never ended (> 119 s of sim time; 6.2 s without the gate's checks).
TEST(RobotLoop, GoToPastTheStandingUserIsNotHeldByTheGate) {
  ASSERT_TRUE(RobotLoopOptions{}.Validate().has_value())
      << RobotLoopOptions{}.Validate().error().message;
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  WaitSimTime(loop, 1.0);  // the tracker confirms Alice
  const double drive_end = loop.Snapshot()->sim_time + 1.5;
  while (loop.Snapshot()->sim_time < drive_end)
    ASSERT_TRUE(loop.Submit(api::CmdVel{{0.5, 0.0}}).get().has_value());
  WaitSimTime(loop, drive_end + 1.0);  // the deadman lapses, the robot stands
  api::TaskRequest go;
  go.type = "go_to";
  go.pose = Pose2{4.14, -0.12, 0.0};
  go.pose_has_theta = false;
  auto reply = loop.Submit(api::StartTask{go}).get();
  ASSERT_TRUE(reply.has_value()) << reply.error().message;
  const std::uint64_t id = reply->task->id;
  const double t0 = loop.Snapshot()->sim_time;
  std::optional<tasks::TaskRecord> last;
  double min_user = std::numeric_limits<double>::infinity();
  double held = 0.0, prev = t0;  // s of sim time the gate zeroed a moving request
  // Bounded at 30 s of simulated time; the wall-clock safety net only catches a hung loop.
  const auto deadline = std::chrono::steady_clock::now() + kHangTimeout;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto snap = loop.Snapshot();
    for (const auto& t : snap->tasks)
      if (t.id == id) last = t;
    for (const auto& p : snap->sim->people)
      if (p.is_user)
        min_user = std::min(
            min_user, std::hypot(p.x - snap->sim->robot_pose.x, p.y - snap->sim->robot_pose.y));
    if (snap->safety.stopped && snap->safety.stop == SafetyStop::kCollision)
      held += snap->sim_time - prev;
    prev = snap->sim_time;
    if ((last && tasks::IsTerminal(last->state)) || snap->sim_time > t0 + 30.0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_LT(std::chrono::steady_clock::now(), deadline)
      << "the go_to neither ended nor ran out of simulated time within the wall-clock safety net: "
         "the loop hangs";
  const auto snap = loop.Snapshot();
  loop.Stop();
  ASSERT_TRUE(last.has_value());
  std::cout << "go_to past the user: " << tasks::TaskStateName(last->state) << " after "
            << snap->sim_time - t0 << " s, gate held it " << held << " s, closest to the user "
            << min_user << " m (centre)\n";
  EXPECT_EQ(tasks::TaskStateName(last->state), std::string("succeeded")) << last->reason;
  EXPECT_LT(snap->sim_time - t0, 20.0);
  EXPECT_EQ(snap->sim->contacts, 0);
}

// ---- Motion safety: each stop rule through the robot loop. -------------------------------------

std::optional<tasks::TaskRecord> FindTask(const api::StateSnapshot& s, std::uint64_t id) {
  for (const auto& t : s.tasks)
    if (t.id == id) return t;
  return std::nullopt;
}

bool HasEvent(const RobotLoop& loop, const std::string& type, const std::string& text = "") {
  for (const auto& e : loop.EventsSince(0))
    if (e.type == type && e.message.find(text) != std::string::npos) return true;
  return false;
}

// The front laser fails for 2 s of sim time while teleop drives: the gate stops the robot within
// max_sensor_age, reports why in the state, emits safety_stop, and drives again once scans are
// back.
TEST(RobotLoopSafety, StaleLaserStopsTheRobot) {
  sim::SimulatorOptions so;
  so.front_laser.outages = {{2.0, 6.0}};
  RobotLoopOptions opt;
  // Paced (2 sim s per wall s), not as fast as possible: on a loaded machine an unpaced loop can
  // run past the end of a 2 s outage between the test's commands and its snapshot. The outage
  // ends 2.2 s sim (1.1 s wall) after the last check inside it.
  opt.realtime_factor = 2.0;
  RobotLoop loop(MakeSim(so), MakePeople(), nullptr, opt);
  loop.Start();
  // Turn in place (the user stands in front; turning is never blocked by the collision check).
  auto drive_until = [&](double t) {
    while (loop.Snapshot()->sim_time < t) {
      ASSERT_TRUE(loop.Submit(api::CmdVel{{0.0, 0.5}}).get().has_value());
      WaitSimTime(loop, loop.Snapshot()->sim_time + 0.1);
    }
  };
  drive_until(1.5);
  auto s = loop.Snapshot();
  EXPECT_FALSE(s->safety.stopped) << s->safety.reason;
  EXPECT_GT(s->command.angular, 0.2);
  EXPECT_LT(s->safety.laser_age, 0.05);
  drive_until(2.5);  // 0.5 s into the outage: past the 0.3 s max age
  s = loop.Snapshot();
  EXPECT_TRUE(s->safety.stopped);
  EXPECT_EQ(s->safety.reason, "stale laser");
  EXPECT_GT(s->safety.laser_age, 0.3);
  EXPECT_EQ(s->command.angular, 0.0);
  drive_until(3.8);
  s = loop.Snapshot();
  EXPECT_EQ(s->safety.reason, "stale laser");
  EXPECT_NEAR(s->robot_velocity.angular, 0.0, 1e-6);  // the base has stopped
  drive_until(6.6);                                   // scans again
  s = loop.Snapshot();
  EXPECT_FALSE(s->safety.stopped) << s->safety.reason;
  EXPECT_GT(s->command.angular, 0.2);
  loop.Stop();
  EXPECT_TRUE(HasEvent(loop, "safety_stop", "stale laser"));
}

TEST(RobotLoopSafety, StaleOdometryStopsTheRobot) {
  sim::SimulatorOptions so;
  // An outage that outlasts the test: the loop runs as fast as it can (realtime factor 0), so a
  // short one could end between the commands and the snapshot.
  so.odometry_outages = {{1.0, 1.0e4}};
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(so), MakePeople(), nullptr, opt);
  loop.Start();
  WaitSimTime(loop, 1.5);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(loop.Submit(api::CmdVel{{0.0, 0.5}}).get().has_value());
    WaitSimTime(loop, loop.Snapshot()->sim_time + 0.05);
  }
  const auto s = loop.Snapshot();
  EXPECT_TRUE(s->safety.stopped);
  EXPECT_EQ(s->safety.reason, "stale odometry");
  EXPECT_EQ(s->command.angular, 0.0);
  loop.Stop();
}

// A follow task started with a heartbeat aborts "heartbeat lapsed" when the client stops
// pinging; the robot stops. Pings within the timeout keep it running.
TEST(RobotLoopSafety, FollowHeartbeatLapseAbortsAndStops) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  WaitSimTime(loop, 1.5);  // the tracker confirms the user standing in front
  loop.Submit(api::SimUserWalk{{9.0, 0.0}}).get();  // the user walks off down the corridor
  api::TaskRequest req;
  req.type = "follow";
  auto reply = loop.Submit(api::StartTask{req}).get();
  ASSERT_TRUE(reply.has_value()) << reply.error().message;
  ASSERT_TRUE(reply->task->heartbeat);  // on by default for follow
  const std::uint64_t id = reply->task->id;
  const double t0 = loop.Snapshot()->sim_time;
  // The app pings every 0.5 s for 4 s: still following.
  while (loop.Snapshot()->sim_time < t0 + 4.0) {
    auto hb = loop.Submit(api::TaskHeartbeat{id}).get();
    ASSERT_TRUE(hb.has_value()) << hb.error().message;
    WaitSimTime(loop, loop.Snapshot()->sim_time + 0.5);
  }
  auto s = loop.Snapshot();
  ASSERT_EQ(tasks::TaskStateName(FindTask(*s, id)->state), std::string("executing"))
      << FindTask(*s, id)->reason;
  EXPECT_GT(std::abs(s->robot_velocity.linear), 0.1);  // it is following the walking user
  const double last_ping = FindTask(*s, id)->last_heartbeat;
  // The app goes quiet: aborted after 2 s, and the robot comes to rest.
  WaitSimTime(loop, last_ping + 3.5);
  s = loop.Snapshot();
  const auto rec = FindTask(*s, id);
  ASSERT_TRUE(rec);
  EXPECT_EQ(tasks::TaskStateName(rec->state), std::string("aborted"));
  EXPECT_EQ(rec->reason, "heartbeat lapsed");
  EXPECT_NEAR(rec->updated, last_ping + 2.0, 0.1);
  EXPECT_EQ(s->command.linear, 0.0);
  EXPECT_NEAR(s->robot_velocity.linear, 0.0, 1e-3);
  auto late = loop.Submit(api::TaskHeartbeat{id}).get();
  ASSERT_FALSE(late.has_value());
  EXPECT_EQ(late.error().code, ErrorCode::kFailedPrecondition);
  // Scripted use may opt out.
  req.heartbeat = false;
  reply = loop.Submit(api::StartTask{req}).get();
  ASSERT_TRUE(reply.has_value());
  EXPECT_FALSE(reply->task->heartbeat);
  const auto id2 = reply->task->id;
  WaitSimTime(loop, loop.Snapshot()->sim_time + 3.0);
  EXPECT_NE(FindTask(*loop.Snapshot(), id2)->reason, "heartbeat lapsed");
  loop.Stop();
}

// The latched e-stop cancels the running task, stops the robot at once, refuses new tasks and
// teleop, and stays engaged until released.
TEST(RobotLoopSafety, EstopCancelsTheTaskAndNeedsRelease) {
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;
  RobotLoop loop(MakeSim(), MakePeople(), nullptr, opt);
  loop.Start();
  api::TaskRequest go;
  go.type = "go_to";
  go.pose = Pose2{12.0, 0.0, 0.0};
  auto reply = loop.Submit(api::StartTask{go}).get();
  ASSERT_TRUE(reply.has_value()) << reply.error().message;
  const auto id = reply->task->id;
  WaitSimTime(loop, 4.0);
  ASSERT_GT(std::abs(loop.Snapshot()->robot_velocity.linear), 0.1);
  ASSERT_TRUE(loop.Submit(api::EngageEstop{}).get().has_value());
  auto s = loop.Snapshot();
  EXPECT_TRUE(s->estop_engaged);
  EXPECT_EQ(s->command.linear, 0.0);
  EXPECT_TRUE(s->safety.stopped);
  EXPECT_EQ(s->safety.reason, "emergency stop");
  EXPECT_EQ(FindTask(*s, id)->reason, "emergency stop");
  EXPECT_EQ(tasks::TaskStateName(FindTask(*s, id)->state), std::string("canceled"));
  auto refused = loop.Submit(api::StartTask{go}).get();
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_FALSE(loop.Submit(api::CmdVel{{0.3, 0.0}}).get().has_value());
  WaitSimTime(loop, s->sim_time + 2.0);  // latched: still engaged, still stopped
  s = loop.Snapshot();
  EXPECT_TRUE(s->estop_engaged);
  EXPECT_NEAR(s->robot_velocity.linear, 0.0, 1e-3);
  ASSERT_TRUE(loop.Submit(api::ReleaseEstop{}).get().has_value());
  EXPECT_TRUE(loop.Submit(api::StartTask{go}).get().has_value());
  WaitSimTime(loop, loop.Snapshot()->sim_time + 0.2);
  EXPECT_FALSE(loop.Snapshot()->safety.stopped) << loop.Snapshot()->safety.reason;
  loop.Stop();
}

}  // namespace
}  // namespace semnav::server
