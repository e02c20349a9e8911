#include "semnav/core/localization/scan_agreement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

namespace semnav::localization {
namespace {

// A 12 m x 8 m room at 0.05 m per cell: outer walls, a 1 m pillar, a 3 m wall stub and a table
// footprint, so no shift or turn of the pose maps the walls onto themselves.
OccupancyGrid Room() {
  OccupancyGrid g;
  g.resolution = 0.05;
  g.origin = {-1.0, -1.0};
  g.width = 280;   // 14 m
  g.height = 200;  // 10 m
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, OccupancyGrid::kUnknown);
  const auto fill = [&](double x0, double y0, double x1, double y1, std::int8_t v) {
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const Eigen::Vector2d p = g.CellCenter(c, r);
        if (p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1)
          g.cells[static_cast<std::size_t>(r) * g.width + c] = v;
      }
  };
  fill(0.0, 0.0, 12.0, 8.0, OccupancyGrid::kOccupied);  // walls ...
  fill(0.1, 0.1, 11.9, 7.9, OccupancyGrid::kFree);      // ... 0.1 m thick
  fill(3.0, 5.0, 4.0, 6.0, OccupancyGrid::kOccupied);   // pillar
  fill(7.0, 0.1, 7.2, 3.1, OccupancyGrid::kOccupied);   // wall stub from the south wall
  fill(9.0, 5.5, 10.5, 6.3, OccupancyGrid::kOccupied);  // table footprint
  return g;
}

// A 360-beam, 270 degree scan ray-cast in `g` from `truth` (base = sensor), 10 m range.
LaserScan CastScan(const OccupancyGrid& g, const Pose2& truth) {
  LaserScan s;
  s.angle_min = -0.75 * M_PI;
  s.angle_increment = 1.5 * M_PI / 359;
  s.range_min = 0.05;
  s.range_max = 10.0;
  for (int i = 0; i < 360; ++i) {
    const double a = truth.theta + s.BeamAngle(i);
    float range = std::numeric_limits<float>::infinity();
    for (double r = 0.0; r < s.range_max; r += 0.01) {
      const Eigen::Vector2i c = g.CellOf({truth.x + r * std::cos(a), truth.y + r * std::sin(a)});
      if (!g.InBounds(c.x(), c.y())) break;
      if (g.At(c.x(), c.y()) >= 65) {
        range = static_cast<float>(r);
        break;
      }
    }
    s.ranges.push_back(range);
  }
  return s;
}

double Fraction(const ScanScore& s) { return static_cast<double>(s.agreeing) / s.beams; }

TEST(ScanAgreement, OptionsAreValidated) {
  EXPECT_TRUE(ScanAgreementOptions{}.Validate());
  ScanAgreementOptions o;
  o.tolerance = 0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.min_valid_scans = o.window + 1;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.disagree_below = o.agree_above + 0.1;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.occupied_threshold = 0;
  EXPECT_FALSE(o.Validate());
  EXPECT_FALSE(ScanAgreement::Create(OccupancyGrid{}).has_value());
}

TEST(ScanAgreement, DistanceFieldIsTheExactDistanceToTheNearestOccupiedCell) {
  const OccupancyGrid g = Room();
  const std::vector<float> d = OccupiedDistanceField(g, 65);
  for (int r = 0; r < g.height; r += 7)
    for (int c = 0; c < g.width; c += 11) {
      double best = std::numeric_limits<double>::infinity();
      for (int rr = 0; rr < g.height; ++rr)
        for (int cc = 0; cc < g.width; ++cc)
          if (g.At(cc, rr) >= 65) best = std::min(best, std::hypot(cc - c, rr - r) * g.resolution);
      ASSERT_NEAR(d[static_cast<std::size_t>(r) * g.width + c], best, 1e-4) << c << "," << r;
    }
}

TEST(ScanAgreement, ScanAtTheTruePoseAgreesAndOneMetreOrAFifthOfARadianOffDoesNot) {
  const OccupancyGrid g = Room();
  const Pose2 truth{5.0, 3.0, 0.4};
  const LaserScan scan = CastScan(g, truth);
  auto agreement = ScanAgreement::Create(g);
  ASSERT_TRUE(agreement.has_value());
  const ScanScore at_truth = agreement->Score(scan, truth);
  EXPECT_GE(at_truth.beams, 300u);
  EXPECT_GT(Fraction(at_truth), 0.97);
  const Pose2 wrong[] = {
      {6.0, 3.0, 0.4}, {5.0, 4.0, 0.4}, {5.7, 3.7, 0.4}, {5.0, 3.0, 0.7}, {5.0, 3.0, 0.1}};
  for (const Pose2& belief : wrong) {
    const ScanScore s = agreement->Score(scan, belief);
    std::printf("belief (%.1f, %.1f, %.2f): %zu of %zu agree\n", belief.x, belief.y, belief.theta,
                s.agreeing, s.beams);
    EXPECT_LT(Fraction(s), 0.7) << belief.x << " " << belief.y << " " << belief.theta;
    auto a = *ScanAgreement::Create(g);
    for (int k = 0; k < 10; ++k) a.Add(scan, belief);
    EXPECT_EQ(a.state(), AgreementState::kDisagreeing) << a.reason();
  }
  for (int k = 0; k < 10; ++k) agreement->Add(scan, truth);
  EXPECT_EQ(agreement->state(), AgreementState::kAgreeing) << agreement->reason();
  EXPECT_GT(agreement->fraction(), 0.97);
}

// A localized robot keeps a small pose error: within the tolerance its scans still agree.
TEST(ScanAgreement, ASmallPoseErrorStillAgrees) {
  const OccupancyGrid g = Room();
  const Pose2 truth{5.0, 3.0, 0.4};
  const LaserScan scan = CastScan(g, truth);
  const Pose2 close[] = {{5.1, 3.0, 0.4}, {5.0, 2.9, 0.4}, {5.0, 3.0, 0.43}, {5.07, 3.07, 0.38}};
  for (const Pose2& belief : close) {
    auto a = *ScanAgreement::Create(g);
    std::printf("belief (%.2f, %.2f, %.2f): %.0f%% agree\n", belief.x, belief.y, belief.theta,
                100.0 * Fraction(a.Score(scan, belief)));
    for (int k = 0; k < 10; ++k) a.Add(scan, belief);
    EXPECT_EQ(a.state(), AgreementState::kAgreeing) << a.reason();
  }
}

TEST(ScanAgreement, UnknownWithoutEnoughBeamsOnTheMap) {
  const OccupancyGrid g = Room();
  LaserScan empty = CastScan(g, {5.0, 3.0, 0.0});
  for (auto& r : empty.ranges) r = std::numeric_limits<float>::infinity();  // no returns
  auto a = *ScanAgreement::Create(g);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(a.Add(empty, {5.0, 3.0, 0.0}), AgreementState::kUnknown);
  EXPECT_NE(a.reason().find("0 of the last 10 scans"), std::string::npos) << a.reason();
  // A believed pose far off the map: every end point off the grid.
  const LaserScan scan = CastScan(g, {5.0, 3.0, 0.0});
  auto b = *ScanAgreement::Create(g);
  for (int k = 0; k < 10; ++k)
    EXPECT_EQ(b.Add(scan, {100.0, 100.0, 0.0}), AgreementState::kUnknown);
}

TEST(ScanAgreement, HysteresisAndReset) {
  const OccupancyGrid g = Room();
  const Pose2 truth{5.0, 3.0, 0.4};
  const LaserScan scan = CastScan(g, truth);
  // Half of the beams see a person the map does not have: a return 1 m short of the wall.
  LaserScan crowded = scan;
  for (std::size_t i = 0; i < crowded.ranges.size(); i += 3) crowded.ranges[i] -= 1.0f;
  auto a = *ScanAgreement::Create(g);
  const double crowded_fraction = Fraction(a.Score(crowded, truth));
  ASSERT_GT(crowded_fraction, 0.6);  // between the thresholds
  ASSERT_LT(crowded_fraction, 0.8);
  // Not agreeing yet: the middle band is not enough to start agreeing ...
  for (int k = 0; k < 10; ++k) a.Add(crowded, truth);
  EXPECT_EQ(a.state(), AgreementState::kDisagreeing);
  // ... but once agreeing, it is enough to stay so.
  for (int k = 0; k < 10; ++k) a.Add(scan, truth);
  ASSERT_EQ(a.state(), AgreementState::kAgreeing);
  for (int k = 0; k < 10; ++k) a.Add(crowded, truth);
  EXPECT_EQ(a.state(), AgreementState::kAgreeing);
  a.Reset();
  EXPECT_EQ(a.state(), AgreementState::kUnknown);
  EXPECT_EQ(a.fraction(), 0.0);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(a.Add(scan, truth), AgreementState::kUnknown);  // 4 < 5
  EXPECT_EQ(a.Add(scan, truth), AgreementState::kAgreeing);
}

}  // namespace
}  // namespace semnav::localization
