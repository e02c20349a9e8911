// Tests for pointing at plane landmarks (paper §4.3 with the §4.2 distance).
#include "semnav/core/labeling/plane_target.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav::labeling {
namespace {

using gesture::AngleErrorStats;
using gesture::PointingDecision;
using gesture::PointingMethod;

constexpr double kDeg = M_PI / 180.0;

gesture::PointingStatsTable Table() {
  gesture::PointingStatsTable t;
  gesture::TargetCategory near;
  near.name = "near";
  near.location = Eigen::Vector3d(0.75, 0.0, 0.75);
  near.stats[0] = {-4 * kDeg, 6 * kDeg, 10 * kDeg, 10 * kDeg};
  near.stats[1] = {10 * kDeg, 7 * kDeg, -6 * kDeg, 8 * kDeg};
  gesture::TargetCategory all;
  all.name = "all";
  all.stats[0] = {-11 * kDeg, 8 * kDeg, 9 * kDeg, 6 * kDeg};
  all.stats[1] = {-2 * kDeg, 10 * kDeg, -5 * kDeg, 6 * kDeg};
  t.categories = {near, all};
  return t;
}

gesture::PointingEstimator Estimator(const gesture::PointingEstimatorOptions& o = {}) {
  auto e = gesture::PointingEstimator::Create(Table(), o);
  EXPECT_TRUE(e.has_value());
  return *e;
}

Eigen::Matrix3d OpticalAxes() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return m;
}

// A user at (2.5, 0) facing -x; the elbow-hand ray from the hand is chosen so that its
// corrected direction (near row) goes through `aim`.
gesture::PointingGesture GestureAiming(const Eigen::Vector3d& aim) {
  gesture::PointingGesture g;
  g.user.origin = {2.5, 0, 0};
  g.user.forward = {-1, 0, 0};
  gesture::PointingRay r;
  r.sensor_axes = OpticalAxes();
  r.origin = {2.1, 0.05, 1.1};
  r.direction = (aim - r.origin).normalized();
  const AngleErrorStats& st = Table().categories[0].stats[0];
  // Fixed point: rotate the raw ray until its corrected direction points at `aim`.
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector3d c = gesture::CorrectedDirection(
        gesture::MakeHandFrame(r, gesture::PointingEstimatorOptions{}.hand_frame), st);
    const Eigen::Vector3d want = (aim - r.origin).normalized();
    r.direction = (Eigen::Quaterniond::FromTwoVectors(c, want) * r.direction).normalized();
  }
  g.elbow_hand = g.head_hand = r;
  return g;
}

// A 1.2 x 0.8 m table top at z = 0.75 centred at (1.6, 0), plane normal up.
slam::Landmark TableTop(int id = 1) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPlane;
  l.plane = {0, 0, 1, -0.75};
  l.hull = {{1.2, -0.6, 0.75}, {2.0, -0.6, 0.75}, {2.0, 0.6, 0.75}, {1.2, 0.6, 0.75}};
  return l;
}

slam::Landmark Wall(int id = 2) {  // x = -1, facing +x, 2 m wide, 0..2.5 m
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPlane;
  l.plane = {1, 0, 0, 1};
  l.hull = {{-1, -1, 0}, {-1, 1, 0}, {-1, 1, 2.5}, {-1, -1, 2.5}};
  return l;
}

TEST(PlaneTargetTest, CorrectedRayInsideTheHull) {
  const auto e = Estimator();
  const Eigen::Vector3d aim(1.6, 0.1, 0.75);
  const auto g = GestureAiming(aim);
  auto s = ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {TableTop()});
  ASSERT_TRUE(s.has_value()) << s.error().message;
  ASSERT_EQ(s->size(), 1u);
  const PlaneTargetScore& t = (*s)[0];
  EXPECT_EQ(t.landmark_id, 1);
  EXPECT_EQ(t.category, "near");
  EXPECT_TRUE(t.hits_plane);
  EXPECT_TRUE(t.inside_hull);
  EXPECT_NEAR((t.intersection - aim).norm(), 0.0, 1e-6);
  EXPECT_NEAR(t.range, (aim - g.elbow_hand.origin).norm(), 1e-6);
  EXPECT_EQ(t.gap, 0.0);
  EXPECT_NEAR(t.d_mah, 0.0, 1e-6);
  // The raw ray hits the table too: uncorrected 0.
  EXPECT_NEAR(t.d_mah_uncorrected, 0.0, 1e-6);
}

TEST(PlaneTargetTest, MissingTheHullScoresItsLeastDistancePoint) {
  // The category is chosen where the RAW ray meets the plane: in the gravity-aligned hand frame
  // that is 0.5-0.8 m from "near" for this aim (the raw elbow-hand ray points ~10 deg above the
  // corrected one), so the radius is widened to keep the near row for the boundary check.
  gesture::PointingEstimatorOptions o;
  o.category_radius = 0.8;
  const auto e = Estimator(o);
  slam::Landmark narrow = TableTop();  // y in [-0.2, 0.2]
  for (auto& v : narrow.hull) v.y() = std::copysign(0.2, v.y());
  const Eigen::Vector3d aim(1.6, 0.35, 0.75);  // 0.15 m beyond the side edge
  const auto g = GestureAiming(aim);
  auto s = ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {narrow});
  ASSERT_TRUE(s.has_value());
  const PlaneTargetScore& t = (*s)[0];
  ASSERT_EQ(t.category, "near");
  EXPECT_TRUE(t.hits_plane);
  EXPECT_FALSE(t.inside_hull);
  EXPECT_NEAR(t.gap, 0.15, 1e-6);
  EXPECT_NEAR(t.nearest_point.y(), 0.2, 1e-9);  // on the boundary
  EXPECT_GT(t.d_mah, 0.5);
  // Brute force over the polygon (2 mm grid): the boundary minimum is the polygon minimum.
  const gesture::HandFrame f = gesture::MakeHandFrame(g.elbow_hand, e.options().hand_frame);
  const AngleErrorStats& st = Table().categories[0].stats[0];
  double best = 1e9;
  for (double x = 1.2; x <= 2.0 + 1e-9; x += 0.002)
    for (double y = -0.2; y <= 0.2 + 1e-9; y += 0.002)
      best = std::min(
          best, gesture::MahalanobisDistance(gesture::TargetAngles(f, {x, y, 0.75}), st, true));
  EXPECT_LE(t.d_mah, best + 1e-9);
  EXPECT_NEAR(t.d_mah, best, 2e-3);
  EXPECT_NEAR(gesture::MahalanobisDistance(gesture::TargetAngles(f, t.nearest_point), st, true),
              t.d_mah, 1e-9);
  // Farther out the statistics switch to the fallback row.
  auto far =
      ScorePlaneTargets(e, GestureAiming({1.6, 0.9, 0.75}), PointingMethod::kElbowHand, {narrow});
  ASSERT_TRUE(far.has_value());
  EXPECT_EQ((*far)[0].category, "all");
  EXPECT_GT((*far)[0].d_mah, t.d_mah);
}

TEST(PlaneTargetTest, RayAwayFromThePlaneDoesNotHitIt) {
  const auto e = Estimator();
  auto g = GestureAiming({1.6, 0.0, 0.75});
  g.elbow_hand.direction = Eigen::Vector3d(-0.6, 0.0, 0.8);  // upward
  auto s = ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {TableTop()});
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE((*s)[0].hits_plane);
  EXPECT_FALSE((*s)[0].inside_hull);
  EXPECT_TRUE(std::isinf((*s)[0].gap));
  EXPECT_GT((*s)[0].d_mah, 2.0);
  EXPECT_TRUE(std::isfinite((*s)[0].d_mah));
}

TEST(PlaneTargetTest, RanksTheTableOverTheWallAndSkipsOtherLandmarks) {
  const auto e = Estimator();
  const auto g = GestureAiming({1.6, 0.1, 0.75});
  slam::Landmark line;
  line.id = 9;
  line.kind = slam::LandmarkKind::kLine;
  slam::Landmark no_hull = TableTop(8);
  no_hull.hull.clear();
  auto r = RankPlaneTargets(e, g, PointingMethod::kElbowHand, {Wall(), line, TableTop(), no_hull});
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->ranked.size(), 2u);
  EXPECT_EQ(r->ranked[0].landmark_id, 1);
  EXPECT_EQ(r->ranked[1].landmark_id, 2);
  EXPECT_EQ(r->ranked[1].category, "all");  // the wall is far from the table category
  EXPECT_EQ(r->decision, PointingDecision::kTarget);
  EXPECT_EQ(r->landmark_id, 1);
  // Pointing at the wall instead.
  const auto w = GestureAiming({-1.0, 0.2, 1.2});
  r = RankPlaneTargets(e, w, PointingMethod::kElbowHand, {TableTop(), Wall()});
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->landmark_id, 2);
  EXPECT_TRUE(r->ranked[0].inside_hull);
}

// Two landmarks of the same table top whose hulls overlap where the ray hits: both score ~0
// (rounding level), a tie -- the user is asked, whatever the rounding errors divide to.
TEST(PlaneTargetTest, TwoHullsContainingTheHitAreAmbiguous) {
  const auto e = Estimator();
  const auto g = GestureAiming({1.6, 0.1, 0.75});
  slam::Landmark wide = TableTop(7);
  wide.hull = {{1.5, -0.6, 0.75}, {4.0, -0.6, 0.75}, {4.0, 0.6, 0.75}, {1.5, 0.6, 0.75}};
  auto r = RankPlaneTargets(e, g, PointingMethod::kElbowHand, {TableTop(), wide});
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->ranked.size(), 2u);
  EXPECT_TRUE(r->ranked[0].inside_hull);
  EXPECT_TRUE(r->ranked[1].inside_hull);
  EXPECT_LT(r->ranked[1].d_mah, 1e-6);
  EXPECT_EQ(r->decision, PointingDecision::kAmbiguous);
  EXPECT_EQ(r->ratio, 1.0);
}

// The floor under the table: the corrected ray meets the table top first, so the floor behind it
// is occluded (without occlusion both score D_mah 0 inside their hulls and the floor could win).
TEST(PlaneTargetTest, TheTableTopOccludesTheFloorUnderIt) {
  const auto e = Estimator();
  const auto g = GestureAiming({1.6, 0.1, 0.75});
  slam::Landmark floor;
  floor.id = 3;
  floor.kind = slam::LandmarkKind::kPlane;
  floor.plane = {0, 0, 1, 0};
  floor.hull = {{-1, -3, 0}, {5, -3, 0}, {5, 3, 0}, {-1, 3, 0}};
  auto r = RankPlaneTargets(e, g, PointingMethod::kElbowHand, {floor, TableTop()});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->ranked.size(), 2u);
  EXPECT_EQ(r->ranked[0].landmark_id, 1);
  EXPECT_TRUE(r->ranked[1].inside_hull);        // the ray does reach the floor's hull...
  EXPECT_TRUE(std::isinf(r->ranked[1].d_mah));  // ...behind the table: occluded
  EXPECT_EQ(r->decision, PointingDecision::kTarget);
  EXPECT_EQ(r->landmark_id, 1);
  // Aiming at the floor beside the table, the floor is the first surface met and is chosen.
  const auto past = GestureAiming({1.6, 2.0, 0.0});
  r = RankPlaneTargets(e, past, PointingMethod::kElbowHand, {floor, TableTop()});
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->landmark_id, 3);
  // Zero margin is allowed, a negative one is not.
  PlaneTargetOptions o;
  o.occlusion_margin = -0.1;
  EXPECT_FALSE(o.Validate().has_value());
}

TEST(PlaneTargetTest, BadInputsAreErrors) {
  const auto e = Estimator();
  const auto g = GestureAiming({1.6, 0.1, 0.75});
  slam::Landmark bad = TableTop();
  bad.hull[1].x() = NAN;
  EXPECT_FALSE(ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {bad}).has_value());
  bad = TableTop();
  bad.plane = {0, 0, 0, 1};
  EXPECT_FALSE(ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {bad}).has_value());
  PlaneTargetOptions o;
  o.boundary_step = 0;
  EXPECT_FALSE(ScorePlaneTargets(e, g, PointingMethod::kElbowHand, {TableTop()}, o).has_value());
  auto r = RankPlaneTargets(e, g, PointingMethod::kElbowHand, {});
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->decision, PointingDecision::kNone);
  EXPECT_EQ(r->landmark_id, -1);
}

}  // namespace
}  // namespace semnav::labeling
