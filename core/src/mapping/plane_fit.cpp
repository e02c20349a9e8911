// Least-squares and RANSAC plane fitting (no PCL: pure Eigen), the covariance model of
// plane_extraction.h and the option checks.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "semnav/core/mapping/hull.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "plane_fit_internal.h"

namespace semnav::mapping {

Status PlaneExtractionOptions::Validate() const {
  if (!(normal_max_depth_change > 0.0f)) return MakeError(ErrorCode::kInvalidArgument, "normal_max_depth_change must be > 0");
  if (!(normal_smoothing_size > 0.0f)) return MakeError(ErrorCode::kInvalidArgument, "normal_smoothing_size must be > 0");
  if (min_inliers < 3) return MakeError(ErrorCode::kInvalidArgument, "min_inliers must be >= 3");
  if (!(angular_threshold > 0.0 && angular_threshold < M_PI / 2)) return MakeError(ErrorCode::kInvalidArgument, "angular_threshold must be in (0, pi/2)");
  if (!(distance_threshold > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "distance_threshold must be > 0");
  if (!(max_curvature > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "max_curvature must be > 0");
  if (!std::isfinite(refit_outlier_distance)) return MakeError(ErrorCode::kInvalidArgument, "refit_outlier_distance must be finite");
  if (!(floor_normal_tolerance >= 0.0 && floor_height_tolerance >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "floor tolerances must be >= 0");
  if (!(range_sigma0 >= 0.0 && range_sigma2 >= 0.0 && range_sigma0 + range_sigma2 > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "range sigmas must be >= 0, not both 0");
  if (max_effective_inliers < 3) return MakeError(ErrorCode::kInvalidArgument, "max_effective_inliers must be >= 3");
  if (max_planes < 1) return MakeError(ErrorCode::kInvalidArgument, "max_planes must be >= 1");
  if (segmenter != PlaneSegmenter::kCells && segmenter != PlaneSegmenter::kPcl)
    return MakeError(ErrorCode::kInvalidArgument, "segmenter must be kCells or kPcl");
  if (cell_size < 3 || cell_size > 256)
    return MakeError(ErrorCode::kInvalidArgument, "cell_size must be in [3, 256] px");
  if (!(cell_min_valid_fraction > 0.0 && cell_min_valid_fraction <= 1.0))
    return MakeError(ErrorCode::kInvalidArgument, "cell_min_valid_fraction must be in (0, 1]");
  if (!(cell_planarity_factor > 0.0 && std::isfinite(cell_planarity_factor)))
    return MakeError(ErrorCode::kInvalidArgument, "cell_planarity_factor must be > 0");
  if (!(cell_angle_threshold > 0.0 && cell_angle_threshold < M_PI / 2))
    return MakeError(ErrorCode::kInvalidArgument, "cell_angle_threshold must be in (0, pi/2)");
  if (!(cell_min_extent_factor > 0.0 && std::isfinite(cell_min_extent_factor)))
    return MakeError(ErrorCode::kInvalidArgument, "cell_min_extent_factor must be > 0");
  if (refine_reach_cells < 0 || refine_reach_cells > 8)
    return MakeError(ErrorCode::kInvalidArgument, "refine_reach_cells must be in [0, 8]");
  if (!(cell_min_kept_fraction >= 0.0 && cell_min_kept_fraction <= 1.0))
    return MakeError(ErrorCode::kInvalidArgument, "cell_min_kept_fraction must be in [0, 1]");
  if (!(refine_distance_factor > 0.0 && std::isfinite(refine_distance_factor)))
    return MakeError(ErrorCode::kInvalidArgument, "refine_distance_factor must be > 0");
  return OkStatus();
}

Status RansacPlaneOptions::Validate() const {
  if (!(distance_threshold > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "distance_threshold must be > 0");
  if (max_iterations < 1) return MakeError(ErrorCode::kInvalidArgument, "max_iterations must be >= 1");
  if (min_inliers < 3) return MakeError(ErrorCode::kInvalidArgument, "min_inliers must be >= 3");
  if (!(range_sigma > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "range_sigma must be > 0");
  if (max_effective_inliers < 3) return MakeError(ErrorCode::kInvalidArgument, "max_effective_inliers must be >= 3");
  return OkStatus();
}

bool IsFloorPlane(const Eigen::Vector4d& plane, const PlaneExtractionOptions& options) {
  const Eigen::Vector3d n = plane.head<3>().normalized();
  const double angle = std::acos(std::clamp(std::abs(n.z()), 0.0, 1.0));
  return angle <= options.floor_normal_tolerance &&
         std::abs(plane[3] / plane.head<3>().norm()) <= options.floor_height_tolerance;
}

namespace internal {

Result<PlaneMeasurement> FitPlane(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector3d>& hull_points,
                                  const Eigen::Vector3d& viewpoint, double point_sigma,
                                  int max_effective_inliers, bool with_hull) {
  // One pass: sums about the first finite point (shifted, so no cancellation at range), then
  // the centroid and the scatter about it.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : points)
    if (p.allFinite()) {
      origin = p;
      break;
    }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  size_t n = 0;
  for (const auto& p : points)
    if (p.allFinite()) {
      const Eigen::Vector3d r = p - origin;
      sum += r;
      outer.noalias() += r * r.transpose();
      ++n;
    }
  if (n < 3) return MakeError(ErrorCode::kInvalidArgument, "plane fit needs >= 3 finite points");
  const Eigen::Vector3d mean = sum / static_cast<double>(n);
  const Eigen::Matrix3d scatter = outer / static_cast<double>(n) - mean * mean.transpose();
  PlaneScatter sc{origin + mean, scatter, n};
  auto m = FitPlaneScatter(sc, viewpoint, point_sigma, max_effective_inliers);
  if (m && with_hull)
    m->hull = ConvexHullOnPlane(hull_points.empty() ? points : hull_points, m->coefficients);
  return m;
}

Result<PlaneMeasurement> FitPlaneScatter(const PlaneScatter& sc, const Eigen::Vector3d& viewpoint,
                                         double point_sigma, int max_effective_inliers) {
  const size_t n = sc.count;
  if (n < 3) return MakeError(ErrorCode::kInvalidArgument, "plane fit needs >= 3 finite points");
  const Eigen::Vector3d& c = sc.centroid;
  const Eigen::Matrix3d& scatter = sc.scatter;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter);
  const Eigen::Vector3d l = es.eigenvalues();  // ascending
  if (!(l[1] > 1e-12)) return MakeError(ErrorCode::kInvalidArgument, "degenerate (collinear) points");
  Eigen::Vector3d normal = es.eigenvectors().col(0).normalized();
  Eigen::Vector3d e1 = es.eigenvectors().col(1), e2 = es.eigenvectors().col(2);
  double d = -normal.dot(c);
  if (normal.dot(viewpoint) + d < 0) normal = -normal, d = -d;

  PlaneMeasurement m;
  m.coefficients << normal, d;
  m.centroid = c;
  m.inliers = static_cast<int>(n);
  const double sigma2 = std::max(std::max(l[0], 0.0), point_sigma * point_sigma);
  const double neff = static_cast<double>(std::min<size_t>(n, static_cast<size_t>(max_effective_inliers)));
  Eigen::Matrix<double, 4, 3> J;
  J.block<3, 1>(0, 0) = e1;
  J.block<3, 1>(0, 1) = e2;
  J.block<3, 1>(0, 2).setZero();
  J(3, 0) = -e1.dot(c);
  J(3, 1) = -e2.dot(c);
  J(3, 2) = -1.0;
  const Eigen::Vector3d var(sigma2 / (neff * l[1]), sigma2 / (neff * l[2]), sigma2 / neff);
  m.covariance = J * var.asDiagonal() * J.transpose() + 1e-12 * Eigen::Matrix4d::Identity();
  return m;
}

}  // namespace internal

Result<PlaneMeasurement> FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points,
                                              const Eigen::Vector3d& viewpoint,
                                              double point_sigma, int max_effective_inliers) {
  return internal::FitPlane(points, {}, viewpoint, point_sigma, std::max(3, max_effective_inliers));
}

Result<PlaneMeasurement> FitPlaneRansac(const std::vector<Eigen::Vector3f>& points,
                                        const RansacPlaneOptions& options, std::uint64_t seed,
                                        const Eigen::Vector3d& viewpoint) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(points.size());
  for (const auto& p : points)
    if (p.allFinite()) pts.push_back(p.cast<double>());
  if (pts.size() < static_cast<size_t>(options.min_inliers) || pts.size() < 3)
    return MakeError(ErrorCode::kNotFound, "too few finite points for a plane");

  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, pts.size() - 1);
  const double thr = options.distance_threshold;
  size_t best_count = 0;
  Eigen::Vector4d best(0, 0, 1, 0);
  int needed = options.max_iterations;
  for (int it = 0; it < needed && it < options.max_iterations; ++it) {
    const size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    Eigen::Vector3d nrm = (pts[j] - pts[i]).cross(pts[k] - pts[i]);
    const double len = nrm.norm();
    if (!(len > 1e-12)) continue;
    nrm /= len;
    const double d = -nrm.dot(pts[i]);
    size_t count = 0;
    for (const auto& p : pts) count += std::abs(nrm.dot(p) + d) <= thr;
    if (count > best_count) {
      best_count = count;
      best << nrm, d;
      // Adaptive stop at 99% confidence of having drawn an all-inlier sample.
      const double w = static_cast<double>(count) / static_cast<double>(pts.size());
      const double denom = std::log(std::max(1e-12, 1.0 - w * w * w));
      if (denom < 0) needed = static_cast<int>(std::min<double>(options.max_iterations, std::ceil(std::log(0.01) / denom)));
    }
  }
  if (best_count < static_cast<size_t>(options.min_inliers))
    return MakeError(ErrorCode::kNotFound, "no plane with enough inliers");
  // Refit on the inliers twice (inliers recounted against the refined plane).
  PlaneMeasurement m;
  Eigen::Vector4d plane = best;
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Vector3d> in;
    for (const auto& p : pts)
      if (std::abs(plane.head<3>().dot(p) + plane[3]) <= thr) in.push_back(p);
    if (in.size() < static_cast<size_t>(options.min_inliers)) break;
    auto fit = internal::FitPlane(in, {}, viewpoint, options.range_sigma, options.max_effective_inliers);
    if (!fit) break;
    m = std::move(*fit);
    plane = m.coefficients;
  }
  if (m.inliers < options.min_inliers) return MakeError(ErrorCode::kNotFound, "refit lost the plane");
  return m;
}

}  // namespace semnav::mapping
