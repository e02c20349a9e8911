#include "semnav/core/mapping/hull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace semnav::mapping {
namespace {

std::vector<Eigen::Vector3d> Rect(double x0, double y0, double x1, double y1, double z) {
  return {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
}

TEST(ConvexHull2D, SquareWithInteriorAndCollinearPoints) {
  std::vector<Eigen::Vector2d> pts = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.5},
                                      {0.5, 0},  // collinear on an edge
                                      {0.2, 0.7}, {1, 1}};
  const auto hull = ConvexHull2D(pts);
  ASSERT_EQ(hull.size(), 4u);
  EXPECT_NEAR(PolygonArea2D(hull), 1.0, 1e-12);  // CCW: positive
}

TEST(ConvexHull2D, DegenerateInputs) {
  EXPECT_TRUE(ConvexHull2D({}).empty());
  EXPECT_EQ(ConvexHull2D({{1, 2}}).size(), 1u);
  EXPECT_EQ(ConvexHull2D({{1, 2}, {1, 2}}).size(), 1u);
  const auto line = ConvexHull2D({{0, 0}, {1, 1}, {2, 2}, {0.5, 0.5}});
  ASSERT_EQ(line.size(), 2u);
  EXPECT_TRUE(line[1].isApprox(Eigen::Vector2d(2, 2)));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ConvexHull2D({{nan, 0}, {0, 0}, {1, 0}, {0, 1}}).size(), 3u);
}

TEST(ConvexHull2D, RandomPointsAllInside) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 500; ++i) pts.emplace_back(u(rng), u(rng));
  const auto hull = ConvexHull2D(pts);
  ASSERT_GE(hull.size(), 3u);
  for (const auto& p : pts)
    for (size_t i = 0; i < hull.size(); ++i) {
      const auto& a = hull[i];
      const auto& b = hull[(i + 1) % hull.size()];
      EXPECT_GE((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x(), -1e-12);
    }
}

TEST(ProjectOntoPlane, LandsOnPlane) {
  const Eigen::Vector4d plane(0, 0, 1, -0.75);  // z = 0.75
  const auto out = ProjectOntoPlane({{1, 2, 3}, {-1, 0, 0.7}}, plane);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[0].z(), 0.75, 1e-12);
  EXPECT_NEAR(out[0].x(), 1, 1e-12);
  EXPECT_NEAR(out[1].z(), 0.75, 1e-12);
  // A tilted, unnormalized plane: x + y = 2.
  const auto t = ProjectOntoPlane({{0, 0, 5}}, Eigen::Vector4d(2, 2, 0, -4));
  EXPECT_NEAR(t[0].x() + t[0].y(), 2.0, 1e-12);
  EXPECT_NEAR(t[0].z(), 5.0, 1e-12);
}

TEST(GrowHull, UnionOfTwoHalvesOfATable) {
  const Eigen::Vector4d plane(0, 0, 1, -0.75);
  const auto left = Rect(0, 0, 0.8, 0.8, 0.75);
  // The measured right half comes in slightly off the plane (z = 0.78): projected along n.
  const auto right = Rect(0.7, 0, 1.6, 0.8, 0.78);
  const auto grown = GrowHull(plane, left, right);
  ASSERT_EQ(grown.size(), 4u);
  EXPECT_NEAR(HullArea(grown), 1.6 * 0.8, 1e-9);
  for (const auto& v : grown) EXPECT_NEAR(v.z(), 0.75, 1e-12);
  // Growing by a hull inside the landmark changes nothing.
  EXPECT_NEAR(HullArea(GrowHull(plane, grown, Rect(0.2, 0.2, 0.4, 0.4, 0.75))), 1.28, 1e-9);
  // Growing an empty landmark gives the measured hull on the plane.
  EXPECT_NEAR(HullArea(GrowHull(plane, {}, right)), 0.9 * 0.8, 1e-9);
}

TEST(HullArea, VerticalWallPatch) {
  // A 2 m x 1.5 m patch of the wall x = 3.
  const std::vector<Eigen::Vector3d> wall = {{3, 0, 0}, {3, 2, 0}, {3, 2, 1.5}, {3, 0, 1.5}};
  EXPECT_NEAR(HullArea(wall), 3.0, 1e-12);
  EXPECT_NEAR(std::abs(HullNormal(wall).x()), 1.0, 1e-12);
  EXPECT_EQ(HullArea({}), 0.0);
}

TEST(HullsOverlap, CoplanarTablesStaySeparate) {
  const auto t1 = Rect(0, 0, 1.6, 0.8, 0.75);
  const auto t2 = Rect(2.7, 0, 4.3, 0.8, 0.75);  // 1.1 m gap
  EXPECT_FALSE(HullsOverlap(t1, t2, 0.1));
  EXPECT_FALSE(HullsOverlap(t1, t2, Eigen::Vector4d(0, 0, 1, -0.75), 1.0));
  EXPECT_TRUE(HullsOverlap(t1, t2, Eigen::Vector4d(0, 0, 1, -0.75), 1.2));
  EXPECT_TRUE(HullsOverlap(t1, Rect(1.5, 0.1, 2.0, 0.5, 0.75), 0.0));  // intersecting
  EXPECT_TRUE(HullsOverlap(t1, Rect(0.2, 0.2, 0.4, 0.4, 0.75), 0.0));  // contained
  EXPECT_TRUE(HullsOverlap(Rect(0.2, 0.2, 0.4, 0.4, 0.75), t1, 0.0));  // container second
  EXPECT_TRUE(HullsOverlap(t1, Rect(1.65, 0, 2, 0.8, 0.75), 0.1));     // 5 cm apart
  EXPECT_FALSE(HullsOverlap(t1, {}, 10.0));
}

TEST(ConvexPolygonDistance2D, Exact) {
  const std::vector<Eigen::Vector2d> sq = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const std::vector<Eigen::Vector2d> far = {{4, 5}, {5, 5}, {5, 6}};  // corner (1,1)-(4,5): 5
  EXPECT_NEAR(ConvexPolygonDistance2D(sq, far), 5.0, 1e-12);
  EXPECT_NEAR(ConvexPolygonDistance2D(sq, {{3, 0.5}}), 2.0, 1e-12);
  // Clockwise input is accepted.
  std::vector<Eigen::Vector2d> cw(sq.rbegin(), sq.rend());
  EXPECT_EQ(ConvexPolygonDistance2D(cw, {{0.5, 0.5}}), 0.0);
}

}  // namespace
}  // namespace semnav::mapping
