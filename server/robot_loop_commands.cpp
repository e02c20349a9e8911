// The robot loop's API commands: each command's effect on the gate, the tasks, labeling or the
// simulated people, and the tasks built from go_to / follow requests.
#include <cmath>
#include <cstdio>
#include <set>
#include <utility>

#include "robot_loop.h"
#include "semnav/core/follow/follow_task.h"
#include "semnav/core/semantic_map/label.h"
#include "semnav/core/signs/sign_text.h"

namespace semnav::server {

namespace {
template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};

// An empty reply, or the command's error.
Result<api::CommandReply> StatusOnly(const Status& s) {
  if (!s) return std::unexpected(s.error());
  return api::CommandReply{};
}

// The labeling session as the command left it, or the command's error.
Result<api::CommandReply> LabelingResult(const Result<labeling::LabelingRecord>& r) {
  if (!r) return std::unexpected(r.error());
  api::CommandReply reply;
  reply.labeling = *r;
  return reply;
}
}  // namespace

Result<api::CommandReply> RobotLoop::Execute(const api::Command& command) {
  const double now = robot_->Now();
  using Reply = Result<api::CommandReply>;
  return std::visit(
      Overloaded{
          [&](const api::CmdVel& c) -> Reply { return StatusOnly(gate_.SetTeleop(c.twist, now)); },
          [&](const api::EngageEstop&) { return EngageEstop(now); },
          [&](const api::ReleaseEstop&) { return ReleaseEstop(); },
          [&](const api::StartTask& c) { return StartTask(c.request, now); },
          [&](const api::CancelTask& c) {
            return TaskReply(c.id, tasks_.Cancel(c.id, "canceled by the user", now));
          },
          [&](const api::TaskHeartbeat& c) { return TaskReply(c.id, tasks_.Heartbeat(c.id, now)); },
          [&](const api::StartLabeling& c) { return StartLabeling(c, now); },
          [&](const api::ConfirmLabeling& c) { return ConfirmLabeling(c, now); },
          [&](const api::CancelLabeling& c) { return CancelLabeling(c, now); },
          [&](const api::SimUserPoint& c) { return SimUserCommand(c); },
          [&](const api::SimUserHoldDoor& c) { return SimUserCommand(c); },
          [&](const api::SimUserWalk& c) { return SimUserCommand(c); },
          [&](const api::SetInitialPose& c) { return PlaceRobot(c.pose); },
      },
      command);
}

Result<api::CommandReply> RobotLoop::EngageEstop(double now) {
  if (!gate_.estop_engaged()) {
    gate_.EngageEstop();
    tasks_.CancelAll("emergency stop", now);
    Emit("estop_engaged", "emergency stop engaged: the robot is stopped");
  }
  return api::CommandReply{};
}

Result<api::CommandReply> RobotLoop::ReleaseEstop() {
  if (gate_.estop_engaged()) {
    gate_.ReleaseEstop();
    Emit("estop_released", "emergency stop released");
  }
  return api::CommandReply{};
}

Result<api::CommandReply> RobotLoop::StartTask(const api::TaskRequest& request, double now) {
  if (gate_.estop_engaged())
    return MakeError(ErrorCode::kFailedPrecondition,
                     "emergency stop is engaged; release it before starting a task");
  auto task = MakeTask(request);
  if (!task) return std::unexpected(task.error());
  const bool heartbeat = request.heartbeat.value_or(request.type == "follow");
  const auto id = tasks_.Submit(std::move(*task), now, heartbeat);
  return TaskReply(id, OkStatus());
}

Result<api::CommandReply> RobotLoop::TaskReply(std::uint64_t id, const Status& status) const {
  if (!status) return std::unexpected(status.error());
  return api::CommandReply{tasks_.Get(id), std::nullopt, std::nullopt};
}

Result<api::CommandReply> RobotLoop::StartLabeling(const api::StartLabeling& c, double now) {
  if (!labeling_)
    return MakeError(ErrorCode::kUnavailable,
                     "labeling is off (no pointing statistics or no semantic mapping)");
  auto label = semantic_map::NormalizeLabel(c.label);
  if (!label) return std::unexpected(label.error());
  // A label it could not store: refused now rather than after the user pointed.
  if (write_gate_) {
    if (auto s = write_gate_->CheckLabelWrite(); !s) return std::unexpected(s.error());
  }
  return LabelingResult(labeling_->Start(*label, c.kind, now));
}

Result<api::CommandReply> RobotLoop::PlaceRobot(const Pose2& pose) {
  const Odometry odom = robot_->odometry();
  if (!mapper_ || !placed_) {
    // Nothing mapped in the old frame: the odometry frame itself is placed.
    slam_from_odom_ = Compose(pose, Inverse(odom.pose));
    placed_ = true;
  } else {
    // The SLAM keeps its frame (its landmarks, held writes included, stay consistent with each
    // other); that frame is placed anew in the map frame.
    const Pose2 slam_pose = Compose(mapper_->Snapshot()->map_from_odom, ToSlamFrame(odom).pose);
    std::lock_guard lock(frame_mutex_);
    building_from_slam_ = Compose(pose, Inverse(slam_pose));
  }
  correction_ = MapFromOdom();
  if (agreement_) agreement_->Reset();
  char text[160];
  std::snprintf(text, sizeof text, "the robot was placed at (%.2f, %.2f) heading %.3f rad", pose.x,
                pose.y, pose.theta);
  Emit("robot_placed", text);
  return api::CommandReply{};
}

Result<api::CommandReply> RobotLoop::ConfirmLabeling(const api::ConfirmLabeling& c, double now) {
  if (!labeling_) return MakeError(ErrorCode::kNotFound, "no labeling session");
  if (c.by_landmark_id) {
    if (auto rec = labeling_->Get(c.id); rec && rec->kind == "object")
      return MakeError(ErrorCode::kInvalidArgument,
                       "an object session is confirmed by candidate_id (its candidates "
                       "are not landmarks yet)");
  }
  return LabelingResult(labeling_->Confirm(c.id, c.candidate_id, now));
}

Result<api::CommandReply> RobotLoop::CancelLabeling(const api::CancelLabeling& c, double now) {
  if (!labeling_) return MakeError(ErrorCode::kNotFound, "no labeling session");
  return LabelingResult(labeling_->Cancel(c.id, now));
}

namespace {
Error NoSimulator(const std::string& backend) {
  return {ErrorCode::kNotFound,
          "there is no simulator: this server drives a real robot (backend '" + backend + "')"};
}
}  // namespace

// The simulated user's commands: kNotFound on a real robot.
Result<api::CommandReply> RobotLoop::SimUserCommand(const api::SimUserPoint& c) {
  if (!sim_) return std::unexpected(NoSimulator(robot_->name()));
  if (!c.target.allFinite() || !std::isfinite(c.duration) || c.duration <= 0)
    return MakeError(ErrorCode::kInvalidArgument, "target and duration must be finite");
  sim_->UserPoint(c.target, c.duration);
  return api::CommandReply{};
}

Result<api::CommandReply> RobotLoop::SimUserCommand(const api::SimUserHoldDoor& c) {
  if (!sim_) return std::unexpected(NoSimulator(robot_->name()));
  return StatusOnly(sim_->UserHoldDoor(c.door, c.duration, c.point, c.point_duration));
}

Result<api::CommandReply> RobotLoop::SimUserCommand(const api::SimUserWalk& c) {
  if (!sim_) return std::unexpected(NoSimulator(robot_->name()));
  if (!c.to.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "'to' must be finite");
  sim_->SetUserGoal(c.to);
  return api::CommandReply{};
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

Result<std::unique_ptr<tasks::Task>> RobotLoop::MakeTask(const api::TaskRequest& request) const {
  if (request.type == "go_to") {
    if (!map_)
      return MakeError(ErrorCode::kFailedPrecondition,
                       "no metric map to plan in: the robot provides none; start the server "
                       "with --map FILE.yaml");
    nav::GoToGoal goal;
    const Pose2 robot = Compose(correction_, robot_->odometry().pose);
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
