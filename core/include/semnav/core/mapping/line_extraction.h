// Wall lines from a planar laser scan (paper §3: walls as line landmarks): sequential RANSAC on
// the scan's end points in the base frame, a total-least-squares refit per line, and a split of
// each line's inliers into segments at gaps. Only segments at least min_length long become
// LineMeasurements. Deterministic: all randomness comes from the seed argument.
//
// Covariance of (alpha, range): with N inliers, point noise sigma^2 = max(residual variance,
// range_sigma^2) along the normal, and S = sum_i (s_i - s_mean)^2 the spread of the inliers along
// the line (m^2): var(alpha) = sigma^2 / S, var(r) = sigma^2 / N + t^2 var(alpha),
// cov(alpha, r) = t var(alpha), where t = centroid . (-sin alpha, cos alpha).
#pragma once

#include <cstdint>
#include <vector>

#include "semnav/core/mapping/measurements.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::mapping {

struct LineExtractionOptions {
  double distance_threshold = 0.03;  // m, inlier distance from the line
  int iterations = 200;              // RANSAC hypotheses per extracted line
  int sample_window = 40;            // beams: the second sample point is within this index span
  int min_inliers = 15;              // points per line and per segment
  double min_length = 0.5;           // m, shorter segments are not reported
  double max_gap = 0.25;             // m, split a line's inliers where consecutive ones are farther apart
  int max_lines = 30;                // lines attempted per scan
  double range_sigma = 0.01;         // m, floor of the point noise in the covariance
  double max_range = 0.0;            // m, ignore returns beyond (0: the scan's range_max)

  Status Validate() const;
};

// Lines in the base frame (the scan's mount applied), longest first. +inf / NaN / out-of-range
// beams are ignored; an empty or all-invalid scan gives no lines. Invalid options: no lines.
std::vector<LineMeasurement> ExtractLines(const LaserScan& scan,
                                          const LineExtractionOptions& options,
                                          std::uint64_t seed);

// Total-least-squares line through points with the covariance model above; inliers = N,
// end points = the extreme projections. false if fewer than 2 points or degenerate.
bool FitLine(const std::vector<Eigen::Vector2d>& points, double range_sigma, LineMeasurement* out);

}  // namespace semnav::mapping
