#include "semnav/core/people/laser_features.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace semnav::people {
namespace {

bool AllFinite(const std::vector<Eigen::Vector2d>& pts) {
  for (const auto& p : pts)
    if (!p.allFinite()) return false;
  return true;
}

// Splits one scan into segments of valid beams (finite, within the range limits).
class ScanSegmenter {
 public:
  ScanSegmenter(const LaserScan& scan, const SegmentationOptions& options)
      : scan_(scan),
        options_(options),
        n_(static_cast<int>(scan.ranges.size())),
        rmin_(std::isfinite(scan.range_min) ? scan.range_min : 0.0) {
    rmax_ = std::isfinite(scan.range_max) && scan.range_max > 0.0
                ? scan.range_max
                : std::numeric_limits<double>::infinity();
    if (options.max_range > 0.0) rmax_ = std::min(rmax_, options.max_range);
    pts_.assign(n_, Eigen::Vector2d::Zero());
    for (int i = 0; i < n_; ++i)
      if (Valid(i)) {
        const double a = scan.BeamAngle(i);
        pts_[i] = scan.ranges[i] * Eigen::Vector2d(std::cos(a), std::sin(a));
      }
  }

  // Runs of consecutive valid beams, split where neighbouring points are more than
  // jump_distance apart.
  std::vector<Segment> ByJumps() {
    const double jump = options_.jump_distance;
    std::vector<int> cur;
    for (int i = 0; i < n_; ++i) {
      if (!Valid(i)) {
        if (!cur.empty()) Emit(cur);
        cur.clear();
        continue;
      }
      if (!cur.empty() && (pts_[i] - pts_[cur.back()]).squaredNorm() > jump * jump) {
        Emit(cur);
        cur.clear();
      }
      cur.push_back(i);
    }
    if (!cur.empty()) Emit(cur);
    return std::move(out_);
  }

  // Beam-window Euclidean clustering: breadth-first over the "closer than jump" relation,
  // searching each return's angular neighbourhood only.
  std::vector<Segment> ByBeamWindows() {
    const double jump = options_.jump_distance;
    const double inc = std::abs(scan_.angle_increment);
    std::vector<int> cur;
    std::vector<char> taken(n_, 0);
    for (int s = 0; s < n_; ++s) {
      if (taken[s] || !Valid(s)) continue;
      cur.assign(1, s);
      taken[s] = 1;
      for (size_t k = 0; k < cur.size(); ++k) {
        const int i = cur[k];
        const double r = scan_.ranges[i];
        const int w = r > jump && inc > 0.0 ? static_cast<int>(std::asin(jump / r) / inc) : n_;
        for (int j = std::max(0, i - w); j <= std::min(n_ - 1, i + w); ++j)
          if (!taken[j] && Valid(j) && (pts_[j] - pts_[i]).squaredNorm() < jump * jump) {
            taken[j] = 1;
            cur.push_back(j);
          }
      }
      std::sort(cur.begin(), cur.end());
      Emit(cur);  // seeds ascend, so segments come in the order of their first beam
    }
    return std::move(out_);
  }

 private:
  bool Valid(int i) const {
    const double r = scan_.ranges[i];
    return std::isfinite(r) && r > rmin_ && r < rmax_;
  }

  double NeighbourGap(int beam, double r_end) const {
    if (beam < 0 || beam >= n_ || !Valid(beam)) return kMaxGap;
    return std::clamp(scan_.ranges[beam] - r_end, -kMaxGap, kMaxGap);
  }

  // Emits the segment of the valid beams `beams` (ascending).
  void Emit(const std::vector<int>& beams) {
    const int m = static_cast<int>(beams.size());
    if (m < options_.min_points || m > options_.max_points) return;
    Segment seg;
    seg.first_beam = beams.front();
    seg.last_beam = beams.back();
    seg.angle_increment = std::abs(scan_.angle_increment);
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int b : beams) {
      seg.points.push_back(pts_[b]);
      c += pts_[b];
    }
    seg.centroid = c / m;
    seg.gap_before = NeighbourGap(seg.first_beam - 1, seg.points.front().norm());
    seg.gap_after = NeighbourGap(seg.last_beam + 1, seg.points.back().norm());
    out_.push_back(std::move(seg));
  }

  const LaserScan& scan_;
  const SegmentationOptions& options_;
  const int n_;
  const double rmin_;
  double rmax_;
  std::vector<Eigen::Vector2d> pts_;  // sensor frame; zero for invalid beams
  std::vector<Segment> out_;
};

// A conic A x^2 + B x y + C y^2 + D x + E y + F = 0.
struct Conic {
  double A, B, C, D, E, F;
};

// Halir & Flusser's direct least-squares ellipse fit (Fitzgibbon's ellipse-specific constraint)
// on the points normalized as (p - mean) / scale.
Result<Conic> FitEllipseConic(const std::vector<Eigen::Vector2d>& points,
                              const Eigen::Vector2d& mean, double scale) {
  const int n = static_cast<int>(points.size());
  Eigen::MatrixXd D1(n, 3), D2(n, 3);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = (points[i] - mean) / scale;
    D1.row(i) << q.x() * q.x(), q.x() * q.y(), q.y() * q.y();
    D2.row(i) << q.x(), q.y(), 1.0;
  }
  const Eigen::Matrix3d S1 = D1.transpose() * D1;
  const Eigen::Matrix3d S2 = D1.transpose() * D2;
  const Eigen::Matrix3d S3 = D2.transpose() * D2;
  const Eigen::Vector3d s3sv = Eigen::JacobiSVD<Eigen::Matrix3d>(S3).singularValues();
  if (s3sv(2) < 1e-10 * s3sv(0))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: collinear points");
  const Eigen::Matrix3d T = -S3.inverse() * S2.transpose();
  const Eigen::Matrix3d M = S1 + S2 * T;
  Eigen::Matrix3d Mc;
  Mc.row(0) = M.row(2) / 2.0;
  Mc.row(1) = -M.row(1);
  Mc.row(2) = M.row(0) / 2.0;
  Eigen::EigenSolver<Eigen::Matrix3d> es(Mc);
  int best = -1;
  double best_cond = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(es.eigenvalues()(k).imag()) > 1e-9) continue;
    const Eigen::Vector3d v = es.eigenvectors().col(k).real();
    const double cond = 4.0 * v(0) * v(2) - v(1) * v(1);
    if (cond > best_cond) {
      best_cond = cond;
      best = k;
    }
  }
  if (best < 0) return MakeError(ErrorCode::kInvalidArgument, "ellipse: conic is not an ellipse");
  const Eigen::Vector3d a1 = es.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = T * a1;
  return Conic{a1(0), a1(1), a1(2), a2(0), a2(1), a2(2)};
}

// The centre, semi-axes and major-axis angle of an ellipse conic fitted on points normalized as
// (p - mean) / scale, in the points' frame.
Result<Ellipse> EllipseOfConic(const Conic& k, const Eigen::Vector2d& mean, double scale) {
  const double A = k.A, B = k.B, C = k.C, Dd = k.D, E = k.E, F = k.F;
  if (!(4.0 * A * C - B * B > 0.0))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: conic is not an ellipse");
  Eigen::Matrix2d H;
  H << 2 * A, B, B, 2 * C;
  const Eigen::Vector2d c0 = H.inverse() * Eigen::Vector2d(-Dd, -E);
  const double F0 = A * c0.x() * c0.x() + B * c0.x() * c0.y() + C * c0.y() * c0.y() + Dd * c0.x() +
                    E * c0.y() + F;
  Eigen::Matrix2d Q;
  Q << A, B / 2, B / 2, C;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> qs(Q);
  const double l0 = qs.eigenvalues()(0), l1 = qs.eigenvalues()(1);  // l0 <= l1
  const double s0 = -F0 / l0, s1 = -F0 / l1;
  if (!(s0 > 0.0) || !(s1 > 0.0) || !std::isfinite(s0) || !std::isfinite(s1))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: imaginary ellipse");
  Ellipse e;
  // |l| smaller -> longer axis. With both eigenvalues of the same sign, pick by magnitude.
  const bool first_major = std::abs(l0) <= std::abs(l1);
  const double ax0 = std::sqrt(s0) * scale, ax1 = std::sqrt(s1) * scale;
  e.major = first_major ? ax0 : ax1;
  e.minor = first_major ? ax1 : ax0;
  const Eigen::Vector2d dir = qs.eigenvectors().col(first_major ? 0 : 1);
  e.angle = std::atan2(dir.y(), dir.x());
  e.center = c0 * scale + mean;
  return e;
}

// RMS Sampson distance of the points to the conic (normalized as in FitEllipseConic), in the
// points' units.
double ConicResidual(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& mean,
                     double scale, const Conic& k) {
  const int n = static_cast<int>(points.size());
  const double A = k.A, B = k.B, C = k.C, Dd = k.D, E = k.E, F = k.F;
  double res = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = (points[i] - mean) / scale;
    const double val =
        A * q.x() * q.x() + B * q.x() * q.y() + C * q.y() * q.y() + Dd * q.x() + E * q.y() + F;
    const Eigen::Vector2d g(2 * A * q.x() + B * q.y() + Dd, B * q.x() + 2 * C * q.y() + E);
    const double gn = g.norm();
    const double d = gn > 1e-12 ? val / gn : 1e3;
    res += d * d;
  }
  return std::sqrt(res / n) * scale;
}

}  // namespace

Status SegmentationOptions::Validate() const {
  if (!(jump_distance > 0.0) || !std::isfinite(jump_distance))
    return MakeError(ErrorCode::kInvalidArgument, "segmentation.jump_distance must be > 0");
  if (min_points < 1)
    return MakeError(ErrorCode::kInvalidArgument, "segmentation.min_points must be >= 1");
  if (max_points < min_points)
    return MakeError(ErrorCode::kInvalidArgument, "segmentation.max_points must be >= min_points");
  if (!(max_range >= 0.0) || !std::isfinite(max_range))
    return MakeError(ErrorCode::kInvalidArgument, "segmentation.max_range must be >= 0");
  return OkStatus();
}

std::vector<Segment> SegmentScan(const LaserScan& scan, const SegmentationOptions& options) {
  if (scan.ranges.empty() || !std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment))
    return {};
  ScanSegmenter segmenter(scan, options);
  return options.beam_window ? segmenter.ByBeamWindows() : segmenter.ByJumps();
}

Result<LegFeatures> ComputeLegFeatures(const std::vector<Eigen::Vector2d>& points) {
  const int n = static_cast<int>(points.size());
  if (n < 3) return MakeError(ErrorCode::kInvalidArgument, "leg features need >= 3 points");
  if (!AllFinite(points)) return MakeError(ErrorCode::kInvalidArgument, "non-finite point");
  LegFeatures f;
  const Eigen::Vector2d& a = points.front();
  const Eigen::Vector2d& b = points.back();
  f.width = (b - a).norm();

  // Inscribed angles at the interior points.
  double sum = 0.0, sum2 = 0.0;
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d u = a - points[i], v = b - points[i];
    const double ang = std::atan2(std::abs(u.x() * v.y() - u.y() * v.x()), u.dot(v));
    sum += ang;
    sum2 += ang * ang;
  }
  const int m = n - 2;
  f.ia_mean = sum / m;
  f.ia_std = std::sqrt(std::max(0.0, sum2 / m - f.ia_mean * f.ia_mean));

  // Kasa circle fit on centred points: x^2 + y^2 + D x + E y + F = 0.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= n;
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd rhs(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = points[i] - mean;
    A(i, 0) = q.x();
    A(i, 1) = q.y();
    A(i, 2) = 1.0;
    rhs(i) = -q.squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  bool circle_ok = sv(sv.size() - 1) > 1e-9 * std::max(1.0, sv(0));
  if (circle_ok) {
    const Eigen::Vector3d s = svd.solve(rhs);
    const Eigen::Vector2d c(-s(0) / 2.0, -s(1) / 2.0);
    const double r2 = c.squaredNorm() - s(2);
    circle_ok = std::isfinite(r2) && r2 > 0.0 && std::sqrt(r2) < 1e3;
    if (circle_ok) {
      f.circle_center = c + mean;
      f.circle_radius = std::sqrt(r2);
      double res = 0.0;
      for (const auto& p : points) {
        const double d = (p - f.circle_center).norm() - f.circle_radius;
        res += d * d;
      }
      f.circularity = std::sqrt(res / n);
    }
  }
  if (!circle_ok) {
    // (Near-)collinear points: a circle of infinite radius, i.e. the best line.
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    f.circularity = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / n);
    f.circle_center = mean;
    f.circle_radius = std::numeric_limits<double>::infinity();
  }
  return f;
}

std::vector<double> LegFeatureVector(const LegFeatures& f) {
  return {f.width, f.circularity, f.ia_mean, f.ia_std};
}

Status EllipseFitOptions::Validate() const {
  if (!(min_axis > 0.0) || !(max_axis > min_axis) || !std::isfinite(max_axis))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: need 0 < min_axis < max_axis");
  if (!(max_residual > 0.0) || !std::isfinite(max_residual))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: max_residual must be > 0");
  if (min_points < 5)
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: min_points must be >= 5");
  return OkStatus();
}

Result<Ellipse> FitEllipse(const std::vector<Eigen::Vector2d>& points,
                           const EllipseFitOptions& options) {
  const int n = static_cast<int>(points.size());
  if (n < std::max(5, options.min_points))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: too few points");
  if (!AllFinite(points))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: non-finite point");
  // Normalize: centre and scale to unit RMS radius for conditioning.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= n;
  double scale = 0.0;
  for (const auto& p : points) scale += (p - mean).squaredNorm();
  scale = std::sqrt(scale / n);
  if (!(scale > 1e-9)) return MakeError(ErrorCode::kInvalidArgument, "ellipse: coincident points");
  const auto conic = FitEllipseConic(points, mean, scale);
  if (!conic) return std::unexpected(conic.error());
  auto fit = EllipseOfConic(*conic, mean, scale);
  if (!fit) return std::unexpected(fit.error());
  Ellipse& e = *fit;
  e.residual = ConicResidual(points, mean, scale, *conic);
  if (!std::isfinite(e.major) || !std::isfinite(e.center.x()) || !std::isfinite(e.center.y()))
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: non-finite fit");
  if (e.minor < options.min_axis || e.major > options.max_axis)
    return MakeError(ErrorCode::kInvalidArgument, "ellipse: semi-axes " + std::to_string(e.minor) +
                                                      ", " + std::to_string(e.major) +
                                                      " outside the accepted range");
  if (e.residual > options.max_residual)
    return MakeError(ErrorCode::kInvalidArgument,
                     "ellipse: residual " + std::to_string(e.residual) + " m too large");
  return e;
}

std::optional<double> NamedLegFeature(const LegFeatures& f, const std::string& name) {
  if (name == "width") return f.width;
  if (name == "circularity") return f.circularity;
  if (name == "ia_mean") return f.ia_mean;
  if (name == "ia_std") return f.ia_std;
  if (name == "radius") return std::min(f.circle_radius > 0.0 ? f.circle_radius : 1.0, 1.0);
  if (name == "num_points") return static_cast<double>(f.num_points);
  if (name == "mean_range") return f.mean_range;
  if (name == "linearity") return f.linearity;
  if (name == "spread") return f.spread;
  if (name == "angular_width") return f.angular_width;
  if (name == "occlusion_gap") return f.occlusion_gap;
  return std::nullopt;
}

Result<LegFeatures> ComputeSegmentFeatures(const Segment& segment) {
  auto f = ComputeLegFeatures(segment.points);
  if (!f) return f;
  const int n = static_cast<int>(segment.points.size());
  f->num_points = n;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double r = 0.0;
  for (const auto& p : segment.points) c += p, r += p.norm();
  c /= n;
  f->mean_range = r / n;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : segment.points) cov += (p - c) * (p - c).transpose();
  cov /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  f->linearity = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
  f->spread = std::sqrt(std::max(0.0, cov.trace()));
  f->angular_width = n * f->mean_range * segment.angle_increment;
  f->occlusion_gap = std::min(segment.gap_before, segment.gap_after);
  return f;
}

}  // namespace semnav::people
