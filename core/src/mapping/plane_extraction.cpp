// Organized plane extraction with PCL (the only PCL translation unit of the mapping front end).
#include "semnav/core/mapping/plane_extraction.h"

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "plane_fit_internal.h"

namespace semnav::mapping {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The points as a PCL organized cloud (non-finite points NaN); `finite` counts the others.
Cloud::Ptr ToOrganizedCloud(int width, int height, const std::vector<Eigen::Vector3f>& points,
                            size_t* finite) {
  auto cloud = pcl::make_shared<Cloud>();
  cloud->width = static_cast<std::uint32_t>(width);
  cloud->height = static_cast<std::uint32_t>(height);
  cloud->is_dense = false;
  cloud->points.resize(points.size());
  *finite = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    auto& q = cloud->points[i];
    if (p.allFinite()) {
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      ++*finite;
    } else {
      q.x = q.y = q.z = std::numeric_limits<float>::quiet_NaN();
    }
  }
  return cloud;
}

// The inliers of the planar regions PCL segments in the cloud (integral-image normals, organized
// multi-plane segmentation).
std::vector<pcl::PointIndices> SegmentPlanarRegions(const Cloud::Ptr& cloud,
                                                    const PlaneExtractionOptions& options) {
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
  return inliers;
}

// A region's finite inliers in the output frame, with their pixel indices and mean sensor depth
// (for the noise model).
struct RegionPoints {
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> pix;
  double depth = 0.0;  // m
};

RegionPoints RegionInBase(const std::vector<int>& idx, const std::vector<Eigen::Vector3f>& points,
                          const Eigen::Isometry3d& sensor_in_base) {
  RegionPoints r;
  r.pts.reserve(idx.size());
  r.pix.reserve(idx.size());
  double zsum = 0.0;
  for (const int i : idx) {
    const auto& p = points[static_cast<size_t>(i)];
    if (!p.allFinite()) continue;
    r.pts.push_back(sensor_in_base * p.cast<double>());
    r.pix.push_back(i);
    zsum += std::abs(p.z());
  }
  if (!r.pts.empty()) r.depth = zsum / static_cast<double>(r.pts.size());
  return r;
}

// Keeps the points within max_distance of the plane; false when fewer than min_inliers remain.
bool DropPlaneOutliers(const Eigen::Vector4d& pl, double max_distance, int min_inliers,
                       RegionPoints* r) {
  std::vector<Eigen::Vector3d> kept;
  std::vector<int> kept_pix;
  kept.reserve(r->pts.size());
  for (size_t i = 0; i < r->pts.size(); ++i)
    if (std::abs(pl.head<3>().dot(r->pts[i]) + pl[3]) <= max_distance) {
      kept.push_back(r->pts[i]);
      kept_pix.push_back(r->pix[i]);
    }
  if (kept.size() < static_cast<size_t>(min_inliers)) return false;
  r->pts.swap(kept);
  r->pix.swap(kept_pix);
  return true;
}

// Hull candidates: the first and last inlier of each image row. A row's rays span a plane
// through the optical centre, so its points on the landmark plane are collinear and the row's
// extremes carry its whole contribution to the convex hull.
std::vector<Eigen::Vector3d> RowExtremes(const RegionPoints& r, int width, int height) {
  const auto& pix = r.pix;
  std::vector<int> row_min(static_cast<size_t>(height), -1),
      row_max(static_cast<size_t>(height), -1);
  for (size_t i = 0; i < pix.size(); ++i) {
    const int row = pix[i] / width, c = pix[i] % width;
    int& lo = row_min[static_cast<size_t>(row)];
    int& hi = row_max[static_cast<size_t>(row)];
    if (lo < 0 || c < pix[static_cast<size_t>(lo)] % width) lo = static_cast<int>(i);
    if (hi < 0 || c > pix[static_cast<size_t>(hi)] % width) hi = static_cast<int>(i);
  }
  std::vector<Eigen::Vector3d> hull_pts;
  for (size_t row = 0; row < static_cast<size_t>(height); ++row) {
    if (row_min[row] >= 0) hull_pts.push_back(r.pts[static_cast<size_t>(row_min[row])]);
    if (row_max[row] >= 0) hull_pts.push_back(r.pts[static_cast<size_t>(row_max[row])]);
  }
  return hull_pts;
}

// The plane measurement of one segmented region, if it makes one: fitted on the region's
// inliers (without the outliers of a first fit when refit_outlier_distance > 0), its hull from
// the row extremes; none for the floor when skip_floor.
std::optional<PlaneMeasurement> RegionPlane(const std::vector<int>& idx, int width, int height,
                                            const std::vector<Eigen::Vector3f>& points,
                                            const PlaneExtractionOptions& options,
                                            const Eigen::Isometry3d& sensor_in_base) {
  if (idx.size() < static_cast<size_t>(options.min_inliers)) return std::nullopt;
  RegionPoints r = RegionInBase(idx, points, sensor_in_base);
  if (r.pts.size() < 3) return std::nullopt;
  const Eigen::Vector3d viewpoint = sensor_in_base.translation();
  const double sigma = options.range_sigma0 + options.range_sigma2 * r.depth * r.depth;
  auto fit = internal::FitPlane(r.pts, {}, viewpoint, sigma, options.max_effective_inliers);
  if (!fit) return std::nullopt;
  if (options.refit_outlier_distance > 0.0 &&
      !DropPlaneOutliers(fit->coefficients, options.refit_outlier_distance, options.min_inliers,
                         &r))
    return std::nullopt;
  auto refit = internal::FitPlane(r.pts, RowExtremes(r, width, height), viewpoint, sigma,
                                  options.max_effective_inliers);
  if (!refit) return std::nullopt;
  if (options.skip_floor && IsFloorPlane(refit->coefficients, options)) return std::nullopt;
  return std::move(*refit);
}

}  // namespace

Result<std::vector<PlaneMeasurement>> ExtractPlanesOrganized(
    int width, int height, const std::vector<Eigen::Vector3f>& points,
    const PlaneExtractionOptions& options, const Eigen::Isometry3d& sensor_in_base, double stamp) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (width <= 0 || height <= 0 ||
      points.size() != static_cast<size_t>(width) * static_cast<size_t>(height))
    return MakeError(ErrorCode::kInvalidArgument,
                     "organized cloud size does not match width x height");
  if (width < 3 || height < 3) return std::vector<PlaneMeasurement>{};

  size_t finite = 0;
  const Cloud::Ptr cloud = ToOrganizedCloud(width, height, points, &finite);
  std::vector<PlaneMeasurement> out;
  if (finite < static_cast<size_t>(options.min_inliers)) return out;
  for (const pcl::PointIndices& region : SegmentPlanarRegions(cloud, options)) {
    auto plane = RegionPlane(region.indices, width, height, points, options, sensor_in_base);
    if (!plane) continue;
    plane->stamp = stamp;
    out.push_back(std::move(*plane));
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
