// What the robot loop publishes: the state snapshot of each tick, the health report and the
// social cost layer for the viewer.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "robot_loop.h"
#include "semnav/core/nav/social_costs.h"

namespace semnav::server {

Result<api::CostLayerView> RobotLoop::SocialCosts() const {
  if (!map_)
    return MakeError(
        ErrorCode::kUnavailable,
        "no metric map: the robot provides none; start the server with --map FILE.yaml");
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
  h.loop_period_nominal_ms = 1e3 * NominalPeriod();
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
  } else if (has_camera_ && mapper_) {
    h.camera_delivery = sim_ ? "inline" : "robot";
  }
  h.world = options_.world_name;
  h.database = options_.database_path;
  if (options_.database_health) h.database_state = options_.database_health();
  const robot::RobotHealth r = robot_->Health();
  h.robot.view = RobotViewOf(r);
  h.robot.link_up = r.link_up;
  h.robot.link = r.link;
  for (const auto& st : r.streams)
    h.robot.streams.push_back({st.name, st.source, st.received, st.rate_hz, st.age_s});
  h.robot.notes = r.notes;
  h.robot.progress = r.progress;
  h.robot.clock_origin = r.clock_origin;
  {
    std::lock_guard lock(agreement_mutex_);
    h.map_agreement = agreement_info_;
  }
  if (!options_.check_scan_agreement)
    h.map_agreement.reason = "no --map: the scans are not checked against a building's map";
  return h;
}

api::RobotView RobotViewOf(const robot::RobotHealth& r) {
  return {r.backend, r.commands_executed, r.pose_source};
}

void RobotLoop::Publish() {
  auto s = std::make_shared<api::StateSnapshot>();
  s->tick = tick_;
  s->sim_time = robot_->Now();
  s->wall_time =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const Odometry odom = robot_->odometry();
  // The map-frame estimate: odometry corrected by the SLAM's latest optimized keyframe.
  s->robot_pose = Compose(MapFromOdom(), odom.pose);
  s->robot_velocity = odom.twist;
  s->command = command_;
  s->estop_engaged = gate_.estop_engaged();
  s->teleop_active = gate_.TeleopActive(s->sim_time);
  s->safety = gate_.status();
  s->front_scan = last_front_scan_;
  s->camera = CameraSnapshot();
  s->simulated = sim_ != nullptr;
  if (sim_) s->sim = TruthSnapshot();
  s->robot = robot_view_;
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

std::optional<api::CameraView> RobotLoop::CameraSnapshot() const {
  const auto c = robot_->camera();
  if (!c) return std::nullopt;
  const Eigen::Isometry3d& cam = c->camera_in_base;
  const Eigen::Vector3d forward = cam.linear().col(2);  // optical z axis
  return api::CameraView{cam.translation().x(),
                         cam.translation().y(),
                         cam.translation().z(),
                         std::atan2(forward.y(), forward.x()),
                         c->hfov,
                         c->range_min,
                         c->range_max,
                         c->pan,
                         camera_aim_ ? camera_aim_->target() : std::nullopt};
}

std::shared_ptr<const api::SimTruth> RobotLoop::TruthSnapshot() const {
  auto truth = std::make_shared<api::SimTruth>();
  truth->robot_pose = sim_->true_pose();
  truth->contacts = sim_->contact_count();
  for (const auto& p : sim_->people()) {
    truth->people.push_back({p.id, p.name, p.is_user, p.pose.x, p.pose.y, p.pose.theta,
                             p.velocity.x(), p.velocity.y(), p.holding_door});
  }
  for (const auto& d : sim_->doors()) truth->doors.push_back({d.name, d.angle, d.held, d.closed});
  return truth;
}

}  // namespace semnav::server
