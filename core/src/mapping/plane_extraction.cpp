// Organized plane extraction with PCL (the only PCL translation unit of the mapping front end).
#include "semnav/core/mapping/plane_extraction.h"

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include <algorithm>
#include <cmath>

#include "plane_fit_internal.h"

namespace semnav::mapping {

Result<std::vector<PlaneMeasurement>> ExtractPlanesOrganized(
    int width, int height, const std::vector<Eigen::Vector3f>& points,
    const PlaneExtractionOptions& options, const Eigen::Isometry3d& sensor_in_base,
    double stamp) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (width <= 0 || height <= 0 ||
      points.size() != static_cast<size_t>(width) * static_cast<size_t>(height))
    return MakeError(ErrorCode::kInvalidArgument, "organized cloud size does not match width x height");
  if (width < 3 || height < 3) return std::vector<PlaneMeasurement>{};

  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->width = static_cast<std::uint32_t>(width);
  cloud->height = static_cast<std::uint32_t>(height);
  cloud->is_dense = false;
  cloud->points.resize(points.size());
  size_t finite = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    auto& q = cloud->points[i];
    if (p.allFinite()) {
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      ++finite;
    } else {
      q.x = q.y = q.z = std::numeric_limits<float>::quiet_NaN();
    }
  }
  std::vector<PlaneMeasurement> out;
  if (finite < static_cast<size_t>(options.min_inliers)) return out;

  auto normals = pcl::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
  ne.setMaxDepthChangeFactor(options.normal_max_depth_change);
  ne.setNormalSmoothingSize(options.normal_smoothing_size);
  ne.setDepthDependentSmoothing(options.depth_dependent_smoothing);
  ne.setInputCloud(cloud);
  ne.compute(*normals);

  pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label> mps;
  mps.setMinInliers(static_cast<unsigned>(options.min_inliers));
  mps.setAngularThreshold(options.angular_threshold);
  mps.setDistanceThreshold(options.distance_threshold);
  mps.setMaximumCurvature(options.max_curvature);
  mps.setInputNormals(normals);
  mps.setInputCloud(cloud);
  std::vector<pcl::ModelCoefficients> coefficients;
  std::vector<pcl::PointIndices> inliers;
  if (options.pcl_refine) {
    std::vector<pcl::PlanarRegion<pcl::PointXYZ>,
                Eigen::aligned_allocator<pcl::PlanarRegion<pcl::PointXYZ>>>
        regions;
    auto labels = pcl::make_shared<pcl::PointCloud<pcl::Label>>();
    std::vector<pcl::PointIndices> label_indices, boundary_indices;
    mps.segmentAndRefine(regions, coefficients, inliers, labels, label_indices, boundary_indices);
  } else {
    mps.segment(coefficients, inliers);
  }

  const Eigen::Vector3d viewpoint = sensor_in_base.translation();
  for (size_t k = 0; k < inliers.size(); ++k) {
    const auto& idx = inliers[k].indices;
    if (idx.size() < static_cast<size_t>(options.min_inliers)) continue;
    // Inliers in the output frame, with their sensor depth for the noise model.
    std::vector<Eigen::Vector3d> pts;
    std::vector<int> pix;
    pts.reserve(idx.size());
    pix.reserve(idx.size());
    double zsum = 0.0;
    for (const int i : idx) {
      const auto& p = points[static_cast<size_t>(i)];
      if (!p.allFinite()) continue;
      pts.push_back(sensor_in_base * p.cast<double>());
      pix.push_back(i);
      zsum += std::abs(p.z());
    }
    if (pts.size() < 3) continue;
    const double depth = zsum / static_cast<double>(pts.size());
    const double sigma = options.range_sigma0 + options.range_sigma2 * depth * depth;
    auto fit = internal::FitPlane(pts, {}, viewpoint, sigma, options.max_effective_inliers);
    if (!fit) continue;
    if (options.refit_outlier_distance > 0.0) {
      const Eigen::Vector4d pl = fit->coefficients;
      std::vector<Eigen::Vector3d> kept;
      std::vector<int> kept_pix;
      kept.reserve(pts.size());
      for (size_t i = 0; i < pts.size(); ++i)
        if (std::abs(pl.head<3>().dot(pts[i]) + pl[3]) <= options.refit_outlier_distance) {
          kept.push_back(pts[i]);
          kept_pix.push_back(pix[i]);
        }
      if (kept.size() < static_cast<size_t>(options.min_inliers)) continue;
      pts.swap(kept);
      pix.swap(kept_pix);
    }
    // Hull candidates: the first and last inlier of each image row. A row's rays span a plane
    // through the optical centre, so its points on the landmark plane are collinear and the
    // row's extremes carry its whole contribution to the convex hull.
    std::vector<int> row_min(static_cast<size_t>(height), -1), row_max(static_cast<size_t>(height), -1);
    for (size_t i = 0; i < pix.size(); ++i) {
      const int r = pix[i] / width, c = pix[i] % width;
      int& lo = row_min[static_cast<size_t>(r)];
      int& hi = row_max[static_cast<size_t>(r)];
      if (lo < 0 || c < pix[static_cast<size_t>(lo)] % width) lo = static_cast<int>(i);
      if (hi < 0 || c > pix[static_cast<size_t>(hi)] % width) hi = static_cast<int>(i);
    }
    std::vector<Eigen::Vector3d> hull_pts;
    for (int r = 0; r < height; ++r) {
      if (row_min[static_cast<size_t>(r)] >= 0) hull_pts.push_back(pts[static_cast<size_t>(row_min[static_cast<size_t>(r)])]);
      if (row_max[static_cast<size_t>(r)] >= 0) hull_pts.push_back(pts[static_cast<size_t>(row_max[static_cast<size_t>(r)])]);
    }
    auto refit = internal::FitPlane(pts, hull_pts, viewpoint, sigma, options.max_effective_inliers);
    if (!refit) continue;
    if (options.skip_floor && IsFloorPlane(refit->coefficients, options)) continue;
    refit->stamp = stamp;
    out.push_back(std::move(*refit));
  }
  std::sort(out.begin(), out.end(),
            [](const PlaneMeasurement& a, const PlaneMeasurement& b) { return a.inliers > b.inliers; });
  if (out.size() > static_cast<size_t>(options.max_planes)) out.resize(static_cast<size_t>(options.max_planes));
  return out;
}

Result<std::vector<PlaneMeasurement>> ExtractPlanes(const RgbdFrame& frame,
                                                    const PlaneExtractionOptions& options) {
  return ExtractPlanesOrganized(frame.intrinsics.width, frame.intrinsics.height, frame.points,
                                options, frame.camera_in_base, frame.stamp);
}

}  // namespace semnav::mapping
