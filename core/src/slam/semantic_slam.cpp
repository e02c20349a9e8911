#include "semnav/core/slam/semantic_slam.h"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>

#include "factors.h"
#include "semnav/core/mapping/hull.h"
#include "semnav/core/slam/models.h"

namespace semnav::slam {
namespace {

bool Finite(double v) { return std::isfinite(v); }

Eigen::Matrix3d RotZ(double th) {
  return Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

std::vector<Eigen::Vector3d> HullToMap(const Eigen::Vector3d& x,
                                       const std::vector<Eigen::Vector3d>& hull) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(hull.size());
  for (const auto& p : hull) out.push_back(PointToMap(x, p));
  return out;
}

// Which side of the map line x cos(a) + y sin(a) = r the pose is on: +1 or -1.
double LineSide(const Eigen::Vector3d& pose, double a, double r) {
  return pose.x() * std::cos(a) + pose.y() * std::sin(a) - r >= 0.0 ? 1.0 : -1.0;
}

// Parameters of a landmark of `kind` (plane [n d], line [alpha r], point xyz).
int LandmarkDim(LandmarkKind kind) {
  return kind == LandmarkKind::kPlane ? 4 : kind == LandmarkKind::kLine ? 2 : 3;
}

// Why the values of a stored landmark cannot be restored, if they cannot (ids aside).
Status CheckRestoredValues(const Landmark& l) {
  auto bad = [](const std::string& what) { return MakeError(ErrorCode::kInvalidArgument, what); };
  const std::string what = "restored landmark " + std::to_string(l.id);
  if (!Finite(l.first_seen) || !Finite(l.last_seen) || !l.covariance_diag.allFinite())
    return bad(what + ": non-finite value");
  if ((l.covariance_diag.array() < 0.0).any()) return bad(what + ": negative variance");
  if (l.observations < 0) return bad(what + ": negative observation count");
  const int dim = LandmarkDim(l.kind);
  if (l.covariance_diag.size() != 0 && l.covariance_diag.size() != dim)
    return bad(what + ": covariance_diag has the wrong size");
  switch (l.kind) {
    case LandmarkKind::kPlane:
      if (!l.plane.allFinite()) return bad(what + ": non-finite plane");
      if (std::abs(l.plane.head<3>().norm() - 1.0) > 1e-6)
        return bad(what + ": plane normal not unit");
      for (const auto& v : l.hull)
        if (!v.allFinite()) return bad(what + ": non-finite hull");
      break;
    case LandmarkKind::kLine:
      if (!Finite(l.line_alpha) || !Finite(l.line_range) || !l.line_from.allFinite() ||
          !l.line_to.allFinite())
        return bad(what + ": non-finite line");
      break;
    case LandmarkKind::kPoint:
    case LandmarkKind::kDoorSign:
      if (!l.point.allFinite()) return bad(what + ": non-finite point");
      break;
    case LandmarkKind::kObject:
      return bad(what + ": objects are not SLAM landmarks (kept beside the graph)");
    default:
      return bad(what + ": unknown kind");
  }
  return OkStatus();
}

}  // namespace

const char* LandmarkKindName(LandmarkKind kind) {
  switch (kind) {
    case LandmarkKind::kPlane: return "plane";
    case LandmarkKind::kLine: return "line";
    case LandmarkKind::kPoint: return "point";
    case LandmarkKind::kDoorSign:
      return "door_sign";
    case LandmarkKind::kObject:
      return "object";
  }
  return "unknown";
}

Status SlamOptions::Validate() const {
  auto bad = [](const char* what) { return MakeError(ErrorCode::kInvalidArgument, what); };
  if (!(keyframe_distance > 0) || !(keyframe_angle > 0)) return bad("keyframe thresholds must be > 0");
  for (double v : {odom_trans_per_m, odom_trans_per_rad, odom_rot_per_rad, odom_rot_per_m})
    if (!(v >= 0)) return bad("odometry noise coefficients must be >= 0");
  for (double v : {odom_min_trans, odom_min_rot, prior_sigma_xy, prior_sigma_theta})
    if (!(v > 0)) return bad("odometry / prior sigmas must be > 0");
  for (double v : {plane_normal_sigma, plane_offset_sigma, line_alpha_sigma, line_range_sigma})
    if (!(v >= 0) || !Finite(v)) return bad("measurement sigma floors must be >= 0");
  if (!Finite(huber_delta)) return bad("huber_delta must be finite");
  if (auto s = jcbb.Validate(); !s) return s;
  if (!(max_normal_angle > 0) || !(max_offset_difference > 0)) return bad("pre-gates must be > 0");
  if (!(hull_margin >= 0) || !(line_gap >= 0)) return bad("hull_margin / line_gap must be >= 0");
  if (min_plane_hull_vertices < 0) return bad("min_plane_hull_vertices must be >= 0");
  if (window_keyframes < 1) return bad("window_keyframes must be >= 1");
  if (window_max_iterations < 1 || full_max_iterations < 1) return bad("max iterations must be >= 1");
  if (min_keyframes_between_full < 0) return bad("min_keyframes_between_full must be >= 0");
  if (!(sign_sigma_floor >= 0) || !Finite(sign_sigma_floor))
    return bad("sign_sigma_floor must be >= 0");
  if (!(sign_gate_chi2 > 0) || !Finite(sign_gate_chi2)) return bad("sign_gate_chi2 must be > 0");
  if (!(camera_prior_sigma_xyz > 0) || !(camera_prior_sigma_rot > 0) ||
      !Finite(camera_prior_sigma_xyz) || !Finite(camera_prior_sigma_rot))
    return bad("camera prior sigmas must be > 0");
  if (!(sign_text.name_errors_per_char >= 0))
    return bad("sign_text.name_errors_per_char must be >= 0");
  return OkStatus();
}

struct SemanticSlam::Impl {
  struct Keyframe {
    double stamp = 0.0;
    Pose2 odom;
    std::array<double, 3> x{};
    double q_xy = 0.0, q_th = 0.0;  // odometry variances of the step into this keyframe
    double dist = 0.0;              // cumulative odometry distance, m
    Eigen::Vector3d odo_z = Eigen::Vector3d::Zero();
    Eigen::Matrix3d odo_cov = Eigen::Matrix3d::Identity();
  };
  struct Obs {
    int kf = -1;
    int lm = -1;
    Eigen::Vector4d z = Eigen::Vector4d::Zero();  // plane [a b c d]; line [alpha r]; point xyz
    Eigen::Matrix4d cov = Eigen::Matrix4d::Identity();
    std::vector<Eigen::Vector3d> hull;            // plane, base frame
    Eigen::Vector2d from{0, 0}, to{0, 0};         // line, base frame
    // Door sign: nominal camera mounting and odometry keyframe base -> base at the frame.
    Eigen::Isometry3d cam = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d odo = Eigen::Isometry3d::Identity();
  };
  struct Lm {
    Landmark pub;
    std::array<double, 4> p{};
    int dim = 4;
    Eigen::MatrixXd cov;       // ambient
    Eigen::MatrixXd cov_pose;  // pose x landmark cross covariance at keyframe cov_pose_kf
    int cov_pose_kf = -1;
    int cov_kf = -1;           // keyframe at which cov was computed
    int last_kf = -1;
    double s_min = 0.0, s_max = 0.0;  // line extent along (-sin a, cos a)
    // Lines: the side of the line the laser saw the wall face from, sign(<n, t> - r) of the
    // creating pose. A laser sees a face only from its free side, so the two faces of a thin
    // wall (parallel lines a wall thickness apart, opposite normals) never share a landmark.
    // 0: unknown (a restored line whose stored segment was degenerate); set on the next match.
    double side = 1.0;
    // Restored landmarks: a prior at their stored value with these sigmas (empty: none).
    std::array<double, 4> prior{};
    Eigen::VectorXd prior_sigma;
    std::vector<int> obs;
    // Door signs: decoded texts and how often each was read, in first-read order; pub.text (and
    // the SLAM's label) is the most read (the first of equals).
    std::vector<std::pair<std::string, int>> texts;

    void AddText(const std::string& text) {
      auto it =
          std::find_if(texts.begin(), texts.end(), [&](const auto& t) { return t.first == text; });
      if (it == texts.end())
        texts.push_back({text, 1});
      else
        ++it->second;
      int best = 0;
      for (const auto& [t, n] : texts)
        if (n > best) best = n, pub.text = t;
      pub.label = pub.text;
    }
  };

  SlamOptions opt;
  std::deque<Odometry> odom;
  std::deque<Keyframe> kfs;
  std::deque<Lm> lms;  // by internal index; Lm::pub.id is the public id
  std::unordered_map<int, int> index_of;  // public id -> index into lms
  int next_id = 0;
  std::deque<Obs> obs;
  Eigen::Matrix3d pose_cov = Eigen::Matrix3d::Identity() * 1e-6;
  // Landmark-landmark cross covariances of the last covariance computation (keys a < b); they
  // must accompany the pose-landmark ones or the joint covariance is not positive semidefinite.
  std::map<std::pair<int, int>, Eigen::MatrixXd> ll_cov;
  int last_full = 0;
  // Robot-to-camera correction [t; roll, pitch, yaw] (door-sign factors), prior at zero.
  std::array<double, 6> calibration{};
  bool sign_loop_closure = false;  // a sign matched an old landmark since the last keyframe
  UpdateReport report;
  std::vector<MapChange> changes;

  std::optional<Pose2> OdomAt(double stamp) const {
    if (odom.empty()) return std::nullopt;
    if (!(stamp > odom.front().stamp)) return odom.front().pose;
    if (stamp >= odom.back().stamp) return odom.back().pose;
    auto it = std::lower_bound(odom.begin(), odom.end(), stamp,
                               [](const Odometry& o, double s) { return o.stamp < s; });
    const Odometry& b = *it;
    const Odometry& a = *(it - 1);
    const double span = b.stamp - a.stamp;
    const double f = span > 0 ? (stamp - a.stamp) / span : 1.0;
    return Pose2{a.pose.x + f * (b.pose.x - a.pose.x), a.pose.y + f * (b.pose.y - a.pose.y),
                 WrapAngle(a.pose.theta + f * WrapAngle(b.pose.theta - a.pose.theta))};
  }

  Eigen::Vector3d X(int k) const { return Eigen::Vector3d(kfs[k].x[0], kfs[k].x[1], kfs[k].x[2]); }

  // Odometry drift covariance accumulated from keyframe a to the newest one.
  Eigen::Matrix3d DriftSince(int a) const {
    const int k_last = static_cast<int>(kfs.size()) - 1;
    double vxy = 0, vth = 0;
    for (int k = std::max(a + 1, 1); k <= k_last; ++k) {
      const double lever = kfs[k_last].dist - kfs[k].dist;
      vxy += kfs[k].q_xy + kfs[k].q_th * lever * lever;
      vth += kfs[k].q_th;
    }
    return Eigen::Vector3d(vxy, vxy, vth).asDiagonal();
  }

  Eigen::MatrixXd LandmarkCov(const Lm& l) const {
    if (l.cov.rows() == l.dim) return l.cov;
    return Eigen::MatrixXd::Identity(l.dim, l.dim) * 0.01;
  }

  void AddChange(MapChange::Type type, int id, double stamp) {
    for (const auto& c : changes)
      if (c.landmark_id == id && c.stamp == stamp && c.type == type) return;
    if (type == MapChange::Type::kUpdated)
      for (const auto& c : changes)
        if (c.landmark_id == id && c.stamp == stamp) return;  // already added this keyframe
    changes.push_back({type, id, stamp});
  }

  int NewLandmark(LandmarkKind kind, double stamp, int kf) {
    Lm l;
    l.pub.id = next_id++;
    index_of[l.pub.id] = static_cast<int>(lms.size());
    l.pub.kind = kind;
    l.pub.first_seen = l.pub.last_seen = stamp;
    l.dim = kind == LandmarkKind::kPlane ? 4 : kind == LandmarkKind::kLine ? 2 : 3;
    l.last_kf = kf;
    lms.push_back(std::move(l));
    return static_cast<int>(lms.size()) - 1;
  }

  int AddObs(Obs o) {
    obs.push_back(std::move(o));
    const int idx = static_cast<int>(obs.size()) - 1;
    lms[obs.back().lm].obs.push_back(idx);
    return idx;
  }

  // A plane or line measurement of the new keyframe, with what pairing it needs.
  struct KeyframeMeas {
    bool plane = true;
    int input = -1;
    Obs obs;
    Eigen::MatrixXd R;              // minimal covariance
    Eigen::Matrix<double, 3, 4> P;  // plane tangent projection
    std::vector<Eigen::Vector3d> hull_map;
  };

  // Appends the keyframe at `stamp` predicted from the odometry pose `o`.
  void AddPredictedKeyframe(double stamp, const Pose2& o) {
    Keyframe kf;
    kf.stamp = stamp;
    kf.odom = o;
    if (kfs.empty()) {
      kf.x = {o.x, o.y, o.theta};
      pose_cov = Eigen::Vector3d(opt.prior_sigma_xy * opt.prior_sigma_xy,
                                 opt.prior_sigma_xy * opt.prior_sigma_xy,
                                 opt.prior_sigma_theta * opt.prior_sigma_theta)
                     .asDiagonal();
    } else {
      PredictFromLastKeyframe(o, &kf);
    }
    kfs.push_back(kf);
  }

  // The odometry step from the last keyframe into `kf`, its noise and the predicted pose; the
  // pose covariance and the pose-landmark cross covariances are propagated through it.
  void PredictFromLastKeyframe(const Pose2& o, Keyframe* kf) {
    const Keyframe& prev = kfs.back();
    const Pose2 u = Compose(Inverse(prev.odom), o);
    const double ds = std::hypot(u.x, u.y), dth = std::abs(WrapAngle(u.theta));
    const double st =
        std::max(opt.odom_trans_per_m * ds + opt.odom_trans_per_rad * dth, opt.odom_min_trans);
    const double sr =
        std::max(opt.odom_rot_per_rad * dth + opt.odom_rot_per_m * ds, opt.odom_min_rot);
    kf->q_xy = st * st;
    kf->q_th = sr * sr;
    kf->dist = prev.dist + ds;
    kf->odo_z = ToVector(u);
    kf->odo_cov = Eigen::Vector3d(kf->q_xy, kf->q_xy, kf->q_th).asDiagonal();
    const Eigen::Vector3d xp = X(static_cast<int>(kfs.size()) - 1);
    const Pose2 xn = Compose(ToPose(xp), u);
    kf->x = {xn.x, xn.y, xn.theta};
    // Covariance propagation: x' = x (+) u.
    const double c = std::cos(xp.z()), s = std::sin(xp.z());
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 2) = -s * u.x - c * u.y;
    F(1, 2) = c * u.x - s * u.y;
    Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
    G.topLeftCorner<2, 2>() << c, -s, s, c;
    pose_cov = F * pose_cov * F.transpose() + G * kf->odo_cov * G.transpose();
    const int prev_k = static_cast<int>(kfs.size()) - 1;
    for (auto& l : lms)
      if (l.cov_pose_kf == prev_k) {
        l.cov_pose = F * l.cov_pose;
        l.cov_pose_kf = prev_k + 1;
      }
  }

  // The valid plane and line measurements of keyframe K at pose x (planes first); the invalid
  // ones count as dropped.
  std::vector<KeyframeMeas> ValidMeasurements(int K, const Eigen::Vector3d& x,
                                              const std::vector<mapping::PlaneMeasurement>& planes,
                                              const std::vector<mapping::LineMeasurement>& lines) {
    std::vector<KeyframeMeas> meas;
    report.plane_landmarks.assign(planes.size(), -1);
    report.line_landmarks.assign(lines.size(), -1);
    for (size_t i = 0; i < planes.size(); ++i) {
      if (auto mm = PlaneMeas(planes[i], static_cast<int>(i), K, x))
        meas.push_back(std::move(*mm));
      else
        ++report.dropped;
    }
    for (size_t i = 0; i < lines.size(); ++i) {
      if (auto mm = LineMeas(lines[i], static_cast<int>(i), K))
        meas.push_back(std::move(*mm));
      else
        ++report.dropped;
    }
    return meas;
  }

  // A plane measurement with a unit normal and the sigma floors; none when not finite or its
  // hull is too small.
  std::optional<KeyframeMeas> PlaneMeas(const mapping::PlaneMeasurement& pm, int input, int K,
                                        const Eigen::Vector3d& x) const {
    Eigen::Vector4d z = pm.coefficients;
    const double nn = z.head<3>().norm();
    bool ok = z.allFinite() && pm.covariance.allFinite() && nn > 1e-6 &&
              static_cast<int>(pm.hull.size()) >= opt.min_plane_hull_vertices;
    for (const auto& v : pm.hull) ok = ok && v.allFinite();
    if (!ok) return std::nullopt;
    z /= nn;
    KeyframeMeas mm;
    mm.plane = true;
    mm.input = input;
    mm.obs.kf = K;
    mm.obs.z = z;
    const double sn = opt.plane_normal_sigma, sd = opt.plane_offset_sigma;
    mm.obs.cov = pm.covariance +
                 Eigen::Vector4d(sn * sn, sn * sn, sn * sn, sd * sd).asDiagonal().toDenseMatrix();
    mm.obs.hull = pm.hull;
    mm.P = PlaneTangentProjection(z.head<3>());
    mm.R = mm.P * mm.obs.cov * mm.P.transpose();
    mm.hull_map = HullToMap(x, pm.hull);
    return mm;
  }

  // A line measurement with the sigma floors; none when not finite.
  std::optional<KeyframeMeas> LineMeas(const mapping::LineMeasurement& lm, int input, int K) const {
    const bool ok = Finite(lm.alpha) && Finite(lm.range) && lm.covariance.allFinite() &&
                    lm.from.allFinite() && lm.to.allFinite();
    if (!ok) return std::nullopt;
    KeyframeMeas mm;
    mm.plane = false;
    mm.input = input;
    mm.obs.kf = K;
    mm.obs.z = Eigen::Vector4d(WrapAngle(lm.alpha), lm.range, 0, 0);
    mm.obs.cov.setIdentity();
    mm.obs.cov.topLeftCorner<2, 2>() =
        lm.covariance + Eigen::Vector2d(opt.line_alpha_sigma * opt.line_alpha_sigma,
                                        opt.line_range_sigma * opt.line_range_sigma)
                            .asDiagonal()
                            .toDenseMatrix();
    mm.obs.from = lm.from;
    mm.obs.to = lm.to;
    mm.R = mm.obs.cov.topLeftCorner<2, 2>();
    return mm;
  }

  // Pairs the measurements of keyframe K jointly (JCBB) with the landmarks: per measurement the
  // landmark's internal index, or -1 for a new one.
  Result<std::vector<int>> AssociateJointly(const std::vector<KeyframeMeas>& meas, int K,
                                            const Eigen::Vector3d& x) {
    const std::vector<JcbbMeasurement> jm = JcbbInputs(meas, K, x);
    std::vector<int> assign(meas.size(), -1);
    if (meas.empty()) return assign;
    auto res = RunJcbb(jm, JcbbCovariances(K), opt.jcbb);
    if (!res) return std::unexpected(res.error());
    report.jcbb_nodes = res->nodes;
    report.jcbb_truncated = res->truncated;
    for (size_t i = 0; i < meas.size(); ++i)
      if (res->assignment[i] >= 0) assign[i] = jm[i].candidates[res->assignment[i]].landmark;
    return assign;
  }

  // Per measurement, every landmark of its kind that passes the pre-gates, as a JCBB candidate.
  std::vector<JcbbMeasurement> JcbbInputs(const std::vector<KeyframeMeas>& meas, int K,
                                          const Eigen::Vector3d& x) const {
    std::vector<JcbbMeasurement> jm(meas.size());
    for (size_t i = 0; i < meas.size(); ++i) {
      const KeyframeMeas& mm = meas[i];
      jm[i].R = mm.R;
      jm[i].dof = mm.plane ? 3 : 2;
      for (int li = 0; li < static_cast<int>(lms.size()); ++li) {
        const Lm& l = lms[li];
        JcbbCandidate c;
        c.landmark = li;  // internal index (== id unless landmarks were restored)
        const bool gated = mm.plane
                               ? l.pub.kind == LandmarkKind::kPlane && PlaneCandidate(l, mm, x, &c)
                               : l.pub.kind == LandmarkKind::kLine && LineCandidate(l, mm, x, &c);
        if (!gated) continue;
        if (l.cov_pose_kf != K)
          c.extra_cov = c.H_pose * DriftSince(std::max(l.cov_kf, l.last_kf)) * c.H_pose.transpose();
        jm[i].candidates.push_back(std::move(c));
      }
    }
    return jm;
  }

  // Plane landmark l as a candidate for mm: false when the normals, offsets or hulls disagree.
  bool PlaneCandidate(const Lm& l, const KeyframeMeas& mm, const Eigen::Vector3d& x,
                      JcbbCandidate* c) const {
    const PlanePrediction pr = PredictPlane(x, Eigen::Vector4d(l.p[0], l.p[1], l.p[2], l.p[3]));
    const double cosang = pr.h.head<3>().dot(mm.obs.z.head<3>());
    if (cosang < std::cos(opt.max_normal_angle)) return false;
    if (std::abs(pr.h(3) - mm.obs.z(3)) > opt.max_offset_difference) return false;
    const Eigen::Vector4d plane(l.p[0], l.p[1], l.p[2], l.p[3]);
    if (!l.pub.hull.empty() &&
        !mapping::HullsOverlap(l.pub.hull, mm.hull_map, plane, opt.hull_margin))
      return false;
    c->innovation = mm.P * (pr.h - mm.obs.z);
    c->H_pose = mm.P * pr.J_pose;
    c->H_landmark = mm.P * pr.J_landmark;
    return true;
  }

  // Line landmark l as a candidate for mm: false for the other face of a wall, disagreeing
  // angle or range, or segments too far apart along the line.
  bool LineCandidate(const Lm& l, const KeyframeMeas& mm, const Eigen::Vector3d& x,
                     JcbbCandidate* c) const {
    if (l.side != 0.0 && LineSide(x, l.p[0], l.p[1]) != l.side) return false;  // the other face
    const LinePrediction pr = PredictLine(x, Eigen::Vector2d(l.p[0], l.p[1]), mm.obs.z(0));
    const Eigen::Vector2d e = pr.h - mm.obs.z.head<2>();
    if (std::abs(e(0)) > opt.max_normal_angle || std::abs(e(1)) > opt.max_offset_difference)
      return false;
    // Segment overlap along the landmark line.
    const Eigen::Vector2d dir(-std::sin(l.p[0]), std::cos(l.p[0]));
    const double s0 = dir.dot(TransformPoint(ToPose(x), mm.obs.from));
    const double s1 = dir.dot(TransformPoint(ToPose(x), mm.obs.to));
    const double gap = std::max(std::min(s0, s1) - l.s_max, l.s_min - std::max(s0, s1));
    if (gap > opt.line_gap) return false;
    c->innovation = e;
    c->H_pose = pr.J_pose;
    c->H_landmark = pr.J_landmark;
    return true;
  }

  // The joint covariance JCBB sees at keyframe K (cross terms only where computed at K).
  JcbbCovariance JcbbCovariances(int K) const {
    JcbbCovariance jc;
    jc.pose = pose_cov;
    jc.landmark = [this](int id) { return LandmarkCov(lms[id]); };
    jc.pose_landmark = [this, K](int id) -> Eigen::MatrixXd {
      const auto& l = lms[id];
      if (l.cov_pose_kf == K && l.cov_pose.rows() == 3) return l.cov_pose;
      return {};
    };
    jc.landmark_landmark = [this, K](int a, int b) -> Eigen::MatrixXd {
      if (lms[a].cov_pose_kf != K || lms[b].cov_pose_kf != K) return {};
      auto it = ll_cov.find({std::min(a, b), std::max(a, b)});
      if (it == ll_cov.end()) return {};
      return a < b ? it->second : Eigen::MatrixXd(it->second.transpose());
    };
    return jc;
  }

  // Adds each measurement's observation to its paired landmark, or to a new one created from
  // it; returns the observations' indices (per measurement).
  std::vector<int> AddKeyframeObservations(std::vector<KeyframeMeas>& meas,
                                           const std::vector<int>& assign, int K, int wfirst,
                                           double stamp, const Eigen::Vector3d& x) {
    std::vector<int> obs_idx(meas.size());
    for (size_t i = 0; i < meas.size(); ++i) {
      KeyframeMeas& mm = meas[i];
      int id = assign[i];
      if (id >= 0) {
        ++report.matched;
        if (lms[id].last_kf < wfirst) report.loop_closure = true;
      } else {
        ++report.new_landmarks;
        id = NewLandmarkFrom(mm, stamp, K, x);
      }
      mm.obs.lm = id;
      Lm& l = lms[id];
      (mm.plane ? report.plane_landmarks : report.line_landmarks)[mm.input] = l.pub.id;
      if (l.pub.kind == LandmarkKind::kLine && l.side == 0.0) l.side = LineSide(x, l.p[0], l.p[1]);
      l.last_kf = K;
      l.pub.last_seen = std::max(l.pub.last_seen, stamp);
      l.pub.first_seen = std::min(l.pub.first_seen, stamp);
      ++l.pub.observations;
      obs_idx[i] = AddObs(mm.obs);
    }
    return obs_idx;
  }

  // A plane or line landmark initialized from mm seen at pose x; returns its internal index.
  int NewLandmarkFrom(const KeyframeMeas& mm, double stamp, int K, const Eigen::Vector3d& x) {
    const int id = NewLandmark(mm.plane ? LandmarkKind::kPlane : LandmarkKind::kLine, stamp, K);
    Lm& l = lms[id];
    if (mm.plane) {
      const Eigen::Vector4d pl = PlaneToMap(x, mm.obs.z);
      for (int k = 0; k < 4; ++k) l.p[k] = pl(k);
    } else {
      const Eigen::Vector2d ln = LineToMap(x, mm.obs.z.head<2>());
      l.p[0] = ln(0);
      l.p[1] = ln(1);
      const Eigen::Vector2d dir(-std::sin(ln(0)), std::cos(ln(0)));
      const double s0 = dir.dot(TransformPoint(ToPose(x), mm.obs.from));
      const double s1 = dir.dot(TransformPoint(ToPose(x), mm.obs.to));
      l.s_min = std::min(s0, s1);
      l.s_max = std::max(s0, s1);
      l.side = LineSide(x, l.p[0], l.p[1]);
    }
    AddChange(MapChange::Type::kAdded, lms[id].pub.id, stamp);
    return id;
  }

  // Solves after keyframe K: the sliding window from wfirst, or the full graph periodically and
  // on loop closure.
  Status SolveAtKeyframe(int K, int wfirst) {
    const int since_full = K - last_full;
    const bool full = (opt.full_solve_every > 0 && since_full >= opt.full_solve_every) ||
                      (opt.full_solve_on_loop_closure && report.loop_closure &&
                       since_full >= opt.min_keyframes_between_full);
    report.full_solve = full;
    if (full) last_full = K;
    return Solve(full ? 0 : wfirst, full ? opt.full_max_iterations : opt.window_max_iterations,
                 true);
  }

  // Grows the observed landmarks' extents (plane hulls, line segments) with the optimized
  // keyframe K pose and landmarks.
  void GrowExtents(const std::vector<int>& obs_idx, int K) {
    const Eigen::Vector3d xs = X(K);
    for (const int oi : obs_idx) {
      const Obs& ob = obs[oi];
      Lm& l = lms[ob.lm];
      if (l.pub.kind == LandmarkKind::kPlane) {
        const Eigen::Vector4d plane(l.p[0], l.p[1], l.p[2], l.p[3]);
        const auto old = mapping::ProjectOntoPlane(l.pub.hull, plane);
        l.pub.hull = mapping::GrowHull(plane, old, HullToMap(xs, ob.hull));
      } else if (l.pub.kind == LandmarkKind::kLine) {
        const Eigen::Vector2d dir(-std::sin(l.p[0]), std::cos(l.p[0]));
        for (const auto& e : {ob.from, ob.to}) {
          const double s = dir.dot(TransformPoint(ToPose(xs), e));
          l.s_min = std::min(l.s_min, s);
          l.s_max = std::max(l.s_max, s);
        }
      }
    }
  }

  // Per sign, the odometry from keyframe K's base to the base at the sign's frame; errors when a
  // sign is not finite, has no text or no odometry at its stamp (all or nothing).
  Result<std::vector<Eigen::Isometry3d>> DoorSignOdometry(
      const std::vector<DoorSignObservation>& signs, int K) const {
    const Keyframe& kf = kfs[K];
    std::vector<Eigen::Isometry3d> odo(signs.size(), Eigen::Isometry3d::Identity());
    for (size_t i = 0; i < signs.size(); ++i) {
      const DoorSignObservation& s = signs[i];
      if (!Finite(s.stamp) || !s.point_camera.allFinite() || !s.covariance.allFinite() ||
          !s.camera_in_base.matrix().allFinite())
        return MakeError(ErrorCode::kInvalidArgument, "door sign observation is not finite");
      if (s.text.empty()) return MakeError(ErrorCode::kInvalidArgument, "door sign without text");
      const auto at = OdomAt(s.stamp);
      if (!at) return MakeError(ErrorCode::kFailedPrecondition, "no odometry at the sign's stamp");
      const Pose2 d = Compose(Inverse(kf.odom), *at);
      odo[i].linear() = RotZ(d.theta);
      odo[i].translation() = Eigen::Vector3d(d.x, d.y, 0.0);
    }
    return odo;
  }

  // The door-sign landmarks (internal indices) a sign gates with at keyframe K: the nearest
  // whose text matches, and the nearest whose text does not (-1: none).
  struct SignMatch {
    int best = -1;
    int conflict = -1;
  };

  // R: the sign's covariance with the floor; odo: DoorSignOdometry's; c: the calibration.
  SignMatch MatchDoorSign(const DoorSignObservation& s, const Eigen::Matrix3d& R,
                          const Eigen::Isometry3d& odo, int K,
                          const Eigen::Matrix<double, 6, 1>& c) const {
    const Eigen::Vector3d x = X(K);
    SignMatch match;
    double best_d2 = opt.sign_gate_chi2, conflict_d2 = opt.sign_gate_chi2;
    for (int li = 0; li < static_cast<int>(lms.size()); ++li) {
      const Lm& l = lms[li];
      if (l.pub.kind != LandmarkKind::kDoorSign) continue;
      const bool text_ok = signs::SignTextsMatch(l.pub.text, s.text, opt.sign_text);
      const DoorSignPrediction pr =
          PredictDoorSign(x, Eigen::Vector3d(l.p[0], l.p[1], l.p[2]), c, s.camera_in_base, odo);
      const Eigen::Vector3d e = pr.h - s.point_camera;
      Eigen::Matrix3d S = pr.J_pose * pose_cov * pr.J_pose.transpose() +
                          pr.J_landmark * LandmarkCov(l) * pr.J_landmark.transpose() + R;
      if (l.cov_pose_kf == K && l.cov_pose.rows() == 3) {
        const Eigen::Matrix3d cross = pr.J_pose * l.cov_pose * pr.J_landmark.transpose();
        S += cross + cross.transpose();
      } else {
        S += pr.J_pose * DriftSince(std::max(l.cov_kf, l.last_kf)) * pr.J_pose.transpose();
      }
      const double d2 = e.dot(S.ldlt().solve(e));
      if (text_ok && d2 < best_d2) best_d2 = d2, match.best = li;
      if (!text_ok && d2 < conflict_d2) conflict_d2 = d2, match.conflict = li;
    }
    return match;
  }

  // Adds sign s as an observation of the door-sign landmark `best` at keyframe K (a new one when
  // -1); returns the landmark's public id.
  int AddDoorSignObservation(const DoorSignObservation& s, const Eigen::Matrix3d& R,
                             const Eigen::Isometry3d& odo, int best, int K,
                             const Eigen::Matrix<double, 6, 1>& c) {
    const double stamp = s.stamp;
    const double kf_stamp = kfs[K].stamp;
    if (best < 0) {
      best = NewLandmark(LandmarkKind::kDoorSign, stamp, K);
      const Eigen::Vector3d p = DoorSignToMap(X(K), s.point_camera, c, s.camera_in_base, odo);
      for (int k = 0; k < 3; ++k) lms[best].p[k] = p(k);
      AddChange(MapChange::Type::kAdded, lms[best].pub.id, kf_stamp);
    } else {
      if (lms[best].last_kf < K - opt.window_keyframes + 1) sign_loop_closure = true;
      AddChange(MapChange::Type::kUpdated, lms[best].pub.id, kf_stamp);
    }
    Obs o;
    o.kf = K;
    o.lm = best;
    o.z.head<3>() = s.point_camera;
    o.cov.setIdentity();
    o.cov.topLeftCorner<3, 3>() = R;
    o.cam = s.camera_in_base;
    o.odo = odo;
    AddObs(o);
    Lm& l = lms[best];
    l.AddText(s.text);
    l.last_kf = K;
    l.pub.last_seen = std::max(l.pub.last_seen, stamp);
    l.pub.first_seen = std::min(l.pub.first_seen, stamp);
    ++l.pub.observations;
    return l.pub.id;
  }

  // A stored landmark as restored: at its stored value, with a prior there whose sigmas are the
  // stored marginals' (floored).
  static Lm RestoredLandmark(const Landmark& in) {
    // Minimum prior sigmas (the stored marginals can be overconfident; a restart also re-anchors
    // the map frame only up to the first-pose prior).
    constexpr double kMinNormal = 0.01, kMinOffset = 0.01;  // plane: per normal component, m
    constexpr double kMinAlpha = 0.005, kMinRange = 0.01;   // line: rad, m
    constexpr double kMinPoint = 0.01;                      // point: m
    constexpr double kDefaultVar = 0.01;                    // no stored covariance
    Lm l;
    l.pub = in;
    l.dim = LandmarkDim(in.kind);
    l.last_kf = -1;  // pairing gets the drift since the first keyframe
    l.cov_kf = -1;
    Eigen::VectorXd floors(l.dim);
    if (in.kind == LandmarkKind::kPlane) {
      const Eigen::Vector4d pl(in.plane.head<3>().normalized().x(),
                               in.plane.head<3>().normalized().y(),
                               in.plane.head<3>().normalized().z(), in.plane(3));
      for (int k = 0; k < 4; ++k) l.p[k] = pl(k);
      l.pub.plane = pl;
      floors << kMinNormal, kMinNormal, kMinNormal, kMinOffset;
    } else if (in.kind == LandmarkKind::kLine) {
      RestoreLineExtent(in, &l);
      floors << kMinAlpha, kMinRange;
    } else {
      for (int k = 0; k < 3; ++k) l.p[k] = in.point(k);
      floors << kMinPoint, kMinPoint, kMinPoint;
      if (in.kind == LandmarkKind::kDoorSign && !in.text.empty()) l.texts = {{in.text, 1}};
    }
    l.prior = l.p;
    Eigen::VectorXd var = in.covariance_diag.size() == l.dim
                              ? Eigen::VectorXd(in.covariance_diag)
                              : Eigen::VectorXd::Constant(l.dim, kDefaultVar);
    l.prior_sigma = var.cwiseSqrt().cwiseMax(floors);
    l.cov = l.prior_sigma.cwiseAbs2().asDiagonal();
    return l;
  }

  // A restored line's parameters, extent and seen side (from the stored segment's orientation).
  static void RestoreLineExtent(const Landmark& in, Lm* l) {
    const double a = WrapAngle(in.line_alpha), r = in.line_range;
    l->p[0] = a;
    l->p[1] = r;
    const Eigen::Vector2d n(std::cos(a), std::sin(a)), dir(-std::sin(a), std::cos(a));
    const double s0 = dir.dot(in.line_from), s1 = dir.dot(in.line_to);
    l->s_min = std::min(s0, s1);
    l->s_max = std::max(s0, s1);
    // Landmarks() orients from -> to with the seen face on its left.
    const Eigen::Vector2d u = in.line_to - in.line_from;
    const double left_n = Eigen::Vector2d(-u.y(), u.x()).dot(n);
    l->side =
        u.norm() < 1e-6 || std::abs(left_n) < 1e-6 * u.norm() ? 0.0 : (left_n > 0 ? 1.0 : -1.0);
  }

  // The pose parameter blocks of a problem, added on first use: keyframes [first_free, end)
  // free, older ones (seen by observations of the problem's landmarks) constant.
  struct PoseBlocks {
    std::deque<Keyframe>& kfs;
    ceres::Problem& problem;
    int first_free;
    std::set<int> constant;

    double* operator()(int k) {
      double* p = kfs[k].x.data();
      if (!problem.HasParameterBlock(p)) problem.AddParameterBlock(p, 3);
      if (k < first_free && !constant.count(k)) {
        problem.SetParameterBlockConstant(p);
        constant.insert(k);
      }
      return p;
    }
  };

  // Builds the problem with keyframes [first_free, end) free; solves it; optionally computes the
  // covariances of the newest pose and the problem's landmarks.
  Status Solve(int first_free, int max_iterations, bool covariance) {
    const int n = static_cast<int>(kfs.size());
    ceres::LossFunction* loss = nullptr;  // shared by the landmark factors; owned here
    std::unique_ptr<ceres::LossFunction> loss_owner;
    if (opt.huber_delta > 0) {
      loss_owner = std::make_unique<ceres::HuberLoss>(opt.huber_delta);
      loss = loss_owner.get();
    }
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    PoseBlocks pose_block{kfs, problem, first_free, {}};
    AddOdometryFactors(problem, pose_block);
    std::set<int> active;
    for (const auto& o : obs)
      if (o.kf >= first_free) active.insert(o.lm);
    AddLandmarkFactors(problem, pose_block, active, loss);
    if (auto s = RunSolver(problem, max_iterations); !s) return s;
    // Renormalize plane normals (the manifold keeps them unit; guard against drift).
    for (int id : active) {
      Lm& l = lms[id];
      if (l.pub.kind == LandmarkKind::kPlane) {
        const double nn = Eigen::Vector3d(l.p[0], l.p[1], l.p[2]).norm();
        if (nn > 1e-9)
          for (double& v : l.p) v /= nn;
      }
      AddChange(MapChange::Type::kUpdated, l.pub.id, kfs.back().stamp);
    }
    report.covariance_ok = false;
    if (covariance && opt.compute_covariance && n > 0)
      report.covariance_ok = ComputeCovariances(problem, active);
    return OkStatus();
  }

  // The free poses, the first pose's prior (when free) and the odometry factors between free
  // poses and into the first free one.
  void AddOdometryFactors(ceres::Problem& problem, PoseBlocks& pose_block) {
    const int n = static_cast<int>(kfs.size());
    const int first_free = pose_block.first_free;
    for (int k = first_free; k < n; ++k) pose_block(k);
    if (first_free == 0 && n > 0) {
      const Eigen::Vector3d z = ToVector(kfs[0].odom);
      const Eigen::Matrix3d c = Eigen::Vector3d(opt.prior_sigma_xy * opt.prior_sigma_xy,
                                                opt.prior_sigma_xy * opt.prior_sigma_xy,
                                                opt.prior_sigma_theta * opt.prior_sigma_theta)
                                    .asDiagonal();
      problem.AddResidualBlock(new internal::PosePriorFactor(z, c), nullptr, pose_block(0));
    }
    for (int k = std::max(first_free, 1); k < n; ++k)
      problem.AddResidualBlock(new internal::OdometryFactor(kfs[k].odo_z, kfs[k].odo_cov), nullptr,
                               pose_block(k - 1), pose_block(k));
  }

  // The landmarks `active` with their priors and all their observations' factors (door signs
  // with the camera calibration, which gets its prior with the first of them).
  void AddLandmarkFactors(ceres::Problem& problem, PoseBlocks& pose_block,
                          const std::set<int>& active, ceres::LossFunction* loss) {
    bool calibration_block = false;
    for (int id : active) {
      Lm& l = lms[id];
      problem.AddParameterBlock(l.p.data(), l.dim);
      if (l.pub.kind == LandmarkKind::kPlane)
        problem.SetManifold(l.p.data(), internal::NewPlaneManifold());
      if (l.prior_sigma.size() == l.dim) AddLandmarkPrior(problem, l);
      for (int oi : l.obs) {
        const Obs& o = obs[oi];
        double* xp = pose_block(o.kf);
        if (l.pub.kind != LandmarkKind::kDoorSign) {
          problem.AddResidualBlock(NewObservationFactor(l.pub.kind, o), loss, xp, l.p.data());
          continue;
        }
        if (!calibration_block) {
          calibration_block = true;
          AddCalibrationPrior(problem);
        }
        problem.AddResidualBlock(
            new internal::DoorSignFactor(o.z.head<3>(), o.cov.topLeftCorner<3, 3>(), o.cam, o.odo),
            loss, xp, l.p.data(), calibration.data());
      }
    }
  }

  // A restored landmark's prior at its stored value.
  static void AddLandmarkPrior(ceres::Problem& problem, Lm& l) {
    ceres::Matrix A = ceres::Matrix::Zero(l.dim, l.dim);
    ceres::Vector b(l.dim);
    for (int k = 0; k < l.dim; ++k) {
      A(k, k) = 1.0 / l.prior_sigma(k);
      b(k) = l.prior[k];
    }
    problem.AddResidualBlock(new ceres::NormalPrior(A, b), nullptr, l.p.data());
  }

  // The robot-to-camera correction's prior at zero.
  void AddCalibrationPrior(ceres::Problem& problem) {
    ceres::Matrix A = ceres::Matrix::Zero(6, 6);
    for (int k = 0; k < 6; ++k)
      A(k, k) = 1.0 / (k < 3 ? opt.camera_prior_sigma_xyz : opt.camera_prior_sigma_rot);
    problem.AddResidualBlock(new ceres::NormalPrior(A, ceres::Vector::Zero(6)), nullptr,
                             calibration.data());
  }

  // The factor of a plane, line or point observation.
  static ceres::CostFunction* NewObservationFactor(LandmarkKind kind, const Obs& o) {
    if (kind == LandmarkKind::kPlane) return new internal::PlaneFactor(o.z, o.cov);
    if (kind == LandmarkKind::kLine)
      return new internal::LineFactor(o.z.head<2>(), o.cov.topLeftCorner<2, 2>());
    return new internal::PointFactor(o.z.head<3>(), o.cov.topLeftCorner<3, 3>());
  }

  Status RunSolver(ceres::Problem& problem, int max_iterations) {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    std::string why;
    if (!so.IsValid(&why)) so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = max_iterations;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    report.final_cost = summary.final_cost;
    if (!summary.IsSolutionUsable())
      return MakeError(ErrorCode::kInternal, "slam solve failed: " + summary.message);
    return OkStatus();
  }

  // The covariances of the newest pose and of the window's landmarks among `active`, with the
  // pose-landmark and landmark-landmark cross terms; false when no algorithm computed them.
  bool ComputeCovariances(ceres::Problem& problem, const std::set<int>& active) {
    const int n = static_cast<int>(kfs.size());
    const int cur = n - 1;
    double* xp = kfs[cur].x.data();
    // Landmarks of the window only (bounded work even after a full solve).
    const int wfirst = std::max(0, n - opt.window_keyframes);
    std::vector<int> cov_lms;
    for (int id : active)
      if (lms[id].last_kf >= wfirst) cov_lms.push_back(id);
    std::vector<std::pair<const double*, const double*>> blocks;
    blocks.push_back({xp, xp});
    for (size_t a = 0; a < cov_lms.size(); ++a) {
      blocks.push_back({lms[cov_lms[a]].p.data(), lms[cov_lms[a]].p.data()});
      blocks.push_back({xp, lms[cov_lms[a]].p.data()});
      for (size_t b = a + 1; b < cov_lms.size(); ++b)
        blocks.push_back({lms[cov_lms[a]].p.data(), lms[cov_lms[b]].p.data()});
    }
    for (auto& l : lms) l.cov_pose_kf = -1;  // cross terms of an older computation are dropped
    ll_cov.clear();
    for (auto algo : {ceres::SPARSE_QR, ceres::DENSE_SVD}) {
      ceres::Covariance::Options co;
      co.algorithm_type = algo;
      co.num_threads = 1;
      ceres::Covariance cv(co);
      if (!cv.Compute(blocks, &problem)) continue;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> pc;
      if (!cv.GetCovarianceBlock(xp, xp, pc.data()) || !pc.allFinite()) continue;
      pose_cov = pc;
      StoreLandmarkCovariances(cv, xp, cov_lms, cur);
      return true;
    }
    return false;
  }

  // The landmarks' covariances and cross terms (with pose xp of keyframe cur, and pairwise) that
  // cv computed finite.
  void StoreLandmarkCovariances(const ceres::Covariance& cv, const double* xp,
                                const std::vector<int>& cov_lms, int cur) {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    for (int id : cov_lms) {
      Lm& l = lms[id];
      RowMajor c(l.dim, l.dim), x(3, l.dim);
      if (cv.GetCovarianceBlock(l.p.data(), l.p.data(), c.data()) && c.allFinite()) {
        l.cov = c;
        l.cov_kf = cur;
        l.pub.covariance_diag = c.diagonal();
      }
      if (cv.GetCovarianceBlock(xp, l.p.data(), x.data()) && x.allFinite()) {
        l.cov_pose = x;
        l.cov_pose_kf = cur;
      }
    }
    for (size_t a = 0; a < cov_lms.size(); ++a)
      for (size_t b = a + 1; b < cov_lms.size(); ++b) {
        const Lm& la = lms[cov_lms[a]];
        const Lm& lb = lms[cov_lms[b]];
        RowMajor c(la.dim, lb.dim);
        if (cv.GetCovarianceBlock(la.p.data(), lb.p.data(), c.data()) && c.allFinite())
          ll_cov[{std::min(cov_lms[a], cov_lms[b]), std::max(cov_lms[a], cov_lms[b])}] =
              cov_lms[a] < cov_lms[b] ? Eigen::MatrixXd(c) : Eigen::MatrixXd(c.transpose());
      }
  }
};

SemanticSlam::SemanticSlam(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SemanticSlam::SemanticSlam(SemanticSlam&&) noexcept = default;
SemanticSlam& SemanticSlam::operator=(SemanticSlam&&) noexcept = default;
SemanticSlam::~SemanticSlam() = default;

Result<SemanticSlam> SemanticSlam::Create(const SlamOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto impl = std::make_unique<Impl>();
  impl->opt = options;
  return SemanticSlam(std::move(impl));
}

const SlamOptions& SemanticSlam::options() const { return impl_->opt; }
const UpdateReport& SemanticSlam::LastUpdate() const { return impl_->report; }
Eigen::Matrix3d SemanticSlam::CurrentPoseCovariance() const { return impl_->pose_cov; }
Eigen::Matrix<double, 6, 1> SemanticSlam::CameraCalibration() const {
  return Eigen::Map<const Eigen::Matrix<double, 6, 1>>(impl_->calibration.data());
}

void SemanticSlam::AddOdometry(const Odometry& o) {
  auto& q = impl_->odom;
  if (!Finite(o.stamp) || !Finite(o.pose.x) || !Finite(o.pose.y) || !Finite(o.pose.theta)) return;
  if (!q.empty() && o.stamp < q.back().stamp) return;
  q.push_back(o);
  // Keep what interpolation at the next keyframe can need (a few seconds).
  while (q.size() > 2 && q[1].stamp < q.back().stamp - 5.0) q.pop_front();
}

bool SemanticSlam::KeyframeDue() const {
  const Impl& m = *impl_;
  if (m.odom.empty()) return false;
  if (m.kfs.empty()) return true;
  const Pose2 d = Compose(Inverse(m.kfs.back().odom), m.odom.back().pose);
  return std::hypot(d.x, d.y) > m.opt.keyframe_distance ||
         std::abs(WrapAngle(d.theta)) > m.opt.keyframe_angle;
}

Status SemanticSlam::AddKeyframeMeasurements(double stamp,
                                             const std::vector<mapping::PlaneMeasurement>& planes,
                                             const std::vector<mapping::LineMeasurement>& lines) {
  Impl& m = *impl_;
  const SlamOptions& opt = m.opt;
  if (!Finite(stamp)) return MakeError(ErrorCode::kInvalidArgument, "keyframe stamp is not finite");
  const auto o = m.OdomAt(stamp);
  if (!o) return MakeError(ErrorCode::kFailedPrecondition, "no odometry before the first keyframe");
  m.report = UpdateReport{};
  UpdateReport& rep = m.report;

  m.AddPredictedKeyframe(stamp, *o);
  const int K = static_cast<int>(m.kfs.size()) - 1;
  rep.keyframe = K;
  rep.loop_closure = std::exchange(m.sign_loop_closure, false);
  const Eigen::Vector3d x = m.X(K);

  std::vector<Impl::KeyframeMeas> meas = m.ValidMeasurements(K, x, planes, lines);
  const Result<std::vector<int>> assign = m.AssociateJointly(meas, K, x);
  if (!assign) return std::unexpected(assign.error());
  const int wfirst = std::max(0, K - opt.window_keyframes + 1);
  const std::vector<int> obs_idx = m.AddKeyframeObservations(meas, *assign, K, wfirst, stamp, x);
  if (auto s = m.SolveAtKeyframe(K, wfirst); !s) return s;
  m.GrowExtents(obs_idx, K);
  return OkStatus();
}

Result<int> SemanticSlam::AddPointMeasurement(const Eigen::Vector3d& point_base,
                                              const Eigen::Matrix3d& cov, int landmark_id) {
  Impl& m = *impl_;
  if (m.kfs.empty()) return MakeError(ErrorCode::kFailedPrecondition, "no keyframe yet");
  if (!point_base.allFinite() || !cov.allFinite())
    return MakeError(ErrorCode::kInvalidArgument, "point measurement is not finite");
  const int K = static_cast<int>(m.kfs.size()) - 1;
  int id = -1;  // internal index
  if (landmark_id >= 0) {
    const auto it = m.index_of.find(landmark_id);
    if (it == m.index_of.end() || m.lms[it->second].pub.kind != LandmarkKind::kPoint)
      return MakeError(ErrorCode::kNotFound, "no point landmark " + std::to_string(landmark_id));
    id = it->second;
  } else {
    id = m.NewLandmark(LandmarkKind::kPoint, m.kfs[K].stamp, K);
    const Eigen::Vector3d p = PointToMap(m.X(K), point_base);
    for (int k = 0; k < 3; ++k) m.lms[id].p[k] = p(k);
    m.AddChange(MapChange::Type::kAdded, m.lms[id].pub.id, m.kfs[K].stamp);
  }
  Impl::Obs o;
  o.kf = K;
  o.lm = id;
  o.z.head<3>() = point_base;
  o.cov.setIdentity();
  o.cov.topLeftCorner<3, 3>() = cov;
  m.AddObs(o);
  Impl::Lm& l = m.lms[id];
  l.last_kf = K;
  l.pub.last_seen = m.kfs[K].stamp;
  ++l.pub.observations;
  return l.pub.id;
}

Result<std::vector<int>> SemanticSlam::AddDoorSigns(const std::vector<DoorSignObservation>& signs) {
  Impl& m = *impl_;
  const SlamOptions& opt = m.opt;
  if (m.kfs.empty()) return MakeError(ErrorCode::kFailedPrecondition, "no keyframe yet");
  const int K = static_cast<int>(m.kfs.size()) - 1;
  const Eigen::Matrix<double, 6, 1> c(m.calibration.data());
  const auto odo = m.DoorSignOdometry(signs, K);
  if (!odo) return std::unexpected(odo.error());
  const double floor2 = opt.sign_sigma_floor * opt.sign_sigma_floor;
  std::vector<int> ids;
  for (size_t i = 0; i < signs.size(); ++i) {
    const DoorSignObservation& s = signs[i];
    const Eigen::Matrix3d R = s.covariance + floor2 * Eigen::Matrix3d::Identity();
    const Impl::SignMatch match = m.MatchDoorSign(s, R, (*odo)[i], K, c);
    if (match.best < 0 && match.conflict >= 0) {
      // Two signs cannot share a plate: another text where a sign is mapped is a misreading of
      // it (or it of this one). It votes for the sign's text, without a factor.
      m.lms[match.conflict].AddText(s.text);
      m.AddChange(MapChange::Type::kUpdated, m.lms[match.conflict].pub.id,
                  m.kfs[K].stamp);  // the text may flip
      ids.push_back(-1);
      continue;
    }
    ids.push_back(m.AddDoorSignObservation(s, R, (*odo)[i], match.best, K, c));
  }
  return ids;
}

Status SemanticSlam::RestoreLandmarks(const std::vector<Landmark>& landmarks) {
  Impl& m = *impl_;
  auto bad = [](const std::string& what) { return MakeError(ErrorCode::kInvalidArgument, what); };
  if (!m.kfs.empty())
    return MakeError(ErrorCode::kFailedPrecondition, "landmarks must be restored before any keyframe");
  // Validate everything first: a rejected call leaves the map unchanged.
  std::set<int> ids;
  for (const auto& [id, idx] : m.index_of) ids.insert(id);
  for (const Landmark& l : landmarks) {
    const std::string what = "restored landmark " + std::to_string(l.id);
    if (l.id < 0) return bad(what + ": negative id");
    if (!ids.insert(l.id).second) return bad(what + ": duplicate id");
    if (auto s = CheckRestoredValues(l); !s) return s;
  }
  for (const Landmark& in : landmarks) {
    m.index_of[in.id] = static_cast<int>(m.lms.size());
    m.next_id = std::max(m.next_id, in.id + 1);
    m.lms.push_back(Impl::RestoredLandmark(in));
  }
  return OkStatus();
}

Status SemanticSlam::SolveFull() {
  Impl& m = *impl_;
  if (m.kfs.empty()) return OkStatus();
  m.last_full = static_cast<int>(m.kfs.size()) - 1;
  return m.Solve(0, m.opt.full_max_iterations, true);
}

Pose2 SemanticSlam::CurrentPose() const {
  const Impl& m = *impl_;
  if (m.kfs.empty()) return m.odom.empty() ? Pose2{} : m.odom.back().pose;
  const auto& kf = m.kfs.back();
  const Pose2 x = ToPose(m.X(static_cast<int>(m.kfs.size()) - 1));
  if (m.odom.empty()) return x;
  return Compose(x, Compose(Inverse(kf.odom), m.odom.back().pose));
}

std::vector<Pose2> SemanticSlam::Trajectory() const {
  std::vector<Pose2> out;
  for (int k = 0; k < static_cast<int>(impl_->kfs.size()); ++k) out.push_back(ToPose(impl_->X(k)));
  return out;
}

std::vector<double> SemanticSlam::KeyframeStamps() const {
  std::vector<double> out;
  for (const auto& k : impl_->kfs) out.push_back(k.stamp);
  return out;
}

std::vector<Landmark> SemanticSlam::Landmarks() const {
  std::vector<Landmark> out;
  for (const auto& l : impl_->lms) {
    Landmark p = l.pub;
    if (p.kind == LandmarkKind::kPlane) {
      p.plane = Eigen::Vector4d(l.p[0], l.p[1], l.p[2], l.p[3]);
      p.hull = mapping::ProjectOntoPlane(p.hull, p.plane);
    } else if (p.kind == LandmarkKind::kLine) {
      double a = l.p[0], r = l.p[1];
      const Eigen::Vector2d n(std::cos(a), std::sin(a)), dir(-std::sin(a), std::cos(a));
      // Oriented so that the face the laser saw lies left of line_from -> line_to (left of dir
      // is -n, i.e. side -1); RestoreLandmarks reads the side back from this orientation.
      p.line_from = r * n + l.s_min * dir;
      p.line_to = r * n + l.s_max * dir;
      if (l.side > 0.0) std::swap(p.line_from, p.line_to);
      if (r < 0) {
        a += M_PI;
        r = -r;
      }
      p.line_alpha = WrapAngle(a);
      p.line_range = r;
    } else {
      p.point = Eigen::Vector3d(l.p[0], l.p[1], l.p[2]);
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<MapChange> SemanticSlam::TakeChanges() {
  std::vector<MapChange> out;
  out.swap(impl_->changes);
  return out;
}

}  // namespace semnav::slam
