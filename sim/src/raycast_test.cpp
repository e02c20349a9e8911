#include "semnav/sim/raycast.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace semnav::sim {
namespace {

const Eigen::Vector3d kX(1, 0, 0);

TEST(PrimTest, BoxCylinderEllipseSphereEntryDistances) {
  const Eigen::Vector3d o(0, 0, 0.5);
  EXPECT_NEAR(Prim::Box({3, 0}, 0.5, 1.0, 0.0, 0, 1).Intersect(o, kX, 0), 2.5, 1e-12);
  // Rotated by 90 deg: the half length now spans y, the half width x.
  EXPECT_NEAR(Prim::Box({3, 0}, 0.5, 0.2, M_PI / 2, 0, 1).Intersect(o, kX, 0), 2.8, 1e-12);
  EXPECT_NEAR(Prim::Cylinder({3, 0}, 0.25, 0, 1).Intersect(o, kX, 0), 2.75, 1e-12);
  EXPECT_NEAR(Prim::Ellipse({3, 0}, 0.13, 0.22, 0.0, 0, 1).Intersect(o, kX, 0), 2.87, 1e-12);
  EXPECT_NEAR(Prim::Ellipse({3, 0}, 0.13, 0.22, M_PI / 2, 0, 1).Intersect(o, kX, 0), 2.78, 1e-12);
  EXPECT_NEAR(Prim::Sphere({3, 0, 0.5}, 0.1).Intersect(o, kX, 0), 2.9, 1e-12);
  // Capsule: vertical limb hit on its side, horizontal one hit on its end cap, and with a
  // non-unit direction the parameter scales.
  EXPECT_NEAR(Prim::Capsule({3, 0, 0}, {3, 0, 1}, 0.05).Intersect(o, kX, 0), 2.95, 1e-12);
  EXPECT_NEAR(Prim::Capsule({3, 0, 0.5}, {4, 0, 0.5}, 0.05).Intersect(o, kX, 0), 2.95, 1e-12);
  EXPECT_NEAR(Prim::Capsule({3, 0, 0}, {3, 0, 1}, 0.05).Intersect(o, 2 * kX, 0), 1.475, 1e-12);
  EXPECT_TRUE(std::isinf(Prim::Capsule({3, 1, 0}, {3, 1, 1}, 0.05).Intersect(o, kX, 0)));
  // Outside the z range: miss; a ray starting inside: miss.
  EXPECT_TRUE(std::isinf(Prim::Cylinder({3, 0}, 0.25, 0.6, 1).Intersect(o, kX, 0)));
  EXPECT_TRUE(std::isinf(Prim::Cylinder({0, 0}, 0.25, 0, 1).Intersect(o, kX, 0)));
  // Behind: miss.
  EXPECT_TRUE(std::isinf(Prim::Box({-3, 0}, 0.5, 1, 0, 0, 1).Intersect(o, kX, 0)));
  // Looking down onto a can top (cap hit).
  const Eigen::Vector3d down(0, 0, -1);
  EXPECT_NEAR(Prim::Cylinder({0, 0}, 0.03, 0.75, 0.87).Intersect({0, 0, 1.3}, down, 0), 0.43,
              1e-12);
}

TEST(SceneTest, GridTraversalEqualsBruteForce) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-10, 10), unit(0, 1), ang(-M_PI, M_PI);
  std::vector<Prim> prims;
  for (int i = 0; i < 150; ++i) {
    const Eigen::Vector2d c(pos(rng), pos(rng));
    const double z0 = unit(rng), z1 = z0 + 0.1 + 2 * unit(rng);
    switch (i % 5) {
      case 4:
        prims.push_back(Prim::Capsule({c.x(), c.y(), z0 + 0.2},
                                      {c.x() + unit(rng) - 0.5, c.y() + unit(rng) - 0.5, z0 + 1.0},
                                      0.05 + 0.1 * unit(rng)));
        break;
      case 0:
        prims.push_back(
            Prim::Box(c, 0.1 + 3 * unit(rng), 0.05 + 0.2 * unit(rng), ang(rng), z0, z1));
        break;
      case 1:
        prims.push_back(Prim::Cylinder(c, 0.03 + 0.3 * unit(rng), z0, z1));
        break;
      case 2:
        prims.push_back(
            Prim::Ellipse(c, 0.1 + 0.3 * unit(rng), 0.1 + 0.2 * unit(rng), ang(rng), z0, z1));
        break;
      default:
        prims.push_back(Prim::Sphere({c.x(), c.y(), z0 + 0.5}, 0.05 + 0.3 * unit(rng)));
        break;
    }
    prims.back().With(SurfaceKind::kWall, i % 256, kSeenByAll, i);
  }
  Scene scene;
  scene.SetStatic(prims, 0.7);
  int hits = 0;
  for (int r = 0; r < 5000; ++r) {
    const Eigen::Vector3d o(pos(rng), pos(rng), 3 * unit(rng));
    Eigen::Vector3d d(std::cos(ang(rng)), std::sin(ang(rng)), r % 3 == 0 ? 0.0 : unit(rng) - 0.7);
    if (r % 50 == 0) d = Eigen::Vector3d(1e-4, 0, -1);  // nearly vertical
    double best = 25.0;
    int owner = -1;
    for (const Prim& p : prims) {
      const double t = p.Intersect(o, d, 0.0);
      if (t < best) best = t, owner = p.owner;
    }
    const Hit h = scene.Cast(o, d, 0.0, 25.0, kSeenByLaser, /*floor=*/false);
    if (owner < 0) {
      EXPECT_FALSE(h.hit()) << r;
    } else {
      ++hits;
      ASSERT_TRUE(h.hit()) << r;
      EXPECT_NEAR(h.t, best, 1e-9) << r;
      EXPECT_EQ(h.owner, owner) << r;
    }
  }
  EXPECT_GT(hits, 1000);
}

TEST(SceneTest, FloorAndMaskAndDynamicGroups) {
  Scene scene;
  scene.SetStatic(
      {Prim::Box({5, 0}, 0.05, 5, 0, 0, 2).With(SurfaceKind::kWall, 200, kSeenByCamera)});
  scene.AddDynamicGroup(
      {Prim::Cylinder({2, 0}, 0.1, 0, 1).With(SurfaceKind::kPersonLeg, 40, kSeenByLaser, 3)});
  const Eigen::Vector3d o(0, 0, 0.5);
  Hit h = scene.Cast(o, kX, 0, 30, kSeenByLaser, false);
  ASSERT_TRUE(h.hit());
  EXPECT_EQ(h.kind, SurfaceKind::kPersonLeg);
  EXPECT_NEAR(h.t, 1.9, 1e-12);
  h = scene.Cast(o, kX, 0, 30, kSeenByCamera, false);
  EXPECT_EQ(h.kind, SurfaceKind::kWall);
  EXPECT_NEAR(h.t, 4.95, 1e-12);
  h = scene.Cast({0, 0, 1.0}, {1, 0, -1}, 0, 30, kSeenByCamera, true);
  EXPECT_EQ(h.kind, SurfaceKind::kFloor);
  EXPECT_NEAR(h.t, 1.0, 1e-12);
  EXPECT_EQ(h.albedo, scene.floor_albedo);
  // Beyond t_max: no hit.
  EXPECT_FALSE(scene.Cast(o, kX, 0, 4.0, kSeenByCamera, false).hit());
}

}  // namespace
}  // namespace semnav::sim
