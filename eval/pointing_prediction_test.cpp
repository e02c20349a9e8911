// The object separation prediction (pointing_prediction.h): its geometry against core's hand
// frame, its integral against closed forms, the decision rule and the binomial acceptance.
#include "eval/pointing_prediction.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav::eval::pointing_prediction {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A Gaussian population whose sd and mean are the rule's: whitened, the intended can's D is the
// radius of a standard 2-D normal, so P(D <= T) = 1 - exp(-T^2 / 2).
RayPopulation MatchingPopulation(const gesture::AngleErrorStats& s) {
  RayPopulation p;
  p.mu_theta = s.mu_theta, p.mu_psi = s.mu_psi;
  p.sigma_theta = s.sigma_theta, p.sigma_psi = s.sigma_psi;
  p.spread_log_sigma = 0.0;
  return p;
}

Rule TestRule() {
  Rule r;
  r.stats = r.other_stats = {-1.0 * kDeg, 5.5 * kDeg, 10.0 * kDeg, 9.0 * kDeg};
  return r;
}

// The separation scene: the hand above and behind two cans on a table, 0.55 m away.
Scene CansScene(double centre_gap) {
  Scene s;
  s.hand = {2.05, -0.2, 1.2};
  s.intended = {1.6, 0.5 * centre_gap, 0.81};
  s.other = {1.6, -0.5 * centre_gap, 0.81};
  return s;
}

TEST(PointingPrediction, OtherAnglesMatchCoreHandFrame) {
  const Scene sc = CansScene(0.10);
  for (double yaw : {-0.3, 0.0, 0.2})
    for (double pitch : {-0.9, -0.6, -0.3}) {
      gesture::PointingRay ray;
      ray.origin = sc.hand;
      const Eigen::Vector3d base = (sc.intended - sc.hand).normalized();
      const double y0 = std::atan2(base.y(), base.x()) + yaw, p0 = pitch;
      ray.direction = {std::cos(p0) * std::cos(y0), std::cos(p0) * std::sin(y0), std::sin(p0)};
      const gesture::HandFrame f =
          gesture::MakeHandFrame(ray, gesture::HandFrameReference::kGravity);
      const gesture::PointingAngles ai = gesture::TargetAngles(f, sc.intended);
      const gesture::PointingAngles ao = gesture::TargetAngles(f, sc.other);
      double t = 0, p = 0;
      ASSERT_TRUE(OtherAngles(sc.hand, sc.intended, ai.theta, ai.psi, sc.other, &t, &p));
      EXPECT_NEAR(t, ao.theta, 1e-9);
      EXPECT_NEAR(p, ao.psi, 1e-9);
    }
}

TEST(PointingPrediction, FarApartCansAreNeverAmbiguous) {
  const Rule r = TestRule();
  auto p = Predict(MatchingPopulation(r.stats), r, CansScene(1.2));
  ASSERT_TRUE(p) << p.error().message;
  const double within = 1 - std::exp(-0.5 * r.d_thresh * r.d_thresh);  // 0.8647
  EXPECT_NEAR(p->nominal.intended_within, within, 2e-3);
  EXPECT_NEAR(p->nominal.correct, within, 2e-3);
  EXPECT_EQ(p->nominal.ambiguous, 0.0);
}

TEST(PointingPrediction, CoincidentCansAreAlwaysAmbiguous) {
  const Rule r = TestRule();
  auto p = Predict(MatchingPopulation(r.stats), r, CansScene(0.0));
  ASSERT_TRUE(p) << p.error().message;
  const double within = 1 - std::exp(-0.5 * r.d_thresh * r.d_thresh);
  EXPECT_NEAR(p->nominal.ambiguous, within, 2e-3);
  EXPECT_NEAR(p->nominal.correct, 0.0, 1e-3);  // rounding on the D = D_thresh circle only
}

TEST(PointingPrediction, LiteralCovarianceIsSqrtOfSigmaInDegrees) {
  EXPECT_NEAR(EffectiveSigma(9.0 * kDeg, Covariance::kPaperLiteral), 3.0 * kDeg, 1e-12);
  EXPECT_EQ(EffectiveSigma(9.0 * kDeg, Covariance::kVariance), 9.0 * kDeg);
  // A population as wide as the literal rule is narrow keeps few intended cans within 2.
  Rule r = TestRule();
  r.covariance = Covariance::kPaperLiteral;
  auto p = Predict(MatchingPopulation(r.stats), r, CansScene(1.2));
  ASSERT_TRUE(p);
  EXPECT_LT(p->nominal.intended_within, 0.35);
  EXPECT_NEAR(p->nominal.correct, p->nominal.intended_within, 1e-12);
}

TEST(PointingPrediction, SpreadAndMarginBracketTheNominal) {
  Rule r = TestRule();
  RayPopulation pop = MatchingPopulation(r.stats);
  pop.spread_log_sigma = 0.25;
  pop.between_user_fraction = 0.5;
  pop.tracker_sigma_theta = pop.tracker_sigma_psi = 2.0 * kDeg;
  PredictionOptions o;
  o.sigma_margin = 0.07;
  o.hand_distance_sd = 0.03;
  auto p = Predict(pop, r, CansScene(0.12), o);
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_GT(p->nominal.ambiguous, 0.0);
  EXPECT_LE(p->low.ambiguous, p->nominal.ambiguous);
  EXPECT_GE(p->high.ambiguous, p->nominal.ambiguous);
  EXPECT_LT(p->low.intended_within, p->high.intended_within);
  // A narrower ratio band flags fewer gestures.
  Rule strict = r;
  strict.ambiguity_ratio = 0.9;
  auto q = Predict(pop, strict, CansScene(0.12), o);
  ASSERT_TRUE(q);
  EXPECT_LT(q->nominal.ambiguous, p->nominal.ambiguous);
}

TEST(PointingPrediction, DecisionRule) {
  const Rule r = TestRule();                            // d_thresh 2, ratio 0.7
  EXPECT_EQ(Decide(2.5, 3.0, r), Outcome::kOther);      // none within
  EXPECT_EQ(Decide(2.5, 1.0, r), Outcome::kOther);      // only the other
  EXPECT_EQ(Decide(1.9, 2.1, r), Outcome::kIntended);   // only the intended
  EXPECT_EQ(Decide(1.0, 1.2, r), Outcome::kAmbiguous);  // ratio 0.83
  EXPECT_EQ(Decide(0.5, 1.5, r), Outcome::kIntended);   // ratio 0.33
  EXPECT_EQ(Decide(1.5, 0.5, r), Outcome::kOther);
}

TEST(PointingPrediction, BinomialAcceptance) {
  int lo = 0, hi = 0;
  // Bin(100, 0.5): P(X <= 39) = 0.018, P(X <= 40) = 0.028.
  EXPECT_TRUE(BinomialAccepts(50, {{100, 0.5, 0.5}}, 0.05, &lo, &hi));
  EXPECT_EQ(lo, 40);
  EXPECT_EQ(hi, 60);
  EXPECT_FALSE(BinomialAccepts(39, {{100, 0.5, 0.5}}, 0.05));
  EXPECT_TRUE(BinomialAccepts(39, {{100, 0.45, 0.5}}, 0.05));  // the margin widens it
  EXPECT_TRUE(BinomialAccepts(0, {{100, 0.0, 0.0}}, 0.05, &lo, &hi));
  EXPECT_EQ(hi, 0);
  EXPECT_FALSE(BinomialAccepts(1, {{100, 0.0, 0.0}}, 0.05));
  // Two groups of 50 at 0.5 are one group of 100.
  EXPECT_TRUE(BinomialAccepts(50, {{50, 0.5, 0.5}, {50, 0.5, 0.5}}, 0.05, &lo, &hi));
  EXPECT_EQ(lo, 40);
  EXPECT_EQ(hi, 60);
  // A certain group adds its n: 100 at 0.5 and 20 at 1.
  EXPECT_TRUE(BinomialAccepts(70, {{100, 0.5, 0.5}, {20, 1.0, 1.0}}, 0.05, &lo, &hi));
  EXPECT_EQ(lo, 60);
  EXPECT_EQ(hi, 80);
}

}  // namespace
}  // namespace semnav::eval::pointing_prediction
