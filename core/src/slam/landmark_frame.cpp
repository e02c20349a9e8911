#include "semnav/core/slam/landmark_frame.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace semnav::slam {

namespace {

Eigen::Vector3d Move(const Pose2& t, const Eigen::Vector3d& p) {
  const Eigen::Vector2d xy = TransformPoint(t, p.head<2>());
  return {xy.x(), xy.y(), p.z()};
}

// The diagonal variances (i, i + 1) of an x / y pair rotated by theta.
void RotateVariances(double theta, Eigen::VectorXd* diag, int i) {
  if (diag->size() < i + 2) return;
  const double c = std::cos(theta), s = std::sin(theta);
  const double vx = (*diag)[i], vy = (*diag)[i + 1];
  (*diag)[i] = c * c * vx + s * s * vy;
  (*diag)[i + 1] = s * s * vx + c * c * vy;
}

}  // namespace

semantic_map::ObjectModel TransformObjectModel(const Pose2& a_from_b,
                                               const semantic_map::ObjectModel& model) {
  semantic_map::ObjectModel out = model;
  out.centroid = Move(a_from_b, model.centroid);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d corner((k & 1) ? model.max.x() : model.min.x(),
                                 (k & 2) ? model.max.y() : model.min.y(), model.min.z());
    const Eigen::Vector3d moved = Move(a_from_b, corner);
    lo = lo.cwiseMin(moved);
    hi = hi.cwiseMax(moved);
  }
  out.min = {lo.x(), lo.y(), model.min.z()};
  out.max = {hi.x(), hi.y(), model.max.z()};
  return out;
}

Landmark TransformLandmark(const Pose2& a_from_b, const Landmark& landmark) {
  Landmark out = landmark;
  const double c = std::cos(a_from_b.theta), s = std::sin(a_from_b.theta);
  const Eigen::Vector3d t(a_from_b.x, a_from_b.y, 0.0);
  // Plane n . x + d = 0: n' = R n, d' = d - n' . t.
  const Eigen::Vector3d n = landmark.plane.head<3>();
  const Eigen::Vector3d n2(c * n.x() - s * n.y(), s * n.x() + c * n.y(), n.z());
  out.plane << n2, landmark.plane[3] - n2.dot(t);
  for (auto& p : out.hull) p = Move(a_from_b, p);
  out.line_from = TransformPoint(a_from_b, landmark.line_from);
  out.line_to = TransformPoint(a_from_b, landmark.line_to);
  // Line x cos(alpha) + y sin(alpha) = r: alpha' = alpha + theta, r' = r + (cos, sin)(alpha') . t.
  out.line_alpha = WrapAngle(landmark.line_alpha + a_from_b.theta);
  out.line_range =
      landmark.line_range + std::cos(out.line_alpha) * t.x() + std::sin(out.line_alpha) * t.y();
  if (out.line_range < 0) {  // keep r >= 0, as the SLAM's lines
    out.line_range = -out.line_range;
    out.line_alpha = WrapAngle(out.line_alpha + M_PI);
  }
  out.point = Move(a_from_b, landmark.point);
  if (landmark.kind == LandmarkKind::kPlane || landmark.kind == LandmarkKind::kPoint ||
      landmark.kind == LandmarkKind::kDoorSign || landmark.kind == LandmarkKind::kObject)
    RotateVariances(a_from_b.theta, &out.covariance_diag, 0);
  if (landmark.object)
    out.object = std::make_shared<const semantic_map::ObjectModel>(
        TransformObjectModel(a_from_b, *landmark.object));
  return out;
}

}  // namespace semnav::slam
