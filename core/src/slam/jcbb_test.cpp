#include "semnav/core/slam/jcbb.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace semnav::slam {
namespace {

TEST(Jcbb, ChiSquareQuantileMatchesTables) {
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 3.841, 0.005);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 1), 6.635, 0.01);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 2), 5.991, 0.005);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 3), 11.345, 0.1);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 4), 9.488, 0.08);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 10), 23.209, 0.15);
  EXPECT_NEAR(ChiSquareQuantile(0.999, 30), 59.703, 0.4);
}

// 1-D world: measurement of landmark l from pose x is l - x. Pose very uncertain (sigma 1 m),
// landmarks 1 m apart, precise sensor: every pairing is individually plausible, only a common
// pose shift is jointly plausible.
struct World1D {
  std::map<int, double> lm{{0, 0.0}, {1, 1.0}, {2, 2.0}, {3, 3.0}};
  double r = 0.05 * 0.05;
  JcbbMeasurement Meas(double z) const {
    JcbbMeasurement m;
    m.R = Eigen::MatrixXd::Constant(1, 1, r);
    for (auto [id, l] : lm) {
      JcbbCandidate c;
      c.landmark = id;
      c.innovation = Eigen::VectorXd::Constant(1, l - 0.0 - z);  // predicted at x = 0
      c.H_pose = Eigen::MatrixXd::Constant(1, 1, -1.0);
      c.H_landmark = Eigen::MatrixXd::Constant(1, 1, 1.0);
      m.candidates.push_back(c);
    }
    return m;
  }
  JcbbCovariance Cov() const {
    JcbbCovariance c;
    c.pose = Eigen::MatrixXd::Constant(1, 1, 1.0);
    c.landmark = [](int) { return Eigen::MatrixXd::Constant(1, 1, 1e-6); };
    return c;
  }
};

TEST(Jcbb, PicksTheJointlyConsistentHypothesisNotNearestNeighbours) {
  World1D w;
  // True pose shift 0.45 m: true landmarks 0 and 1, with +0.1 m noise on the second.
  // Nearest neighbours would pick 0 (|0.45|) and 2 (|-0.45|), which is jointly inconsistent.
  const double shift = 0.45;
  std::vector<JcbbMeasurement> m = {w.Meas(0.0 - shift), w.Meas(1.0 - shift - 0.1)};
  auto res = RunJcbb(m, w.Cov(), {});
  ASSERT_TRUE(res.has_value());
  ASSERT_EQ(res->pairings, 2);
  const int l0 = m[0].candidates[res->assignment[0]].landmark;
  const int l1 = m[1].candidates[res->assignment[1]].landmark;
  EXPECT_EQ(l1, l0 + 1) << l0 << " " << l1;
  EXPECT_LT(res->joint_nis, ChiSquareQuantile(0.99, 2));
}

TEST(Jcbb, IncompatibleMeasurementBecomesNew) {
  World1D w;
  auto cov = w.Cov();
  cov.pose = Eigen::MatrixXd::Constant(1, 1, 0.01);  // pose known to 0.1 m
  std::vector<JcbbMeasurement> m = {w.Meas(1.0), w.Meas(2.5)};  // second is between landmarks
  auto res = RunJcbb(m, cov, {});
  ASSERT_TRUE(res.has_value());
  EXPECT_EQ(res->pairings, 1);
  EXPECT_EQ(m[0].candidates[res->assignment[0]].landmark, 1);
  EXPECT_EQ(res->assignment[1], -1);
}

TEST(Jcbb, CrossCovarianceMakesCorrelatedPairingsCompatible) {
  // Landmark and pose errors fully correlated (landmark mapped from this pose): their
  // difference is certain, so an innovation of 0.3 m is incompatible only when the cross term
  // is used.
  JcbbMeasurement m;
  m.R = Eigen::MatrixXd::Constant(1, 1, 1e-4);
  JcbbCandidate c;
  c.landmark = 0;
  c.innovation = Eigen::VectorXd::Constant(1, 0.3);
  c.H_pose = Eigen::MatrixXd::Constant(1, 1, -1.0);
  c.H_landmark = Eigen::MatrixXd::Constant(1, 1, 1.0);
  m.candidates = {c};
  JcbbCovariance cov;
  cov.pose = Eigen::MatrixXd::Constant(1, 1, 1.0);
  cov.landmark = [](int) { return Eigen::MatrixXd::Constant(1, 1, 1.0); };
  auto without = RunJcbb({m}, cov, {});
  ASSERT_TRUE(without.has_value());
  EXPECT_EQ(without->pairings, 1);
  cov.pose_landmark = [](int) { return Eigen::MatrixXd::Constant(1, 1, 0.999); };
  auto with = RunJcbb({m}, cov, {});
  ASSERT_TRUE(with.has_value());
  EXPECT_EQ(with->pairings, 0);
}

TEST(Jcbb, NanCandidatesAreSkippedAndBadShapesRejected) {
  World1D w;
  auto m = w.Meas(1.0);
  m.candidates[1].innovation(0) = NAN;
  auto res = RunJcbb({m}, w.Cov(), {});
  ASSERT_TRUE(res.has_value());
  EXPECT_NE(m.candidates[res->assignment[0]].landmark, 1);
  auto bad = w.Meas(1.0);
  bad.candidates[0].H_pose = Eigen::MatrixXd::Zero(2, 1);
  EXPECT_FALSE(RunJcbb({bad}, w.Cov(), {}).has_value());
  JcbbOptions o;
  o.confidence = 1.5;
  EXPECT_FALSE(o.Validate().has_value());
  EXPECT_FALSE(RunJcbb({m}, w.Cov(), o).has_value());
}

TEST(Jcbb, NodeBoundIsReported) {
  World1D w;
  std::vector<JcbbMeasurement> m;
  for (int i = 0; i < 8; ++i) m.push_back(w.Meas(0.5 * (i % 4)));
  JcbbOptions o;
  o.max_nodes = 10;
  auto res = RunJcbb(m, w.Cov(), o);
  ASSERT_TRUE(res.has_value());
  EXPECT_TRUE(res->truncated);
  EXPECT_LE(res->nodes, 11);
}

}  // namespace
}  // namespace semnav::slam
