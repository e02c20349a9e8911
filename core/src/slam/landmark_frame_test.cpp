#include "semnav/core/slam/landmark_frame.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav::slam {
namespace {

TEST(LandmarkFrame, PlanesLinesAndPointsMoveWithTheFrame) {
  const Pose2 a_from_b{2.0, -1.0, 0.5};
  // A vertical plane x = 3 in B (normal +x), its hull on it.
  Landmark plane;
  plane.kind = LandmarkKind::kPlane;
  plane.plane << 1, 0, 0, -3;
  plane.hull = {{3, 0, 0}, {3, 1, 0}, {3, 1, 1}};
  plane.covariance_diag = Eigen::Vector4d(1e-4, 4e-4, 1e-4, 1e-3);
  const Landmark moved = TransformLandmark(a_from_b, plane);
  for (const auto& p : moved.hull)
    EXPECT_NEAR(moved.plane.head<3>().dot(p) + moved.plane[3], 0.0, 1e-12);
  EXPECT_NEAR(moved.plane.head<3>().norm(), 1.0, 1e-12);
  const Eigen::Vector2d h0 = TransformPoint(a_from_b, {3, 0});
  EXPECT_NEAR(moved.hull[0].x(), h0.x(), 1e-12);
  EXPECT_NEAR(moved.hull[0].y(), h0.y(), 1e-12);
  // Variances: a rotation keeps their sum.
  EXPECT_NEAR(moved.covariance_diag[0] + moved.covariance_diag[1], 5e-4, 1e-15);
  EXPECT_EQ(moved.covariance_diag[3], 1e-3);

  // A line y = 2 (alpha = pi/2, r = 2) from (0, 2) to (4, 2).
  Landmark line;
  line.kind = LandmarkKind::kLine;
  line.line_from = {0, 2};
  line.line_to = {4, 2};
  line.line_alpha = M_PI / 2;
  line.line_range = 2;
  const Landmark l = TransformLandmark(a_from_b, line);
  for (const Eigen::Vector2d& p : {l.line_from, l.line_to})
    EXPECT_NEAR(p.x() * std::cos(l.line_alpha) + p.y() * std::sin(l.line_alpha), l.line_range,
                1e-12);
  EXPECT_GE(l.line_range, 0.0);

  // There and back again.
  Landmark sign;
  sign.kind = LandmarkKind::kDoorSign;
  sign.point = {1, 2, 1.5};
  const Landmark back = TransformLandmark(Inverse(a_from_b), TransformLandmark(a_from_b, sign));
  EXPECT_NEAR((back.point - sign.point).norm(), 0.0, 1e-12);
  const Landmark round = TransformLandmark(Inverse(a_from_b), moved);
  EXPECT_NEAR((round.plane - plane.plane).norm(), 0.0, 1e-12);
}

TEST(LandmarkFrame, ObjectModelsBoxStaysAroundTheMovedCorners) {
  semantic_map::ObjectModel m;
  m.centroid = {1, 1, 0.8};
  m.min = {0.9, 0.9, 0.75};
  m.max = {1.1, 1.2, 0.9};
  const Pose2 t{0.0, 0.0, M_PI / 2};
  const auto out = TransformObjectModel(t, m);
  EXPECT_NEAR(out.centroid.x(), -1.0, 1e-12);
  EXPECT_NEAR(out.centroid.y(), 1.0, 1e-12);
  EXPECT_NEAR(out.min.x(), -1.2, 1e-12);
  EXPECT_NEAR(out.max.x(), -0.9, 1e-12);
  EXPECT_NEAR(out.min.y(), 0.9, 1e-12);
  EXPECT_NEAR(out.max.y(), 1.1, 1e-12);
  EXPECT_EQ(out.min.z(), 0.75);
  EXPECT_EQ(out.max.z(), 0.9);
}

}  // namespace
}  // namespace semnav::slam
