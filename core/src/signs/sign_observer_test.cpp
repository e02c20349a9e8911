// Door-sign measurements (paper 3.2): range from the depth at the sign, or from the nearest laser
// beam when the depth is missing.
#include "semnav/core/signs/sign_observer.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

namespace semnav::signs {
namespace {

// A 640x480 frame looking at a wall 2 m ahead (optical z), the camera 1.3 m up on the base
// looking along the base's +x.
RgbdFrame WallFrame(bool depth) {
  RgbdFrame f;
  f.stamp = 4.5;
  f.intrinsics = {640, 480, 577.0, 577.0, 319.5, 239.5};
  Eigen::Matrix3d optical_to_base;
  optical_to_base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  f.camera_in_base.linear() = optical_to_base;
  f.camera_in_base.translation() = Eigen::Vector3d(0, 0, 1.3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  f.points.assign(640 * 480, Eigen::Vector3f(nan, nan, nan));
  f.gray.assign(640 * 480, 128);
  if (depth)
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u)
        f.points[v * 640 + u] =
            Eigen::Vector3f((u - 319.5f) / 577.f * 2.f, (v - 239.5f) / 577.f * 2.f, 2.f);
  return f;
}

// The search gate on a wall 2 m ahead, the camera 1.3 m up (fy 577 px): a 0.15 m plate there is
// 43 px tall; a box of that height at door-sign height is searched, one 4x as tall (a 0.6 m
// "plate") or one on the floor band is not, and without depth everything is.
TEST(SignSearchGate, SearchesPlatesOfSignSizeAtSignHeightOnly) {
  const SignSearchGateOptions o;
  auto gate = MakeSignSearchGate(WallFrame(true), o);
  ASSERT_TRUE(gate);
  // Row v is at height 1.3 - (v - 239.5) / 577 * 2 m on the wall.
  const auto row_at = [](double height) {
    return static_cast<int>(239.5 + (1.3 - height) * 577 / 2);
  };
  EXPECT_TRUE(gate({300, row_at(1.5) - 22, 72, 43}));     // 0.15 m plate at 1.5 m
  EXPECT_FALSE(gate({300, row_at(1.5) - 86, 288, 173}));  // 0.6 m tall
  EXPECT_FALSE(gate({300, row_at(1.5) - 6, 20, 12}));     // 4 cm tall
  EXPECT_FALSE(gate({300, row_at(0.45) - 22, 72, 43}));   // 0.45 m above the floor
  SignSearchGateOptions off;
  off.enabled = false;
  EXPECT_FALSE(MakeSignSearchGate(WallFrame(true), off));  // no filter: everything searched
  auto blind = MakeSignSearchGate(WallFrame(false), o);
  ASSERT_TRUE(blind);
  EXPECT_TRUE(blind({300, row_at(0.45) - 86, 288, 173}));  // no depth, no gate
  SignSearchGateOptions bad;
  bad.min_plate_height = 0.5;
  EXPECT_FALSE(bad.Validate());
}

TEST(SignMeasurement, RangeFromTheDepthAtTheSign) {
  const RgbdFrame f = WallFrame(true);
  const SignDetection det{{400, 100, 70, 42}, 1.5};
  auto m = MeasureSign(f, det, nullptr, {});
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_FALSE(m->range_from_laser);
  EXPECT_NEAR(m->centroid.x(), 434.5, 1e-9);
  EXPECT_NEAR(m->centroid.y(), 120.5, 1e-9);
  EXPECT_NEAR(m->point_camera.z(), 2.0, 1e-6);
  EXPECT_NEAR(m->point_camera.x(), (434.5 - 319.5) / 577.0 * 2.0, 1e-6);
  EXPECT_EQ(m->stamp, 4.5);
  // Depth floor 1 cm along the ray, 3 px across at 2 m (~1 cm): about a centimetre each way.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m->covariance);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(std::sqrt(es.eigenvalues().maxCoeff()), 0.02);
  const auto o = m->ToObservation();
  EXPECT_EQ(o.point_camera, m->point_camera);
  EXPECT_TRUE(o.camera_in_base.isApprox(f.camera_in_base));
}

TEST(SignMeasurement, FallsBackToTheNearestLaserBeamWithoutDepth) {
  const RgbdFrame f = WallFrame(false);
  const SignDetection det{{285, 100, 70, 42}, 1.0};  // centred horizontally: bearing 0
  EXPECT_EQ(MeasureSign(f, det, nullptr, {}).error().code, ErrorCode::kNotFound);
  // The laser sees the wall 2 m ahead at ankle height.
  LaserScan scan;
  scan.angle_min = -1.0;
  scan.angle_increment = 0.01;
  scan.range_min = 0.1;
  scan.range_max = 30;
  for (int i = 0; i <= 200; ++i)
    scan.ranges.push_back(static_cast<float>(2.0 / std::cos(scan.BeamAngle(i))));
  auto m = MeasureSign(f, det, &scan, {});
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_TRUE(m->range_from_laser);
  EXPECT_NEAR(m->point_camera.z(), 2.0, 0.02);
  // Larger range uncertainty than with depth.
  EXPECT_GT(m->covariance.trace(),
            MeasureSign(WallFrame(true), det, nullptr, {})->covariance.trace());
  // A scan seeing nothing near the sign's bearing gives no range.
  for (auto& r : scan.ranges) r = std::numeric_limits<float>::infinity();
  EXPECT_EQ(MeasureSign(f, det, &scan, {}).error().code, ErrorCode::kNotFound);
}

TEST(SignMeasurement, BadInputsAreRejected) {
  RgbdFrame f = WallFrame(true);
  EXPECT_EQ(MeasureSign(f, {{700, 100, 10, 10}, 1}, nullptr, {}).error().code,
            ErrorCode::kInvalidArgument);
  SignMeasurementOptions o;
  o.inner_fraction = 0;
  EXPECT_EQ(MeasureSign(f, {{100, 100, 10, 10}, 1}, nullptr, o).error().code,
            ErrorCode::kInvalidArgument);
  f.intrinsics.fx = 0;
  EXPECT_EQ(MeasureSign(f, {{100, 100, 10, 10}, 1}, nullptr, {}).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_FALSE(SignObserver::Create("/nonexistent/model.yml").has_value());
}

}  // namespace
}  // namespace semnav::signs
