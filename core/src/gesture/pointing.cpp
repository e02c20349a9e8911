// Pointing gesture detection and target estimation (Cosgun & Christensen §4.2, Table 2 of §5.2).
#include "semnav/core/gesture/pointing.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

namespace semnav::gesture {
namespace {

constexpr double kDeg = M_PI / 180.0;

std::unexpected<Error> Invalid(std::string m) {
  return MakeError(ErrorCode::kInvalidArgument, std::move(m));
}

bool Finite(double x) { return std::isfinite(x); }

std::optional<PointingMethod> MethodFromName(std::string_view s) {
  for (PointingMethod m : kPointingMethods)
    if (s == PointingMethodName(m)) return m;
  return std::nullopt;
}

std::optional<double> ParseNumber(const std::string& s) {
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !Finite(v)) return std::nullopt;
    return v;
  } catch (...) {
    return std::nullopt;
  }
}

Eigen::Vector3d Horizontal(const Eigen::Vector3d& v) { return {v.x(), v.y(), 0.0}; }

}  // namespace

const char* PointingMethodName(PointingMethod m) {
  return m == PointingMethod::kElbowHand ? "elbow_hand" : "head_hand";
}

const char* HandFrameReferenceName(HandFrameReference r) {
  return r == HandFrameReference::kGravity ? "gravity" : "sensor_z";
}

const char* PointingDecisionName(PointingDecision d) {
  switch (d) {
    case PointingDecision::kTarget:
      return "target";
    case PointingDecision::kAmbiguous:
      return "ambiguous";
    case PointingDecision::kNone:
      return "none";
  }
  return "none";
}

// ---------------------------------------------------------------------------------------------
// Hand frame, angles, Mahalanobis distance.

Eigen::Matrix3d NiteAxes(const Eigen::Matrix3d& optical_axes) {
  Eigen::Matrix3d n = optical_axes;
  n.col(0) = -optical_axes.col(0);
  n.col(1) = -optical_axes.col(1);
  return n;
}

HandFrame MakeHandFrame(const PointingRay& ray, HandFrameReference reference) {
  assert(std::abs(ray.direction.norm() - 1.0) < 1e-6);
  if (reference == HandFrameReference::kGravity) {
    const Eigen::Vector3d x = ray.direction.cross(Eigen::Vector3d::UnitZ());
    if (x.norm() > 1e-9) {
      HandFrame f;
      f.origin = ray.origin;
      f.axes.col(0) = x.normalized();
      f.axes.col(1) = ray.direction.cross(f.axes.col(0));
      f.axes.col(2) = ray.direction;
      return f;
    }
  }
  const Eigen::Vector3d zs = ray.sensor_axes.col(2);
  const Eigen::Vector3d axis = zs.cross(ray.direction);
  const double s = axis.norm(), c = zs.dot(ray.direction);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (s < 1e-12) {
    if (c < 0) r = Eigen::AngleAxisd(M_PI, ray.sensor_axes.col(0)).toRotationMatrix();
  } else {
    r = Eigen::AngleAxisd(std::atan2(s, c), axis / s).toRotationMatrix();
  }
  HandFrame f;
  f.origin = ray.origin;
  f.axes = r * ray.sensor_axes;
  return f;
}

PointingAngles TargetAngles(const HandFrame& frame, const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p = frame.ToHand(p_w);
  return {std::atan2(p.x(), p.z()), std::atan2(p.y(), p.z())};
}

Status AngleErrorStats::Validate() const {
  for (double v : {mu_theta, sigma_theta, mu_psi, sigma_psi})
    if (!Finite(v)) return Invalid("angle error statistics must be finite");
  if (!(sigma_theta > 0 && sigma_psi > 0)) return Invalid("sigma_theta and sigma_psi must be > 0");
  if (!(std::abs(mu_theta) < M_PI / 2 && std::abs(mu_psi) < M_PI / 2))
    return Invalid("|mu_theta| and |mu_psi| must be < 90 deg");
  return OkStatus();
}

double MahalanobisDistance(const PointingAngles& a, const AngleErrorStats& s, bool corrected) {
  const double dt = WrapAngle(a.theta - (corrected ? s.mu_theta : 0.0));
  const double dp = WrapAngle(a.psi - (corrected ? s.mu_psi : 0.0));
  // S = diag(sigma_theta^2, sigma_psi^2).
  return std::sqrt(dt * dt / (s.sigma_theta * s.sigma_theta) +
                   dp * dp / (s.sigma_psi * s.sigma_psi));
}

Eigen::Vector3d CorrectedDirection(const HandFrame& frame, const AngleErrorStats& s) {
  return (frame.axes * Eigen::Vector3d(std::tan(s.mu_theta), std::tan(s.mu_psi), 1.0)).normalized();
}

Eigen::Vector3d UserFrame::ToUser(const Eigen::Vector3d& p_w) const {
  const Eigen::Vector3d d = p_w - origin;
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(forward);
  return {d.dot(forward), d.dot(left), d.z()};
}

// ---------------------------------------------------------------------------------------------
// Statistics table.

namespace {

// Which methods' stats each category (by index) has.
using StatsSeen = std::vector<std::array<bool, kPointingMethodCount>>;

int FindCategory(const PointingStatsTable& table, const std::string& name) {
  for (size_t i = 0; i < table.categories.size(); ++i)
    if (table.categories[i].name == name) return static_cast<int>(i);
  return -1;
}

// 'category NAME X Y Z' or 'category NAME any'; errors without the line prefix.
Status ParseCategoryRecord(const std::vector<std::string>& tok, PointingStatsTable* table,
                           StatsSeen* have) {
  if (tok.size() != 3 && tok.size() != 5)
    return Invalid("expected 'category NAME X Y Z' or 'category NAME any'");
  if (FindCategory(*table, tok[1]) >= 0) return Invalid("duplicate category '" + tok[1] + "'");
  TargetCategory c;
  c.name = tok[1];
  if (tok.size() == 3) {
    if (tok[2] != "any") return Invalid("expected 'any' or a location X Y Z");
    for (const auto& o : table->categories)
      if (!o.location) return Invalid("more than one fallback ('any') category");
  } else {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) {
      const auto v = ParseNumber(tok[2 + k]);
      if (!v) return Invalid("bad number '" + tok[2 + k] + "'");
      p[k] = *v;
    }
    c.location = p;
  }
  table->categories.push_back(c);
  have->push_back({false, false});
  return OkStatus();
}

// 'stats NAME METHOD MU_THETA SIGMA_THETA MU_PSI SIGMA_PSI' (degrees); errors without the line
// prefix.
Status ParseStatsRecord(const std::vector<std::string>& tok, PointingStatsTable* table,
                        StatsSeen* have) {
  if (tok.size() != 7)
    return Invalid("expected 'stats NAME METHOD MU_THETA SIGMA_THETA MU_PSI SIGMA_PSI'");
  const int k = FindCategory(*table, tok[1]);
  if (k < 0) return Invalid("stats for undefined category '" + tok[1] + "'");
  const auto m = MethodFromName(tok[2]);
  if (!m) return Invalid("unknown method '" + tok[2] + "' (elbow_hand, head_hand)");
  const int mi = static_cast<int>(*m);
  if ((*have)[k][mi]) return Invalid("duplicate stats for " + tok[1] + " " + tok[2]);
  double v[4];
  for (int j = 0; j < 4; ++j) {
    const auto x = ParseNumber(tok[3 + j]);
    if (!x) return Invalid("bad number '" + tok[3 + j] + "'");
    v[j] = *x * kDeg;
  }
  AngleErrorStats s{v[0], v[1], v[2], v[3]};
  if (auto st = s.Validate(); !st) return Invalid(st.error().message);
  table->categories[k].stats[mi] = s;
  (*have)[k][mi] = true;
  return OkStatus();
}

// 'hand_frame gravity|sensor_z'; errors without the line prefix.
Status ParseHandFrameRecord(const std::vector<std::string>& tok, PointingStatsTable* table) {
  if (tok.size() != 2) return Invalid("expected 'hand_frame gravity|sensor_z'");
  if (table->hand_frame) return Invalid("more than one hand_frame record");
  if (tok[1] == HandFrameReferenceName(HandFrameReference::kGravity))
    table->hand_frame = HandFrameReference::kGravity;
  else if (tok[1] == HandFrameReferenceName(HandFrameReference::kSensorZ))
    table->hand_frame = HandFrameReference::kSensorZ;
  else
    return Invalid("unknown hand_frame '" + tok[1] + "' (gravity, sensor_z)");
  return OkStatus();
}

}  // namespace

Result<PointingStatsTable> ParsePointingStats(std::string_view text) {
  PointingStatsTable table;
  StatsSeen have;
  std::istringstream in{std::string(text)};
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    Status s;
    if (tok[0] == "category")
      s = ParseCategoryRecord(tok, &table, &have);
    else if (tok[0] == "stats")
      s = ParseStatsRecord(tok, &table, &have);
    else if (tok[0] == "hand_frame")
      s = ParseHandFrameRecord(tok, &table);
    else
      s = Invalid("unknown record '" + tok[0] + "' (category, stats, hand_frame)");
    if (!s)
      return Invalid("pointing stats line " + std::to_string(line_no) + ": " + s.error().message);
  }
  if (table.categories.empty()) return Invalid("pointing stats: no categories");
  for (size_t k = 0; k < table.categories.size(); ++k)
    for (PointingMethod m : kPointingMethods)
      if (!have[k][static_cast<int>(m)])
        return Invalid("pointing stats: category '" + table.categories[k].name + "' has no " +
                       PointingMethodName(m) + " stats");
  return table;
}

Result<PointingStatsTable> LoadPointingStats(const std::string& path) {
  std::ifstream in(path);
  if (!in) return MakeError(ErrorCode::kIo, "cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  auto t = ParsePointingStats(ss.str());
  if (!t) return MakeError(t.error().code, path + ": " + t.error().message);
  return t;
}

std::string FormatPointingStats(const PointingStatsTable& table, std::string_view header) {
  std::ostringstream out;
  std::istringstream h{std::string(header)};
  for (std::string line; std::getline(h, line);) out << (line.empty() ? "#" : "# " + line) << "\n";
  char buf[256];
  if (table.hand_frame) out << "hand_frame " << HandFrameReferenceName(*table.hand_frame) << "\n";
  for (const auto& c : table.categories) {
    out << "\n";
    if (c.location) {
      std::snprintf(buf, sizeof buf, "category %-12s %.3f %.3f %.3f\n", c.name.c_str(),
                    c.location->x(), c.location->y(), c.location->z());
    } else {
      std::snprintf(buf, sizeof buf, "category %-12s any\n", c.name.c_str());
    }
    out << buf;
    for (PointingMethod m : kPointingMethods) {
      const AngleErrorStats& s = c.stats[static_cast<int>(m)];
      std::snprintf(buf, sizeof buf, "stats    %-12s %-10s %7.2f %6.2f %7.2f %6.2f\n",
                    c.name.c_str(), PointingMethodName(m), s.mu_theta / kDeg, s.sigma_theta / kDeg,
                    s.mu_psi / kDeg, s.sigma_psi / kDeg);
      out << buf;
    }
  }
  return out.str();
}

Result<AngleErrorStats> FitAngleErrorStats(const std::vector<PointingAngles>& samples) {
  if (samples.size() < 2) return Invalid("angle error statistics need at least 2 samples");
  double st = 0, sp = 0;
  for (const auto& a : samples) {
    if (!Finite(a.theta) || !Finite(a.psi)) return Invalid("non-finite pointing angle sample");
    st += a.theta, sp += a.psi;
  }
  const double n = static_cast<double>(samples.size());
  AngleErrorStats s;
  s.mu_theta = st / n, s.mu_psi = sp / n;
  double vt = 0, vp = 0;
  for (const auto& a : samples) {
    vt += (a.theta - s.mu_theta) * (a.theta - s.mu_theta);
    vp += (a.psi - s.mu_psi) * (a.psi - s.mu_psi);
  }
  s.sigma_theta = std::sqrt(vt / (n - 1)), s.sigma_psi = std::sqrt(vp / (n - 1));
  if (auto st2 = s.Validate(); !st2) return std::unexpected(st2.error());
  return s;
}

// ---------------------------------------------------------------------------------------------
// Gesture.

PointingGesture PointingGesture::Transformed(const Eigen::Isometry3d& t) const {
  PointingGesture g = *this;
  for (PointingRay* r : {&g.elbow_hand, &g.head_hand}) {
    r->origin = t * r->origin;
    r->direction = t.linear() * r->direction;
    r->sensor_axes = t.linear() * r->sensor_axes;
  }
  g.user.origin = t * user.origin;
  g.user.forward = t.linear() * user.forward;
  return g;
}

// ---------------------------------------------------------------------------------------------
// Detector.

Status PointingDetectorOptions::Validate() const {
  if (!(min_forearm_angle > 0 && min_forearm_angle < M_PI))
    return Invalid("min_forearm_angle must be in (0, pi) rad");
  if (!(release_angle >= 0 && release_angle < min_forearm_angle))
    return Invalid("release_angle must be in [0, min_forearm_angle) rad");
  if (!(hold_duration > 0 && Finite(hold_duration))) return Invalid("hold_duration must be > 0 s");
  if (!(max_joint_spread > 0 && Finite(max_joint_spread)))
    return Invalid("max_joint_spread must be > 0 m");
  if (!(min_extension >= 0 && min_extension <= 1))
    return Invalid("min_extension must be in [0, 1]");
  if (!(max_frame_gap > 0 && Finite(max_frame_gap))) return Invalid("max_frame_gap must be > 0 s");
  if (min_frames < 2) return Invalid("min_frames must be >= 2");
  return OkStatus();
}

Result<PointingDetector> PointingDetector::Create(const PointingDetectorOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return PointingDetector(options);
}

void PointingDetector::Arm() { armed_ = true; }

void PointingDetector::Disarm() {
  armed_ = false;
  windows_.clear();
}

double ForearmAngleFromVertical(const Eigen::Vector3d& elbow, const Eigen::Vector3d& hand) {
  const Eigen::Vector3d f = hand - elbow;
  const double n = f.norm();
  if (n < 1e-9) return 0.0;
  return std::acos(std::clamp(-f.z() / n, -1.0, 1.0));
}

namespace {
double Extension(const Eigen::Vector3d& shoulder, const Eigen::Vector3d& elbow,
                 const Eigen::Vector3d& hand) {
  const double arm = (elbow - shoulder).norm() + (hand - elbow).norm();
  return arm > 1e-9 ? (hand - shoulder).norm() / arm : 0.0;
}
}  // namespace

bool PointingDetector::Released(const Sample& s) const {
  return ForearmAngleFromVertical(s.elbow, s.hand) < options_.release_angle ||
         Extension(s.shoulder, s.elbow, s.hand) < options_.min_extension;
}

bool PointingDetector::Raised(const Sample& mean) const {
  return ForearmAngleFromVertical(mean.elbow, mean.hand) > options_.min_forearm_angle &&
         Extension(mean.shoulder, mean.elbow, mean.hand) >= options_.min_extension;
}

std::optional<PointingGesture> PointingDetector::Update(Window* w, const Sample& s, int user_id,
                                                        bool right) {
  if (Released(s)) {
    w->samples.clear();
    w->latched = false;
    return std::nullopt;
  }
  if (w->latched) return std::nullopt;
  if (!w->samples.empty() && s.stamp - w->samples.back().stamp > options_.max_frame_gap)
    w->samples.clear();
  w->samples.push_back(s);
  constexpr double kEps = 1e-9;
  while (s.stamp - w->samples.front().stamp > options_.hold_duration + kEps) w->samples.pop_front();
  const auto& q = w->samples;
  if (static_cast<int>(q.size()) < options_.min_frames ||
      q.back().stamp - q.front().stamp < options_.hold_duration - kEps)
    return std::nullopt;
  // Stillness: RMS distance of the elbow and of the hand to their window means.
  Sample mean = q.front();
  for (Eigen::Vector3d Sample::*j :
       {&Sample::head, &Sample::torso, &Sample::left_shoulder, &Sample::right_shoulder,
        &Sample::shoulder, &Sample::elbow, &Sample::hand}) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const Sample& x : q) sum += x.*j;
    mean.*j = sum / static_cast<double>(q.size());
  }
  if (!Raised(mean)) return std::nullopt;
  for (Eigen::Vector3d Sample::*j : {&Sample::elbow, &Sample::hand}) {
    double ss = 0.0;
    for (const Sample& x : q) ss += (x.*j - mean.*j).squaredNorm();
    if (std::sqrt(ss / static_cast<double>(q.size())) > options_.max_joint_spread)
      return std::nullopt;
  }
  PointingGesture g;
  g.stamp = q.back().stamp;
  g.hold_start = q.front().stamp;
  g.frames = static_cast<int>(q.size());
  g.user_id = user_id;
  g.right_arm = right;
  const Eigen::Matrix3d axes = q.back().sensor_axes;
  g.elbow_hand = {mean.hand, (mean.hand - mean.elbow).normalized(), axes};
  g.head_hand = {mean.hand, (mean.hand - mean.head).normalized(), axes};
  g.user.origin = Horizontal(mean.torso);
  // Facing from the shoulders: forward = left x up; degenerate -> toward the robot.
  Eigen::Vector3d fwd =
      Horizontal((mean.left_shoulder - mean.right_shoulder).cross(Eigen::Vector3d::UnitZ()));
  if (fwd.norm() < 1e-6) fwd = -g.user.origin;
  g.user.forward = fwd.norm() > 1e-9 ? fwd.normalized() : Eigen::Vector3d::UnitX();
  w->samples.clear();
  w->latched = true;
  return g;
}

SkeletonFrame InWorldFrame(const SkeletonFrame& frame, const Eigen::Isometry3d& base_in_world) {
  SkeletonFrame out = frame;
  out.camera_in_base = base_in_world * frame.camera_in_base;
  return out;
}

Result<std::optional<PointingGesture>> PointingDetector::Feed(const SkeletonFrame& frame) {
  if (!Finite(frame.stamp) || frame.stamp < last_stamp_)
    return Invalid("skeleton frame stamp " + std::to_string(frame.stamp) +
                   " is older than the previous one");
  last_stamp_ = frame.stamp;
  if (!armed_) return std::optional<PointingGesture>();
  const Eigen::Isometry3d& cam = frame.camera_in_base;
  std::optional<PointingGesture> best;
  std::string bad;
  for (const Skeleton& sk : frame.skeletons) {
    bool finite = true;
    for (const auto& j : sk.joints) finite = finite && j.allFinite();
    if (!finite) {
      windows_.erase({sk.user_id, false});
      windows_.erase({sk.user_id, true});
      bad = "skeleton of user " + std::to_string(sk.user_id) + " has non-finite joints";
      continue;
    }
    for (bool right : {true, false}) {
      Sample s;
      s.stamp = frame.stamp;
      s.head = cam * sk[Joint::kHead];
      s.torso = cam * sk[Joint::kTorso];
      s.left_shoulder = cam * sk[Joint::kLeftShoulder];
      s.right_shoulder = cam * sk[Joint::kRightShoulder];
      s.shoulder = right ? s.right_shoulder : s.left_shoulder;
      s.elbow = cam * sk[right ? Joint::kRightElbow : Joint::kLeftElbow];
      s.hand = cam * sk[right ? Joint::kRightHand : Joint::kLeftHand];
      s.sensor_axes = NiteAxes(cam.linear());
      auto g = Update(&windows_[{sk.user_id, right}], s, sk.user_id, right);
      if (g && (!best || g->hold_start < best->hold_start)) best = std::move(g);
    }
  }
  if (!bad.empty()) return Invalid(bad);
  return best;
}

// ---------------------------------------------------------------------------------------------
// Estimator.

Status PointingEstimatorOptions::Validate() const {
  if (!(d_thresh > 0 && Finite(d_thresh))) return Invalid("d_thresh must be > 0");
  if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1))
    return Invalid("ambiguity_ratio must be in (0, 1]");
  if (!(category_radius >= 0) || std::isnan(category_radius))
    return Invalid("category_radius must be >= 0 m");
  return OkStatus();
}

PointingDecision Decide(const std::vector<double>& d, const PointingEstimatorOptions& o,
                        double* ratio_out) {
  if (ratio_out) *ratio_out = 0.0;
  assert(std::is_sorted(d.begin(), d.end()));
  const size_t within = static_cast<size_t>(
      std::count_if(d.begin(), d.end(), [&](double x) { return x <= o.d_thresh; }));
  if (within == 0) return PointingDecision::kNone;
  if (within == 1) return PointingDecision::kTarget;
  constexpr double kZero = 1e-6;  // Mahalanobis distances below this are numerically zero
  const double ratio = std::max(d[0], kZero) / std::max(d[1], kZero);
  if (ratio_out) *ratio_out = ratio;
  return ratio > o.ambiguity_ratio ? PointingDecision::kAmbiguous : PointingDecision::kTarget;
}

Result<PointingEstimator> PointingEstimator::Create(PointingStatsTable table,
                                                    const PointingEstimatorOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (table.categories.empty()) return Invalid("pointing stats table has no categories");
  if (table.hand_frame && *table.hand_frame != options.hand_frame)
    return Invalid(std::string("pointing statistics were measured in the ") +
                   HandFrameReferenceName(*table.hand_frame) + " hand frame, the estimator uses " +
                   HandFrameReferenceName(options.hand_frame));
  for (const auto& c : table.categories)
    for (const auto& s : c.stats)
      if (auto st = s.Validate(); !st)
        return Invalid("category '" + c.name + "': " + st.error().message);
  if (!options.force_category.empty()) {
    const bool found = std::any_of(table.categories.begin(), table.categories.end(),
                                   [&](const auto& c) { return c.name == options.force_category; });
    if (!found)
      return Invalid("force_category '" + options.force_category + "' is not in the table");
  }
  return PointingEstimator(std::move(table), options);
}

const TargetCategory& PointingEstimator::CategoryFor(const UserFrame& user,
                                                     const Eigen::Vector3d& p_w) const {
  const TargetCategory* fallback = nullptr;
  const TargetCategory* closest = nullptr;
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d p = user.ToUser(p_w);
  for (const auto& c : table_.categories) {
    if (!options_.force_category.empty() && c.name == options_.force_category) return c;
    if (!c.location) {
      fallback = &c;
      continue;
    }
    const double d = (*c.location - p).norm();
    if (d < best) best = d, closest = &c;
  }
  if (closest && (best <= options_.category_radius || !fallback)) return *closest;
  assert(fallback);
  return *fallback;
}

Result<PointingEstimate> PointingEstimator::Estimate(
    const PointingGesture& gesture, PointingMethod method,
    const std::vector<PointingTarget>& targets) const {
  if (targets.empty()) return Invalid("no candidate targets");
  const PointingRay& ray = gesture.ray(method);
  if (!ray.origin.allFinite() || !ray.direction.allFinite() ||
      std::abs(ray.direction.norm() - 1.0) > 1e-6)
    return Invalid("gesture ray must be finite with a unit direction");
  const HandFrame frame = MakeHandFrame(ray, options_.hand_frame);
  PointingEstimate est;
  est.method = method;
  for (const auto& t : targets) {
    if (t.points.empty()) return Invalid("target " + std::to_string(t.id) + " has no points");
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : t.points) {
      if (!p.allFinite())
        return Invalid("target " + std::to_string(t.id) + " has a non-finite point");
      centroid += p;
    }
    centroid /= static_cast<double>(t.points.size());
    const TargetCategory& cat = CategoryFor(gesture.user, centroid);
    const AngleErrorStats& st = cat.stats[static_cast<int>(method)];
    CandidateScore c;
    c.id = t.id;
    c.category = cat.name;
    c.d_mah = c.d_mah_uncorrected = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < t.points.size(); ++i) {
      const PointingAngles a = TargetAngles(frame, t.points[i]);
      const double d = MahalanobisDistance(a, st, true);
      if (d < c.d_mah) c.d_mah = d, c.angles = a, c.point_index = i;
      c.d_mah_uncorrected = std::min(c.d_mah_uncorrected, MahalanobisDistance(a, st, false));
    }
    est.ranked.push_back(c);
  }
  std::stable_sort(est.ranked.begin(), est.ranked.end(),
                   [](const auto& a, const auto& b) { return a.d_mah < b.d_mah; });
  std::vector<double> d;
  for (const auto& c : est.ranked) d.push_back(c.d_mah);
  est.decision = Decide(d, options_, &est.ratio);
  est.target_id = est.decision == PointingDecision::kNone ? -1 : est.ranked.front().id;
  return est;
}

}  // namespace semnav::gesture
