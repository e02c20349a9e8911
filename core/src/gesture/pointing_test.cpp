// Tests for the pointing detector and target estimator (paper §4.2, Table 2).
#include "semnav/core/gesture/pointing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace semnav::gesture {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Camera optical frame in the base frame, looking along base +x (x right = base -y, y down).
Eigen::Matrix3d OpticalAxes() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return m;
}

Eigen::Isometry3d CameraInBase(double height = 1.3) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = OpticalAxes();
  t.translation() = Eigen::Vector3d(0, 0, height);
  return t;
}

PointingStatsTable TwoCategoryTable() {
  PointingStatsTable t;
  TargetCategory near;
  near.name = "near";
  near.location = Eigen::Vector3d(0.75, 0.0, 0.75);
  near.stats[0] = {-4 * kDeg, 6 * kDeg, 10 * kDeg, 10 * kDeg};
  near.stats[1] = {10 * kDeg, 7 * kDeg, -6 * kDeg, 8 * kDeg};
  TargetCategory all;
  all.name = "all";
  all.stats[0] = {-11 * kDeg, 8 * kDeg, 9 * kDeg, 6 * kDeg};
  all.stats[1] = {-2 * kDeg, 10 * kDeg, -5 * kDeg, 6 * kDeg};
  t.categories = {near, all};
  return t;
}

PointingEstimator MustEstimator(PointingStatsTable t, PointingEstimatorOptions o = {}) {
  auto e = PointingEstimator::Create(std::move(t), o);
  EXPECT_TRUE(e.has_value()) << e.error().message;
  return *e;
}

// A point at angles (theta, psi) and distance r (along hand z) seen from the ray's hand frame.
Eigen::Vector3d PointAtAngles(const HandFrame& f, double theta, double psi, double r = 1.0) {
  return f.origin + f.axes * (r * Eigen::Vector3d(std::tan(theta), std::tan(psi), 1.0));
}

TEST(HandFrameTest, ZAlongTheRayByTheMinimalRotationFromTheSensorZ) {
  PointingRay ray;
  ray.origin = {0.3, -0.2, 1.0};
  ray.direction = Eigen::Vector3d(0.2, -0.5, 0.6).normalized();
  ray.sensor_axes = OpticalAxes();
  const HandFrame f = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  EXPECT_NEAR((f.axes.col(2) - ray.direction).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.axes.transpose() * f.axes - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(f.axes.determinant(), 1.0, 1e-12);
  // Angle-axis: the rotation R = axes * sensor^T fixes z_s x d and turns by acos(z_s . d).
  const Eigen::Matrix3d r = f.axes * ray.sensor_axes.transpose();
  const Eigen::Vector3d zs = ray.sensor_axes.col(2);
  const Eigen::Vector3d axis = zs.cross(ray.direction).normalized();
  EXPECT_NEAR((r * axis - axis).norm(), 0.0, 1e-12);
  const Eigen::AngleAxisd aa(r);
  EXPECT_NEAR(aa.angle(), std::acos(zs.dot(ray.direction)), 1e-9);
  // Origin at the hand.
  EXPECT_NEAR(f.ToHand(ray.origin).norm(), 0.0, 1e-15);
}

TEST(HandFrameTest, RayAlongTheSensorZIsTheSensorFrameAndAntiParallelTurnsAboutX) {
  PointingRay ray;
  ray.sensor_axes = OpticalAxes();
  ray.direction = OpticalAxes().col(2);
  EXPECT_NEAR((MakeHandFrame(ray, HandFrameReference::kSensorZ).axes - OpticalAxes()).norm(), 0.0,
              1e-12);
  ray.direction = -OpticalAxes().col(2);
  const HandFrame f = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  EXPECT_NEAR((f.axes.col(0) - OpticalAxes().col(0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.axes.col(1) + OpticalAxes().col(1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.axes.col(2) - ray.direction).norm(), 0.0, 1e-12);
}

// The paper's frame twists about a ray that leaves the sensor's vertical plane; the gravity
// ablation stays horizontal/vertical. In the vertical plane both agree.
TEST(HandFrameTest, PaperFrameTwistsForSidewaysRaysGravityFrameDoesNot) {
  PointingRay ray;
  ray.sensor_axes = NiteAxes(OpticalAxes());
  ray.origin = {2.0, 0.0, 1.2};
  ray.direction = Eigen::Vector3d(-0.7, 0.0, -0.7).normalized();
  const HandFrame p0 = MakeHandFrame(ray, HandFrameReference::kSensorZ),
                  g0 = MakeHandFrame(ray, HandFrameReference::kGravity);
  EXPECT_NEAR((p0.axes - g0.axes).norm(), 0.0, 1e-12);
  ray.direction = Eigen::Vector3d(-0.8, 0.25, -0.55).normalized();  // ~17 deg sideways
  const HandFrame p = MakeHandFrame(ray, HandFrameReference::kSensorZ),
                  g = MakeHandFrame(ray, HandFrameReference::kGravity);
  EXPECT_NEAR(g.axes.col(0).z(), 0.0, 1e-12);  // horizontal
  EXPECT_NEAR((g.axes.col(2) - ray.direction).norm(), 0.0, 1e-12);
  EXPECT_NEAR(g.axes.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((p.axes.col(2) - g.axes.col(2)).norm(), 0.0, 1e-12);
  const double twist = std::acos(std::clamp(p.axes.col(0).dot(g.axes.col(0)), -1.0, 1.0));
  EXPECT_GT(twist, 25 * kDeg);
  // The estimator option selects it.
  PointingEstimatorOptions o;
  o.hand_frame = HandFrameReference::kGravity;
  const PointingEstimator e = MustEstimator(TwoCategoryTable(), o);
  PointingGesture gs;
  gs.user.origin = {2.5, 0, 0};
  gs.user.forward = {-1, 0, 0};
  gs.elbow_hand = gs.head_hand = ray;
  const Eigen::Vector3d target = PointAtAngles(g, 0.1, -0.05, 0.5);
  auto est = e.Estimate(gs, PointingMethod::kElbowHand, {{1, {target}}});
  ASSERT_TRUE(est.has_value());
  EXPECT_NEAR(est->ranked[0].angles.theta, 0.1, 1e-9);
  EXPECT_NEAR(est->ranked[0].angles.psi, -0.05, 1e-9);
}

TEST(HandFrameTest, AnglesAreAtan2OfHandCoordinates) {
  PointingRay ray;  // sensor = W, ray along z: hand frame = W shifted to the hand
  ray.origin = {1, 2, 3};
  const HandFrame f = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  const PointingAngles a = TargetAngles(f, ray.origin + Eigen::Vector3d(0.3, -0.4, 2.0));
  EXPECT_NEAR(a.theta, std::atan2(0.3, 2.0), 1e-12);
  EXPECT_NEAR(a.psi, std::atan2(-0.4, 2.0), 1e-12);
  // Behind the hand: |angle| > 90 deg.
  const PointingAngles b = TargetAngles(f, ray.origin + Eigen::Vector3d(0.1, 0.0, -1.0));
  EXPECT_GT(std::abs(b.theta), M_PI / 2);
}

// The user stands 2.5 m in front of the camera facing it and points back toward the robot,
// down at a table: from the NITE frame, hand x ~ the user's right, hand y ~ down.
TEST(HandFrameTest, SignsForAUserPointingBackTowardTheSensor) {
  const Eigen::Matrix3d nite = NiteAxes(OpticalAxes());
  EXPECT_NEAR((nite.col(0) - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-12);  // sensor's left
  EXPECT_NEAR((nite.col(1) - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, 1e-12);  // up
  EXPECT_NEAR((nite.col(2) - Eigen::Vector3d(1, 0, 0)).norm(), 0.0, 1e-12);  // away
  PointingRay ray;
  ray.sensor_axes = nite;  // in the base frame
  ray.origin = {2.1, 0.1, 1.1};
  const Eigen::Vector3d target(1.6, 0.1, 0.8);
  ray.direction = (target - ray.origin).normalized();
  const HandFrame f = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  const Eigen::Vector3d users_right(0, 1, 0);  // the user faces base -x
  EXPECT_GT(f.axes.col(0).dot(users_right), 0.99);
  EXPECT_LT(f.axes.col(1).z(), -0.5);
  const PointingAngles on = TargetAngles(f, target);
  EXPECT_NEAR(on.theta, 0.0, 1e-12);
  EXPECT_NEAR(on.psi, 0.0, 1e-12);
  EXPECT_GT(TargetAngles(f, target + 0.05 * users_right).theta, 0.0);
  EXPECT_LT(TargetAngles(f, target - 0.05 * users_right).theta, 0.0);
  EXPECT_GT(TargetAngles(f, target - Eigen::Vector3d(0, 0, 0.05)).psi, 0.0);  // below
  EXPECT_LT(TargetAngles(f, target + Eigen::Vector3d(0, 0, 0.05)).psi, 0.0);
  // From the optical frame the hand frame is turned by pi about the ray: both signs flip.
  ray.sensor_axes = OpticalAxes();
  const HandFrame o = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  EXPECT_NEAR((o.axes.col(0) + f.axes.col(0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((o.axes.col(1) + f.axes.col(1)).norm(), 0.0, 1e-9);
}

TEST(MahalanobisTest, CovarianceHoldsVariancesOneSigmaOffIsOne) {
  const AngleErrorStats s{0.05, 0.1, -0.1, 0.2};
  // One sigma off in theta, at the mean in psi: D = 1 with S = diag(sigma^2); S = diag(sigma)
  // (the paper's literal matrix) would give sqrt(0.1) = 0.316.
  EXPECT_NEAR(MahalanobisDistance({0.05 + 0.1, -0.1}, s, true), 1.0, 1e-12);
  EXPECT_NEAR(MahalanobisDistance({0.05, -0.1 - 0.2}, s, true), 1.0, 1e-12);
  EXPECT_NEAR(MahalanobisDistance({0.05 + 0.2, -0.1 + 0.2}, s, true), std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(MahalanobisDistance({0.05, -0.1}, s, true), 0.0, 1e-12);
  // Uncorrected: mu = 0, same sigmas.
  EXPECT_NEAR(MahalanobisDistance({0.05, -0.1}, s, false), std::sqrt(0.25 + 0.25), 1e-12);
  EXPECT_NEAR(MahalanobisDistance({0.1, 0.0}, s, false), 1.0, 1e-12);
  // Wrapped differences.
  const AngleErrorStats w{3.1, 0.1, 0.0, 0.1};
  EXPECT_NEAR(MahalanobisDistance({-3.1, 0.0}, w, true), (2 * M_PI - 6.2) / 0.1, 1e-9);
}

TEST(MahalanobisTest, CorrectionSubtractsTheMeansOfTheTable) {
  PointingRay ray;
  ray.sensor_axes = OpticalAxes();
  ray.origin = {2.0, 0.0, 1.1};
  ray.direction = Eigen::Vector3d(-0.8, 0.1, -0.5).normalized();
  const HandFrame f = MakeHandFrame(ray, HandFrameReference::kSensorZ);
  const AngleErrorStats s{-3.8 * kDeg, 6.6 * kDeg, 11.3 * kDeg, 10.9 * kDeg};
  const Eigen::Vector3d p = PointAtAngles(f, s.mu_theta, s.mu_psi, 0.6);
  EXPECT_NEAR(MahalanobisDistance(TargetAngles(f, p), s, true), 0.0, 1e-9);
  EXPECT_NEAR(MahalanobisDistance(TargetAngles(f, p), s, false), std::hypot(3.8 / 6.6, 11.3 / 10.9),
              1e-9);
  // The corrected direction points at angles (mu_theta, mu_psi).
  const Eigen::Vector3d c = CorrectedDirection(f, s);
  EXPECT_NEAR(c.norm(), 1.0, 1e-12);
  const PointingAngles a = TargetAngles(f, ray.origin + 2.0 * c);
  EXPECT_NEAR(a.theta, s.mu_theta, 1e-12);
  EXPECT_NEAR(a.psi, s.mu_psi, 1e-12);
}

TEST(PointingStatsTest, TheTable2FileHoldsThePapersNumbersInThePapersFrame) {
  auto t = LoadPointingStats("config/pointing_stats_table2.txt");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  ASSERT_EQ(t->hand_frame, HandFrameReference::kSensorZ);
  ASSERT_EQ(t->categories.size(), 2u);
  const TargetCategory& t2 = t->categories[0];
  EXPECT_EQ(t2.name, "target_2");
  ASSERT_TRUE(t2.location.has_value());
  const auto& eh = t2.stats[static_cast<int>(PointingMethod::kElbowHand)];
  const auto& hh = t2.stats[static_cast<int>(PointingMethod::kHeadHand)];
  EXPECT_NEAR(eh.mu_theta, -3.8 * kDeg, 1e-12);
  EXPECT_NEAR(eh.sigma_theta, 6.6 * kDeg, 1e-12);
  EXPECT_NEAR(eh.mu_psi, 11.3 * kDeg, 1e-12);
  EXPECT_NEAR(eh.sigma_psi, 10.9 * kDeg, 1e-12);
  EXPECT_NEAR(hh.mu_theta, 10.2 * kDeg, 1e-12);
  EXPECT_NEAR(hh.sigma_theta, 6.7 * kDeg, 1e-12);
  EXPECT_NEAR(hh.mu_psi, -5.7 * kDeg, 1e-12);
  EXPECT_NEAR(hh.sigma_psi, 8.0 * kDeg, 1e-12);
  const TargetCategory& all = t->categories[1];
  EXPECT_EQ(all.name, "all_targets");
  EXPECT_FALSE(all.location.has_value());
  EXPECT_NEAR(all.stats[0].mu_theta, -11.2 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[0].sigma_theta, 7.6 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[0].mu_psi, 9.6 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[0].sigma_psi, 6.3 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[1].mu_theta, -2.4 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[1].sigma_theta, 9.6 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[1].mu_psi, -5.3 * kDeg, 1e-12);
  EXPECT_NEAR(all.stats[1].sigma_psi, 6.4 * kDeg, 1e-12);
}

// The shipped default is measured (semnav-eval train-pointing) in the estimator's default frame,
// with the separation test's target_2 and the pooled fallback row.
TEST(PointingStatsTest, TheShippedDefaultIsTrainedInTheDefaultFrame) {
  auto t = LoadPointingStats("config/pointing_stats.txt");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  ASSERT_TRUE(t->hand_frame.has_value());
  EXPECT_EQ(*t->hand_frame, PointingEstimatorOptions{}.hand_frame);
  EXPECT_EQ(*t->hand_frame, HandFrameReference::kGravity);
  int located = 0, fallback = 0;
  bool target_2 = false;
  for (const auto& c : t->categories) {
    (c.location ? located : fallback)++;
    target_2 = target_2 || c.name == "target_2";
  }
  EXPECT_EQ(located, 7);
  EXPECT_EQ(fallback, 1);
  EXPECT_TRUE(target_2);
  EXPECT_TRUE(PointingEstimator::Create(*t).has_value());
  auto paper = LoadPointingStats("config/pointing_stats_sensor_z.txt");
  ASSERT_TRUE(paper.has_value()) << paper.error().message;
  EXPECT_EQ(paper->hand_frame, HandFrameReference::kSensorZ);
}

TEST(PointingStatsTest, HandFrameRecordAndMismatchWithTheEstimator) {
  const std::string body =
      "category a 1 0 0.7\nstats a elbow_hand 1 2 3 4\nstats a head_hand 1 2 3 4\n";
  auto none = ParsePointingStats(body);
  ASSERT_TRUE(none.has_value());
  EXPECT_FALSE(none->hand_frame.has_value());
  auto g = ParsePointingStats("hand_frame gravity\n" + body);
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->hand_frame, HandFrameReference::kGravity);
  auto z = ParsePointingStats(body + "hand_frame sensor_z\n");
  ASSERT_TRUE(z.has_value());
  EXPECT_EQ(z->hand_frame, HandFrameReference::kSensorZ);
  EXPECT_FALSE(ParsePointingStats("hand_frame gravity\nhand_frame gravity\n" + body));
  EXPECT_FALSE(ParsePointingStats("hand_frame optical\n" + body));
  EXPECT_FALSE(ParsePointingStats("hand_frame\n" + body));
  // The estimator refuses statistics measured in another frame; undeclared is accepted.
  PointingEstimatorOptions o;  // default: gravity
  EXPECT_TRUE(PointingEstimator::Create(*g, o).has_value());
  auto bad = PointingEstimator::Create(*z, o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("sensor_z"), std::string::npos);
  o.hand_frame = HandFrameReference::kSensorZ;
  EXPECT_TRUE(PointingEstimator::Create(*z, o).has_value());
  EXPECT_FALSE(PointingEstimator::Create(*g, o).has_value());
  EXPECT_TRUE(PointingEstimator::Create(*none, o).has_value());
}

TEST(PointingStatsTest, FormatParsesBackToTheSameTable) {
  PointingStatsTable t = TwoCategoryTable();
  t.hand_frame = HandFrameReference::kGravity;
  t.categories[0].stats[1].mu_psi = -5.678 * kDeg;  // printed as -5.68
  const std::string text = FormatPointingStats(t, "generated\n\nby a test");
  EXPECT_EQ(text.rfind("# generated\n#\n# by a test\n", 0), 0u) << text;
  auto back = ParsePointingStats(text);
  ASSERT_TRUE(back.has_value()) << back.error().message << "\n" << text;
  EXPECT_EQ(back->hand_frame, HandFrameReference::kGravity);
  ASSERT_EQ(back->categories.size(), t.categories.size());
  for (size_t k = 0; k < t.categories.size(); ++k) {
    const auto& a = t.categories[k];
    const auto& b = back->categories[k];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.location.has_value(), b.location.has_value());
    if (a.location) {
      EXPECT_NEAR((*a.location - *b.location).norm(), 0.0, 1e-9);
    }
    for (int m = 0; m < kPointingMethodCount; ++m) {
      EXPECT_NEAR(a.stats[m].mu_theta, b.stats[m].mu_theta, 0.005 * kDeg);
      EXPECT_NEAR(a.stats[m].sigma_theta, b.stats[m].sigma_theta, 0.005 * kDeg);
      EXPECT_NEAR(a.stats[m].mu_psi, b.stats[m].mu_psi, 0.005 * kDeg);
      EXPECT_NEAR(a.stats[m].sigma_psi, b.stats[m].sigma_psi, 0.005 * kDeg);
    }
  }
  EXPECT_NEAR(back->categories[0].stats[1].mu_psi, -5.68 * kDeg, 1e-12);
}

TEST(PointingStatsTest, FitIsTheSampleMeanAndStandardDeviation) {
  // theta 1, 2, 3, 6 (mean 3, sample variance (4 + 1 + 0 + 9) / 3); psi -1, -1, 1, 1 (0, 4/3).
  std::vector<PointingAngles> s = {{1, -1}, {2, -1}, {3, 1}, {6, 1}};
  for (auto& a : s) a.theta *= kDeg, a.psi *= kDeg;
  auto f = FitAngleErrorStats(s);
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_NEAR(f->mu_theta, 3 * kDeg, 1e-12);
  EXPECT_NEAR(f->sigma_theta, std::sqrt(14.0 / 3) * kDeg, 1e-12);
  EXPECT_NEAR(f->mu_psi, 0.0, 1e-12);
  EXPECT_NEAR(f->sigma_psi, std::sqrt(4.0 / 3) * kDeg, 1e-12);
  EXPECT_FALSE(FitAngleErrorStats({{0.1, 0.2}}).has_value());
  EXPECT_FALSE(FitAngleErrorStats({{0.1, 0.2}, {0.1, 0.2}}).has_value());  // zero spread
  EXPECT_FALSE(FitAngleErrorStats({{0.1, NAN}, {0.2, 0.1}}).has_value());
}

TEST(PointingEstimatorTest, DefaultHandFrameIsGravityAligned) {
  EXPECT_EQ(PointingEstimatorOptions{}.hand_frame, HandFrameReference::kGravity);
  EXPECT_STREQ(HandFrameReferenceName(HandFrameReference::kGravity), "gravity");
  EXPECT_STREQ(HandFrameReferenceName(HandFrameReference::kSensorZ), "sensor_z");
}

TEST(PointingStatsTest, ParseErrorsNameTheLine) {
  const std::string ok =
      "category a 1 0 0.7\nstats a elbow_hand 1 2 3 4\nstats a head_hand 1 2 3 4\n";
  EXPECT_TRUE(ParsePointingStats(ok).has_value());
  auto bad = [](const std::string& text, const std::string& needle) {
    auto r = ParsePointingStats(text);
    ASSERT_FALSE(r.has_value()) << text;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  bad("", "no categories");
  bad("category a 1 0 0.7\nstats a elbow_hand 1 2 3 4\n", "no head_hand");
  bad("stats a elbow_hand 1 2 3 4\n", "line 1: stats for undefined");
  bad(ok + "category a any\n", "line 4: duplicate category");
  bad(ok + "category b any\nstats b elbow_hand 1 2 3 4\nstats b head_hand 1 2 3 4\n"
           "category c any\n",
      "line 7: more than one fallback");
  bad(ok + "stats a elbow_hand 1 2 3 4\n", "duplicate stats");
  bad("category a 1 0 x\n", "bad number 'x'");
  bad("category a 1 0 0.7\nstats a elbow_hand 1 -2 3 4\n", "sigma");
  bad("category a 1 0 0.7\nstats a wrist_hand 1 2 3 4\n", "unknown method");
  bad("label a\n", "unknown record 'label'");
  auto missing = LoadPointingStats("config/no_such_pointing_stats.txt");
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, ErrorCode::kIo);
}

TEST(PointingEstimatorTest, ClosestCategoryWithinTheRadiusElseTheFallback) {
  const PointingEstimator e = MustEstimator(TwoCategoryTable());
  UserFrame u;
  u.origin = {2.5, 0.0, 0.0};
  u.forward = {-1, 0, 0};
  EXPECT_EQ(e.CategoryFor(u, {1.75, 0.0, 0.75}).name, "near");
  EXPECT_EQ(e.CategoryFor(u, {1.75, 0.3, 0.9}).name, "near");
  EXPECT_EQ(e.CategoryFor(u, {0.0, 0.0, 1.5}).name, "all");    // 2.5 m away
  EXPECT_EQ(e.CategoryFor(u, {3.25, 0.0, 0.75}).name, "all");  // behind the user
  PointingEstimatorOptions o;
  o.force_category = "all";
  EXPECT_EQ(MustEstimator(TwoCategoryTable(), o).CategoryFor(u, {1.75, 0, 0.75}).name, "all");
  o.force_category = "nope";
  EXPECT_FALSE(PointingEstimator::Create(TwoCategoryTable(), o).has_value());
  o = {};
  o.ambiguity_ratio = 1.5;
  EXPECT_FALSE(PointingEstimator::Create(TwoCategoryTable(), o).has_value());
  EXPECT_FALSE(PointingEstimator::Create(PointingStatsTable{}).has_value());
}

TEST(PointingEstimatorTest, DecisionRuleThresholdAndRatio) {
  PointingEstimatorOptions o;  // D_thresh 2, ratio 0.7
  double ratio = -1;
  EXPECT_EQ(Decide({2.5, 3.0}, o, &ratio), PointingDecision::kNone);
  EXPECT_EQ(ratio, 0.0);
  EXPECT_EQ(Decide({1.0, 2.5}, o, &ratio), PointingDecision::kTarget);
  EXPECT_EQ(Decide({0.5, 1.9}, o, &ratio), PointingDecision::kTarget);
  EXPECT_NEAR(ratio, 0.5 / 1.9, 1e-12);
  EXPECT_EQ(Decide({1.5, 1.9}, o, &ratio), PointingDecision::kAmbiguous);
  EXPECT_NEAR(ratio, 1.5 / 1.9, 1e-12);
  EXPECT_EQ(Decide({0.0, 0.0}, o, &ratio), PointingDecision::kAmbiguous);
  EXPECT_EQ(ratio, 1.0);
  // Two hulls that both contain the ray's hit: rounding-level distances are a tie (divided,
  // 6.5e-15 and 1.0e-14 would give 0.65 and pick one of them).
  EXPECT_EQ(Decide({6.5e-15, 1.0e-14}, o, &ratio), PointingDecision::kAmbiguous);
  EXPECT_EQ(ratio, 1.0);
  EXPECT_EQ(Decide({0.0, 0.5}, o, &ratio), PointingDecision::kTarget);
  EXPECT_EQ(Decide({2.0, 2.0}, o), PointingDecision::kAmbiguous);  // <= D_thresh counts
  EXPECT_EQ(Decide({}, o), PointingDecision::kNone);
}

struct Scene {
  PointingGesture g;
  HandFrame eh;
};

// A gesture of a user at (2.5, 0) facing -x, both rays from the hand down toward a table.
Scene MakeScene() {
  Scene s;
  s.g.user.origin = {2.5, 0, 0};
  s.g.user.forward = {-1, 0, 0};
  PointingRay r;
  r.sensor_axes = OpticalAxes();
  r.origin = {2.1, 0.05, 1.1};
  r.direction = (Eigen::Vector3d(1.75, 0.0, 0.8) - r.origin).normalized();
  s.g.elbow_hand = s.g.head_hand = r;
  s.eh = MakeHandFrame(r, PointingEstimatorOptions{}.hand_frame);  // the estimator's frame
  return s;
}

TEST(PointingEstimatorTest, RanksPointTargetsAndFlagsAmbiguity) {
  const PointingEstimator e = MustEstimator(TwoCategoryTable());
  Scene sc = MakeScene();
  const AngleErrorStats& st = TwoCategoryTable().categories[0].stats[0];  // near, elbow-hand
  // Intended: at the corrected zero, 0.45 m from the hand; other: +1.5 sigma in theta.
  const Eigen::Vector3d a = PointAtAngles(sc.eh, st.mu_theta, st.mu_psi, 0.45);
  const Eigen::Vector3d b =
      PointAtAngles(sc.eh, st.mu_theta + 1.5 * st.sigma_theta, st.mu_psi, 0.45);
  const Eigen::Vector3d far =
      PointAtAngles(sc.eh, st.mu_theta - 4 * st.sigma_theta, st.mu_psi, 0.45);
  auto est = e.Estimate(sc.g, PointingMethod::kElbowHand, {{7, {b}}, {3, {a}}, {9, {far}}});
  ASSERT_TRUE(est.has_value()) << est.error().message;
  ASSERT_EQ(est->ranked.size(), 3u);
  EXPECT_EQ(est->ranked[0].id, 3);
  EXPECT_EQ(est->ranked[1].id, 7);
  EXPECT_EQ(est->ranked[2].id, 9);
  EXPECT_NEAR(est->ranked[0].d_mah, 0.0, 1e-9);
  EXPECT_NEAR(est->ranked[1].d_mah, 1.5, 1e-9);
  EXPECT_NEAR(est->ranked[2].d_mah, 4.0, 1e-9);
  EXPECT_EQ(est->ranked[0].category, "near");
  EXPECT_NEAR(est->ranked[0].d_mah_uncorrected, std::hypot(4.0 / 6.0, 10.0 / 10.0), 1e-9);
  EXPECT_EQ(est->decision, PointingDecision::kTarget);  // 0 / 1.5 = 0 <= 0.7
  EXPECT_EQ(est->target_id, 3);
  // Both near the ray, close in D: ambiguous.
  const Eigen::Vector3d c1 =
      PointAtAngles(sc.eh, st.mu_theta + 0.6 * st.sigma_theta, st.mu_psi, 0.45);
  const Eigen::Vector3d c2 =
      PointAtAngles(sc.eh, st.mu_theta - 0.7 * st.sigma_theta, st.mu_psi, 0.45);
  est = e.Estimate(sc.g, PointingMethod::kElbowHand, {{1, {c1}}, {2, {c2}}});
  ASSERT_TRUE(est.has_value());
  EXPECT_EQ(est->decision, PointingDecision::kAmbiguous);
  EXPECT_EQ(est->target_id, 1);
  EXPECT_NEAR(est->ratio, 0.6 / 0.7, 1e-9);
  // Everything beyond D_thresh: none.
  const Eigen::Vector3d n1 =
      PointAtAngles(sc.eh, st.mu_theta + 2.2 * st.sigma_theta, st.mu_psi, 0.45);
  const Eigen::Vector3d n2 = PointAtAngles(sc.eh, st.mu_theta, st.mu_psi - 3 * st.sigma_psi, 0.45);
  est = e.Estimate(sc.g, PointingMethod::kElbowHand, {{1, {n1}}, {2, {n2}}});
  ASSERT_TRUE(est.has_value());
  EXPECT_EQ(est->decision, PointingDecision::kNone);
  EXPECT_EQ(est->target_id, -1);
  EXPECT_GT(est->ranked[0].d_mah, 2.0);
}

TEST(PointingEstimatorTest, CloudTargetsScoreTheirBestPoint) {
  const PointingEstimator e = MustEstimator(TwoCategoryTable());
  Scene sc = MakeScene();
  const AngleErrorStats& st = TwoCategoryTable().categories[0].stats[0];
  std::vector<Eigen::Vector3d> cloud;
  for (double k : {3.0, 2.0, 0.5, 1.0})
    cloud.push_back(PointAtAngles(sc.eh, st.mu_theta + k * st.sigma_theta, st.mu_psi, 0.45));
  auto est = e.Estimate(sc.g, PointingMethod::kElbowHand, {{4, cloud}});
  ASSERT_TRUE(est.has_value());
  EXPECT_NEAR(est->ranked[0].d_mah, 0.5, 1e-9);
  EXPECT_EQ(est->ranked[0].point_index, 2u);
  EXPECT_EQ(est->decision, PointingDecision::kTarget);
  EXPECT_FALSE(e.Estimate(sc.g, PointingMethod::kElbowHand, {}).has_value());
  EXPECT_FALSE(e.Estimate(sc.g, PointingMethod::kElbowHand, {{1, {}}}).has_value());
  EXPECT_FALSE(e.Estimate(sc.g, PointingMethod::kElbowHand, {{1, {Eigen::Vector3d(NAN, 0, 0)}}})
                   .has_value());
}

TEST(PointingEstimatorTest, HeadHandUsesItsOwnRayAndRow) {
  const PointingEstimator e = MustEstimator(TwoCategoryTable());
  Scene sc = MakeScene();
  sc.g.head_hand.direction = (Eigen::Vector3d(1.75, 0.3, 0.8) - sc.g.head_hand.origin).normalized();
  const HandFrame hh = MakeHandFrame(sc.g.head_hand, PointingEstimatorOptions{}.hand_frame);
  const AngleErrorStats& st = TwoCategoryTable().categories[0].stats[1];
  const Eigen::Vector3d p = PointAtAngles(hh, st.mu_theta, st.mu_psi + st.sigma_psi, 0.5);
  auto est = e.Estimate(sc.g, PointingMethod::kHeadHand, {{1, {p}}});
  ASSERT_TRUE(est.has_value());
  EXPECT_NEAR(est->ranked[0].d_mah, 1.0, 1e-9);
  EXPECT_EQ(est->method, PointingMethod::kHeadHand);
}

TEST(PointingGestureTest, TransformedMovesRaysAndUserFrame) {
  Scene sc = MakeScene();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(3, -1, 0);
  const PointingGesture m = sc.g.Transformed(t);
  const Eigen::Vector3d p(1.7, 0.1, 0.8);
  for (HandFrameReference kFrame : {HandFrameReference::kSensorZ, HandFrameReference::kGravity}) {
    const PointingAngles a = TargetAngles(MakeHandFrame(sc.g.elbow_hand, kFrame), p);
    const PointingAngles b = TargetAngles(MakeHandFrame(m.elbow_hand, kFrame), t * p);
    EXPECT_NEAR(a.theta, b.theta, 1e-12);
    EXPECT_NEAR(a.psi, b.psi, 1e-12);
  }
  EXPECT_NEAR((sc.g.user.ToUser(p) - m.user.ToUser(t * p)).norm(), 0.0, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Detector.

// A synthetic user at (2.5, 0) facing the camera (base -x). arm: "point" at `target`, "hang",
// "phone" (forearm horizontal, hand at the chest).
struct Pose {
  Eigen::Vector3d head{2.5, 0, 1.65}, torso{2.5, 0, 1.1};
  Eigen::Vector3d ls{2.5, -0.2, 1.42}, rs{2.5, 0.2, 1.42};
  Eigen::Vector3d le{2.5, -0.245, 1.13}, lh{2.5, -0.245, 0.86};
  Eigen::Vector3d re{2.5, 0.245, 1.13}, rh{2.5, 0.245, 0.86};
};

Pose Pointing(const Eigen::Vector3d& target) {
  Pose p;
  const Eigen::Vector3d d = (target - p.rs).normalized();
  p.re = p.rs + 0.29 * d;
  p.rh = p.rs + 0.56 * d;
  return p;
}

Pose Phone() {
  Pose p;
  p.re = {2.5, 0.22, 1.13};
  p.rh = {2.25, 0.1, 1.15};
  return p;
}

SkeletonFrame Frame(double stamp, const Pose& p, std::mt19937_64* rng = nullptr, double sigma = 0.0,
                    int id = 5) {
  SkeletonFrame f;
  f.stamp = stamp;
  f.camera_in_base = CameraInBase();
  const Eigen::Isometry3d to_cam = f.camera_in_base.inverse();
  Skeleton s;
  s.user_id = id;
  auto set = [&](Joint j, const Eigen::Vector3d& b) {
    Eigen::Vector3d c = to_cam * b;
    if (rng)
      for (int a = 0; a < 3; ++a) c[a] += std::normal_distribution<double>(0, sigma)(*rng);
    s.joints[static_cast<int>(j)] = c;
  };
  set(Joint::kHead, p.head);
  set(Joint::kNeck, p.head - Eigen::Vector3d(0, 0, 0.2));
  set(Joint::kTorso, p.torso);
  set(Joint::kLeftShoulder, p.ls);
  set(Joint::kRightShoulder, p.rs);
  set(Joint::kLeftElbow, p.le);
  set(Joint::kLeftHand, p.lh);
  set(Joint::kRightElbow, p.re);
  set(Joint::kRightHand, p.rh);
  f.skeletons.push_back(s);
  return f;
}

PointingDetector MustDetector(PointingDetectorOptions o = {}) {
  auto d = PointingDetector::Create(o);
  EXPECT_TRUE(d.has_value());
  return *d;
}

// Feeds frames at 10 Hz from t0 for `seconds`; returns the gestures.
std::vector<PointingGesture> RunFrames(PointingDetector* d, double t0, double seconds,
                                       const std::function<Pose(double)>& pose,
                                       std::mt19937_64* rng = nullptr, double sigma = 0.0) {
  std::vector<PointingGesture> out;
  for (int k = 0; k <= static_cast<int>(std::lround(seconds * 10)); ++k) {
    const double t = t0 + 0.1 * k;
    auto r = d->Feed(Frame(t, pose(t), rng, sigma));
    EXPECT_TRUE(r.has_value());
    if (r.has_value() && r->has_value()) out.push_back(**r);
  }
  return out;
}

const Eigen::Vector3d kTable(1.75, 0.05, 0.8);

TEST(PointingDetectorTest, FiresOnceWhenArmedAndStillWithBothRays) {
  PointingDetector d = MustDetector();
  const Pose p = Pointing(kTable);
  EXPECT_TRUE(RunFrames(&d, 0.0, 3.0, [&](double) { return p; }).empty());  // not armed
  d.Arm();
  auto g = RunFrames(&d, 3.1, 3.0, [&](double) { return p; });
  ASSERT_EQ(g.size(), 1u);  // one per hold
  EXPECT_NEAR(g[0].hold_start, 3.1, 1e-9);
  EXPECT_NEAR(g[0].stamp, 4.1, 1e-9);
  EXPECT_EQ(g[0].frames, 11);
  EXPECT_EQ(g[0].user_id, 5);
  EXPECT_TRUE(g[0].right_arm);
  EXPECT_NEAR((g[0].elbow_hand.origin - p.rh).norm(), 0.0, 1e-9);
  EXPECT_NEAR((g[0].head_hand.origin - p.rh).norm(), 0.0, 1e-9);
  EXPECT_NEAR(g[0].elbow_hand.direction.dot((p.rh - p.re).normalized()), 1.0, 1e-12);
  EXPECT_NEAR(g[0].head_hand.direction.dot((p.rh - p.head).normalized()), 1.0, 1e-12);
  EXPECT_NEAR((g[0].elbow_hand.sensor_axes - NiteAxes(OpticalAxes())).norm(), 0.0, 1e-12);
  EXPECT_NEAR((g[0].user.origin - Eigen::Vector3d(2.5, 0, 0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(g[0].user.forward.dot(Eigen::Vector3d(-1, 0, 0)), 1.0, 1e-9);
  // The arm drops and comes back: a new gesture.
  const Pose hang;
  EXPECT_TRUE(RunFrames(&d, 6.2, 1.0, [&](double) { return hang; }).empty());
  EXPECT_EQ(RunFrames(&d, 7.3, 1.5, [&](double) { return p; }).size(), 1u);
  d.Disarm();
  EXPECT_TRUE(RunFrames(&d, 8.9, 3.0, [&](double) { return p; }).empty());
}

// The user holds still while the robot turns in place at 0.3 rad/s (keeping them in view): in
// the robot's base frame the hand sweeps ~0.7 m/s and no hold is seen; through InWorldFrame
// (the base pose of each frame) the hand stands still and the gesture fires, in the world frame.
TEST(PointingDetectorTest, AHoldIsStillInTheWorldWhileTheRobotTurns) {
  const Pose p = Pointing(kTable);  // world frame (the robot starts at the origin)
  auto base_at = [](double t) {
    Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
    b.linear() = Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return b;
  };
  auto seen_from_base = [&](double t) {  // the joints in the turning base frame
    const Eigen::Isometry3d w2b = base_at(t).inverse();
    Pose q = p;
    for (Eigen::Vector3d* v : {&q.head, &q.torso, &q.ls, &q.rs, &q.le, &q.lh, &q.re, &q.rh})
      *v = w2b * *v;
    return q;
  };
  PointingDetector base_frame = MustDetector();
  base_frame.Arm();
  EXPECT_TRUE(RunFrames(&base_frame, 0.0, 2.0, seen_from_base).empty());
  PointingDetector world_frame = MustDetector();
  world_frame.Arm();
  std::vector<PointingGesture> g;
  for (int k = 0; k <= 20; ++k) {
    const double t = 0.1 * k;
    auto r = world_frame.Feed(InWorldFrame(Frame(t, seen_from_base(t)), base_at(t)));
    ASSERT_TRUE(r.has_value());
    if (*r) g.push_back(**r);
  }
  ASSERT_EQ(g.size(), 1u);
  EXPECT_NEAR((g[0].elbow_hand.origin - p.rh).norm(), 0.0, 1e-9);
  EXPECT_NEAR(g[0].elbow_hand.direction.dot((p.rh - p.re).normalized()), 1.0, 1e-12);
}

TEST(PointingDetectorTest, NotWhileTheArmMovesHangsOrHoldsAPhone) {
  PointingDetector d = MustDetector();
  d.Arm();
  const Pose hang;
  EXPECT_TRUE(RunFrames(&d, 0.0, 3.0, [&](double) { return hang; }).empty());
  EXPECT_LT(ForearmAngleFromVertical(hang.re, hang.rh), 0.01);
  // Sweeping across the table (aim point at 0.8 m/s, hand ~0.45 m/s).
  EXPECT_TRUE(RunFrames(&d, 3.1, 3.0, [&](double t) {
                return Pointing(kTable + Eigen::Vector3d(0, 0.8 * (t - 3.1) - 1.2, 0));
              }).empty());
  // Only a long enough hold: 0.8 s still, then moving fast.
  EXPECT_TRUE(RunFrames(&d, 6.2, 2.0, [&](double t) {
                const double m = std::max(0.0, t - 7.05);
                return Pointing(kTable + Eigen::Vector3d(0, 3.0 * m, 0));
              }).empty());
  // A phone held still with the forearm raised: the paper's two criteria fire; the optional
  // extension test rejects it and still accepts pointing.
  const Pose phone = Phone();
  EXPECT_GT(ForearmAngleFromVertical(phone.re, phone.rh), 1.3);
  PointingDetector plain = MustDetector();
  plain.Arm();
  EXPECT_EQ(RunFrames(&plain, 0.0, 3.0, [&](double) { return phone; }).size(), 1u);
  PointingDetectorOptions o;
  o.min_extension = 0.75;
  PointingDetector strict = MustDetector(o);
  strict.Arm();
  EXPECT_TRUE(RunFrames(&strict, 0.0, 3.0, [&](double) { return phone; }).empty());
  EXPECT_EQ(RunFrames(&strict, 3.1, 2.0, [&](double) { return Pointing(kTable); }).size(), 1u);
}

TEST(PointingDetectorTest, NoisyJointsAreAveragedOverTheHold) {
  PointingDetector d = MustDetector();
  d.Arm();
  const Pose p = Pointing(kTable);
  std::mt19937_64 rng(11);
  auto g = RunFrames(
      &d, 0.0, 2.0, [&](double) { return p; }, &rng, 0.02);
  ASSERT_EQ(g.size(), 1u);
  const double err =
      std::acos(std::clamp(g[0].elbow_hand.direction.dot((p.rh - p.re).normalized()), -1.0, 1.0));
  EXPECT_LT(err, 6 * kDeg);  // one frame: sigma ~ 6 deg; 11 averaged: ~1.8 deg
  EXPECT_LT((g[0].elbow_hand.origin - p.rh).norm(), 0.04);
}

// A steep hold (forearm 36 deg from the vertical) with 2 cm joint noise: single frames dip
// below 30 deg, the averaged forearm does not.
TEST(PointingDetectorTest, SteepNoisyHoldStillFires) {
  const Pose p = Pointing({2.05, 0.2, 0.8});
  EXPECT_NEAR(ForearmAngleFromVertical(p.re, p.rh), std::atan2(0.45, 0.62), 1e-9);
  std::mt19937_64 rng(5);
  int below = 0;
  for (int k = 0; k < 50; ++k) {
    const SkeletonFrame f = Frame(0.1 * k, p, &rng, 0.02);
    const Eigen::Isometry3d& c = f.camera_in_base;
    below += ForearmAngleFromVertical(c * f.skeletons[0][Joint::kRightElbow],
                                      c * f.skeletons[0][Joint::kRightHand]) < 30 * kDeg;
  }
  EXPECT_GT(below, 3);  // the per-frame test would reset the window
  PointingDetector d = MustDetector();
  d.Arm();
  EXPECT_EQ(RunFrames(
                &d, 0.0, 3.0, [&](double) { return p; }, &rng, 0.02)
                .size(),
            1u);
  PointingDetectorOptions o;
  o.release_angle = o.min_forearm_angle;
  EXPECT_FALSE(PointingDetector::Create(o).has_value());
}

TEST(PointingDetectorTest, GapsRestartTheHoldAndOldStampsAreErrors) {
  PointingDetector d = MustDetector();
  d.Arm();
  const Pose p = Pointing(kTable);
  for (double t :
       {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1}) {
    auto r = d.Feed(Frame(t, p));
    ASSERT_TRUE(r.has_value());
    EXPECT_FALSE(r->has_value()) << t;  // the 0.7 s gap restarted the window at 1.2
  }
  auto r = d.Feed(Frame(2.2, p));
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->has_value());
  auto old = d.Feed(Frame(2.0, p));
  ASSERT_FALSE(old.has_value());
  EXPECT_EQ(old.error().code, ErrorCode::kInvalidArgument);
  SkeletonFrame bad = Frame(2.3, p);
  bad.skeletons[0].joints[0].x() = NAN;
  EXPECT_FALSE(d.Feed(bad).has_value());
  PointingDetectorOptions o;
  o.hold_duration = 0;
  EXPECT_FALSE(PointingDetector::Create(o).has_value());
}

}  // namespace
}  // namespace semnav::gesture
