#include "semnav/core/types.h"

#include <gtest/gtest.h>

#include <cmath>

namespace semnav {
namespace {

TEST(Types, WrapAngleStaysInHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(0.5), 0.5, 1e-12);
  EXPECT_NEAR(WrapAngle(2 * M_PI + 0.25), 0.25, 1e-12);
}

TEST(Types, ComposeWithInverseIsIdentity) {
  const Pose2 p{1.5, -2.0, 0.7};
  const Pose2 q = Compose(p, Inverse(p));
  EXPECT_NEAR(q.x, 0.0, 1e-12);
  EXPECT_NEAR(q.y, 0.0, 1e-12);
  EXPECT_NEAR(q.theta, 0.0, 1e-12);
}

TEST(Types, TransformPointRotatesThenTranslates) {
  const Eigen::Vector2d p = TransformPoint({1.0, 2.0, M_PI / 2}, {1.0, 0.0});
  EXPECT_NEAR(p.x(), 1.0, 1e-12);
  EXPECT_NEAR(p.y(), 3.0, 1e-12);
}

TEST(Types, OccupancyGridCellLookup) {
  OccupancyGrid g;
  g.resolution = 0.05;
  g.origin = {-1.0, -2.0};
  g.width = 40;
  g.height = 80;
  const Eigen::Vector2i c = g.CellOf({-0.97, -1.0});
  EXPECT_EQ(c.x(), 0);
  EXPECT_EQ(c.y(), 20);
  EXPECT_TRUE(g.InBounds(c.x(), c.y()));
  EXPECT_FALSE(g.InBounds(-1, 0));
  const Eigen::Vector2d center = g.CellCenter(0, 20);
  EXPECT_NEAR(center.x(), -0.975, 1e-12);
  EXPECT_NEAR(center.y(), -0.975, 1e-12);
}

}  // namespace
}  // namespace semnav
