#include "semnav/core/motion/unicycle.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav {
namespace {

TEST(Unicycle, StraightLine) {
  const Pose2 p = IntegrateUnicycle({1.0, 1.0, M_PI / 2}, {0.5, 0.0}, 2.0);
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, 2.0, 1e-12);
  EXPECT_NEAR(p.theta, M_PI / 2, 1e-12);
}

TEST(Unicycle, FullCircleReturnsToStart) {
  // v = 1 m/s, w = 1 rad/s: radius 1 m, a full turn takes 2*pi seconds.
  const Pose2 p = IntegrateUnicycle({0.0, 0.0, 0.0}, {1.0, 1.0}, 2 * M_PI);
  EXPECT_NEAR(p.x, 0.0, 1e-9);
  EXPECT_NEAR(p.y, 0.0, 1e-9);
}

TEST(Unicycle, QuarterCircleEndsOnTheArc) {
  const Pose2 p = IntegrateUnicycle({0.0, 0.0, 0.0}, {1.0, 1.0}, M_PI / 2);
  EXPECT_NEAR(p.x, 1.0, 1e-9);
  EXPECT_NEAR(p.y, 1.0, 1e-9);
  EXPECT_NEAR(p.theta, M_PI / 2, 1e-9);
}

TEST(Unicycle, ManySmallStepsMatchOneBigStep) {
  Pose2 p{0.2, -0.3, 0.4};
  const Twist2 t{0.8, -0.6};
  for (int i = 0; i < 1000; ++i) p = IntegrateUnicycle(p, t, 0.003);
  const Pose2 q = IntegrateUnicycle({0.2, -0.3, 0.4}, t, 3.0);
  EXPECT_NEAR(p.x, q.x, 1e-9);
  EXPECT_NEAR(p.y, q.y, 1e-9);
  EXPECT_NEAR(p.theta, q.theta, 1e-9);
}

TEST(Unicycle, ClampVelocityEnforcesLimitsAndRejectsNonFinite) {
  UnicycleLimits lim;
  Twist2 t = ClampVelocity({5.0, -9.0}, lim);
  EXPECT_DOUBLE_EQ(t.linear, lim.max_linear);
  EXPECT_DOUBLE_EQ(t.angular, -lim.max_angular);
  t = ClampVelocity({-5.0, NAN}, lim);
  EXPECT_DOUBLE_EQ(t.linear, lim.min_linear);
  EXPECT_DOUBLE_EQ(t.angular, 0.0);
}

TEST(Unicycle, StepVelocityRespectsAcceleration) {
  UnicycleLimits lim;
  lim.max_linear_accel = 1.0;
  lim.max_angular_accel = 2.0;
  Twist2 v;
  int steps = 0;
  while (v.linear < lim.max_linear - 1e-12) {
    const Twist2 next = StepVelocity(v, {10.0, 10.0}, 0.1, lim);
    EXPECT_LE(next.linear - v.linear, 0.1 + 1e-12);
    EXPECT_LE(next.angular - v.angular, 0.2 + 1e-12);
    v = next;
    ++steps;
  }
  EXPECT_EQ(steps, 10);  // 1 m/s at 1 m/s^2 in 0.1 s steps
  EXPECT_DOUBLE_EQ(v.angular, lim.max_angular);
}

TEST(Unicycle, LimitsValidate) {
  UnicycleLimits lim;
  EXPECT_TRUE(lim.Validate().has_value());
  lim.max_linear = -1;
  EXPECT_FALSE(lim.Validate().has_value());
  lim = {};
  lim.max_angular_accel = NAN;
  EXPECT_FALSE(lim.Validate().has_value());
}

}  // namespace
}  // namespace semnav
