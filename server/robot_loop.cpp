#include "robot_loop.h"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <set>
#include <utility>

#include "semnav/core/follow/follow_task.h"
#include "semnav/core/motion/unicycle.h"
#include "semnav/core/nav/social_costs.h"
#include "semnav/core/semantic_map/label.h"
#include "semnav/core/signs/sign_text.h"

namespace semnav::server {

namespace {
template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};

// CPU time the calling thread has used, s.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

Status RobotLoopOptions::Validate() const {
  if (!std::isfinite(realtime_factor))
    return MakeError(ErrorCode::kInvalidArgument, "realtime_factor must be finite");
  if (event_history == 0)
    return MakeError(ErrorCode::kInvalidArgument, "event_history must be > 0");
  if (!(sim_mapping_max_lag >= 0.0) || !std::isfinite(sim_mapping_max_lag))
    return MakeError(ErrorCode::kInvalidArgument, "sim_mapping_max_lag must be finite and >= 0");
  if (auto s = tasks.Validate(); !s) return s;
  if (auto s = go_to.Validate(); !s) return s;
  if (auto s = go_to_goal.Validate(); !s) return s;
  if (auto s = loop_stats.Validate(); !s) return s;
  if (auto s = camera_aim.Validate(); !s) return s;
  if (auto s = gate.Validate(); !s) return s;
  if (auto s = camera_driver.Validate(); !s) return s;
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
    : options_(options),
      sim_(std::move(sim)),
      map_(std::make_shared<const OccupancyGrid>(sim_->StaticOccupancy())),
      gate_(options.gate),
      people_(std::move(people)),
      mapper_(std::move(mapper)),
      tasks_(options.tasks),
      camera_age_(options.loop_stats),
      loop_stats_(options.loop_stats),
      loop_cpu_(options.loop_stats) {
  static_assert(kStageCount == 7, "Tick's stage array");
  for (std::size_t i = 0; i < kStageCount; ++i)
    stage_stats_.push_back(std::make_unique<LoopStats>(options.loop_stats));
  if (sim_->options().enable_camera) {
    // Within the mast's own range.
    labeling::CameraAimOptions aim = options.camera_aim;
    aim.pan_min = std::max(aim.pan_min, sim_->options().camera.pan_min);
    aim.pan_max = std::min(aim.pan_max, sim_->options().camera.pan_max);
    if (auto a = labeling::CameraAim::Create(aim)) camera_aim_.emplace(std::move(*a));
    // Frames rendered off the loop thread when the simulator captures exposures for a driver.
    if (mapper_ && sim_->options().camera_exposures) {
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
  if (mapper_) mapper_->Start();
  if (camera_) camera_->Start();
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "semnav-loop");  // for top -H and the load test
    std::string scheduling = "normal";
    if (options_.realtime_priority > 0 && options_.realtime_factor > 0) {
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

void RobotLoop::Stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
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

std::future<Result<api::CommandReply>> RobotLoop::Submit(api::Command command) {
  Pending p{std::move(command), {}};
  auto fut = p.done.get_future();
  if (!running_.load()) {
    p.done.set_value(MakeError(ErrorCode::kUnavailable, "the robot loop is not running"));
    return fut;
  }
  std::lock_guard lock(queue_mutex_);
  queue_.push_back(std::move(p));
  return fut;
}

std::vector<api::Event> RobotLoop::EventsSince(std::uint64_t after_seq) const {
  std::lock_guard lock(events_mutex_);
  std::vector<api::Event> out;
  for (const auto& e : events_)
    if (e.seq > after_seq) out.push_back(e);
  return out;
}

std::shared_ptr<const api::SemanticMapSnapshot> RobotLoop::SemanticMap() const {
  static const auto kEmpty = std::make_shared<const api::SemanticMapSnapshot>();
  return mapper_ ? mapper_->Snapshot() : kEmpty;
}

std::future<Result<api::CommandReply>> RobotLoop::SetLandmarkLabel(
    int id, std::optional<std::string> label) {
  // Off the robot loop: the label is synced to disk (SQLite, synchronous=FULL) on a thread of its
  // own; the HTTP side polls the future.
  return std::async(
      std::launch::async, [this, id, label = std::move(label)]() -> Result<api::CommandReply> {
        if (!mapper_)
          return MakeError(ErrorCode::kUnavailable,
                           "semantic mapping is off (started with --no-camera)");
        auto landmark = mapper_->SetLabel(id, label);
        if (!landmark) return std::unexpected(landmark.error());
        Emit("landmark_labeled",
             landmark->label.empty()
                 ? "landmark " + std::to_string(id) + " is no longer labeled"
                 : "landmark " + std::to_string(id) + " labeled '" + landmark->label + "'");
        api::CommandReply reply;
        reply.landmark = std::move(*landmark);
        return reply;
      });
}

Result<api::CostLayerView> RobotLoop::SocialCosts() const {
  if (!map_) return MakeError(ErrorCode::kUnavailable, "no map loaded");
  const auto snapshot = Snapshot();
  std::vector<nav::Human> people;
  if (snapshot) {
    for (const auto& p : snapshot->people) {
      nav::Human h;
      h.id = p.track_id;
      h.position = {p.x, p.y};
      h.velocity = {p.vx, p.vy};
      h.orientation = p.heading;
      people.push_back(h);
    }
  }
  // Twice the map's cell size: enough for the viewer, a quarter of the cells.
  api::CostLayerView view;
  view.grid.resolution = map_->resolution * 2;
  view.grid.origin = map_->origin;
  view.grid.width = (map_->width + 1) / 2;
  view.grid.height = (map_->height + 1) / 2;
  const std::vector<double> costs =
      nav::SocialCostLayer(view.grid, people, options_.go_to.planner.social);
  for (double c : costs) view.max_cost = std::max(view.max_cost, c);
  view.grid.cells.resize(costs.size());
  for (std::size_t i = 0; i < costs.size(); ++i) {
    view.grid.cells[i] = static_cast<std::int8_t>(
        view.max_cost > 0 ? std::lround(100.0 * costs[i] / view.max_cost) : 0);
  }
  return view;
}

api::HealthInfo RobotLoop::Health() const {
  api::HealthInfo h;
  h.version = SEMNAV_VERSION;
  h.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  h.sim_time = sim_time_.load();
  h.loop_rate_hz = loop_rate_hz_.load();
  h.realtime_factor = measured_rtf_.load();
  if (options_.realtime_factor > 0)
    h.loop_period_nominal_ms = 1e3 * sim_->options().dt / options_.realtime_factor;
  const LoopStatsSummary t = loop_stats_.Summarize();
  h.loop_period_p50_ms = 1e3 * t.period_p50;
  h.loop_period_p99_ms = 1e3 * t.period_p99;
  h.loop_period_max_ms = 1e3 * t.period_max;
  h.loop_work_p50_ms = 1e3 * t.work_p50;
  h.loop_work_p99_ms = 1e3 * t.work_p99;
  h.loop_work_max_ms = 1e3 * t.work_max;
  h.loop_stats_window_s = t.window;
  h.loop_stats_ticks = t.ticks;
  {
    std::lock_guard lock(scheduling_mutex_);
    h.loop_scheduling = loop_scheduling_;
  }
  const LoopStatsSummary cpu = loop_cpu_.Summarize();
  h.loop_cpu_p50_ms = 1e3 * cpu.work_p50;
  h.loop_cpu_p99_ms = 1e3 * cpu.work_p99;
  h.loop_cpu_max_ms = 1e3 * cpu.work_max;
  for (std::size_t i = 0; i < kStageCount; ++i) {
    const LoopStatsSummary st = stage_stats_[i]->Summarize();
    h.loop_stages.push_back(
        {kLoopStages[i], 1e3 * st.work_p50, 1e3 * st.work_p99, 1e3 * st.work_max});
  }
  if (camera_) {
    h.camera_delivery = camera_next_tick_ ? "next_tick" : "when_ready";
    const CameraDriverStats c = camera_->Stats();
    h.camera_frames_rendered = c.rendered;
    h.camera_frames_dropped = c.dropped;
    h.camera_render_p50_ms = 1e3 * c.render_p50;
    h.camera_render_p99_ms = 1e3 * c.render_p99;
    h.camera_render_max_ms = 1e3 * c.render_max;
    const LoopStatsSummary age = camera_age_.Summarize();
    h.camera_frame_age_p50_ms = 1e3 * age.work_p50;
    h.camera_frame_age_p99_ms = 1e3 * age.work_p99;
  } else if (sim_->options().enable_camera && mapper_) {
    h.camera_delivery = "inline";
  }
  h.world = options_.world_name;
  h.database = options_.database_path;
  return h;
}

void RobotLoop::Emit(std::string type, std::string message, std::optional<tasks::TaskEvent> task) {
  std::lock_guard lock(events_mutex_);
  events_.push_back({next_event_seq_++, sim_time_.load(), std::move(type), std::move(message),
                     std::move(task), std::nullopt});
  while (events_.size() > options_.event_history) events_.pop_front();
}

Result<api::CommandReply> RobotLoop::Execute(const api::Command& command) {
  const double now = sim_->time();
  using Reply = Result<api::CommandReply>;
  auto status_only = [](Status s) -> Reply {
    if (!s) return std::unexpected(s.error());
    return api::CommandReply{};
  };
  return std::visit(
      Overloaded{
          [&](const api::CmdVel& c) -> Reply { return status_only(gate_.SetTeleop(c.twist, now)); },
          [&](const api::EngageEstop&) -> Reply {
            if (!gate_.estop_engaged()) {
              gate_.EngageEstop();
              tasks_.CancelAll("emergency stop", now);
              Emit("estop_engaged", "emergency stop engaged: the robot is stopped");
            }
            return api::CommandReply{};
          },
          [&](const api::ReleaseEstop&) -> Reply {
            if (gate_.estop_engaged()) {
              gate_.ReleaseEstop();
              Emit("estop_released", "emergency stop released");
            }
            return api::CommandReply{};
          },
          [&](const api::StartTask& c) -> Reply {
            if (gate_.estop_engaged())
              return MakeError(ErrorCode::kFailedPrecondition,
                               "emergency stop is engaged; release it before starting a task");
            auto task = MakeTask(c.request);
            if (!task) return std::unexpected(task.error());
            const bool heartbeat = c.request.heartbeat.value_or(c.request.type == "follow");
            const auto id = tasks_.Submit(std::move(*task), now, heartbeat);
            return api::CommandReply{tasks_.Get(id), std::nullopt, std::nullopt};
          },
          [&](const api::CancelTask& c) -> Reply {
            if (auto s = tasks_.Cancel(c.id, "canceled by the user", now); !s)
              return std::unexpected(s.error());
            return api::CommandReply{tasks_.Get(c.id), std::nullopt, std::nullopt};
          },
          [&](const api::TaskHeartbeat& c) -> Reply {
            if (auto s = tasks_.Heartbeat(c.id, now); !s) return std::unexpected(s.error());
            return api::CommandReply{tasks_.Get(c.id), std::nullopt, std::nullopt};
          },
          [&](const api::StartLabeling& c) -> Reply {
            if (!labeling_)
              return MakeError(ErrorCode::kUnavailable,
                               "labeling is off (no pointing statistics or no semantic mapping)");
            auto label = semantic_map::NormalizeLabel(c.label);
            if (!label) return std::unexpected(label.error());
            auto r = labeling_->Start(*label, c.kind, now);
            if (!r) return std::unexpected(r.error());
            return LabelingReply(*r);
          },
          [&](const api::ConfirmLabeling& c) -> Reply {
            if (!labeling_) return MakeError(ErrorCode::kNotFound, "no labeling session");
            if (c.by_landmark_id) {
              if (auto rec = labeling_->Get(c.id); rec && rec->kind == "object")
                return MakeError(ErrorCode::kInvalidArgument,
                                 "an object session is confirmed by candidate_id (its candidates "
                                 "are not landmarks yet)");
            }
            auto r = labeling_->Confirm(c.id, c.candidate_id, now);
            if (!r) return std::unexpected(r.error());
            return LabelingReply(*r);
          },
          [&](const api::CancelLabeling& c) -> Reply {
            if (!labeling_) return MakeError(ErrorCode::kNotFound, "no labeling session");
            auto r = labeling_->Cancel(c.id, now);
            if (!r) return std::unexpected(r.error());
            return LabelingReply(*r);
          },
          [&](const api::SimUserPoint& c) -> Reply {
            // This robot is always the built-in simulator; a real-robot backend refuses these.
            if (!c.target.allFinite() || !std::isfinite(c.duration) || c.duration <= 0)
              return MakeError(ErrorCode::kInvalidArgument, "target and duration must be finite");
            sim_->UserPoint(c.target, c.duration);
            return api::CommandReply{};
          },
          [&](const api::SimUserHoldDoor& c) -> Reply {
            if (auto s = sim_->UserHoldDoor(c.door, c.duration, c.point, c.point_duration); !s)
              return std::unexpected(s.error());
            return api::CommandReply{};
          },
          [&](const api::SimUserWalk& c) -> Reply {
            if (!c.to.allFinite())
              return MakeError(ErrorCode::kInvalidArgument, "'to' must be finite");
            sim_->SetUserGoal(c.to);
            return api::CommandReply{};
          },
      },
      command);
}

api::CommandReply RobotLoop::LabelingReply(const labeling::LabelingRecord& r) {
  api::CommandReply reply;
  reply.labeling = r;
  return reply;
}

void RobotLoop::EnableLabeling(std::shared_ptr<const gesture::PointingEstimator> estimator,
                               const labeling::LabelingOptions& options) {
  auto m = labeling::LabelingManager::Create(std::move(estimator), options);
  if (m) labeling_.emplace(std::move(*m));
}

Result<std::vector<slam::Landmark>> LandmarksNamed(const std::vector<slam::Landmark>& landmarks,
                                                   const std::string& label) {
  std::vector<slam::Landmark> chosen;
  std::set<std::string> known;
  for (const auto& l : landmarks) {
    // A door sign is also named by its text, its room number or name ("go to 214"), with or
    // without a label of its own (a cleared label leaves the text).
    const bool sign = l.kind == slam::LandmarkKind::kDoorSign && !l.text.empty();
    if (!l.label.empty()) known.insert(l.label);
    if (sign && l.label.empty()) known.insert(l.text);
    if ((!l.label.empty() && semantic_map::LabelMatches(label, l.label)) ||
        (sign && signs::SignTextNames(label, l.text)))
      chosen.push_back(l);
  }
  if (chosen.empty()) {
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    return MakeError(ErrorCode::kNotFound,
                     "no landmark labeled '" + label + "'; known labels: " +
                         (list.empty() ? "none yet (label landmarks first)" : list));
  }
  return chosen;
}

tasks::SemanticContext SemanticContextFromMap(const std::vector<slam::Landmark>& landmarks) {
  tasks::SemanticContext out;
  for (const auto& l : landmarks) {
    if (l.kind == slam::LandmarkKind::kPlane && !l.hull.empty()) {
      tasks::ContextLandmark c;
      c.id = l.id;
      c.labeled = !l.label.empty();
      c.horizontal = std::abs(l.plane[2]) > 0.9;
      if (c.horizontal) c.height = -l.plane[3] / l.plane[2];  // n.p + d = 0 at (x, y, z)
      Eigen::Vector2d sum(0, 0);
      for (const auto& p : l.hull) {
        c.hull.push_back(p.head<2>());
        sum += p.head<2>();
      }
      c.centroid = sum / static_cast<double>(l.hull.size());
      out.landmarks.push_back(std::move(c));
    }
  }
  // Door signs: the sign's centroid on the floor; the wall normal from the nearest wall line
  // (its free side, the side the laser saw, is the left of line_from -> line_to).
  for (const auto& l : landmarks) {
    if (l.kind != slam::LandmarkKind::kDoorSign) continue;
    const Eigen::Vector2d p = l.point.head<2>();
    const slam::Landmark* wall = nullptr;
    double best = 0.3;  // m
    for (const auto& w : landmarks) {
      if (w.kind != slam::LandmarkKind::kLine) continue;
      const Eigen::Vector2d ab = w.line_to - w.line_from;
      if (ab.squaredNorm() <= 0) continue;
      const double t = std::clamp((p - w.line_from).dot(ab) / ab.squaredNorm(), -0.5, 1.5);
      const double d =
          std::abs((p - w.line_from).x() * ab.y() - (p - w.line_from).y() * ab.x()) / ab.norm();
      if (t >= -0.5 && t <= 1.5 && d < best) {
        best = d;
        wall = &w;
      }
    }
    if (!wall) continue;
    const Eigen::Vector2d ab = (wall->line_to - wall->line_from).normalized();
    tasks::ContextDoor d;
    d.id = l.id;
    d.name = l.text;
    d.position = p;
    d.normal = {-ab.y(), ab.x()};
    out.doors.push_back(std::move(d));
  }
  return out;
}

void RobotLoop::UpdateSemanticContext(double now, const Pose2& robot, const SkeletonFrame* frame) {
  const auto semantic = SemanticMap();
  if (semantic->version != semantic_context_version_) {
    auto pointing = std::move(semantic_context_.pointing);
    semantic_context_ = SemanticContextFromMap(semantic->landmarks);
    semantic_context_.pointing = std::move(pointing);
    semantic_context_version_ = semantic->version;
  }
  if (!context_pointing_) {
    if (auto d = gesture::PointingDetector::Create(); d) {
      context_pointing_.emplace(std::move(*d));
      context_pointing_->Arm();
    }
  }
  if (frame && context_pointing_) {
    Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
    base.linear() = Eigen::AngleAxisd(robot.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    base.translation() = Eigen::Vector3d(robot.x, robot.y, 0.0);
    auto g = context_pointing_->Feed(gesture::InWorldFrame(*frame, base));  // map frame
    if (g && *g) {
      const gesture::PointingGesture& m = **g;
      semantic_context_.pointing.push_back({m.stamp, m.head_hand.origin, m.head_hand.direction});
    }
  }
  auto& pts = semantic_context_.pointing;
  while (!pts.empty() && pts.front().stamp < now - 10.0) pts.erase(pts.begin());
}

void RobotLoop::TickLabeling(double now, const Pose2& robot, const SkeletonFrame* frame) {
  if (!labeling_) return;
  const auto semantic = SemanticMap();
  labeling_->Tick(now, frame, robot, semantic->landmarks);
  // Object sessions: segmentation, scoring and ORB of the newest RGB-D frame off the loop thread.
  if (!object_locate_.valid()) {
    if (auto req = labeling_->PendingLocate()) {
      object_locate_id_ = req->id;
      auto estimator = labeling_->estimator();
      const labeling::LabelingOptions options = labeling_->options();
      std::shared_ptr<const RgbdFrame> rgbd = last_rgbd_;
      const Pose2 pose = last_rgbd_pose_;
      object_locate_ = std::async(
          std::launch::async,
          [estimator, options, g = req->gesture, rgbd,
           pose]() -> Result<labeling::ObjectLocateResult> {
            if (!rgbd) return MakeError(ErrorCode::kUnavailable, "no camera frame yet");
            Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
            base.linear() =
                Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
            base.translation() = Eigen::Vector3d(pose.x, pose.y, 0.0);
            return labeling::LabelingManager::LocateObjects(*estimator, options, g, *rgbd, base);
          });
    }
  } else if (object_locate_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    labeling_->ObjectsLocated(object_locate_id_, object_locate_.get(), now);
  }
  // The chosen landmark's label (or the new object landmark) goes to disk off the loop thread;
  // the session ends `labeled` only once it is stored (a 2xx for a label always means the label
  // is on disk).
  if (!label_commit_.valid()) {
    if (auto pending = labeling_->PendingCommit();
        pending && (pending->landmark_id || pending->object)) {
      label_commit_id_ = pending->id;
      const int landmark = pending->landmark_id.value_or(-1);
      const std::string label = pending->label;
      std::shared_ptr<const semantic_map::ObjectModel> object = pending->object;
      label_commit_ = std::async(std::launch::async, [this, landmark, label, object, now] {
        if (!mapper_)
          return Result<slam::Landmark>(MakeError(ErrorCode::kUnavailable, "no semantic map"));
        if (object) return mapper_->AddObject(*object, now);
        return mapper_->SetLabel(landmark, label);
      });
    }
  } else if (label_commit_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    auto r = label_commit_.get();
    if (r) {
      labeling_->Committed(label_commit_id_, now, r->id);
      Emit("landmark_labeled",
           (r->kind == slam::LandmarkKind::kObject ? "object landmark " : "landmark ") +
               std::to_string(r->id) + " labeled '" + r->label + "'");
    } else {
      labeling_->CommitFailed(label_commit_id_, "cannot store the label: " + r.error().message,
                              now);
    }
  }
  for (auto& e : labeling_->TakeEvents()) {
    std::string message = "labeling " + std::to_string(e.id) + " ('" + e.label + "') " +
                          labeling::LabelingStateName(e.state);
    if (!e.reason.empty()) message += ": " + e.reason;
    std::lock_guard lock(events_mutex_);
    api::Event ev{next_event_seq_++, sim_time_.load(), "labeling_update", std::move(message),
                  std::nullopt};
    ev.labeling = e;
    events_.push_back(std::move(ev));
    while (events_.size() > options_.event_history) events_.pop_front();
  }
}

void RobotLoop::AimCamera(double now, const Pose2& robot) {
  if (!camera_aim_) return;
  labeling::CameraAimInput in;
  in.stamp = now;
  in.robot = robot;
  in.mast = {sim_->options().camera.mast_x, sim_->options().camera.mast_y};
  in.people = &tracks_;
  if (labeling_) {
    for (const auto& r : labeling_->List())
      if (r.state == labeling::LabelingState::kWaiting) in.aim = true;
  }
  if (const auto task = tasks_.Active(); task && task->type == "follow")
    in.preferred_track = task->feedback.target_person;
  sim_->SetCameraPan(camera_aim_->Update(in));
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
  // Wall time per stage (health: loop_stages), for finding what keeps the loop from its rate.
  using Clock = std::chrono::steady_clock;
  auto stage_start = Clock::now();
  const auto end_stage = [&](std::size_t stage) {
    const auto t = Clock::now();
    (*stage_s)[stage] = std::chrono::duration<double>(t - stage_start).count();
    stage_start = t;
  };
  sim_time_.store(sim_->time());  // stamps the events of this tick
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
  for (auto& p : batch) answers.push_back(Execute(p.command));
  end_stage(0);

  // 2. Perception: people from both lasers (robot pose = wheel odometry until SLAM lands).
  const double now = sim_->time();
  const Odometry odom = sim_->odometry();
  if (auto scan = sim_->TakeFrontScan()) {
    people_.OnFrontScan(*scan, odom.pose);
    last_front_scan_ = std::make_shared<const LaserScan>(std::move(*scan));
    front_scan_pose_ = odom.pose;  // the scan was taken at the end of the last step, as odom
  }
  if (auto scan = sim_->TakeBackScan()) {
    people_.OnBackScan(*scan, odom.pose);
    last_back_scan_ = std::make_shared<const LaserScan>(std::move(*scan));
    back_scan_pose_ = odom.pose;
  }
  people_.Predict(now);
  const std::vector<people::Track> odom_tracks = people_.Tracks();
  end_stage(1);
  if (mapper_) {
    mapper_->PushOdometry(odom);
    if (camera_) {
      DeliverCameraFrames(odom);
    } else if (auto frame = sim_->TakeRgbd()) {
      // Rendered in the last step: the odometry and scan of this tick are the frame's.
      DeliverFrame(std::make_shared<const RgbdFrame>(std::move(*frame)), odom.pose,
                   last_front_scan_);
    }
    const auto map = mapper_->Snapshot();
    if (map->version != map_version_) {
      map_version_ = map->version;
      Emit("map_changed", "semantic map updated: " + std::to_string(map->landmarks.size()) +
                              " landmarks after " + std::to_string(map->keyframes) + " keyframes");
    }
  }

  end_stage(2);
  // 3. Tasks and control: every command source passes the gate (limits, deadman, e-stop).
  const bool teleop = gate_.TeleopActive(now);
  if (was_teleop_active_ && !teleop && !gate_.estop_engaged())
    Emit("teleop_timeout", "no velocity command for the deadman period: the robot stopped");
  was_teleop_active_ = teleop;
  // Tasks run in the map frame: odometry (and the people tracked in its frame) corrected by the
  // SLAM's latest optimized keyframe, so the occupancy map, landmark goals and the robot agree.
  correction_ = mapper_ ? mapper_->Snapshot()->map_from_odom : Pose2{};
  tracks_ = ToMapFrame(odom_tracks, correction_);
  tasks::TickContext ctx;
  ctx.stamp = now;
  ctx.robot_pose = Compose(correction_, odom.pose);
  ctx.robot_velocity = odom.twist;
  ctx.front_scan = last_front_scan_.get();
  ctx.map = map_.get();
  ctx.people = &tracks_;
  {
    const auto frame = sim_->TakeSkeletons();
    TickLabeling(now, ctx.robot_pose, frame ? &*frame : nullptr);
    UpdateSemanticContext(now, ctx.robot_pose, frame ? &*frame : nullptr);
  }
  ctx.semantic = &semantic_context_;
  const Twist2 autonomous = tasks_.Tick(ctx);
  EmitTaskEvents();
  end_stage(3);
  // The last stage: limits, e-stop, stale sensors, and the collision check of the command against
  // the newest scans (moved into the current base frame by odometry).
  GateSensors sensors;
  sensors.front_scan = last_front_scan_.get();
  sensors.front_scan_pose = front_scan_pose_;
  sensors.back_scan = last_back_scan_.get();
  sensors.back_scan_pose = back_scan_pose_;
  const std::vector<GatePerson> people_odom = GatePeople(odom_tracks);
  sensors.people = &people_odom;
  sensors.odometry_stamp = odom.stamp;
  sensors.odometry_pose = odom.pose;
  AimCamera(now, ctx.robot_pose);
  const Twist2 requested = teleop ? gate_.Output(now) : autonomous;
  command_ = gate_.Filter(autonomous, now, sensors);
  EmitSafetyEvents(now, requested);
  sim_->SetCommand(command_);
  end_stage(4);

  // 4. The robot (simulated) moves and senses; the camera driver renders what the camera saw.
  sim_->Step();
  if (camera_) {
    if (auto e = sim_->TakeRgbdExposure()) {
      exposed_stamp_ = e->stamp();
      camera_->Expose(std::move(*e));
    }
  }
  ++tick_;
  end_stage(5);
  Publish();
  end_stage(6);
  for (std::size_t i = 0; i < batch.size(); ++i) batch[i].done.set_value(std::move(answers[i]));
}

void RobotLoop::DeliverFrame(std::shared_ptr<const RgbdFrame> frame, const Pose2& odom_pose,
                             std::shared_ptr<const LaserScan> scan) {
  last_rgbd_ = std::move(frame);
  last_rgbd_pose_ = Compose(mapper_->Snapshot()->map_from_odom, odom_pose);
  mapper_->OfferFrame(last_rgbd_, std::move(scan));
}

void RobotLoop::DeliverCameraFrames(const Odometry& odom) {
  const double now = sim_->time();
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

void RobotLoop::Publish() {
  auto s = std::make_shared<api::StateSnapshot>();
  s->tick = tick_;
  s->sim_time = sim_->time();
  s->wall_time =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const Odometry odom = sim_->odometry();
  // The map-frame estimate: odometry corrected by the SLAM's latest optimized keyframe.
  s->robot_pose = mapper_ ? Compose(mapper_->Snapshot()->map_from_odom, odom.pose) : odom.pose;
  s->robot_velocity = odom.twist;
  s->command = command_;
  s->estop_engaged = gate_.estop_engaged();
  s->teleop_active = gate_.TeleopActive(s->sim_time);
  s->safety = gate_.status();
  s->front_scan = last_front_scan_;
  if (sim_->options().enable_camera) {
    const sim::CameraOptions& c = sim_->options().camera;
    const Eigen::Isometry3d cam = sim_->CameraInBase();
    const Eigen::Vector3d forward = cam.linear().col(2);  // optical z axis
    s->camera = api::CameraView{cam.translation().x(),
                                cam.translation().y(),
                                cam.translation().z(),
                                std::atan2(forward.y(), forward.x()),
                                c.hfov,
                                c.min_depth,
                                c.max_depth,
                                sim_->camera_pan(),
                                camera_aim_ ? camera_aim_->target() : std::nullopt};
  }
  auto truth = std::make_shared<api::SimTruth>();
  truth->robot_pose = sim_->true_pose();
  truth->contacts = sim_->contact_count();
  for (const auto& p : sim_->people()) {
    truth->people.push_back({p.id, p.name, p.is_user, p.pose.x, p.pose.y, p.pose.theta,
                             p.velocity.x(), p.velocity.y(), p.holding_door});
  }
  for (const auto& d : sim_->doors()) truth->doors.push_back({d.name, d.angle, d.held, d.closed});
  s->sim = std::move(truth);
  // People and tasks are in the map frame already (see Tick).
  for (const auto& track : tracks_) {
    s->people.push_back(
        {track.id, track.state[0], track.state[1], track.state[2], track.state[3], track.heading});
  }
  auto records = tasks_.List();
  if (records.size() > options_.tasks_in_snapshot) records.resize(options_.tasks_in_snapshot);
  s->tasks = std::move(records);
  if (labeling_) s->labeling = labeling_->List();
  sim_time_.store(s->sim_time);
  snapshot_.store(std::move(s));
}

void RobotLoop::Run() {
  using Clock = std::chrono::steady_clock;
  const double dt = sim_->options().dt;
  const bool paced = options_.realtime_factor > 0;
  const auto period = std::chrono::duration<double>(paced ? dt / options_.realtime_factor : 0.0);
  auto next = Clock::now();
  auto window_start = Clock::now();
  double window_sim_start = sim_->time();
  std::uint64_t window_ticks = 0;
  const auto seconds = [epoch = Clock::now()](Clock::time_point t) {
    return std::chrono::duration<double>(t - epoch).count();
  };
  while (running_.load()) {
    // Mapping lockstep (simulation only): hold the sim clock while the mapper is behind.
    if (mapper_ && options_.sim_mapping_max_lag > 0) {
      while (running_.load() &&
             mapper_->BusyFrameStamp() < sim_->time() - options_.sim_mapping_max_lag)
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
      measured_rtf_.store((sim_->time() - window_sim_start) / window);
      window_start = now;
      window_sim_start = sim_->time();
      window_ticks = 0;
    }
    if (paced) {
      next += std::chrono::duration_cast<Clock::duration>(period);
      if (next < now - std::chrono::milliseconds(200)) next = now;  // fell behind: do not burst
      // Sleep in short slices so Stop() is prompt even at a tiny realtime factor.
      while (running_.load()) {
        const auto left = next - Clock::now();
        if (left <= Clock::duration::zero()) break;
        std::this_thread::sleep_for(std::min<Clock::duration>(left, std::chrono::milliseconds(50)));
      }
    }
  }
}

}  // namespace semnav::server

namespace semnav::server {

Result<std::unique_ptr<tasks::Task>> RobotLoop::MakeTask(const api::TaskRequest& request) const {
  if (request.type == "go_to") {
    nav::GoToGoal goal;
    const Pose2 robot = Compose(correction_, sim_->odometry().pose);
    if (request.pose) {
      goal.pose = *request.pose;
      goal.orientation_free = !request.pose_has_theta;
      char text[96];
      std::snprintf(text, sizeof text, "pose (%.2f, %.2f)", goal.pose.x, goal.pose.y);
      goal.description = text;
    } else {
      const auto semantic = SemanticMap();
      std::vector<slam::Landmark> chosen;
      std::string name;
      if (request.landmark_id) {
        for (const auto& l : semantic->landmarks)
          if (l.id == *request.landmark_id) chosen.push_back(l);
        if (chosen.empty()) {
          return MakeError(ErrorCode::kNotFound,
                           "no landmark with id " + std::to_string(*request.landmark_id));
        }
        name = chosen.front().label.empty() ? "landmark " + std::to_string(chosen.front().id)
                                            : chosen.front().label;
      } else {
        auto named = LandmarksNamed(semantic->landmarks, *request.label);
        if (!named) return std::unexpected(named.error());
        chosen = std::move(*named);
        name = chosen.front().label.empty() ? chosen.front().text : chosen.front().label;
      }
      auto g = nav::GoalFromLandmarks(chosen, robot, *map_, options_.go_to_goal);
      if (!g) return std::unexpected(g.error());
      goal.pose = g->pose;
      goal.orientation_free = g->orientation_free;
      goal.description =
          name + " (" + g->method +
          (chosen.size() > 1 ? ", region of " + std::to_string(chosen.size()) + " landmarks" : "") +
          ")";
    }
    auto task = nav::GoToTask::Create(map_, goal, options_.go_to);
    if (!task) return std::unexpected(task.error());
    return std::unique_ptr<tasks::Task>(std::move(*task));
  }
  if (request.type == "follow") {
    follow::FollowTaskOptions options;
    options.target_id = request.person_id;
    options.context_aware = request.context_aware;
    options.approach = options_.go_to;
    auto task = follow::FollowTask::Create(options);
    if (!task) return std::unexpected(task.error());
    return std::unique_ptr<tasks::Task>(std::move(*task));
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown task type '" + request.type + "' (known: follow, go_to)");
}

}  // namespace semnav::server
