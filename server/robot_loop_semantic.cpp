// The robot loop's semantic side: the follow task's context from the semantic map, interactive
// labeling's steps off the loop thread, and the camera mast's aim.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <string>
#include <utility>

#include "robot_loop.h"
#include "semnav/core/slam/landmark_frame.h"

namespace semnav::server {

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
      // On the label writer (bounded, one thread); when it is full, the next tick tries again.
      auto done = std::make_shared<std::promise<Result<slam::Landmark>>>();
      auto fut = done->get_future();
      if (label_writer_->Post([this, landmark, label, object, now, done] {
            if (!mapper_)
              done->set_value(MakeError(ErrorCode::kUnavailable, "no semantic map"));
            else if (object)  // the model is in the map frame, the mapper's objects in its own
              done->set_value(mapper_->AddObject(
                  slam::TransformObjectModel(Inverse(MapFromSlam()), *object), now));
            else
              done->set_value(mapper_->SetLabel(landmark, label));
          }))
        label_commit_ = std::move(fut);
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
  const auto camera = robot_->camera();
  if (!camera || !camera->has_mast) return;
  labeling::CameraAimInput in;
  in.stamp = now;
  in.robot = robot;
  in.mast = camera->mast;
  in.people = &tracks_;
  if (labeling_) {
    for (const auto& r : labeling_->List())
      if (r.state == labeling::LabelingState::kWaiting) in.aim = true;
  }
  if (const auto task = tasks_.Active(); task && task->type == "follow")
    in.preferred_track = task->feedback.target_person;
  robot_->SetCameraPan(camera_aim_->Update(in));
}

}  // namespace semnav::server
