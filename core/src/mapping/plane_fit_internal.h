// Private to core/src/mapping: the least-squares plane fit with a separate hull point set.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "semnav/core/mapping/measurements.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/status.h"

namespace semnav::mapping::internal {

// Fits on `points`; the hull is the convex hull of `hull_points` (all `points` when empty)
// projected onto the fitted plane, none without with_hull.
Result<PlaneMeasurement> FitPlane(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector3d>& hull_points,
                                  const Eigen::Vector3d& viewpoint, double point_sigma,
                                  int max_effective_inliers, bool with_hull = true);

// A point set's centroid, scatter (covariance about the centroid, m^2) and count.
struct PlaneScatter {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  size_t count = 0;
};

// FitPlane from the point set's scatter (no hull): the same plane and covariance.
Result<PlaneMeasurement> FitPlaneScatter(const PlaneScatter& sc, const Eigen::Vector3d& viewpoint,
                                         double point_sigma, int max_effective_inliers);

// The inlier pixels (row-major indices, ascending) of the planar regions the cell segmenter
// finds in an organized cloud (sensor frame; see PlaneExtractionOptions, kCells). Options valid,
// points.size() == width * height.
std::vector<std::vector<int>> SegmentCells(int width, int height,
                                           const std::vector<Eigen::Vector3f>& points,
                                           const PlaneExtractionOptions& options);

}  // namespace semnav::mapping::internal
