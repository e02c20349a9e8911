#include "robot_loop.h"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <utility>

#include "semnav/core/motion/unicycle.h"
#include "semnav/core/slam/landmark_frame.h"
#include "semnav/robot/sim_robot.h"

namespace semnav::server {

namespace {
// CPU time the calling thread has used, s.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Wall time per stage of a tick (health: loop_stages), for finding what keeps the loop from its
// rate: End(i) stores the time since the previous End (or since construction) as stage i's.
template <std::size_t N>
class StageClock {
 public:
  explicit StageClock(std::array<double, N>* seconds) : seconds_(seconds) {}
  void End(std::size_t stage) {
    const auto t = Clock::now();
    (*seconds_)[stage] = std::chrono::duration<double>(t - start_).count();
    start_ = t;
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::array<double, N>* seconds_;
  Clock::time_point start_ = Clock::now();
};
}  // namespace

Status RobotLoopOptions::Validate() const {
  if (!std::isfinite(realtime_factor))
    return MakeError(ErrorCode::kInvalidArgument, "realtime_factor must be finite");
  if (event_history == 0)
    return MakeError(ErrorCode::kInvalidArgument, "event_history must be > 0");
  if (max_queued_commands == 0)
    return MakeError(ErrorCode::kInvalidArgument, "max_queued_commands must be > 0");
  if (!(max_motion_command_age > 0.0) || !std::isfinite(max_motion_command_age))
    return MakeError(ErrorCode::kInvalidArgument,
                     "max_motion_command_age must be a finite number of seconds > 0");
  if (auto s = label_writes.Validate(); !s)
    return MakeError(ErrorCode::kInvalidArgument, "label_writes: " + s.error().message);
  if (!(sim_mapping_max_lag >= 0.0) || !std::isfinite(sim_mapping_max_lag))
    return MakeError(ErrorCode::kInvalidArgument, "sim_mapping_max_lag must be finite and >= 0");
  if (auto s = tasks.Validate(); !s) return s;
  if (auto s = go_to.Validate(); !s) return s;
  if (auto s = go_to_goal.Validate(); !s) return s;
  if (auto s = loop_stats.Validate(); !s) return s;
  if (auto s = camera_aim.Validate(); !s) return s;
  if (auto s = gate.Validate(); !s) return s;
  if (auto s = camera_driver.Validate(); !s) return s;
  if (initial_pose && !(std::isfinite(initial_pose->x) && std::isfinite(initial_pose->y) &&
                        std::isfinite(initial_pose->theta)))
    return MakeError(ErrorCode::kInvalidArgument, "initial_pose must be finite (m, m, rad)");
  if (check_scan_agreement) {
    if (auto s = scan_agreement.Validate(); !s) return s;
  }
  if (realtime_priority < 0 || realtime_priority > 99)
    return MakeError(ErrorCode::kInvalidArgument, "realtime_priority must be in 0..99");
  // The go_to planners plan with what the gate enforces (command_gate.h CheckPlannerEnvelope).
  PlannerEnvelope go_to_envelope;
  go_to_envelope.limits = go_to.dwa.limits;
  go_to_envelope.robot_radius = go_to.dwa.robot_radius;
  go_to_envelope.margin = go_to.dwa.safety_margin;
  go_to_envelope.person_radius = go_to.person_radius;
  if (auto s = CheckPlannerEnvelope(go_to_envelope, gate); !s)
    return MakeError(ErrorCode::kInvalidArgument, "go_to " + s.error().message);
  return OkStatus();
}

RobotLoop::RobotLoop(std::unique_ptr<sim::Simulator> sim, PeoplePipeline people,
                     std::unique_ptr<MappingWorker> mapper, const RobotLoopOptions& options)
    : RobotLoop(std::make_unique<robot::SimRobot>(std::move(sim)), std::move(people),
                std::move(mapper), options) {}

RobotLoop::RobotLoop(std::unique_ptr<robot::Robot> robot, PeoplePipeline people,
                     std::unique_ptr<MappingWorker> mapper, const RobotLoopOptions& options)
    : options_(options),
      robot_(std::move(robot)),
      sim_(robot_->simulator()),
      gate_(options.gate),
      people_(std::move(people)),
      mapper_(std::move(mapper)),
      tasks_(options.tasks),
      camera_age_(options.loop_stats),
      loop_stats_(options.loop_stats),
      loop_cpu_(options.loop_stats),
      label_writer_(std::make_unique<BoundedWorker>(options.label_writes)) {
  static_assert(kStageCount == 7, "Tick's stage array");
  for (std::size_t i = 0; i < kStageCount; ++i)
    stage_stats_.push_back(std::make_unique<LoopStats>(options.loop_stats));
  robot_view_ = RobotViewOf(robot_->Health());
  sim_time_.store(robot_->Now());  // commands queued before the first tick age from here
  if (auto m = robot_->StaticMap()) map_ = std::make_shared<const OccupancyGrid>(std::move(*m));
  if (const auto cam = robot_->camera()) {
    has_camera_ = true;
    if (cam->has_mast) {
      // Within the mast's own range.
      labeling::CameraAimOptions aim = options.camera_aim;
      aim.pan_min = std::max(aim.pan_min, cam->pan_min);
      aim.pan_max = std::min(aim.pan_max, cam->pan_max);
      if (auto a = labeling::CameraAim::Create(aim)) camera_aim_.emplace(std::move(*a));
    }
    // Frames rendered off the loop thread when the simulator captures exposures for a driver.
    if (mapper_ && sim_ && sim_->options().camera_exposures) {
      if (auto d = CameraDriver::Create(options.camera_driver)) camera_ = std::move(*d);
    }
    camera_next_tick_ = options.camera_delivery == FrameDelivery::kNextTick ||
                        (options.camera_delivery == FrameDelivery::kAuto &&
                         (options.realtime_factor <= 0 || options.sim_mapping_max_lag > 0));
  }
  Publish();
}

RobotLoop::~RobotLoop() { Stop(); }

Status RobotLoop::SetMetricMap(OccupancyGrid map) {
  if (running_.load())
    return MakeError(ErrorCode::kFailedPrecondition, "the robot loop is running");
  if (!(std::isfinite(map.resolution) && map.resolution > 0) || !map.origin.allFinite() ||
      map.width <= 0 || map.height <= 0 ||
      map.cells.size() !=
          static_cast<std::size_t>(map.width) * static_cast<std::size_t>(map.height))
    return MakeError(ErrorCode::kInvalidArgument, "the metric map is empty or inconsistent");
  map_ = std::make_shared<const OccupancyGrid>(std::move(map));
  return OkStatus();
}

void RobotLoop::Start() {
  if (running_.exchange(true)) return;
  started_ = std::chrono::steady_clock::now();
  Emit("server_started", "robot loop started in world '" + options_.world_name + "'");
  if (options_.check_scan_agreement && map_) {
    if (auto a = localization::ScanAgreement::Create(*map_, options_.scan_agreement)) {
      agreement_.emplace(std::move(*a));
      // Closed before the mapper starts: nothing is written before a scan agreed.
      if (write_gate_) write_gate_->Update(false, "no scan checked yet", MapFromSlam());
      std::lock_guard lock(agreement_mutex_);
      agreement_info_.state = "unknown";
      agreement_info_.reason = "no scan checked yet";
    }
  }
  if (mapper_) mapper_->Start();
  if (camera_) camera_->Start();
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "semnav-loop");  // for top -H and the load test
    std::string scheduling = "normal";
    if (options_.realtime_priority > 0 && NominalPeriod() > 0) {
      sched_param p{};
      p.sched_priority = options_.realtime_priority;
      const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
      scheduling = rc == 0 ? "fifo " + std::to_string(options_.realtime_priority)
                           : std::string("normal (SCHED_FIFO refused: ") + std::strerror(rc) + ")";
    }
    {
      std::lock_guard lock(scheduling_mutex_);
      loop_scheduling_ = std::move(scheduling);
    }
    Run();
  });
}

double RobotLoop::NominalPeriod() const {
  if (!robot_->stepped()) return robot_->period();  // a live robot: its own clock
  return options_.realtime_factor > 0 ? robot_->period() / options_.realtime_factor : 0.0;
}

void RobotLoop::Stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
  label_writer_->Stop();  // the writes already queued are made; later ones are refused
  if (camera_) camera_->Stop();
  if (mapper_) mapper_->Stop();
  std::deque<Pending> rest;
  {
    std::lock_guard lock(queue_mutex_);
    rest.swap(queue_);
  }
  for (auto& p : rest)
    p.done.set_value(MakeError(ErrorCode::kUnavailable, "the robot loop is shutting down"));
}

std::shared_ptr<const api::StateSnapshot> RobotLoop::Snapshot() const { return snapshot_.load(); }

std::shared_ptr<const OccupancyGrid> RobotLoop::Map() const { return map_; }

std::future<Result<api::CommandReply>> RobotLoop::Submit(api::Command command,
                                                         std::shared_ptr<api::CommandClaim> claim) {
  const bool estop = std::holds_alternative<api::EngageEstop>(command);
  Pending p{std::move(command), {}, std::move(claim), std::chrono::steady_clock::now(),
            sim_time_.load()};
  auto fut = p.done.get_future();
  if (!running_.load()) {
    p.done.set_value(MakeError(ErrorCode::kUnavailable, "the robot loop is not running"));
    return fut;
  }
  std::lock_guard lock(queue_mutex_);
  // Bounded, but an e-stop is never refused: it must get through any flood of commands.
  if (!estop && queue_.size() >= options_.max_queued_commands) {
    p.done.set_value(MakeError(
        ErrorCode::kUnavailable,
        "the robot loop has " + std::to_string(queue_.size()) + " commands waiting; try again"));
    return fut;
  }
  queue_.push_back(std::move(p));
  return fut;
}

Result<api::CommandReply> RobotLoop::ExecuteQueued(Pending& p) {
  const bool motion = std::holds_alternative<api::CmdVel>(p.command) ||
                      std::holds_alternative<api::StartTask>(p.command);
  // Robot time since the tick before Submit (one period more than the queueing itself at most).
  const double waited = sim_time_.load() - p.queued_robot_time;
  // A motion command that waited too long is refused whether or not its client still waits.
  if (motion && waited > options_.max_motion_command_age) {
    if (!p.claim || p.claim->Cancel()) {
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - p.queued).count();
      char text[200];
      std::snprintf(text, sizeof text,
                    "the command waited %.2f s of robot time (%.2f s of wall time) for the robot "
                    "loop (limit %.2f s for motion commands) and was not executed",
                    waited, wall, options_.max_motion_command_age);
      return MakeError(ErrorCode::kUnavailable, text);
    }
  }
  // The client was told it failed (timeout): it must never run.
  if (p.claim && !p.claim->Take())
    return MakeError(ErrorCode::kUnavailable, "the command was canceled before it ran");
  return Execute(p.command);
}

std::vector<api::Event> RobotLoop::EventsSince(std::uint64_t after_seq) const {
  std::lock_guard lock(events_mutex_);
  std::vector<api::Event> out;
  // Events after `after_seq` that the bounded history no longer holds: the subscriber is told.
  if (after_seq > 0 && !events_.empty() && events_.front().seq > after_seq + 1) {
    const std::uint64_t missed = events_.front().seq - after_seq - 1;
    const api::Event& first = events_.front();
    out.push_back({first.seq - 1, first.sim_time, "events_missed",
                   std::to_string(missed) + " event" + (missed == 1 ? "" : "s") +
                       " dropped from the " + std::to_string(options_.event_history) +
                       "-event history before this subscriber read them (seq " +
                       std::to_string(after_seq + 1) + ".." + std::to_string(first.seq - 1) +
                       "); read GET /api/v1/state for the current state",
                   std::nullopt, std::nullopt});
  }
  for (const auto& e : events_)
    if (e.seq > after_seq) out.push_back(e);
  return out;
}

namespace {
bool IsIdentity(const Pose2& p) { return p.x == 0.0 && p.y == 0.0 && p.theta == 0.0; }
}  // namespace

std::shared_ptr<const api::SemanticMapSnapshot> RobotLoop::SemanticMap() const {
  static const auto kEmpty = std::make_shared<const api::SemanticMapSnapshot>();
  if (!mapper_) return kEmpty;
  auto source = mapper_->Snapshot();
  std::lock_guard lock(frame_mutex_);
  const Pose2 r = building_from_slam_;
  if (IsIdentity(r)) return source;
  // Placed anew: the SLAM's map moved into the map frame, once per snapshot and placement.
  if (moved_source_ != source || moved_pose_.x != r.x || moved_pose_.y != r.y ||
      moved_pose_.theta != r.theta) {
    auto moved = std::make_shared<api::SemanticMapSnapshot>(*source);
    for (auto& l : moved->landmarks) l = slam::TransformLandmark(r, l);
    for (auto& p : moved->trajectory) p = Compose(r, p);
    moved->map_from_odom = Compose(r, moved->map_from_odom);
    moved_source_ = std::move(source);
    moved_pose_ = r;
    moved_map_ = std::move(moved);
  }
  return moved_map_;
}

slam::Landmark RobotLoop::InMapFrame(const slam::Landmark& l) const {
  std::lock_guard lock(frame_mutex_);
  return IsIdentity(building_from_slam_) ? l : slam::TransformLandmark(building_from_slam_, l);
}

Pose2 RobotLoop::MapFromOdom() const {
  const Pose2 slam = mapper_ ? mapper_->Snapshot()->map_from_odom : Pose2{};
  std::lock_guard lock(frame_mutex_);
  return Compose(building_from_slam_, Compose(slam, slam_from_odom_));
}

Pose2 RobotLoop::MapFromSlam() const {
  std::lock_guard lock(frame_mutex_);
  return building_from_slam_;
}

Odometry RobotLoop::ToSlamFrame(Odometry odom) const {
  odom.pose = Compose(slam_from_odom_, odom.pose);  // the twist is the base's own
  return odom;
}

void RobotLoop::UpdateScanAgreement(bool new_scan) {
  if (!agreement_) return;
  const std::string before = AgreementStateName(agreement_->state());
  if (new_scan && last_front_scan_)
    agreement_->Add(*last_front_scan_, Compose(correction_, front_scan_pose_));
  const bool open = agreement_->state() == localization::AgreementState::kAgreeing;
  std::string reason = agreement_->reason();
  std::size_t held = 0;
  if (write_gate_) {
    if (write_gate_->Update(open, reason, MapFromSlam())) flush_pending_ = true;
    // The held landmarks are written on the label writer's thread, never the loop's.
    if (flush_pending_ && open)
      flush_pending_ = !label_writer_->Post([gate = write_gate_] {
        if (auto s = gate->Flush(); !s)  // held still: they go with the mapper's next write
          std::fprintf(stderr, "semnav-server: cannot store the held landmarks: %s\n",
                       s.error().message.c_str());
      });
    held = write_gate_->held();
  }
  const std::string state = AgreementStateName(agreement_->state());
  if (state != before)
    Emit("map_agreement", "the robot's scans are " + state + " with the map: " + reason);
  std::lock_guard lock(agreement_mutex_);
  agreement_info_.state = state;
  agreement_info_.fraction = agreement_->fraction();
  agreement_info_.reason = std::move(reason);
  agreement_info_.writes_held = !open && write_gate_ != nullptr;
  agreement_info_.landmarks_held = held;
}

std::future<Result<api::CommandReply>> RobotLoop::SetLandmarkLabel(
    int id, std::optional<std::string> label, std::shared_ptr<api::CommandClaim> claim) {
  // Off the robot loop and off the caller's thread: the label is synced to disk (SQLite,
  // synchronous=FULL) on the label writer's one thread, bounded; the HTTP side polls the future
  // (its destructor never blocks, unlike std::async's).
  auto done = std::make_shared<std::promise<Result<api::CommandReply>>>();
  auto fut = done->get_future();
  if (!mapper_) {
    done->set_value(
        MakeError(ErrorCode::kUnavailable, "semantic mapping is off (started with --no-camera)"));
    return fut;
  }
  if (write_gate_) {
    if (auto s = write_gate_->CheckLabelWrite(); !s) {
      done->set_value(std::unexpected(s.error()));
      return fut;
    }
  }
  const bool queued = label_writer_->Post([this, id, label = std::move(label), claim, done] {
    if (claim && !claim->Take()) {  // its client was answered already: never written
      done->set_value(MakeError(ErrorCode::kUnavailable, "the label write was canceled"));
      return;
    }
    auto landmark = mapper_->SetLabel(id, label);
    if (!landmark) {
      done->set_value(std::unexpected(landmark.error()));
      return;
    }
    Emit("landmark_labeled",
         landmark->label.empty()
             ? "landmark " + std::to_string(id) + " is no longer labeled"
             : "landmark " + std::to_string(id) + " labeled '" + landmark->label + "'");
    api::CommandReply reply;
    reply.landmark = InMapFrame(*landmark);
    done->set_value(std::move(reply));
  });
  if (!queued)
    done->set_value(MakeError(ErrorCode::kUnavailable,
                              "too many label writes waiting for the disk (" +
                                  std::to_string(label_writer_->capacity()) + "); try again"));
  return fut;
}

void RobotLoop::Emit(std::string type, std::string message, std::optional<tasks::TaskEvent> task) {
  std::lock_guard lock(events_mutex_);
  events_.push_back({next_event_seq_++, sim_time_.load(), std::move(type), std::move(message),
                     std::move(task), std::nullopt});
  while (events_.size() > options_.event_history) events_.pop_front();
}

void RobotLoop::EnableLabeling(std::shared_ptr<const gesture::PointingEstimator> estimator,
                               const labeling::LabelingOptions& options) {
  auto m = labeling::LabelingManager::Create(std::move(estimator), options);
  if (m) labeling_.emplace(std::move(*m));
}

void RobotLoop::EmitTaskEvents() {
  for (auto& e : tasks_.TakeEvents()) {
    std::string message =
        "task " + std::to_string(e.id) + " (" + e.type + ") " + tasks::TaskStateName(e.state);
    if (e.notice) {
      // A notice of the running task, e.g. a context-aware following phase change.
      Emit("task_" + e.notice->kind,
           "task " + std::to_string(e.id) + " (" + e.type + ") " + e.notice->message, e);
      continue;
    }
    if (!e.reason.empty()) message += ": " + e.reason;
    Emit("task_update", std::move(message), e);
  }
}

std::vector<people::Track> ToMapFrame(const std::vector<people::Track>& tracks,
                                      const Pose2& map_from_odom) {
  Eigen::Matrix4d r = Eigen::Matrix4d::Zero();
  const double c = std::cos(map_from_odom.theta), sn = std::sin(map_from_odom.theta);
  r.block<2, 2>(0, 0) << c, -sn, sn, c;
  r.block<2, 2>(2, 2) = r.block<2, 2>(0, 0);
  std::vector<people::Track> out = tracks;
  for (auto& t : out) {
    const Eigen::Vector2d p = TransformPoint(map_from_odom, t.position());
    t.state = r * t.state;
    t.state.head<2>() = p;
    t.covariance = r * t.covariance * r.transpose();
    t.heading = WrapAngle(t.heading + map_from_odom.theta);
  }
  return out;
}

void RobotLoop::Tick(std::array<double, kStageCount>* stage_s) {
  StageClock stages(stage_s);
  sim_time_.store(robot_->Now());  // stamps the events of this tick
  // 1. Commands from the API, in arrival order.
  std::deque<Pending> batch;
  {
    std::lock_guard lock(queue_mutex_);
    batch.swap(queue_);
  }
  // Answers go out after this tick's snapshot is published, so a client that reads right after
  // its command was answered sees the command's effect (e.g. GET /tasks/{id} after POST /tasks).
  std::vector<Result<api::CommandReply>> answers;
  answers.reserve(batch.size());
  for (auto& p : batch) answers.push_back(ExecuteQueued(p));
  stages.End(0);

  // 2. Perception: people from both lasers (robot pose = wheel odometry until SLAM lands).
  const double now = robot_->Now();
  const Odometry odom = robot_->odometry();
  // The odometry frame is placed in the map frame at the first odometry (a simulator's is there
  // from the start; a real robot's arrives with its first message); without an initial pose it
  // is the map frame from the first tick.
  if (!placed_ && (!options_.initial_pose || sim_ || odom.stamp > 0)) {
    if (options_.initial_pose)
      slam_from_odom_ = Compose(*options_.initial_pose, Inverse(odom.pose));
    placed_ = true;
  }
  const auto front_before = last_front_scan_;
  SenseLasers(odom);
  people_.Predict(now);
  const std::vector<people::Track> odom_tracks = people_.Tracks();
  stages.End(1);
  if (mapper_) MapCameraFrames(odom);
  stages.End(2);

  // 3. Tasks and control: every command source passes the gate (limits, deadman, e-stop).
  const bool teleop = UpdateTeleop(now);
  // Tasks run in the map frame: odometry (and the people tracked in its frame) corrected by the
  // SLAM's latest optimized keyframe, so the occupancy map, landmark goals and the robot agree.
  correction_ = MapFromOdom();
  UpdateScanAgreement(last_front_scan_ != front_before);
  tracks_ = ToMapFrame(odom_tracks, correction_);
  const Pose2 robot_pose = Compose(correction_, odom.pose);
  const Twist2 autonomous = TickTasks(now, odom, robot_pose);
  stages.End(3);
  GateCommand(now, odom, odom_tracks, robot_pose, teleop, autonomous);
  stages.End(4);

  // 4. The robot steps (a simulator moves and senses; the camera driver renders what its camera
  // saw) and is handed what semnav knows.
  StepRobot();
  PublishToRobot();
  ++tick_;
  stages.End(5);
  Publish();
  stages.End(6);
  for (std::size_t i = 0; i < batch.size(); ++i) batch[i].done.set_value(std::move(answers[i]));
}

void RobotLoop::SenseLasers(const Odometry& odom) {
  if (auto scan = robot_->TakeFrontScan()) {
    people_.OnFrontScan(*scan, odom.pose);
    last_front_scan_ = std::make_shared<const LaserScan>(std::move(*scan));
    front_scan_pose_ = odom.pose;  // the scan was taken at the end of the last step, as odom
  }
  if (auto scan = robot_->TakeBackScan()) {
    people_.OnBackScan(*scan, odom.pose);
    last_back_scan_ = std::make_shared<const LaserScan>(std::move(*scan));
    back_scan_pose_ = odom.pose;
  }
}

void RobotLoop::MapCameraFrames(const Odometry& odom) {
  if (placed_) mapper_->PushOdometry(ToSlamFrame(odom));
  if (camera_) {
    DeliverCameraFrames(odom);
  } else if (auto frame = robot_->TakeRgbd()) {
    // Rendered in the last step (a real camera's newest frame): the odometry and scan of this
    // tick are the frame's.
    DeliverFrame(std::make_shared<const RgbdFrame>(std::move(*frame)), odom.pose, last_front_scan_);
  }
  const auto map = mapper_->Snapshot();
  if (map->version != map_version_) {
    map_version_ = map->version;
    Emit("map_changed", "semantic map updated: " + std::to_string(map->landmarks.size()) +
                            " landmarks after " + std::to_string(map->keyframes) + " keyframes");
  }
}

bool RobotLoop::UpdateTeleop(double now) {
  const bool teleop = gate_.TeleopActive(now);
  if (was_teleop_active_ && !teleop && !gate_.estop_engaged())
    Emit("teleop_timeout", "no velocity command for the deadman period: the robot stopped");
  was_teleop_active_ = teleop;
  return teleop;
}

Twist2 RobotLoop::TickTasks(double now, const Odometry& odom, const Pose2& robot_pose) {
  tasks::TickContext ctx;
  ctx.stamp = now;
  ctx.robot_pose = robot_pose;
  ctx.robot_velocity = odom.twist;
  ctx.front_scan = last_front_scan_.get();
  ctx.map = map_.get();
  ctx.people = &tracks_;
  {
    const auto frame = robot_->TakeSkeletons();
    TickLabeling(now, ctx.robot_pose, frame ? &*frame : nullptr);
    UpdateSemanticContext(now, ctx.robot_pose, frame ? &*frame : nullptr);
  }
  ctx.semantic = &semantic_context_;
  const Twist2 autonomous = tasks_.Tick(ctx);
  EmitTaskEvents();
  return autonomous;
}

void RobotLoop::GateCommand(double now, const Odometry& odom,
                            const std::vector<people::Track>& odom_tracks, const Pose2& robot_pose,
                            bool teleop, const Twist2& autonomous) {
  // Limits, e-stop, stale sensors, and the collision check of the command against the newest
  // scans (moved into the current base frame by odometry).
  GateSensors sensors;
  sensors.front_scan = last_front_scan_.get();
  sensors.front_scan_pose = front_scan_pose_;
  sensors.back_scan = last_back_scan_.get();
  sensors.back_scan_pose = back_scan_pose_;
  const std::vector<GatePerson> people_odom = GatePeople(odom_tracks);
  sensors.people = &people_odom;
  sensors.odometry_stamp = odom.stamp;
  sensors.odometry_pose = odom.pose;
  sensors.odometry_twist = odom.twist;
  AimCamera(now, robot_pose);
  const Twist2 requested = teleop ? gate_.Output(now) : autonomous;
  command_ = gate_.Filter(autonomous, now, sensors);
  EmitSafetyEvents(now, requested);
  robot_->SetCommand(command_);
}

void RobotLoop::StepRobot() {
  robot_->Step();
  if (camera_) {
    if (auto e = sim_->TakeRgbdExposure()) {
      exposed_stamp_ = e->stamp();
      camera_->Expose(std::move(*e));
    }
  }
}

void RobotLoop::PublishToRobot() {
  if (!robot_->publishes()) return;
  robot::WorldView view;
  view.stamp = robot_->Now();
  view.map_from_odom = correction_;
  view.robot_pose = Compose(correction_, robot_->odometry().pose);
  view.people = &tracks_;
  const auto semantic = SemanticMap();
  view.landmarks = &semantic->landmarks;
  view.landmarks_version = semantic->version;
  const auto task = tasks_.Active();
  if (task) view.paths = &task->feedback.paths;
  view.map = map_.get();
  view.command = command_;
  robot_->Publish(view);
}

void RobotLoop::DeliverFrame(std::shared_ptr<const RgbdFrame> frame, const Pose2& odom_pose,
                             std::shared_ptr<const LaserScan> scan) {
  last_rgbd_ = std::move(frame);
  last_rgbd_pose_ = Compose(MapFromOdom(), odom_pose);
  mapper_->OfferFrame(last_rgbd_, std::move(scan));
}

void RobotLoop::DeliverCameraFrames(const Odometry& odom) {
  const double now = robot_->Now();
  // The exposure of the last step: this tick's odometry and front scan go with it, as they did
  // with the frame rendered inline.
  std::optional<double> wait_for;
  if (exposed_stamp_) {
    frame_contexts_.push_back({*exposed_stamp_, odom.pose, last_front_scan_});
    while (frame_contexts_.size() > 16) frame_contexts_.pop_front();  // frames the driver dropped
    if (camera_next_tick_) wait_for = exposed_stamp_;
    exposed_stamp_.reset();
  }
  std::vector<std::shared_ptr<const RgbdFrame>> frames;
  if (camera_next_tick_) {
    if (wait_for) frames.push_back(camera_->WaitFor(*wait_for));
  } else {
    frames = camera_->TakeReady();
  }
  for (auto& f : frames) {
    if (!f) continue;
    while (!frame_contexts_.empty() && frame_contexts_.front().stamp < f->stamp)
      frame_contexts_.pop_front();
    if (frame_contexts_.empty() || frame_contexts_.front().stamp != f->stamp) continue;
    FrameContext c = std::move(frame_contexts_.front());
    frame_contexts_.pop_front();
    camera_age_.Add(now, now - f->stamp);
    DeliverFrame(std::move(f), c.odom_pose, std::move(c.front_scan));
  }
}

void RobotLoop::EmitSafetyEvents(double now, const Twist2& requested) {
  // An event when the gate stops a robot that was asked to move (an idle robot waiting for its
  // first scan is not news), once per reason and second (an obstacle flickering in and out of
  // the margin does not flood the stream). The e-stop has events of its own.
  const SafetyStatus& st = gate_.status();
  const bool asked = requested.linear != 0.0 || requested.angular != 0.0;
  if (!st.stopped || st.stop == SafetyStop::kEstop || !asked) {
    if (!st.stopped) last_safety_stop_ = SafetyStop::kNone;
    return;
  }
  if (st.stop == last_safety_stop_ && now - last_safety_event_ < 1.0) return;
  last_safety_stop_ = st.stop;
  last_safety_event_ = now;
  char detail[96];
  if (st.stop == SafetyStop::kCollision)
    std::snprintf(detail, sizeof detail, " (clearance %.2f m)", st.clearance);
  else
    std::snprintf(detail, sizeof detail, " (laser %.2f s old, odometry %.2f s old)", st.laser_age,
                  st.odometry_age);
  Emit("safety_stop", "the robot stopped: " + st.reason + detail);
}

void RobotLoop::Run() {
  using Clock = std::chrono::steady_clock;
  const double nominal = NominalPeriod();
  const bool paced = nominal > 0;
  const auto period = std::chrono::duration<double>(nominal);
  auto next = Clock::now();
  auto window_start = Clock::now();
  double window_sim_start = robot_->Now();
  std::uint64_t window_ticks = 0;
  const auto seconds = [epoch = Clock::now()](Clock::time_point t) {
    return std::chrono::duration<double>(t - epoch).count();
  };
  // Sleeps in short slices so Stop() is prompt even at a tiny realtime factor.
  const auto sleep_until = [this](Clock::time_point until) {
    while (running_.load()) {
      const auto left = until - Clock::now();
      if (left <= Clock::duration::zero()) break;
      std::this_thread::sleep_for(std::min<Clock::duration>(left, std::chrono::milliseconds(50)));
    }
  };
  while (running_.load()) {
    // Mapping lockstep (a stepped robot only): hold its clock while the mapper is behind.
    if (mapper_ && robot_->stepped() && options_.sim_mapping_max_lag > 0) {
      while (running_.load() &&
             mapper_->BusyFrameStamp() < robot_->Now() - options_.sim_mapping_max_lag)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      if (paced && next < Clock::now()) next = Clock::now();  // no burst after a hold
    }
    const auto tick_start = Clock::now();
    const double cpu_start = ThreadCpuSeconds();
    std::array<double, kStageCount> stage_s{};
    Tick(&stage_s);
    ++window_ticks;
    const auto now = Clock::now();
    loop_stats_.Add(seconds(tick_start), std::chrono::duration<double>(now - tick_start).count());
    loop_cpu_.Add(seconds(tick_start), ThreadCpuSeconds() - cpu_start);
    for (std::size_t i = 0; i < kStageCount; ++i)
      stage_stats_[i]->Add(seconds(tick_start), stage_s[i]);
    const double window = std::chrono::duration<double>(now - window_start).count();
    if (window >= 1.0) {
      loop_rate_hz_.store(window_ticks / window);
      measured_rtf_.store((robot_->Now() - window_sim_start) / window);
      window_start = now;
      window_sim_start = robot_->Now();
      window_ticks = 0;
    }
    if (paced) {
      next += std::chrono::duration_cast<Clock::duration>(period);
      if (next < now - std::chrono::milliseconds(200)) next = now;  // fell behind: do not burst
      sleep_until(next);
    } else if (robot_->ended()) {
      // The recording is over: tick at the robot's period (the API still answers) instead of
      // spinning a core.
      sleep_until(now + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(robot_->period())));
    }
  }
}

}  // namespace semnav::server
