#include "semnav/core/follow/context_behaviors.h"

#include <cmath>
#include <limits>

#include "semnav/core/mapping/hull.h"
#include "semnav/core/scan_points.h"

namespace semnav::follow {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Status Bad(const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); }
bool Pos(double v) { return std::isfinite(v) && v > 0; }
bool NonNeg(double v) { return std::isfinite(v) && v >= 0; }
Eigen::Vector2d Perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }
double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
Eigen::Vector2d NearestOnHull(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& h) {
  if (h.size() == 1) return h[0];
  Eigen::Vector2d best = h[0];
  double bd = kInf;
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d& a = h[i];
    const Eigen::Vector2d& b = h[(i + 1) % h.size()];
    const Eigen::Vector2d ab = b - a;
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d q = a + t * ab;
    if ((q - p).norm() < bd) {
      bd = (q - p).norm();
      best = q;
    }
  }
  return best;
}

}  // namespace

bool LineOfSight(const OccupancyGrid* map, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  if (!map || map->width <= 0) return true;
  const double len = (b - a).norm();
  if (!std::isfinite(len)) return false;
  const int n = static_cast<int>(std::ceil(len / (0.5 * map->resolution))) + 1;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
    const Eigen::Vector2i c = map->CellOf(p);
    if (map->InBounds(c.x(), c.y()) && map->At(c.x(), c.y()) >= 50) return false;
  }
  return true;
}

const char* ContextPhaseName(ContextPhase p) {
  switch (p) {
    case ContextPhase::kFollowing:
      return "following";
    case ContextPhase::kSignal:
      return "signal";
    case ContextPhase::kApproach:
      return "approach";
    case ContextPhase::kExecution:
      return "execution";
    case ContextPhase::kRelease:
      return "release";
  }
  return "?";
}

const char* ContextBehaviorName(ContextBehavior b) {
  switch (b) {
    case ContextBehavior::kNone:
      return "none";
    case ContextBehavior::kLabelingStop:
      return "labeling_stop";
    case ContextBehavior::kDoorPassing:
      return "door_passing";
  }
  return "?";
}

Status ObstacleCostOptions::Validate() const {
  if (!Pos(robot_radius)) return Bad("cost.robot_radius must be > 0");
  if (!(std::isfinite(inflation_radius) && inflation_radius >= robot_radius))
    return Bad("cost.inflation_radius must be >= robot_radius");
  if (!Pos(cost_scaling)) return Bad("cost.cost_scaling must be > 0");
  if (!Pos(scan_range)) return Bad("cost.scan_range must be > 0");
  return OkStatus();
}

Status LabelingStopOptions::Validate() const {
  if (!Pos(threshold)) return Bad("labeling.threshold must be > 0");
  if (!NonNeg(still_speed)) return Bad("labeling.still_speed must be >= 0");
  if (!NonNeg(still_time)) return Bad("labeling.still_time must be >= 0");
  if (!(Pos(facing_half_angle) && facing_half_angle <= M_PI))
    return Bad("labeling.facing_half_angle must be in (0, pi]");
  if (!NonNeg(p_space_margin)) return Bad("labeling.p_space_margin must be >= 0");
  if (radial_samples < 1 || angular_samples < 1)
    return Bad("labeling.radial_samples and angular_samples must be >= 1");
  if (!NonNeg(min_user_distance)) return Bad("labeling.min_user_distance must be >= 0");
  if (!std::isfinite(min_surface_height)) return Bad("labeling.min_surface_height must be finite");
  if (!(NonNeg(max_group_angle) && max_group_angle <= M_PI))
    return Bad("labeling.max_group_angle must be in [0, pi]");
  if (!NonNeg(reapproach_distance)) return Bad("labeling.reapproach_distance must be >= 0");
  return OkStatus();
}

Status DoorPassingOptions::Validate() const {
  if (!Pos(threshold)) return Bad("door.threshold must be > 0");
  if (!NonNeg(still_speed) || !NonNeg(still_time))
    return Bad("door.still_speed and still_time must be >= 0");
  if (!Pos(pointing_max_age)) return Bad("door.pointing_max_age must be > 0");
  if (!Pos(pointing_user_radius)) return Bad("door.pointing_user_radius must be > 0");
  if (!(Pos(pointing_half_angle) && pointing_half_angle < M_PI / 2))
    return Bad("door.pointing_half_angle must be in (0, pi/2)");
  if (!Pos(max_door_offset) || !Pos(min_door_width) || !Pos(default_door_width))
    return Bad("door.max_door_offset, min_door_width, default_door_width must be > 0");
  if (!(Pos(min_along) && max_along >= min_along && Pos(along_step)))
    return Bad("door: need 0 < min_along <= max_along and along_step > 0");
  if (!(NonNeg(max_lateral) && Pos(lateral_step)))
    return Bad("door: need max_lateral >= 0 and lateral_step > 0");
  if (!NonNeg(passage_depth) || !NonNeg(passage_clearance) || !NonNeg(passed_margin))
    return Bad("door.passage_depth, passage_clearance, passed_margin must be >= 0");
  if (!NonNeg(unseen_wait)) return Bad("door.unseen_wait must be >= 0");
  return OkStatus();
}

Status ContextOptions::Validate() const {
  if (auto s = labeling.Validate(); !s) return s;
  if (auto s = door.Validate(); !s) return s;
  if (auto s = cost.Validate(); !s) return s;
  if (!Pos(approach_timeout)) return Bad("approach_timeout must be > 0");
  return OkStatus();
}

double VisibilityCost(const Eigen::Vector2d& p, const Eigen::Vector2d& landmark,
                      const Eigen::Vector2d& user) {
  const double d = (user - landmark).norm();
  if (d <= 0) return 0.0;
  return ((p - landmark).norm() - (p - user).norm()) / d;
}

double LabelingScore(const Eigen::Vector2d& p, const Eigen::Vector2d& landmark,
                     const Eigen::Vector2d& user, double cost_obs) {
  return 1.0 - VisibilityCost(p, landmark, user) - cost_obs;
}

double DistanceToHull(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& h) {
  if (h.empty()) return kInf;
  if (h.size() == 1) return (p - h[0]).norm();
  if (h.size() >= 3) {
    int pos = 0, neg = 0;
    for (size_t i = 0; i < h.size(); ++i) {
      const double c = Cross(h[(i + 1) % h.size()] - h[i], p - h[i]);
      pos += c > 0;
      neg += c < 0;
    }
    if (pos == 0 || neg == 0) return 0.0;  // inside (or on) the convex polygon
  }
  double d = kInf;
  for (size_t i = 0; i < h.size(); ++i)
    d = std::min(d, mapping::PointSegmentDistance<2>(p, h[i], h[(i + 1) % h.size()]));
  return d;
}

// ---------------------------------------------------------------------------------------------

ObstacleCost::ObstacleCost(const ObstacleCostOptions& o, const LaserScan* scan, const Pose2& robot,
                           const OccupancyGrid* map)
    : o_(o), map_(map) {
  if (scan) {
    std::vector<Eigen::Vector2d> pts;
    AppendScanPoints(*scan, robot, &pts);
    const Eigen::Vector2d r(robot.x, robot.y);
    for (const auto& p : pts)
      if ((p - r).norm() <= o_.scan_range) scan_points_.push_back(p);
  }
}

double ObstacleCost::CostOfDistance(double d) const {
  if (d <= o_.robot_radius) return 1.0;
  if (d >= o_.inflation_radius) return 0.0;
  return (252.0 / 253.0) * std::exp(-o_.cost_scaling * (d - o_.robot_radius));
}

double ObstacleCost::Local(const Eigen::Vector2d& p) const {
  double d = kInf;
  for (const auto& q : scan_points_) d = std::min(d, (q - p).norm());
  return CostOfDistance(d);
}

double ObstacleCost::Global(const Eigen::Vector2d& p) const {
  if (!map_ || map_->width <= 0 || map_->height <= 0) return 0.0;
  const Eigen::Vector2i c = map_->CellOf(p);
  const int n = static_cast<int>(std::ceil(o_.inflation_radius / map_->resolution)) + 1;
  double d = kInf;
  for (int row = c.y() - n; row <= c.y() + n; ++row)
    for (int col = c.x() - n; col <= c.x() + n; ++col) {
      if (!map_->InBounds(col, row) || map_->At(col, row) < 50) continue;
      d = std::min(d, (map_->CellCenter(col, row) - p).norm());
    }
  return CostOfDistance(d);
}

// ---------------------------------------------------------------------------------------------

ContextMachine::ContextMachine(const ContextOptions& options) : options_(options) {}

std::vector<ContextTransition> ContextMachine::TakeTransitions() {
  std::vector<ContextTransition> out;
  out.swap(transitions_);
  return out;
}

void ContextMachine::SetPhase(double stamp, ContextPhase to, const std::string& reason) {
  transitions_.push_back({stamp, behavior_, phase_, to, reason});
  phase_ = to;
  phase_since_ = stamp;
  if (to == ContextPhase::kFollowing) {
    behavior_ = ContextBehavior::kNone;
    goal_.reset();
    target_id_ = -1;
    door_.reset();
    user_passed_ = false;
  }
}

const tasks::ContextLandmark* ContextMachine::FindLandmark(const ContextInput& in, int id) const {
  if (!in.semantic) return nullptr;
  for (const auto& l : in.semantic->landmarks)
    if (l.id == id) return &l;
  return nullptr;
}

const tasks::ContextDoor* ContextMachine::FindDoor(const ContextInput& in, int id) const {
  if (!in.semantic) return nullptr;
  for (const auto& d : in.semantic->doors)
    if (d.id == id) return &d;
  return nullptr;
}

bool ContextMachine::UserStill(const ContextInput& in) {
  const double v = in.user.velocity().norm();
  const double still = std::max(options_.labeling.still_speed, options_.door.still_speed);
  if (!(v <= still)) {
    still_since_.reset();
    return false;
  }
  if (!still_since_) still_since_ = in.stamp;
  return true;
}

double ContextMachine::UserToTarget(const ContextInput& in) const {
  const Eigen::Vector2d u = in.user.PredictPosition(in.stamp - in.user.stamp);
  if (behavior_ == ContextBehavior::kLabelingStop) return DistanceToHull(u, target_hull_);
  if (behavior_ == ContextBehavior::kDoorPassing) return (u - door_sign_).norm();
  return kInf;
}

std::vector<ScoredPose> ContextMachine::SampleLabelingPoses(
    const Eigen::Vector2d& user, const Eigen::Vector2d& landmark,
    const std::vector<Eigen::Vector2d>& hull, const ObstacleCost& cost) const {
  const LabelingStopOptions& o = options_.labeling;
  const Eigen::Vector2d c = 0.5 * (user + landmark);
  const double radius = 0.5 * (user - landmark).norm() + o.p_space_margin;
  std::vector<ScoredPose> out;
  for (int i = 1; i <= o.radial_samples; ++i) {
    const double r = radius * i / o.radial_samples;
    for (int j = 0; j < o.angular_samples; ++j) {
      const double a = 2.0 * M_PI * j / o.angular_samples;
      const Eigen::Vector2d p = c + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      ScoredPose s;
      // Face the centre of the group (user and landmark).
      s.pose = {p.x(), p.y(), std::atan2(c.y() - p.y(), c.x() - p.x())};
      s.cost_vis = VisibilityCost(p, landmark, user);
      s.cost_obs = cost.At(p);
      s.score = 1.0 - s.cost_vis - s.cost_obs;
      s.valid = s.cost_obs < 1.0 && (p - user).norm() >= o.min_user_distance &&
                DistanceToHull(p, hull) > options_.cost.robot_radius;
      if (s.valid && o.max_group_angle > 0) {
        const Eigen::Vector2d a = user - p, b = landmark - p;
        const double angle = std::atan2(std::abs(Cross(a, b)), a.dot(b));
        s.valid = angle <= o.max_group_angle;
      }
      out.push_back(s);
    }
  }
  return out;
}

std::optional<DoorOpening> ContextMachine::FindOpening(const tasks::ContextDoor& door,
                                                       const Eigen::Vector2d& near,
                                                       const OccupancyGrid* map) const {
  if (!map || map->width <= 0) return std::nullopt;
  const DoorPassingOptions& o = options_.door;
  const Eigen::Vector2d n = door.normal.normalized();
  const Eigen::Vector2d t = Perp(n);
  const double step = map->resolution;
  const int k = static_cast<int>(std::floor(o.max_door_offset / step));
  // A position along the wall is open when the wall line is free just behind the sign's face
  // (the sign hangs on the wall; the wall's body is behind it).
  auto open = [&](double s) {
    for (double depth : {0.05, 0.12}) {
      const Eigen::Vector2d p = door.position + s * t - depth * n;
      const Eigen::Vector2i c = map->CellOf(p);
      if (!map->InBounds(c.x(), c.y())) return false;
      const std::int8_t v = map->At(c.x(), c.y());
      if (v < 0 || v >= 50) return false;
    }
    return true;
  };
  std::optional<DoorOpening> best;
  double best_d = kInf;
  const double s_near = (near - door.position).dot(t);
  int run_start = -k - 1;
  bool in_run = false;
  for (int i = -k; i <= k + 1; ++i) {
    const bool free = i <= k && open(i * step);
    if (free && !in_run) {
      in_run = true;
      run_start = i;
    } else if (!free && in_run) {
      in_run = false;
      const int run_end = i - 1;
      if (run_start == -k || run_end == k) continue;  // touches the search window: not a door
      const double width = (run_end - run_start + 1) * step;
      if (width < o.min_door_width) continue;
      const double mid = 0.5 * (run_start + run_end) * step;
      const double d = std::abs(mid - s_near);
      if (d < best_d) {
        best_d = d;
        DoorOpening op;
        op.center = door.position + mid * t - 0.05 * n;
        op.width = width;
        op.along = t;
        op.normal = n;
        op.from_map = true;
        best = op;
      }
    }
  }
  return best;
}

std::vector<ScoredPose> ContextMachine::SampleDoorPoses(const DoorOpening& door,
                                                        const Eigen::Vector2d& ray_in,
                                                        const Eigen::Vector2d& user,
                                                        const ObstacleCost& cost) const {
  const DoorPassingOptions& o = options_.door;
  const double r = options_.cost.robot_radius;
  const double side = (user - door.center).dot(door.normal) >= 0 ? 1.0 : -1.0;
  const Eigen::Vector2d pass = -side * door.normal;  // through the door, away from the user
  Eigen::Vector2d ray = ray_in.norm() > 0 ? ray_in.normalized() : pass;
  if (ray.dot(pass) < 0.1) ray = pass;
  const Eigen::Vector2d lat_dir = Perp(ray);
  std::vector<ScoredPose> out;
  for (double a = o.min_along; a <= o.max_along + 1e-9; a += o.along_step)
    for (double l = -o.max_lateral; l <= o.max_lateral + 1e-9; l += o.lateral_step) {
      const Eigen::Vector2d p = door.center + a * ray + l * lat_dir;
      const double depth = (p - door.center).dot(pass);
      const double lateral = std::abs((p - door.center).dot(door.along));
      ScoredPose s;
      s.pose = {p.x(), p.y(), std::atan2(door.center.y() - p.y(), door.center.x() - p.x())};
      s.cost_obs = cost.At(p);
      s.score = 1.0 - s.cost_obs;
      const bool beyond = depth >= r + 0.2;  // clear of the wall on the other side
      const bool blocks =
          lateral < 0.5 * door.width + r + o.passage_clearance && depth < o.passage_depth + r;
      s.valid = s.cost_obs < 1.0 && beyond && !blocks &&
                (!o.require_line_of_sight || LineOfSight(cost.map(), p, user));
      out.push_back(s);
    }
  return out;
}

bool ContextMachine::TrySignalLabeling(const ContextInput& in, const ObstacleCost* cost) {
  const LabelingStopOptions& o = options_.labeling;
  if (!o.enabled || !in.semantic || !still_since_ || in.stamp - *still_since_ < o.still_time ||
      in.user.velocity().norm() > o.still_speed)
    return false;
  const Eigen::Vector2d u = in.user.PredictPosition(in.stamp - in.user.stamp);
  const tasks::ContextLandmark* chosen = nullptr;
  double best = kInf;
  for (const auto& l : in.semantic->landmarks) {
    if (l.labeled || l.hull.empty() || (!l.horizontal && !o.walls)) continue;
    if (l.horizontal && l.height < o.min_surface_height) continue;  // the floor
    if (suppressed_behavior_ == ContextBehavior::kLabelingStop && suppressed_id_ == l.id) continue;
    const double d = DistanceToHull(u, l.hull);
    if (!(d < o.threshold) || d >= best) continue;
    if (d > 0) {
      const Eigen::Vector2d q = NearestOnHull(u, l.hull) - u;
      const double bearing = std::atan2(q.y(), q.x());
      if (std::abs(WrapAngle(bearing - in.user_heading)) > o.facing_half_angle) continue;
    }
    best = d;
    chosen = &l;
  }
  if (!chosen) return false;
  behavior_ = ContextBehavior::kLabelingStop;
  target_id_ = chosen->id;
  target_hull_ = chosen->hull;
  SetPhase(in.stamp, ContextPhase::kSignal,
           "user stopped " + std::to_string(best).substr(0, 4) + " m from unlabeled landmark " +
               std::to_string(chosen->id) + ", facing it");
  samples_ = SampleLabelingPoses(u, chosen->centroid, chosen->hull, *cost);
  approach_user_ = u;
  if (const ScoredPose* top = BestLabelingPose(samples_)) goal_ = top->pose;
  return true;
}

const ScoredPose* ContextMachine::BestLabelingPose(const std::vector<ScoredPose>& samples) {
  const ScoredPose* top = nullptr;
  for (const auto& s : samples)
    if (s.valid && s.score >= 0 && (!top || s.score > top->score)) top = &s;
  return top;
}

bool ContextMachine::TrySignalDoor(const ContextInput& in, const ObstacleCost* cost) {
  const DoorPassingOptions& o = options_.door;
  if (!o.enabled || !in.semantic || in.semantic->doors.empty() || in.semantic->pointing.empty() ||
      !still_since_ || in.stamp - *still_since_ < o.still_time ||
      in.user.velocity().norm() > o.still_speed)
    return false;
  const Eigen::Vector2d u = in.user.PredictPosition(in.stamp - in.user.stamp);
  // The user's latest gesture.
  const tasks::PointingObservation* g = nullptr;
  for (const auto& p : in.semantic->pointing) {
    if (p.stamp < in.stamp - o.pointing_max_age || p.stamp <= last_pointing_used_) continue;
    if ((p.origin.head<2>() - u).norm() > o.pointing_user_radius) continue;
    if (p.direction.head<2>().norm() < 0.2) continue;  // pointing at the floor at one's feet
    if (!g || p.stamp > g->stamp) g = &p;
  }
  if (!g) return false;
  const Eigen::Vector2d ray = g->direction.head<2>().normalized();
  const tasks::ContextDoor* chosen = nullptr;
  double best = kInf;
  for (const auto& d : in.semantic->doors) {
    if (suppressed_behavior_ == ContextBehavior::kDoorPassing && suppressed_id_ == d.id) continue;
    const double dist = (u - d.position).norm();
    if (!(dist < o.threshold) || dist >= best) continue;
    const Eigen::Vector2d n = d.normal.normalized();
    const double side = (u - d.position).dot(n) >= 0 ? 1.0 : -1.0;
    if (std::acos(std::clamp(ray.dot(-side * n), -1.0, 1.0)) > o.pointing_half_angle) continue;
    best = dist;
    chosen = &d;
  }
  if (!chosen) return false;
  const Eigen::Vector2d n = chosen->normal.normalized();
  // Where the ray crosses the wall line.
  const Eigen::Vector2d origin = g->origin.head<2>();
  const Eigen::Vector2d crossing = origin - ((origin - chosen->position).dot(n) / ray.dot(n)) * ray;
  std::optional<DoorOpening> opening = FindOpening(*chosen, crossing, in.map);
  if (!opening) {
    const Eigen::Vector2d t = Perp(n);
    if (std::abs((crossing - chosen->position).dot(t)) > o.max_door_offset) return false;
    DoorOpening op;
    op.center = crossing;
    op.width = o.default_door_width;
    op.along = t;
    op.normal = n;
    opening = op;
  }
  last_pointing_used_ = g->stamp;
  behavior_ = ContextBehavior::kDoorPassing;
  target_id_ = chosen->id;
  door_sign_ = chosen->position;
  door_ = opening;
  user_passed_ = false;
  char buf[200];
  std::snprintf(
      buf, sizeof buf,
      "user stopped %.2f m from door %d%s%s and points through it (opening %.2f m wide%s)", best,
      chosen->id, chosen->name.empty() ? "" : " ", chosen->name.c_str(), opening->width,
      opening->from_map ? ", from the map" : ", assumed");
  SetPhase(in.stamp, ContextPhase::kSignal, buf);
  samples_ = SampleDoorPoses(*opening, ray, u, *cost);
  const ScoredPose* top = nullptr;
  for (const auto& s : samples_) {
    if (!s.valid) continue;
    const double dist = (Eigen::Vector2d(s.pose.x, s.pose.y) - opening->center).norm();
    // Least obstacle cost; among equal costs the goal nearest the opening (shortest detour).
    if (!top || s.score > top->score + 1e-3 ||
        (std::abs(s.score - top->score) <= 1e-3 &&
         dist < (Eigen::Vector2d(top->pose.x, top->pose.y) - opening->center).norm()))
      top = &s;
  }
  if (top) {
    goal_ = top->pose;
    robot_side_ =
        (Eigen::Vector2d(top->pose.x, top->pose.y) - opening->center).dot(n) >= 0 ? 1 : -1;
  }
  return true;
}

bool ContextMachine::ReleaseCondition(const ContextInput& in) const {
  const double d = UserToTarget(in);
  const double threshold = behavior_ == ContextBehavior::kLabelingStop ? options_.labeling.threshold
                                                                       : options_.door.threshold;
  return d > threshold;
}

void ContextMachine::Update(const ContextInput& in) {
  UserStill(in);
  const Eigen::Vector2d u = in.user.PredictPosition(in.stamp - in.user.stamp);
  switch (phase_) {
    case ContextPhase::kFollowing: {
      // A suppressed event (no approach pose) is re-armed once the user leaves it.
      if (suppressed_behavior_ != ContextBehavior::kNone) {
        double d = kInf;
        if (suppressed_behavior_ == ContextBehavior::kLabelingStop) {
          if (const auto* l = FindLandmark(in, suppressed_id_)) d = DistanceToHull(u, l->hull);
          if (d > options_.labeling.threshold) suppressed_behavior_ = ContextBehavior::kNone;
        } else {
          if (const auto* door = FindDoor(in, suppressed_id_)) d = (u - door->position).norm();
          if (d > options_.door.threshold) suppressed_behavior_ = ContextBehavior::kNone;
        }
      }
      if (!in.semantic || !still_since_) break;
      const ObstacleCost cost(options_.cost, in.scan, in.robot_pose, in.map);
      // A door gesture is the more specific cue: it is checked first.
      if (!TrySignalDoor(in, &cost)) TrySignalLabeling(in, &cost);
      break;
    }
    case ContextPhase::kSignal:
      if (goal_) {
        SetPhase(in.stamp, ContextPhase::kApproach, "driving to the approach pose");
      } else {
        suppressed_behavior_ = behavior_;
        suppressed_id_ = target_id_;
        SetPhase(in.stamp, ContextPhase::kRelease,
                 behavior_ == ContextBehavior::kLabelingStop
                     ? "no approach pose with a non-negative score"
                     : "no collision-free goal beyond the door");
      }
      break;
    case ContextPhase::kApproach:
      if (ReleaseCondition(in)) {
        SetPhase(in.stamp, ContextPhase::kRelease, "user left before the robot arrived");
      } else if (in.stamp - phase_since_ > options_.approach_timeout) {
        suppressed_behavior_ = behavior_;
        suppressed_id_ = target_id_;
        SetPhase(in.stamp, ContextPhase::kRelease, "approach timed out");
      }
      break;
    case ContextPhase::kExecution:
      if (behavior_ == ContextBehavior::kDoorPassing && door_ && !user_passed_ &&
          (u - door_->center).dot(door_->normal) * robot_side_ >= options_.door.passed_margin)
        user_passed_ = true;
      if (ReleaseCondition(in)) {
        std::string why = "user moved away from the landmark";
        if (behavior_ == ContextBehavior::kDoorPassing)
          why = user_passed_ ? "user passed the door and moved away"
                             : "user moved away without passing the door";
        SetPhase(in.stamp, ContextPhase::kRelease, why);
      } else if (behavior_ == ContextBehavior::kLabelingStop &&
                 options_.labeling.reapproach_distance > 0 && still_since_ &&
                 in.stamp - *still_since_ >= options_.labeling.still_time &&
                 (u - approach_user_).norm() > options_.labeling.reapproach_distance) {
        // The user stepped along the landmark and stands again: a pose for where they are now.
        approach_user_ = u;
        if (const auto* l = FindLandmark(in, target_id_)) {
          const ObstacleCost cost(options_.cost, in.scan, in.robot_pose, in.map);
          std::vector<ScoredPose> samples = SampleLabelingPoses(u, l->centroid, l->hull, cost);
          if (const ScoredPose* top = BestLabelingPose(samples)) {
            goal_ = top->pose;
            samples_ = std::move(samples);
            SetPhase(in.stamp, ContextPhase::kApproach, "user moved: a new approach pose");
          }
        }
      }
      break;
    case ContextPhase::kRelease:
      SetPhase(in.stamp, ContextPhase::kFollowing, "plain following resumes");
      break;
  }
}

void ContextMachine::ApproachArrived(double stamp) {
  if (phase_ != ContextPhase::kApproach) return;
  SetPhase(stamp, ContextPhase::kExecution,
           behavior_ == ContextBehavior::kLabelingStop
               ? "at the approach pose: waiting for the label"
               : "beyond the door: waiting for the user");
}

void ContextMachine::ApproachFailed(double stamp, const std::string& reason) {
  if (phase_ != ContextPhase::kApproach) return;
  suppressed_behavior_ = behavior_;
  suppressed_id_ = target_id_;
  SetPhase(stamp, ContextPhase::kRelease, "approach failed: " + reason);
}

bool ContextMachine::ContinuesUnseen() const {
  return behavior_ == ContextBehavior::kDoorPassing && options_.door.unseen_wait > 0 &&
         (phase_ == ContextPhase::kApproach || phase_ == ContextPhase::kExecution);
}

void ContextMachine::TargetLost(double stamp) {
  still_since_.reset();
  if (phase_ == ContextPhase::kFollowing) return;
  SetPhase(stamp, ContextPhase::kFollowing, "tracking lost");
}

}  // namespace semnav::follow
