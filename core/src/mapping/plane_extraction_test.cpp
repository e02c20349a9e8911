#include "semnav/core/mapping/plane_extraction.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <random>

#include "semnav/core/mapping/hull.h"

namespace semnav::mapping {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Camera 1.3 m above the base origin looking along +x, tilted down by `tilt`.
Eigen::Isometry3d CameraInBase(double tilt) {
  Eigen::Matrix3d optical_to_level;
  optical_to_level.col(0) = Eigen::Vector3d(0, -1, 0);  // optical x = right
  optical_to_level.col(1) = Eigen::Vector3d(0, 0, -1);  // optical y = down
  optical_to_level.col(2) = Eigen::Vector3d(1, 0, 0);   // optical z = forward
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()).toRotationMatrix() * optical_to_level;
  t.translation() = Eigen::Vector3d(0, 0, 1.3);
  return t;
}

// Depth noise of a scene: sigma0 + sigma2 * z^2 (m) along the ray at depth z.
struct DepthNoise {
  double sigma0 = 0.003;
  double sigma2 = 0.0;
};

// Ray-casts floor z = 0, a wall x = wall_x and a table top z = 0.75 over x in [1.8, 2.6],
// y in [-0.8, 0.8] (area 1.28 m^2) into an organized cloud, up to max_depth (m).
RgbdFrame RenderScene(DepthNoise noise_model, std::uint64_t seed, double tilt = 0.35,
                      double wall_x = 4.0, double max_depth = 6.0) {
  RgbdFrame f;
  f.intrinsics = {640, 480, 525.0, 525.0, 319.5, 239.5};
  f.camera_in_base = CameraInBase(tilt);
  const Eigen::Isometry3d base_to_cam = f.camera_in_base.inverse();
  const Eigen::Vector3d o = f.camera_in_base.translation();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  f.points.assign(640 * 480, Eigen::Vector3f(kNaN, kNaN, kNaN));
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d ray_cam((u - 319.5) / 525.0, (v - 239.5) / 525.0, 1.0);
      const Eigen::Vector3d dir = f.camera_in_base.linear() * ray_cam;
      double best = std::numeric_limits<double>::infinity();
      auto consider = [&](double t, bool ok) {
        if (ok && t > 0 && t < best) best = t;
      };
      if (dir.z() < 0) consider(-o.z() / dir.z(), true);
      if (dir.x() > 0) consider((wall_x - o.x()) / dir.x(), true);
      if (dir.z() < 0) {
        const double t = (0.75 - o.z()) / dir.z();
        const Eigen::Vector3d p = o + t * dir;
        consider(t, p.x() >= 1.8 && p.x() <= 2.6 && std::abs(p.y()) <= 0.8);
      }
      if (!std::isfinite(best)) continue;
      const Eigen::Vector3d p = o + best * dir;
      Eigen::Vector3d pc = base_to_cam * p;
      if (pc.z() > max_depth) continue;
      const double sigma = noise_model.sigma0 + noise_model.sigma2 * pc.z() * pc.z();
      pc *= 1.0 + sigma * noise(rng) / pc.z();  // noise along the ray, sigma in depth
      f.points[static_cast<size_t>(v) * 640 + u] = pc.cast<float>();
    }
  return f;
}

const PlaneMeasurement* Find(const std::vector<PlaneMeasurement>& planes, const Eigen::Vector3d& n,
                             double d) {
  for (const auto& p : planes)
    if (p.coefficients.head<3>().dot(n) > std::cos(0.05) && std::abs(p.coefficients[3] - d) < 0.05)
      return &p;
  return nullptr;
}

TEST(ExtractPlanes, FloorWallAndTableOfASyntheticScene) {
  const RgbdFrame frame = RenderScene({}, 7);
  const auto planes = ExtractPlanes(frame, PlaneExtractionOptions{});
  ASSERT_TRUE(planes.has_value()) << planes.error().message;
  // Normals point towards the sensor: floor up, table up, wall back towards -x.
  const auto* floor = Find(*planes, {0, 0, 1}, 0.0);
  const auto* table = Find(*planes, {0, 0, 1}, -0.75);
  const auto* wall = Find(*planes, {-1, 0, 0}, 4.0);
  ASSERT_NE(floor, nullptr);
  ASSERT_NE(table, nullptr);
  ASSERT_NE(wall, nullptr);
  EXPECT_NEAR(table->coefficients[3], -0.75, 0.01);
  EXPECT_NEAR(wall->coefficients[3], 4.0, 0.02);
  EXPECT_NEAR(floor->coefficients[3], 0.0, 0.01);
  EXPECT_NEAR(table->coefficients.head<3>().norm(), 1.0, 1e-9);
  EXPECT_NEAR(HullArea(table->hull), 1.28, 0.05 * 1.28);
  // The inlier centroid (denser near the camera) lies on the top's footprint.
  EXPECT_GT(table->centroid.x(), 1.8);
  EXPECT_LT(table->centroid.x(), 2.6);
  EXPECT_NEAR(table->centroid.y(), 0.0, 0.05);
  for (const auto& v : table->hull) EXPECT_NEAR(v.z(), 0.75, 0.01);
  // The hull is ordered: consistent turn direction around the normal.
  const Eigen::Vector3d hn = HullNormal(table->hull);
  EXPECT_GT(std::abs(hn.z()), 0.99);
  // Covariance: symmetric PSD, small, d variance of the order sigma^2 / N_eff.
  const Eigen::Matrix4d& c = table->covariance;
  EXPECT_TRUE(c.isApprox(c.transpose()));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(c);
  EXPECT_GE(es.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(c(3, 3), 1e-4);
  EXPECT_GT(c(3, 3), 1e-9);
  EXPECT_GE(table->inliers, 2000);
  // Largest first.
  for (size_t i = 1; i < planes->size(); ++i) EXPECT_GE((*planes)[i - 1].inliers, (*planes)[i].inliers);
}

// Both segmenters on the same frame: the same three planes, the cells' inliers a superset of
// nearly all of PCL's.
TEST(ExtractPlanes, CellsAgreeWithPclOnTheSyntheticScene) {
  const RgbdFrame frame = RenderScene({}, 7);
  const int w = frame.intrinsics.width, h = frame.intrinsics.height;
  PlaneExtractionOptions cells_opt, pcl_opt;
  cells_opt.segmenter = PlaneSegmenter::kCells;
  pcl_opt.segmenter = PlaneSegmenter::kPcl;
  std::vector<std::vector<int>> cells_pix, pcl_pix;
  const auto cells = ExtractPlanesOrganized(w, h, frame.points, cells_opt, frame.camera_in_base,
                                            0.0, &cells_pix);
  const auto pcl = ExtractPlanesOrganized(w, h, frame.points, pcl_opt, frame.camera_in_base, 0.0,
                                          &pcl_pix);
  ASSERT_TRUE(cells && pcl);
  ASSERT_EQ(cells_pix.size(), cells->size());
  ASSERT_EQ(pcl_pix.size(), pcl->size());
  for (const auto& [n, d] : {std::pair{Eigen::Vector3d(0, 0, 1), 0.0},
                             std::pair{Eigen::Vector3d(0, 0, 1), -0.75},
                             std::pair{Eigen::Vector3d(-1, 0, 0), 4.0}}) {
    const auto* c = Find(*cells, n, d);
    const auto* p = Find(*pcl, n, d);
    ASSERT_NE(c, nullptr) << d;
    ASSERT_NE(p, nullptr) << d;
    EXPECT_GT(c->coefficients.head<3>().dot(p->coefficients.head<3>()), std::cos(2 * M_PI / 180));
    const auto& a = cells_pix[static_cast<size_t>(c - cells->data())];
    const auto& b = pcl_pix[static_cast<size_t>(p - pcl->data())];
    EXPECT_EQ(static_cast<int>(a.size()), c->inliers);
    ASSERT_TRUE(std::is_sorted(a.begin(), a.end()));
    std::vector<int> shared;
    std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(shared));
    EXPECT_GE(static_cast<double>(shared.size()), 0.9 * static_cast<double>(b.size())) << d;
    EXPECT_GE(static_cast<double>(shared.size()), 0.9 * static_cast<double>(a.size())) << d;
  }
}

// A wall 6.5 m away seen with a Kinect-like range noise (sigma_z = 1.2 mm + 1.9e-3 z^2, 8 cm at
// 6.5 m): PCL's fixed neighbour tolerances (3 deg, 2 cm) segment no wall, the cells' tolerances
// scale with sigma_z and find it.
TEST(ExtractPlanes, FarWallWithTheDepthNoiseModel) {
  const RgbdFrame frame = RenderScene({0.0012, 0.0019}, 3, /*tilt=*/0.05, /*wall_x=*/6.5,
                                      /*max_depth=*/8.0);
  PlaneExtractionOptions pcl_opt;
  pcl_opt.segmenter = PlaneSegmenter::kPcl;
  const auto pcl = ExtractPlanes(frame, pcl_opt);
  ASSERT_TRUE(pcl.has_value());
  EXPECT_EQ(Find(*pcl, {-1, 0, 0}, 6.5), nullptr);
  PlaneExtractionOptions cells_opt;
  cells_opt.segmenter = PlaneSegmenter::kCells;
  const auto cells = ExtractPlanes(frame, cells_opt);
  ASSERT_TRUE(cells.has_value());
  const auto* wall = Find(*cells, {-1, 0, 0}, 6.5);
  ASSERT_NE(wall, nullptr);
  EXPECT_GT(-wall->coefficients[0], std::cos(M_PI / 180));
  EXPECT_NEAR(wall->coefficients[3], 6.5, 0.03);
  EXPECT_GT(wall->inliers, 20000);
}

TEST(ExtractPlanes, SkipFloorOption) {
  const RgbdFrame frame = RenderScene({}, 8);
  PlaneExtractionOptions opt;
  opt.skip_floor = true;
  const auto planes = ExtractPlanes(frame, opt);
  ASSERT_TRUE(planes.has_value());
  EXPECT_EQ(Find(*planes, {0, 0, 1}, 0.0), nullptr);
  EXPECT_NE(Find(*planes, {0, 0, 1}, -0.75), nullptr);
  EXPECT_TRUE(IsFloorPlane(Eigen::Vector4d(0, 0, 1, 0.02), opt));
  EXPECT_FALSE(IsFloorPlane(Eigen::Vector4d(0, 0, 1, -0.75), opt));
  EXPECT_FALSE(IsFloorPlane(Eigen::Vector4d(1, 0, 0, 0.0), opt));
}

TEST(ExtractPlanes, EmptyNanAndBadInput) {
  RgbdFrame frame;
  frame.intrinsics = {640, 480, 525, 525, 319.5, 239.5};
  frame.points.assign(640 * 480, Eigen::Vector3f(kNaN, kNaN, kNaN));
  auto r = ExtractPlanes(frame, PlaneExtractionOptions{});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->empty());
  frame.points.resize(100);
  r = ExtractPlanes(frame, PlaneExtractionOptions{});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  frame.points.clear();
  frame.intrinsics.width = frame.intrinsics.height = 0;
  EXPECT_FALSE(ExtractPlanes(frame, PlaneExtractionOptions{}).has_value());
  PlaneExtractionOptions bad;
  bad.min_inliers = 0;
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.angular_threshold = std::nan("");
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.cell_size = 2;
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.cell_min_valid_fraction = 0.0;
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.cell_planarity_factor = std::nan("");
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.cell_angle_threshold = M_PI / 2;
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.refine_distance_factor = -1.0;
  EXPECT_FALSE(bad.Validate().has_value());
  bad = {};
  bad.segmenter = static_cast<PlaneSegmenter>(7);
  EXPECT_FALSE(bad.Validate().has_value());
  EXPECT_TRUE(PlaneExtractionOptions{}.Validate().has_value());
}

TEST(FitPlaneRansac, RecoversPlaneAmongOutliersDeterministically) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.005);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  const double d = -1.5;
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i)
    pts.push_back((-d * n + 2 * u(rng) * a + 2 * u(rng) * b + g(rng) * n).cast<float>());
  for (int i = 0; i < 1500; ++i) pts.push_back(Eigen::Vector3d(3 * u(rng), 3 * u(rng), 3 * u(rng)).cast<float>());
  pts.push_back(Eigen::Vector3f(kNaN, 0, 0));
  const auto r1 = FitPlaneRansac(pts, RansacPlaneOptions{}, 5);
  ASSERT_TRUE(r1.has_value()) << r1.error().message;
  // Oriented towards the origin viewpoint: n . 0 + d > 0.
  EXPECT_GT(r1->coefficients[3], 0.0);
  EXPECT_GT(std::abs(r1->coefficients.head<3>().dot(n)), std::cos(0.01));
  EXPECT_NEAR(std::abs(r1->coefficients[3]), 1.5, 0.01);
  EXPECT_GE(r1->inliers, 3000);
  EXPECT_LT(r1->inliers, 3000 + 200);
  const auto r2 = FitPlaneRansac(pts, RansacPlaneOptions{}, 5);
  ASSERT_TRUE(r2.has_value());
  EXPECT_EQ(r1->coefficients, r2->coefficients);
  EXPECT_EQ(r1->inliers, r2->inliers);
  EXPECT_FALSE(FitPlaneRansac({}, RansacPlaneOptions{}, 1).has_value());
  EXPECT_FALSE(FitPlaneRansac({Eigen::Vector3f(kNaN, kNaN, kNaN)}, RansacPlaneOptions{}, 1).has_value());
}

TEST(FitPlaneLeastSquares, DegenerateAndCovarianceScaling) {
  EXPECT_FALSE(FitPlaneLeastSquares({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}, {0, 0, 5}, 0.01, 1000).has_value());
  std::vector<Eigen::Vector3d> small, large;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 10; ++j) {
      small.emplace_back(0.01 * i, 0.01 * j, 1.0);
      large.emplace_back(0.1 * i, 0.1 * j, 1.0);
    }
  const auto s = FitPlaneLeastSquares(small, {0, 0, 5}, 0.01, 1000);
  const auto l = FitPlaneLeastSquares(large, {0, 0, 5}, 0.01, 1000);
  ASSERT_TRUE(s && l);
  EXPECT_NEAR(s->coefficients[2], 1.0, 1e-9);  // towards the viewpoint above
  EXPECT_NEAR(s->coefficients[3], -1.0, 1e-9);
  // A 10x wider patch pins the normal 10x better (std), i.e. 100x in variance.
  EXPECT_NEAR(s->covariance(0, 0) / l->covariance(0, 0), 100.0, 1.0);
  EXPECT_EQ(s->hull.size(), 4u);
}

}  // namespace
}  // namespace semnav::mapping
