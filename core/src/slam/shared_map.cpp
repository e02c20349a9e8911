#include "semnav/core/slam/shared_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "semnav/core/mapping/hull.h"
#include "semnav/core/signs/sign_text.h"
#include "semnav/core/slam/jcbb.h"

namespace semnav::slam {
namespace {

double Variance(const Landmark& l, int k) {
  return l.covariance_diag.size() > k ? std::max(l.covariance_diag[k], 0.0) : 0.0;
}

double WrapAngle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

// (alpha, r) with r >= 0.
Eigen::Vector2d LineParams(const Landmark& l) {
  if (l.line_range < 0.0) return {WrapAngle(l.line_alpha + std::numbers::pi), -l.line_range};
  return {WrapAngle(l.line_alpha), l.line_range};
}

// A difference between two estimates of one parameter: the difference, the sum of both
// estimates' variances, and the SLAM's measurement floor (sigma), counted once for each.
struct Difference {
  double error;
  double variance;
  double floor_sigma;
};

// The chi-square value of an angle and an offset difference (the frames' disagreement added to
// each), or +inf above the gate of `dof` degrees of freedom at `confidence`.
double GateChi2(const Difference& angle, const Difference& offset,
                const SharedAssociationOptions& o, double confidence, int dof) {
  const double var_angle = angle.variance + 2.0 * angle.floor_sigma * angle.floor_sigma +
                           o.frame_sigma_theta * o.frame_sigma_theta;
  const double var_offset = offset.variance + 2.0 * offset.floor_sigma * offset.floor_sigma +
                            o.frame_sigma_xy * o.frame_sigma_xy;
  const double chi2 =
      angle.error * angle.error / var_angle + offset.error * offset.error / var_offset;
  return chi2 <= ChiSquareQuantile(confidence, dof) ? chi2 : INFINITY;
}

// The chi-square value of `mine` against plane `s`, or +inf when a gate rejects it.
double PlaneScore(const Landmark& mine, const Landmark& s, const SlamOptions& g,
                  const SharedAssociationOptions& o) {
  const Eigen::Vector3d a = mine.plane.head<3>().normalized(), b = s.plane.head<3>().normalized();
  const double angle = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
  const double offset = mine.plane[3] - s.plane[3];
  if (angle > g.max_normal_angle || std::abs(offset) > g.max_offset_difference) return INFINITY;
  if (!mine.hull.empty() && !s.hull.empty() &&
      !mapping::HullsOverlap(mine.hull, s.hull, s.plane, g.hull_margin))
    return INFINITY;
  // Per tangent axis of the normal: half the ambient variance of (a, b, c).
  const double var_n = 0.5 * (Variance(mine, 0) + Variance(mine, 1) + Variance(mine, 2) +
                              Variance(s, 0) + Variance(s, 1) + Variance(s, 2));
  return GateChi2({angle, var_n, g.plane_normal_sigma},
                  {offset, Variance(mine, 3) + Variance(s, 3), g.plane_offset_sigma}, o,
                  g.jcbb.confidence, 3);
}

double LineScore(const Landmark& mine, const Landmark& s, const SlamOptions& g,
                 const SharedAssociationOptions& o) {
  const Eigen::Vector2d dm = mine.line_to - mine.line_from, ds = s.line_to - s.line_from;
  if (dm.dot(ds) <= 0.0) return INFINITY;  // the other face of a wall (or a degenerate segment)
  const Eigen::Vector2d pm = LineParams(mine), ps = LineParams(s);
  const double e_alpha = WrapAngle(pm[0] - ps[0]), e_r = pm[1] - ps[1];
  if (std::abs(e_alpha) > g.max_normal_angle || std::abs(e_r) > g.max_offset_difference)
    return INFINITY;
  const Eigen::Vector2d u = ds.normalized();
  const double m0 = u.dot(mine.line_from), m1 = u.dot(mine.line_to);
  const double s0 = u.dot(s.line_from), s1 = u.dot(s.line_to);
  const double gap =
      std::max(std::min(m0, m1) - std::max(s0, s1), std::min(s0, s1) - std::max(m0, m1));
  if (gap > g.line_gap) return INFINITY;
  return GateChi2({e_alpha, Variance(mine, 0) + Variance(s, 0), g.line_alpha_sigma},
                  {e_r, Variance(mine, 1) + Variance(s, 1), g.line_range_sigma}, o,
                  g.jcbb.confidence, 2);
}

double Score(const Landmark& mine, const Landmark& s, const SlamOptions& g,
             const SharedAssociationOptions& o) {
  if (s.kind != mine.kind) return INFINITY;
  switch (mine.kind) {
    case LandmarkKind::kPlane:
      return PlaneScore(mine, s, g, o);
    case LandmarkKind::kLine:
      return LineScore(mine, s, g, o);
    case LandmarkKind::kDoorSign: {
      if (!signs::SignTextsMatch(mine.text, s.text, g.sign_text)) return INFINITY;
      const double d = (mine.point - s.point).norm();
      return d <= o.max_sign_distance ? d : INFINITY;
    }
    case LandmarkKind::kPoint: {
      const double d = (mine.point - s.point).norm();
      return d <= o.max_point_distance ? d : INFINITY;
    }
    case LandmarkKind::kObject:
      return INFINITY;
  }
  return INFINITY;
}

// The extent of both segments along incoming's line, oriented as incoming's segment.
void MergeLineExtent(const Landmark& stored, Landmark& out) {
  const Eigen::Vector2d d = out.line_to - out.line_from;
  if (d.norm() <= 0.0) return;
  const Eigen::Vector2d u = d.normalized();
  const Eigen::Vector2d n(std::cos(out.line_alpha), std::sin(out.line_alpha));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Eigen::Vector2d& p : {out.line_from, out.line_to, stored.line_from, stored.line_to}) {
    lo = std::min(lo, u.dot(p));
    hi = std::max(hi, u.dot(p));
  }
  // Points on the line x . n = r, at lo and hi along u (u is perpendicular to n up to noise).
  const Eigen::Vector2d base = out.line_range * n - u.dot(out.line_range * n) * u;
  out.line_from = base + lo * u;
  out.line_to = base + hi * u;
}

}  // namespace

Status SharedAssociationOptions::Validate() const {
  for (double v : {frame_sigma_xy, frame_sigma_theta}) {
    if (!std::isfinite(v) || v < 0.0)
      return MakeError(ErrorCode::kInvalidArgument, "frame sigmas must be finite and >= 0");
  }
  for (double v : {max_sign_distance, max_point_distance}) {
    if (!std::isfinite(v) || v <= 0.0)
      return MakeError(ErrorCode::kInvalidArgument,
                       "max_sign_distance / max_point_distance must be finite and > 0");
  }
  return OkStatus();
}

int AssociateStoredLandmark(const Landmark& mine, const std::vector<Landmark>& stored,
                            const SlamOptions& gates, const SharedAssociationOptions& options) {
  int best = -1;
  double best_score = INFINITY;
  for (int i = 0; i < static_cast<int>(stored.size()); ++i) {
    const double score = Score(mine, stored[i], gates, options);
    if (score < best_score) best_score = score, best = i;
  }
  return best;
}

Landmark MergeStoredLandmark(const Landmark& stored, const Landmark& incoming) {
  Landmark out = incoming;
  out.id = stored.id;
  if (!stored.label.empty()) out.label = stored.label;
  if (stored.kind != incoming.kind) return out;
  out.first_seen = std::min(stored.first_seen, incoming.first_seen);
  out.last_seen = std::max(stored.last_seen, incoming.last_seen);
  out.observations = std::max(stored.observations, incoming.observations);
  switch (incoming.kind) {
    case LandmarkKind::kPlane:
      if (!stored.hull.empty()) out.hull = mapping::GrowHull(out.plane, out.hull, stored.hull);
      break;
    case LandmarkKind::kLine:
      MergeLineExtent(stored, out);
      break;
    case LandmarkKind::kDoorSign:
      if (out.text.empty()) out.text = stored.text;
      break;
    case LandmarkKind::kPoint:
    case LandmarkKind::kObject:
      break;
  }
  return out;
}

}  // namespace semnav::slam
