// Organized plane extraction: the segmenters' regions to plane measurements; the PCL segmenter
// (the only PCL translation unit of the mapping front end).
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
#include "semnav/core/mapping/hull.h"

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

// The regions' inlier pixels from the configured segmenter.
std::vector<std::vector<int>> SegmentRegions(int width, int height,
                                             const std::vector<Eigen::Vector3f>& points,
                                             const PlaneExtractionOptions& options) {
  if (options.segmenter == PlaneSegmenter::kCells)
    return internal::SegmentCells(width, height, points, options);
  size_t finite = 0;
  const Cloud::Ptr cloud = ToOrganizedCloud(width, height, points, &finite);
  std::vector<std::vector<int>> out;
  if (finite < static_cast<size_t>(options.min_inliers)) return out;
  for (pcl::PointIndices& region : SegmentPlanarRegions(cloud, options)) {
    std::sort(region.indices.begin(), region.indices.end());
    out.push_back(std::move(region.indices));
  }
  return out;
}

// The scatter (sensor frame) of the finite points among `idx` that pass `keep`; their sum of
// |z| in *zsum. Sums about the first point (no cancellation at range).
template <typename Keep>
internal::PlaneScatter ScatterOf(const std::vector<int>& idx,
                                 const std::vector<Eigen::Vector3f>& points, Keep keep,
                                 double* zsum) {
  internal::PlaneScatter sc;
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  bool have_origin = false;
  // The six distinct sums of the outer products, in scalars (a 3 x 3 product per point is the
  // cost of the whole fit).
  double sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0, z = 0;
  for (const int i : idx) {
    const Eigen::Vector3f& p = points[static_cast<size_t>(i)];
    if (!p.allFinite() || !keep(p)) continue;
    if (!have_origin) origin = p, have_origin = true;
    const double x = p.x() - origin.x(), y = p.y() - origin.y(), w = p.z() - origin.z();
    sx += x, sy += y, sz += w;
    xx += x * x, xy += x * y, xz += x * w, yy += y * y, yz += y * w, zz += w * w;
    z += std::abs(p.z());
    ++sc.count;
  }
  if (sc.count == 0) return sc;
  const double n = static_cast<double>(sc.count);
  const Eigen::Vector3d mean(sx / n, sy / n, sz / n);
  Eigen::Matrix3d outer;
  outer << xx, xy, xz, xy, yy, yz, xz, yz, zz;
  sc.centroid = origin.cast<double>() + mean;
  sc.scatter = outer / n - mean * mean.transpose();
  if (zsum) *zsum = z;
  return sc;
}

// The scatter in the output frame (a rigid motion moves the centroid, rotates the scatter).
internal::PlaneScatter Transformed(const internal::PlaneScatter& sc, const Eigen::Isometry3d& t) {
  return {t * sc.centroid, t.linear() * sc.scatter * t.linear().transpose(), sc.count};
}

// Hull candidates: the first and last inlier of each image row (pix ascending), in the output
// frame. A row's rays span a plane through the optical centre, so its points on the landmark
// plane are collinear and the row's extremes carry its whole contribution to the convex hull.
std::vector<Eigen::Vector3d> RowExtremes(const std::vector<int>& pix, int width,
                                         const std::vector<Eigen::Vector3f>& points,
                                         const Eigen::Isometry3d& sensor_in_base) {
  std::vector<Eigen::Vector3d> hull_pts;
  auto at = [&](size_t k) {
    return sensor_in_base * points[static_cast<size_t>(pix[k])].cast<double>();
  };
  for (size_t i = 0; i < pix.size();) {
    const int row_end = (pix[i] / width + 1) * width;
    size_t last = i;
    while (last + 1 < pix.size() && pix[last + 1] < row_end) ++last;
    hull_pts.push_back(at(i));
    if (last != i) hull_pts.push_back(at(last));
    i = last + 1;
  }
  return hull_pts;
}

// The plane measurement of one segmented region, if it makes one: fitted on the region's
// finite inliers (without those beyond refit_outlier_distance of a first fit when > 0), its
// hull from the row extremes; none for the floor when skip_floor. `kept`: the inlier pixels of
// the refit. The noise floor of the covariance is sigma_z at the mean depth of the region.
std::optional<PlaneMeasurement> RegionPlane(const std::vector<int>& idx, int width,
                                            const std::vector<Eigen::Vector3f>& points,
                                            const PlaneExtractionOptions& options,
                                            const Eigen::Isometry3d& sensor_in_base,
                                            std::vector<int>* kept) {
  if (idx.size() < static_cast<size_t>(options.min_inliers)) return std::nullopt;
  double zsum = 0.0;
  const auto all = [](const Eigen::Vector3f&) { return true; };
  internal::PlaneScatter sc = ScatterOf(idx, points, all, &zsum);
  if (sc.count < 3) return std::nullopt;
  const double depth = zsum / static_cast<double>(sc.count);
  const Eigen::Vector3d viewpoint = sensor_in_base.translation();
  const double sigma = options.range_sigma0 + options.range_sigma2 * depth * depth;
  const int neff = options.max_effective_inliers;
  kept->clear();
  kept->reserve(idx.size());
  if (options.refit_outlier_distance > 0.0) {
    // The first fit only finds the outliers (distances do not depend on the frame).
    auto fit = internal::FitPlaneScatter(sc, Eigen::Vector3d::Zero(), sigma, neff);
    if (!fit) return std::nullopt;
    const Eigen::Vector3f n = fit->coefficients.head<3>().cast<float>();
    const float d = static_cast<float>(fit->coefficients[3]);
    const float max_d = static_cast<float>(options.refit_outlier_distance);
    for (const int i : idx) {
      const Eigen::Vector3f& p = points[static_cast<size_t>(i)];
      if (p.allFinite() && std::abs(n.dot(p) + d) <= max_d) kept->push_back(i);
    }
    if (kept->size() < static_cast<size_t>(options.min_inliers)) return std::nullopt;
    if (kept->size() != sc.count) sc = ScatterOf(*kept, points, all, nullptr);  // else the same
  } else {
    for (const int i : idx)
      if (points[static_cast<size_t>(i)].allFinite()) kept->push_back(i);
  }
  auto refit = internal::FitPlaneScatter(Transformed(sc, sensor_in_base), viewpoint, sigma, neff);
  if (!refit) return std::nullopt;
  refit->hull = ConvexHullOnPlane(RowExtremes(*kept, width, points, sensor_in_base),
                                  refit->coefficients);
  if (options.skip_floor && IsFloorPlane(refit->coefficients, options)) return std::nullopt;
  return std::move(*refit);
}

}  // namespace

Result<std::vector<PlaneMeasurement>> ExtractPlanesOrganized(
    int width, int height, const std::vector<Eigen::Vector3f>& points,
    const PlaneExtractionOptions& options, const Eigen::Isometry3d& sensor_in_base, double stamp,
    std::vector<std::vector<int>>* inlier_pixels) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (width <= 0 || height <= 0 ||
      points.size() != static_cast<size_t>(width) * static_cast<size_t>(height))
    return MakeError(ErrorCode::kInvalidArgument,
                     "organized cloud size does not match width x height");
  if (inlier_pixels) inlier_pixels->clear();
  if (width < 3 || height < 3) return std::vector<PlaneMeasurement>{};

  std::vector<PlaneMeasurement> planes;
  std::vector<std::vector<int>> pixels;
  for (const std::vector<int>& region : SegmentRegions(width, height, points, options)) {
    std::vector<int> kept;
    auto plane = RegionPlane(region, width, points, options, sensor_in_base, &kept);
    if (!plane) continue;
    plane->stamp = stamp;
    planes.push_back(std::move(*plane));
    pixels.push_back(std::move(kept));
  }
  // Largest first (ties in segmentation order), at most max_planes.
  std::vector<size_t> order(planes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return planes[a].inliers > planes[b].inliers; });
  if (order.size() > static_cast<size_t>(options.max_planes))
    order.resize(static_cast<size_t>(options.max_planes));
  std::vector<PlaneMeasurement> out;
  out.reserve(order.size());
  for (const size_t i : order) {
    out.push_back(std::move(planes[i]));
    if (inlier_pixels) inlier_pixels->push_back(std::move(pixels[i]));
  }
  return out;
}

Result<std::vector<PlaneMeasurement>> ExtractPlanes(const RgbdFrame& frame,
                                                    const PlaneExtractionOptions& options) {
  return ExtractPlanesOrganized(frame.intrinsics.width, frame.intrinsics.height, frame.points,
                                options, frame.camera_in_base, frame.stamp);
}

}  // namespace semnav::mapping
