// Tests for scan points and the bucketed nearest-point search.
#include "semnav/core/scan_points.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace semnav {
namespace {

TEST(ScanPoints, ValidReturnsOnlyInTheMapFrame) {
  LaserScan s;
  s.angle_min = -M_PI / 2;
  s.angle_increment = M_PI / 2;
  s.range_min = 0.1;
  s.range_max = 10.0;
  s.ranges = {1.0f, 2.0f, std::numeric_limits<float>::infinity(), 0.05f};
  s.mount = Pose2{0.1, 0.0, 0.0};
  std::vector<Eigen::Vector2d> out;
  AppendScanPoints(s, Pose2{1.0, 1.0, M_PI / 2}, &out);
  ASSERT_EQ(out.size(), 2u);
  // Sensor at (1, 1.1) facing +y: the -90 deg beam points along +x, the 0 deg beam along +y.
  EXPECT_NEAR((out[0] - Eigen::Vector2d(2.0, 1.1)).norm(), 0.0, 1e-6);
  EXPECT_NEAR((out[1] - Eigen::Vector2d(1.0, 3.1)).norm(), 0.0, 1e-6);
}

TEST(PointBuckets, NearestMatchesBruteForceWithinReach) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 300; ++i) pts.push_back({u(rng), u(rng)});
  pts.push_back({std::nan(""), 0.0});  // dropped
  pts.push_back({5.0, 5.0});           // outside the grid: dropped
  PointBuckets b;
  b.Build(pts, {-1.0, -1.0}, 0.05, 40);
  EXPECT_FALSE(b.empty());
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector2d q(0.9 * u(rng), 0.9 * u(rng));
    double brute = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 300; ++i) brute = std::min(brute, (pts[i] - q).squaredNorm());
    const double got = b.NearestSquared(q, 8);
    // Exact whenever the nearest point lies within the searched cells (0.4 m at least).
    if (brute < 0.4 * 0.4) {
      EXPECT_DOUBLE_EQ(got, brute) << q.transpose();
    }
    EXPECT_GE(got, brute);
  }
  EXPECT_TRUE(std::isinf(b.NearestSquared({3.0, 0.0}, 8)));  // outside the grid
  PointBuckets none;
  none.Build({}, {0, 0}, 0.05, 10);
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(none.Occupied(0));
  EXPECT_TRUE(std::isinf(none.NearestSquared({0.2, 0.2}, 3)));
}

}  // namespace
}  // namespace semnav
