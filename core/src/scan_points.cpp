#include "semnav/core/scan_points.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace semnav {

void AppendScanPoints(const LaserScan& scan, const Pose2& base_pose,
                      std::vector<Eigen::Vector2d>* out) {
  const Pose2 sensor = Compose(base_pose, scan.mount);
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    if (!std::isfinite(r) || r < scan.range_min || r > scan.range_max) continue;
    const double a = scan.BeamAngle(i);
    out->push_back(TransformPoint(sensor, Eigen::Vector2d(r * std::cos(a), r * std::sin(a))));
  }
}

void PointBuckets::Build(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& origin,
                         double resolution, int n) {
  origin_ = origin;
  resolution_ = resolution;
  n_ = std::max(n, 0);
  const size_t cells = static_cast<size_t>(n_) * n_;
  start_.assign(cells + 1, 0);
  auto cell_of = [&](const Eigen::Vector2d& p) -> std::int64_t {
    const double fx = std::floor((p.x() - origin_.x()) / resolution_);
    const double fy = std::floor((p.y() - origin_.y()) / resolution_);
    if (!(fx >= 0 && fy >= 0 && fx < n_ && fy < n_)) return -1;  // also rejects NaN
    return static_cast<std::int64_t>(fy) * n_ + static_cast<std::int64_t>(fx);
  };
  for (const auto& p : points)
    if (const std::int64_t c = cell_of(p); c >= 0) ++start_[c + 1];
  for (size_t i = 0; i < cells; ++i) start_[i + 1] += start_[i];
  points_.resize(static_cast<size_t>(start_[cells]));
  std::vector<std::int32_t> fill(start_.begin(), start_.end() - 1);
  for (const auto& p : points)
    if (const std::int64_t c = cell_of(p); c >= 0) points_[fill[c]++] = p;
}

double PointBuckets::NearestSquared(const Eigen::Vector2d& q, int reach) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double fx = std::floor((q.x() - origin_.x()) / resolution_);
  const double fy = std::floor((q.y() - origin_.y()) / resolution_);
  if (!(fx >= 0 && fy >= 0 && fx < n_ && fy < n_)) return kInf;
  const int cx = static_cast<int>(fx), cy = static_cast<int>(fy);
  double best2 = kInf;
  const int c0 = std::max(0, cx - reach), c1 = std::min(n_ - 1, cx + reach);
  for (int row = std::max(0, cy - reach); row <= std::min(n_ - 1, cy + reach); ++row) {
    const size_t base = static_cast<size_t>(row) * n_;
    for (std::int32_t i = start_[base + c0]; i < start_[base + c1 + 1]; ++i)
      best2 = std::min(best2, (points_[i] - q).squaredNorm());
  }
  return best2;
}

}  // namespace semnav
