#include "semnav/core/mapping/line_extraction.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

namespace semnav::mapping {

Status LineExtractionOptions::Validate() const {
  if (!(distance_threshold > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "distance_threshold must be > 0");
  if (iterations < 1) return MakeError(ErrorCode::kInvalidArgument, "iterations must be >= 1");
  if (sample_window < 1) return MakeError(ErrorCode::kInvalidArgument, "sample_window must be >= 1");
  if (min_inliers < 2) return MakeError(ErrorCode::kInvalidArgument, "min_inliers must be >= 2");
  if (!(min_length >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "min_length must be >= 0");
  if (!(max_gap > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "max_gap must be > 0");
  if (max_lines < 1) return MakeError(ErrorCode::kInvalidArgument, "max_lines must be >= 1");
  if (!(range_sigma > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "range_sigma must be > 0");
  if (!(max_range >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "max_range must be >= 0");
  return OkStatus();
}

bool FitLine(const std::vector<Eigen::Vector2d>& points, double range_sigma, LineMeasurement* out) {
  const size_t n = points.size();
  if (n < 2) return false;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(n);
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter.noalias() += (p - c) * (p - c).transpose();
  scatter /= static_cast<double>(n);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(scatter);
  const double l_min = std::max(0.0, es.eigenvalues()[0]), l_max = es.eigenvalues()[1];
  if (!(l_max > 1e-12)) return false;
  Eigen::Vector2d normal = es.eigenvectors().col(0).normalized();
  double r = normal.dot(c);
  if (r < 0) normal = -normal, r = -r;
  const double alpha = std::atan2(normal.y(), normal.x());
  const Eigen::Vector2d dir(-normal.y(), normal.x());
  double smin = std::numeric_limits<double>::infinity(), smax = -smin;
  for (const auto& p : points) {
    const double s = p.dot(dir);
    smin = std::min(smin, s);
    smax = std::max(smax, s);
  }
  const double sigma2 = std::max(l_min, range_sigma * range_sigma);
  const double spread = l_max * static_cast<double>(n);  // sum of squared along-line offsets
  const double var_a = sigma2 / spread;
  const double t = c.dot(dir);
  out->alpha = alpha;
  out->range = r;
  out->from = r * normal + smin * dir;
  out->to = r * normal + smax * dir;
  out->covariance << var_a, t * var_a, t * var_a, sigma2 / static_cast<double>(n) + t * t * var_a;
  out->inliers = static_cast<int>(n);
  return true;
}

namespace {

// The finite returns within the range limits, in the base frame (through the scan's mount).
std::vector<Eigen::Vector2d> ReturnsInBase(const LaserScan& scan, double max_range) {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(scan.ranges.size());
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    if (!std::isfinite(r) || r < scan.range_min || (max_range > 0.0 && r > max_range)) continue;
    const double a = scan.BeamAngle(i);
    const Eigen::Vector2d p = TransformPoint(scan.mount, {r * std::cos(a), r * std::sin(a)});
    if (p.allFinite()) pts.push_back(p);
  }
  return pts;
}

// The line n . p = r with the most inliers within `thr` among the points `remaining`.
struct LineHypothesis {
  size_t count = 0;
  Eigen::Vector2d n{1, 0};
  double r = 0.0;
};

// RANSAC over pairs of nearby points (at most sample_window apart in scan order).
LineHypothesis BestSampledLine(const std::vector<Eigen::Vector2d>& pts,
                               const std::vector<int>& remaining,
                               const LineExtractionOptions& options, std::mt19937_64& rng) {
  const double thr = options.distance_threshold;
  const int m = static_cast<int>(remaining.size());
  std::uniform_int_distribution<int> pick(0, m - 1);
  std::uniform_int_distribution<int> offset(1, options.sample_window);
  std::bernoulli_distribution sign(0.5);
  LineHypothesis best;
  for (int it = 0; it < options.iterations; ++it) {
    const int i = pick(rng);
    const int j = std::clamp(i + (sign(rng) ? 1 : -1) * offset(rng), 0, m - 1);
    if (i == j) continue;
    const Eigen::Vector2d& a = pts[static_cast<size_t>(remaining[static_cast<size_t>(i)])];
    const Eigen::Vector2d& b = pts[static_cast<size_t>(remaining[static_cast<size_t>(j)])];
    const Eigen::Vector2d d = b - a;
    if (!(d.norm() > 1e-6)) continue;
    const Eigen::Vector2d n = Eigen::Vector2d(-d.y(), d.x()).normalized();
    const double r = n.dot(a);
    size_t count = 0;
    for (const int k : remaining) count += std::abs(n.dot(pts[static_cast<size_t>(k)]) - r) <= thr;
    if (count > best.count) best = {count, n, r};
  }
  return best;
}

// Refits the line on its consensus set among `remaining` (unchanged when the fit fails).
void RefitOnConsensus(const std::vector<Eigen::Vector2d>& pts, const std::vector<int>& remaining,
                      const LineExtractionOptions& options, LineHypothesis* line) {
  std::vector<Eigen::Vector2d> consensus;
  for (const int k : remaining)
    if (std::abs(line->n.dot(pts[static_cast<size_t>(k)]) - line->r) <= options.distance_threshold)
      consensus.push_back(pts[static_cast<size_t>(k)]);
  LineMeasurement fit;
  if (FitLine(consensus, options.range_sigma, &fit)) {
    line->n = Eigen::Vector2d(std::cos(fit.alpha), std::sin(fit.alpha));
    line->r = fit.range;
  }
}

// Splits the inliers `on_line` ((position along the line, point), sorted) at gaps over max_gap
// and appends the pieces long enough as line measurements.
void AppendPiecesAtGaps(const std::vector<std::pair<double, int>>& on_line,
                        const std::vector<Eigen::Vector2d>& pts,
                        const LineExtractionOptions& options, double stamp,
                        std::vector<LineMeasurement>* out) {
  const size_t min_in = static_cast<size_t>(options.min_inliers);
  size_t start = 0;
  for (size_t i = 1; i <= on_line.size(); ++i) {
    if (i < on_line.size() && on_line[i].first - on_line[i - 1].first <= options.max_gap) continue;
    if (i - start >= min_in) {
      std::vector<Eigen::Vector2d> seg;
      seg.reserve(i - start);
      for (size_t s = start; s < i; ++s) seg.push_back(pts[static_cast<size_t>(on_line[s].second)]);
      LineMeasurement lm;
      if (FitLine(seg, options.range_sigma, &lm) &&
          (lm.to - lm.from).norm() >= options.min_length) {
        lm.stamp = stamp;
        out->push_back(lm);
      }
    }
    start = i;
  }
}

}  // namespace

std::vector<LineMeasurement> ExtractLines(const LaserScan& scan,
                                          const LineExtractionOptions& options,
                                          std::uint64_t seed) {
  std::vector<LineMeasurement> out;
  if (!options.Validate()) return out;
  const double max_range = options.max_range > 0.0 ? options.max_range : scan.range_max;
  const std::vector<Eigen::Vector2d> pts = ReturnsInBase(scan, max_range);
  std::vector<int> remaining(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) remaining[i] = static_cast<int>(i);

  std::mt19937_64 rng(seed);
  const double thr = options.distance_threshold;
  const size_t min_in = static_cast<size_t>(options.min_inliers);
  for (int line = 0; line < options.max_lines && remaining.size() >= min_in; ++line) {
    LineHypothesis best = BestSampledLine(pts, remaining, options, rng);
    if (best.count < min_in) break;
    // Refit on the consensus set, then take the inliers of the refined line.
    RefitOnConsensus(pts, remaining, options, &best);
    const Eigen::Vector2d dir(-best.n.y(), best.n.x());
    std::vector<std::pair<double, int>> on_line;  // (position along the line, point)
    std::vector<int> rest;
    rest.reserve(remaining.size());
    for (const int k : remaining) {
      const auto& p = pts[static_cast<size_t>(k)];
      if (std::abs(best.n.dot(p) - best.r) <= thr)
        on_line.emplace_back(p.dot(dir), k);
      else rest.push_back(k);
    }
    remaining.swap(rest);
    std::sort(on_line.begin(), on_line.end());
    AppendPiecesAtGaps(on_line, pts, options, scan.stamp, &out);
  }
  std::sort(out.begin(), out.end(), [](const LineMeasurement& a, const LineMeasurement& b) {
    return (a.to - a.from).squaredNorm() > (b.to - b.from).squaredNorm();
  });
  return out;
}

}  // namespace semnav::mapping
