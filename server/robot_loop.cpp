#include "robot_loop.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "semnav/core/motion/unicycle.h"

namespace semnav::server {

namespace {
template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
}  // namespace

Status RobotLoopOptions::Validate() const {
  if (!std::isfinite(realtime_factor))
    return MakeError(ErrorCode::kInvalidArgument, "realtime_factor must be finite");
  if (event_history == 0) return MakeError(ErrorCode::kInvalidArgument, "event_history must be > 0");
  return gate.Validate();
}

RobotLoop::RobotLoop(std::unique_ptr<sim::Simulator> sim, const RobotLoopOptions& options)
    : options_(options),
      sim_(std::move(sim)),
      map_(std::make_shared<const OccupancyGrid>(sim_->StaticOccupancy())),
      gate_(options.gate) {
  Publish();
}

RobotLoop::~RobotLoop() { Stop(); }

void RobotLoop::Start() {
  if (running_.exchange(true)) return;
  started_ = std::chrono::steady_clock::now();
  Emit("server_started", "robot loop started in world '" + options_.world_name + "'");
  thread_ = std::thread([this] { Run(); });
}

void RobotLoop::Stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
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

std::future<Status> RobotLoop::Submit(api::Command command) {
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

api::HealthInfo RobotLoop::Health() const {
  api::HealthInfo h;
  h.version = SEMNAV_VERSION;
  h.uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  h.sim_time = sim_time_.load();
  h.loop_rate_hz = loop_rate_hz_.load();
  h.realtime_factor = measured_rtf_.load();
  h.world = options_.world_name;
  h.database = options_.database_path;
  return h;
}

void RobotLoop::Emit(std::string type, std::string message) {
  std::lock_guard lock(events_mutex_);
  events_.push_back({next_event_seq_++, sim_->time(), std::move(type), std::move(message)});
  while (events_.size() > options_.event_history) events_.pop_front();
}

Status RobotLoop::Execute(const api::Command& command) {
  const double now = sim_->time();
  return std::visit(
      Overloaded{
          [&](const api::CmdVel& c) -> Status { return gate_.SetTeleop(c.twist, now); },
          [&](const api::EngageEstop&) -> Status {
            if (!gate_.estop_engaged()) {
              gate_.EngageEstop();
              Emit("estop_engaged", "emergency stop engaged: the robot is stopped");
            }
            return OkStatus();
          },
          [&](const api::ReleaseEstop&) -> Status {
            if (gate_.estop_engaged()) {
              gate_.ReleaseEstop();
              Emit("estop_released", "emergency stop released");
            }
            return OkStatus();
          },
      },
      command);
}

void RobotLoop::Tick() {
  // 1. Commands from the API, in arrival order.
  std::deque<Pending> batch;
  {
    std::lock_guard lock(queue_mutex_);
    batch.swap(queue_);
  }
  for (auto& p : batch) p.done.set_value(Execute(p.command));

  // 2. Control: every command source passes the gate (limits, deadman, e-stop).
  const double now = sim_->time();
  const bool teleop = gate_.TeleopActive(now);
  if (was_teleop_active_ && !teleop && !gate_.estop_engaged())
    Emit("teleop_timeout", "no velocity command for the deadman period: the robot stopped");
  was_teleop_active_ = teleop;
  sim_->SetCommand(gate_.Output(now));

  // 3. The robot (simulated) moves and senses.
  sim_->Step();
  if (auto scan = sim_->TakeFrontScan())
    last_front_scan_ = std::make_shared<const LaserScan>(std::move(*scan));
  ++tick_;
  Publish();
}

void RobotLoop::Publish() {
  auto s = std::make_shared<api::StateSnapshot>();
  s->tick = tick_;
  s->sim_time = sim_->time();
  const Odometry odom = sim_->odometry();
  s->robot_pose = odom.pose;  // dead reckoning until SLAM provides the map-frame estimate
  s->robot_velocity = odom.twist;
  s->command = gate_.Output(s->sim_time);
  s->estop_engaged = gate_.estop_engaged();
  s->teleop_active = gate_.TeleopActive(s->sim_time);
  s->front_scan = last_front_scan_;
  auto truth = std::make_shared<api::SimTruth>();
  truth->robot_pose = sim_->true_pose();
  for (const auto& p : sim_->people()) {
    truth->people.push_back({p.id, p.name, p.is_user, p.pose.x, p.pose.y, p.pose.theta,
                             p.velocity.x(), p.velocity.y()});
  }
  s->sim = std::move(truth);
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
  while (running_.load()) {
    Tick();
    ++window_ticks;
    const auto now = Clock::now();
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
