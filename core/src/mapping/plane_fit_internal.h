// Private to core/src/mapping: the least-squares plane fit with a separate hull point set.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "semnav/core/mapping/measurements.h"
#include "semnav/core/status.h"

namespace semnav::mapping::internal {

// Fits on `points`; the hull is the convex hull of `hull_points` (all `points` when empty)
// projected onto the fitted plane.
Result<PlaneMeasurement> FitPlane(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector3d>& hull_points,
                                  const Eigen::Vector3d& viewpoint, double point_sigma,
                                  int max_effective_inliers);

}  // namespace semnav::mapping::internal
