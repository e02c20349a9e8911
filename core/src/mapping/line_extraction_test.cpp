#include "semnav/core/mapping/line_extraction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace semnav::mapping {
namespace {

struct Seg {
  Eigen::Vector2d a, b;
};

// Ray-casts segments (map == base frame, sensor at `mount`) into a 270 deg, 0.25 deg scan.
LaserScan Cast(const std::vector<Seg>& segs, const Pose2& mount, double sigma, std::uint64_t seed) {
  LaserScan s;
  s.mount = mount;
  s.angle_min = -2.35619449;
  s.angle_increment = 0.00436332313;
  s.range_min = 0.1;
  s.range_max = 30.0;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sigma > 0 ? sigma : 1);
  for (int i = 0; i < 1081; ++i) {
    const double a = mount.theta + s.BeamAngle(i);
    const Eigen::Vector2d o(mount.x, mount.y), d(std::cos(a), std::sin(a));
    double best = std::numeric_limits<double>::infinity();
    for (const auto& sg : segs) {
      const Eigen::Vector2d e = sg.b - sg.a;
      const double den = d.x() * (-e.y()) - d.y() * (-e.x());
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d w = sg.a - o;
      const double t = (w.x() * (-e.y()) - w.y() * (-e.x())) / den;
      const double u = (d.x() * w.y() - d.y() * w.x()) / den;
      if (t > 0 && u >= 0 && u <= 1) best = std::min(best, t);
    }
    if (std::isfinite(best) && sigma > 0) best += g(rng);
    s.ranges.push_back(best > s.range_max ? std::numeric_limits<float>::infinity()
                                          : static_cast<float>(best));
  }
  return s;
}

const LineMeasurement* FindLine(const std::vector<LineMeasurement>& lines, double alpha, double r,
                                double tol_a = 0.02, double tol_r = 0.03) {
  for (const auto& l : lines)
    if (std::abs(std::remainder(l.alpha - alpha, 2 * M_PI)) < tol_a && std::abs(l.range - r) < tol_r)
      return &l;
  return nullptr;
}

TEST(ExtractLines, CorridorWallsWithDoorGapSplitIntoSegments) {
  // Corridor: wall y = 1.2 with a 1 m door gap at x in [2, 3]; wall y = -1.2; end wall x = 6.
  const std::vector<Seg> segs = {{{-5, 1.2}, {2, 1.2}},   {{3, 1.2}, {6, 1.2}},
                                 {{-5, -1.2}, {6, -1.2}}, {{6, -1.2}, {6, 1.2}},
                                 {{2.5, 3.0}, {2.7, 3.0}}};  // a short stub seen through the door
  const LaserScan scan = Cast(segs, {0, 0, 0}, 0.01, 1);
  const auto lines = ExtractLines(scan, LineExtractionOptions{}, 42);
  ASSERT_GE(lines.size(), 4u);
  int left_wall = 0;
  for (const auto& l : lines) {
    if (std::abs(std::remainder(l.alpha - M_PI / 2, 2 * M_PI)) < 0.02 && std::abs(l.range - 1.2) < 0.03) {
      ++left_wall;
      // Neither segment crosses the door gap.
      const double lo = std::min(l.from.x(), l.to.x()), hi = std::max(l.from.x(), l.to.x());
      EXPECT_TRUE(hi <= 2.05 || lo >= 2.95) << lo << " " << hi;
    }
    EXPECT_GE((l.to - l.from).norm(), 0.5);
    EXPECT_GE(l.range, 0.0);
    EXPECT_GT(l.covariance(0, 0), 0.0);
    EXPECT_GT(l.covariance.determinant(), 0.0);
  }
  EXPECT_EQ(left_wall, 2);
  const auto* right = FindLine(lines, -M_PI / 2, 1.2);
  const auto* end = FindLine(lines, 0.0, 6.0);
  ASSERT_NE(right, nullptr);
  ASSERT_NE(end, nullptr);
  EXPECT_NEAR(end->range, 6.0, 0.01);
  EXPECT_NEAR(std::abs(end->from.y() - end->to.y()), 2.4, 0.1);
  // The 0.2 m stub is below min_length: never a measurement.
  EXPECT_EQ(FindLine(lines, M_PI / 2, 3.0), nullptr);
  // Deterministic for a seed.
  const auto again = ExtractLines(scan, LineExtractionOptions{}, 42);
  ASSERT_EQ(again.size(), lines.size());
  for (size_t i = 0; i < lines.size(); ++i) EXPECT_EQ(again[i].alpha, lines[i].alpha);
}

TEST(ExtractLines, MountIsApplied) {
  // The sensor sits 0.2 m ahead of the base, turned 90 deg left: the wall x = 3 (base frame).
  const Pose2 mount{0.2, 0.0, M_PI / 2};
  const LaserScan scan = Cast({{{3, -4}, {3, 4}}}, mount, 0.0, 1);
  const auto lines = ExtractLines(scan, LineExtractionOptions{}, 3);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NEAR(lines[0].range, 3.0, 1e-6);
  EXPECT_NEAR(std::remainder(lines[0].alpha, 2 * M_PI), 0.0, 1e-6);
  EXPECT_NEAR(lines[0].from.x(), 3.0, 1e-6);
}

TEST(ExtractLines, EmptyNanAndInvalidOptions) {
  LaserScan scan;
  EXPECT_TRUE(ExtractLines(scan, LineExtractionOptions{}, 1).empty());
  scan = Cast({{{3, -4}, {3, 4}}}, {0, 0, 0}, 0.0, 1);
  for (size_t i = 0; i < scan.ranges.size(); i += 2) scan.ranges[i] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(ExtractLines(scan, LineExtractionOptions{}, 1).size(), 1u);
  for (auto& r : scan.ranges) r = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(ExtractLines(scan, LineExtractionOptions{}, 1).empty());
  LineExtractionOptions bad;
  bad.max_gap = 0;
  EXPECT_FALSE(bad.Validate().has_value());
  EXPECT_TRUE(ExtractLines(Cast({{{3, -4}, {3, 4}}}, {0, 0, 0}, 0.0, 1), bad, 1).empty());
}

TEST(FitLine, CovarianceShrinksWithLength) {
  std::vector<Eigen::Vector2d> a, b;
  for (int i = 0; i < 50; ++i) {
    a.emplace_back(2.0, -0.5 + 0.02 * i);
    b.emplace_back(2.0, -2.5 + 0.1 * i);
  }
  LineMeasurement la, lb;
  ASSERT_TRUE(FitLine(a, 0.01, &la));
  ASSERT_TRUE(FitLine(b, 0.01, &lb));
  EXPECT_NEAR(la.range, 2.0, 1e-9);
  EXPECT_NEAR(la.covariance(0, 0) / lb.covariance(0, 0), 25.0, 0.5);
  EXPECT_FALSE(FitLine({{1, 1}}, 0.01, &la));
}

}  // namespace
}  // namespace semnav::mapping
