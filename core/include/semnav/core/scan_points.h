// Laser scan returns as points (paper §4.1 and §6.1: the planners check collisions against the
// live laser scan). Shared by the person follower and the DWA local planner.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "semnav/core/types.h"

namespace semnav {

// Appends the map-frame end points of the valid returns of `scan`, taken with the robot base at
// `base_pose` (map frame; the beam origin is scan.mount composed with it). Beams that are NaN,
// infinite (no return) or outside [range_min, range_max] are skipped.
void AppendScanPoints(const LaserScan& scan, const Pose2& base_pose,
                      std::vector<Eigen::Vector2d>* out);

// Obstacle points bucketed per cell of a square grid (a counting sort), for exact distances to
// the nearest point near obstacles where a distance grid is too coarse. Shared by the person
// follower's contact check and DWA's local obstacle field.
class PointBuckets {
 public:
  // Sorts `points` into the n x n cells of side `resolution` (m) whose lower-left corner is
  // `origin` (map frame); points outside the grid or not finite are dropped.
  void Build(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& origin,
             double resolution, int n);
  // Squared distance (m^2) from q to the nearest point in the cells at most `reach` cells from
  // q's cell along each axis; +inf when there is none (or q lies outside the grid).
  double NearestSquared(const Eigen::Vector2d& q, int reach) const;
  bool Occupied(size_t cell) const { return start_[cell + 1] > start_[cell]; }
  bool empty() const { return points_.empty(); }

 private:
  Eigen::Vector2d origin_{0, 0};
  double resolution_ = 1.0;
  int n_ = 0;
  std::vector<std::int32_t> start_{0};  // n*n + 1: cell i holds points_[start_[i], start_[i+1])
  std::vector<Eigen::Vector2d> points_;
};

}  // namespace semnav
