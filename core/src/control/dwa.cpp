#include "semnav/core/control/dwa.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/scan_points.h"

namespace semnav::control {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Share of the angular acceleration limit used to decelerate a rotation towards its target
// heading (the rest is reserve, as goal_decel is for the linear approach).
constexpr double kTurnDecelShare = 0.5;
// A candidate that turns towards the path direction by this much (rad) over its horizon counts as
// progress (turning on the spot to line up with the path is progress).
constexpr double kMinTurnProgress = 0.05;
// Path points behind the robot's projection still considered when projecting trajectory ends.
constexpr double kPathBehind = 0.5;  // m

bool FinitePose(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// Evenly spaced samples of [lo, hi] (the midpoint when n == 1), plus 0 when strictly inside.
void Samples(double lo, double hi, int n, std::vector<double>* out) {
  out->clear();
  if (n <= 1 || hi - lo < 1e-12) {
    out->push_back(n <= 1 ? 0.5 * (lo + hi) : lo);
  } else {
    for (int i = 0; i < n; ++i) out->push_back(lo + (hi - lo) * i / (n - 1));
  }
  if (lo < 0 && hi > 0 &&
      std::none_of(out->begin(), out->end(), [](double x) { return std::abs(x) < 1e-12; }))
    out->push_back(0.0);
}

// A polyline with cumulative arc length.
class Polyline {
 public:
  explicit Polyline(std::vector<Eigen::Vector2d> pts) : p_(std::move(pts)), s_(p_.size(), 0.0) {
    for (size_t i = 1; i < p_.size(); ++i) s_[i] = s_[i - 1] + (p_[i] - p_[i - 1]).norm();
  }
  double length() const { return s_.back(); }
  const Eigen::Vector2d& back() const { return p_.back(); }

  struct Projection {
    double s = 0.0;      // m, arc length of the closest point
    double dist = kInf;  // m, distance to it
  };
  // Closest point on segments [first, last) (segment i joins points i and i + 1).
  Projection Project(const Eigen::Vector2d& q, size_t first, size_t last) const {
    Projection best;
    if (p_.size() == 1) return {0.0, (q - p_[0]).norm()};
    for (size_t i = first; i < last && i + 1 < p_.size(); ++i) {
      const Eigen::Vector2d d = p_[i + 1] - p_[i];
      const double l2 = d.squaredNorm();
      const double t = l2 > 0 ? std::clamp((q - p_[i]).dot(d) / l2, 0.0, 1.0) : 0.0;
      const double dist = (q - (p_[i] + t * d)).norm();
      if (dist < best.dist) best = {s_[i] + t * (s_[i + 1] - s_[i]), dist};
    }
    return best;
  }
  Projection Project(const Eigen::Vector2d& q) const { return Project(q, 0, p_.size()); }

  // Point at arc length s (clamped to the polyline).
  Eigen::Vector2d At(double s) const {
    if (s <= 0) return p_.front();
    if (s >= s_.back()) return p_.back();
    const size_t i = static_cast<size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin());
    const double l = s_[i] - s_[i - 1];
    const double t = l > 0 ? (s - s_[i - 1]) / l : 0.0;
    return p_[i - 1] + t * (p_[i] - p_[i - 1]);
  }
  // Index range of the segments overlapping arc lengths [a, b].
  std::pair<size_t, size_t> Segments(double a, double b) const {
    const size_t first = static_cast<size_t>(
        std::max<std::ptrdiff_t>(0, std::lower_bound(s_.begin(), s_.end(), a) - s_.begin() - 1));
    const size_t last = static_cast<size_t>(std::upper_bound(s_.begin(), s_.end(), b) - s_.begin());
    return {first, std::max(last, first + 1)};
  }

 private:
  std::vector<Eigen::Vector2d> p_;
  std::vector<double> s_;
};

// Heading error (rad, wrapped) from pose q to the point `target`; 0 when on top of it.
double HeadingError(const Pose2& q, const Eigen::Vector2d& target) {
  const Eigen::Vector2d d = target - Eigen::Vector2d(q.x, q.y);
  if (d.norm() < 1e-6) return 0.0;
  return WrapAngle(std::atan2(d.y(), d.x()) - q.theta);
}

// Angular velocity that turns by `error` (rad) and arrives at rest, decelerating with a share of
// the angular acceleration limit.
double TurnVelocity(double error, const UnicycleLimits& l) {
  const double w = std::sqrt(2.0 * kTurnDecelShare * l.max_angular_accel * std::abs(error));
  return std::copysign(std::min(l.max_angular, w), error);
}

// A planar pose integrated step by step along exact arcs, the heading carried as a unit vector
// (no trigonometry per step for the small turn angles of a simulation step).
struct Rover {
  double x = 0.0, y = 0.0, c = 1.0, s = 0.0, theta = 0.0;  // theta not wrapped

  explicit Rover(const Pose2& p)
      : x(p.x), y(p.y), c(std::cos(p.theta)), s(std::sin(p.theta)), theta(p.theta) {}
  Pose2 pose() const { return {x, y, WrapAngle(theta)}; }
  Eigen::Vector2d position() const { return {x, y}; }
  // Drives (v, w) for dt.
  void Step(double v, double w, double dt) {
    const double da = w * dt;
    double rc, rs;
    if (std::abs(da) < 0.1) {  // series: error < 1e-11 rad
      const double da2 = da * da;
      rc = 1 - da2 * (0.5 - da2 / 24);
      rs = da * (1 - da2 * (1.0 / 6 - da2 / 120));
    } else {
      rc = std::cos(da);
      rs = std::sin(da);
    }
    const double nc = c * rc - s * rs, ns = s * rc + c * rs;
    if (std::abs(w) < 1e-9) {
      x += v * dt * c;
      y += v * dt * s;
    } else {
      const double r = v / w;
      x += r * (ns - s);
      y -= r * (nc - c);
    }
    c = nc;
    s = ns;
    theta += da;
  }
};

// Forward simulation of a candidate: every dt the velocity ramps from the current one towards
// `target` at the acceleration limits (the forward target capped by the goal-approach profile
// sqrt(2 * goal_decel * remaining), so that trajectories stop at the goal rather than run on into
// whatever lies behind it); the pose follows the mean velocity of each step along an exact arc.
struct Simulation {
  Rover rover;
  Twist2 velocity;
  double travelled = 0.0;  // m

  Simulation(const Rover& r, const Twist2& v) : rover(r), velocity(v) {}
  // The state after the next step (not applied).
  Simulation Next(const Twist2& target, double dt, double goal_distance, double goal_decel,
                  const UnicycleLimits& l) const {
    Twist2 t = target;
    if (t.linear > 0)
      t.linear = std::min(t.linear,
                          std::sqrt(2.0 * goal_decel * std::max(0.0, goal_distance - travelled)));
    Simulation n = *this;
    n.velocity = StepVelocity(velocity, t, dt, l);
    const double v = 0.5 * (velocity.linear + n.velocity.linear);
    n.rover.Step(v, 0.5 * (velocity.angular + n.velocity.angular), dt);
    n.travelled += std::abs(v) * dt;
    return n;
  }
};

Status CheckInput(const DwaInput& in) {
  if (!FinitePose(in.pose) || !std::isfinite(in.velocity.linear) ||
      !std::isfinite(in.velocity.angular))
    return MakeError(ErrorCode::kInvalidArgument, "robot pose and velocity must be finite");
  if (in.path == nullptr || in.path->empty())
    return MakeError(ErrorCode::kInvalidArgument, "path must not be null or empty");
  for (const auto& p : *in.path)
    if (!p.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "path points must be finite");
  if (in.goal_theta && !std::isfinite(*in.goal_theta))
    return MakeError(ErrorCode::kInvalidArgument, "goal_theta must be finite");
  return OkStatus();
}

// What every candidate of one control cycle is simulated and scored against.
struct Cycle {
  const DwaOptions& o;
  const Pose2& pose;
  Twist2 cur;  // current velocity, clamped to the limits
  const Polyline& path;
  double here_s;               // m, arc length of the robot's projection on the path
  int steps;                   // simulation steps of the horizon
  double dt;                   // s, simulation step
  double goal_distance;        // m, DwaOutput::distance_to_goal
  double limit;                // m, the hard clearance limit
  double comfort;              // m, the comfort-zone clearance
  double heading_now;          // rad, |heading error| to the carrot now
  size_t seg_first, seg_last;  // path segments trajectory ends are projected onto
  int arc_steps;               // steps of the clearance arc
  double arc_step;             // m
  Rover start;  // the robot's pose: its heading's cos / sin once per cycle, not per candidate
};

Cycle MakeCycle(const DwaOptions& o, const Pose2& pose, const Twist2& cur, const Polyline& path,
                double here_s, double goal_distance, double clearance) {
  const int steps = static_cast<int>(std::ceil(o.sim_time / o.sim_dt - 1e-9));
  const double collide = o.robot_radius + o.safety_margin;
  // Never closer than now when already inside the margin (lets the robot back out of it).
  const double limit = std::min(collide, clearance);
  // The comfort zone: first-tier trajectories keep out of it (or, inside it already, do not get
  // closer), so that a passing robot keeps range noise off the hard limit.
  const double comfort = std::max(limit, std::min(collide + o.comfort_margin, clearance));
  const double heading_now = std::abs(HeadingError(pose, path.At(here_s + o.lookahead)));
  const double reach = o.limits.max_linear * o.sim_time + collide;
  const auto [seg_first, seg_last] =
      path.Segments(here_s - kPathBehind, here_s + reach + kPathBehind);
  const int arc_steps = static_cast<int>(std::ceil(o.clearance_length / o.grid_resolution));
  const double dt = o.sim_time / steps, arc_step = o.clearance_length / arc_steps;
  return Cycle{o,     pose,    cur,         path,      here_s,   steps,     dt,       goal_distance,
               limit, comfort, heading_now, seg_first, seg_last, arc_steps, arc_step, Rover(pose)};
}

// The predicted trajectory of a target (full horizon).
std::vector<Pose2> PredictedTrajectory(const Cycle& cy, const Twist2& target) {
  std::vector<Pose2> poses{cy.pose};
  Simulation sim(cy.start, cy.cur);
  for (int k = 1; k <= cy.steps; ++k) {
    sim = sim.Next(target, cy.dt, cy.goal_distance, cy.o.goal_decel, cy.o.limits);
    poses.push_back(sim.rover.pose());
  }
  return poses;
}

// A turn in place instead of the candidate search.
struct InPlaceTurn {
  double w = 0.0;             // rad/s, the desired angular velocity
  bool goal_reached = false;  // stopped at the goal, aligned with goal_theta
};

// The turn in place due this cycle, if any: at the goal position (brake, then turn to
// goal_theta if one is given), with the path far behind (towards the carrot), or near a goal
// beside the robot that lies inside its turning circle.
std::optional<InPlaceTurn> TurnInPlace(const Cycle& cy, const std::optional<double>& goal_theta,
                                       const Eigen::Vector2d& goal, double to_goal) {
  const DwaOptions& o = cy.o;
  const UnicycleLimits& lim = o.limits;
  const bool stopped = std::abs(cy.cur.linear) <= lim.max_linear_accel * o.control_period &&
                       std::abs(cy.cur.angular) <= lim.max_angular_accel * o.control_period;
  // At the goal position: brake, then turn to goal_theta if one is given.
  if (to_goal <= o.goal_tolerance) {
    double w = 0.0, err = 0.0;
    if (goal_theta) {
      err = WrapAngle(*goal_theta - cy.pose.theta);
      if (std::abs(err) > 0.5 * o.yaw_tolerance) w = TurnVelocity(err, lim);
    }
    return InPlaceTurn{w, stopped && std::abs(err) <= o.yaw_tolerance && w == 0.0};
  }
  // Path far behind: brake and rotate in place towards the carrot.
  {
    double err = HeadingError(cy.pose, cy.path.At(cy.here_s + o.lookahead));
    if (std::abs(err) > o.rotate_in_place_angle) {
      // Near +-pi keep turning the way the base already turns (no dithering).
      if (std::abs(err) > M_PI - 0.2 && cy.cur.angular * err < 0)
        err -= std::copysign(2 * M_PI, err);
      return InPlaceTurn{TurnVelocity(err, lim), false};
    }
  }
  // Near the goal, a goal beside the robot: an arc through it has curvature 2 sin(err) / d, and at
  // the speed the window allows (capped by the goal approach profile) that needs more than the
  // base's angular rate: the goal lies inside the turning circle, and the fast candidates circle
  // it for good. Brake and turn towards it in place, then drive on.
  if (to_goal <= o.lookahead) {
    const double err = HeadingError(cy.pose, goal);
    const double v_reach = std::min(
        {lim.max_linear, std::max(0.0, cy.cur.linear) + lim.max_linear_accel * o.window_time,
         std::sqrt(2.0 * o.goal_decel * cy.goal_distance)});
    if (std::abs(err) > o.goal_turn_min_angle &&
        v_reach * 2.0 * std::abs(std::sin(err)) / to_goal > lim.max_angular)
      return InPlaceTurn{TurnVelocity(err, lim), false};
  }
  return std::nullopt;
}

// The dynamic window's samples: reachable within window_time, within the velocity limits, no
// reversing unless the base cannot reach 0 within the window, capped by the goal approach.
void WindowSamples(const Cycle& cy, std::vector<double>* lin, std::vector<double>* ang) {
  const DwaOptions& o = cy.o;
  const UnicycleLimits& lim = o.limits;
  const Twist2& cur = cy.cur;
  const double dv = lim.max_linear_accel * o.window_time;
  const double dw = lim.max_angular_accel * o.window_time;
  double v_lo = std::max(lim.min_linear, cur.linear - dv);
  double v_hi = std::min(lim.max_linear, cur.linear + dv);
  v_lo = std::max(v_lo, std::min(0.0, v_hi));
  const double v_goal = std::sqrt(2.0 * o.goal_decel * cy.goal_distance);
  v_hi = std::min(v_hi, std::max(v_lo, v_goal));
  const double w_lo = std::max(-lim.max_angular, cur.angular - dw);
  const double w_hi = std::min(lim.max_angular, cur.angular + dw);
  Samples(v_lo, v_hi, o.linear_samples, lin);
  Samples(w_lo, w_hi, o.angular_samples, ang);
}

// `distance(q, exact_below)` below is the obstacle field's DwaPlanner::Field::Distance.

// True when braking from the command `cmd` (along the robot's own curve) comes within the limit.
template <class Distance>
bool BrakingCollides(const Cycle& cy, const Twist2& cmd, const Distance& distance) {
  auto collides = [&](const Eigen::Vector2d& q) { return distance(q, cy.limit) < cy.limit; };
  bool brake_hits = false;
  Rover q = cy.start;
  q.Step(cmd.linear, cmd.angular, cy.o.control_period);
  Twist2 vel = cmd;
  while (!brake_hits && (vel.linear != 0.0 || vel.angular != 0.0)) {
    brake_hits = collides(q.position());
    const Twist2 next = StepVelocity(vel, Twist2{}, cy.dt, cy.o.limits);
    q.Step(0.5 * (vel.linear + next.linear), 0.5 * (vel.angular + next.angular), cy.dt);
    vel = next;
  }
  return brake_hits || collides(q.position());
}

// A target's forward simulation with the acceleration ramp, until the first collision.
struct ForwardRun {
  Pose2 end;           // the last pose before the first collision (or the horizon's end)
  double travelled;    // m, to `end`
  double free_length;  // m travelled before the first collision; +inf: none
  bool comfortable;    // out of the comfort zone up to `end`
};

template <class Distance>
ForwardRun SimulateForward(const Cycle& cy, const Twist2& target, const Distance& distance) {
  Simulation sim(cy.start, cy.cur);
  double free_length = kInf;
  bool comfortable = true;
  for (int k = 1; k <= cy.steps; ++k) {
    const Simulation n = sim.Next(target, cy.dt, cy.goal_distance, cy.o.goal_decel, cy.o.limits);
    const double d = distance(n.rover.position(), cy.comfort);
    if (d < cy.limit) {
      free_length = sim.travelled;
      break;
    }
    comfortable = comfortable && d >= cy.comfort;
    sim = n;
  }
  return {sim.rover.pose(), sim.travelled, free_length, comfortable};
}

// Fox et al.'s dist: free length along the candidate's curvature (speed-independent, so slowing
// down does not look safer than steering clear) before the footprint enters the comfort zone,
// capped at clearance_length.
template <class Distance>
double ArcFreeLength(const Cycle& cy, double v, double w, const Distance& distance) {
  double arc_free = cy.o.clearance_length;
  if (std::abs(v) > 1e-9) {
    Rover a = cy.start;
    const double sign = std::copysign(1.0, v), curvature = w / std::abs(v);
    // Locals, not reads through `cy`: after each opaque Distance call those would be reloaded,
    // and the constant step angle's cos / sin in Rover::Step recomputed at every step.
    const double step = cy.arc_step, comfort = cy.comfort;
    const int steps = cy.arc_steps;
    for (int k = 1; k <= steps; ++k) {
      a.Step(sign, sign * curvature, step);
      if (distance(a.position(), comfort) < comfort) {
        arc_free = (k - 1) * step;
        break;
      }
    }
  }
  return arc_free;
}

struct ScoredCandidate {
  int tier = -1;
  double score = -kInf;
};

// Simulates and scores the candidate `target`: none when braking from its command collides, it
// is not admissible (counted in `admissible` otherwise) or it makes no progress.
template <class Distance>
std::optional<ScoredCandidate> ScoreCandidate(const Cycle& cy, const Twist2& target,
                                              const Distance& distance, int* admissible) {
  const DwaOptions& o = cy.o;
  const UnicycleLimits& lim = o.limits;
  const Twist2 cmd = StepVelocity(cy.cur, target, o.control_period, lim);
  if (BrakingCollides(cy, cmd, distance)) return std::nullopt;
  const ForwardRun run = SimulateForward(cy, target, distance);
  const Pose2& q = run.end;
  // Fox et al.'s admissibility, with one control period of latency before braking starts.
  const double c = cmd.linear;
  if (std::abs(c) * o.control_period + c * c / (2.0 * lim.max_linear_accel) >
      run.free_length + 1e-12)
    return std::nullopt;
  ++*admissible;
  const Polyline::Projection proj = cy.path.Project({q.x, q.y}, cy.seg_first, cy.seg_last);
  const double heading_err = std::abs(HeadingError(q, cy.path.At(proj.s + o.lookahead)));
  const bool progress =
      (run.travelled > 0.0 && proj.s - cy.here_s >= o.min_progress) ||
      (std::abs(target.angular) > 1e-12 && cy.heading_now - heading_err >= kMinTurnProgress);
  if (!progress) return std::nullopt;
  const double heading = 1.0 - heading_err / M_PI;
  const double clearance =
      ArcFreeLength(cy, target.linear, target.angular, distance) / o.clearance_length;
  const double velocity = std::max(0.0, target.linear) / lim.max_linear;
  const double path_term = 1.0 - std::clamp(proj.dist / o.path_distance_scale, 0.0, 1.0);
  const double score = o.heading_weight * heading + o.clearance_weight * clearance +
                       o.velocity_weight * velocity + o.path_weight * path_term;
  // Tiers: trajectories out of the comfort zone over the whole horizon, then those free of
  // collisions, then the rest (a trajectory that will need braking for an obstacle is a last
  // resort, e.g. a robot that would swing back into an obstacle it is passing).
  const int tier = std::isfinite(run.free_length) ? 0 : (run.comfortable ? 2 : 1);
  return ScoredCandidate{tier, score};
}

}  // namespace

Status DwaOptions::Validate() const {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (auto s = limits.Validate(); !s) return s;
  if (!pos(control_period)) return bad("control_period must be > 0");
  if (!(pos(window_time) && window_time >= control_period))
    return bad("window_time must be >= control_period");
  if (!pos(sim_dt)) return bad("sim_dt must be > 0");
  if (!(pos(sim_time) && sim_time >= sim_dt && sim_time / sim_dt <= 1000))
    return bad("sim_time must be >= sim_dt and at most 1000 steps");
  if (sim_time < control_period + limits.max_linear / (2.0 * limits.max_linear_accel))
    return bad("sim_time must cover stopping from max_linear (control_period + v / (2 a))");
  if (linear_samples < 1 || angular_samples < 1 || linear_samples > 100 || angular_samples > 200)
    return bad("linear_samples must be in 1..100 and angular_samples in 1..200");
  if (!pos(robot_radius)) return bad("robot_radius must be > 0");
  if (!nonneg(safety_margin)) return bad("safety_margin must be >= 0");
  if (!nonneg(comfort_margin)) return bad("comfort_margin must be >= 0");
  if (!pos(lookahead)) return bad("lookahead must be > 0");
  if (!nonneg(heading_weight) || !nonneg(clearance_weight) || !nonneg(velocity_weight) ||
      !nonneg(path_weight))
    return bad("objective weights must be >= 0");
  if (heading_weight + clearance_weight + velocity_weight + path_weight <= 0)
    return bad("at least one objective weight must be > 0");
  if (!pos(clearance_length)) return bad("clearance_length must be > 0");
  if (!pos(path_distance_scale)) return bad("path_distance_scale must be > 0");
  if (!(pos(rotate_in_place_angle) && rotate_in_place_angle <= M_PI))
    return bad("rotate_in_place_angle must be in (0, pi]");
  if (!(pos(goal_decel) && goal_decel <= limits.max_linear_accel))
    return bad("goal_decel must be in (0, max_linear_accel]");
  if (!nonneg(min_progress)) return bad("min_progress must be >= 0");
  if (!pos(grid_resolution)) return bad("grid_resolution must be > 0");
  const double reach = std::max(limits.max_linear * sim_time, clearance_length) + robot_radius +
                       safety_margin + comfort_margin;
  if (2.0 * reach / grid_resolution > 2000) return bad("local grid would exceed 2000 cells a side");
  if (!pos(goal_tolerance)) return bad("goal_tolerance must be > 0");
  if (!pos(yaw_tolerance)) return bad("yaw_tolerance must be > 0");
  if (!(std::isfinite(goal_turn_min_angle) && goal_turn_min_angle >= 0 &&
        goal_turn_min_angle <= M_PI))
    return bad("goal_turn_min_angle must be in [0, pi]");
  return OkStatus();
}

void DwaPlanner::Field::Build(const Eigen::Vector2d& centre, double half_size, double res) {
  resolution = res;
  n = static_cast<int>(std::ceil(2.0 * half_size / res));
  origin = centre - Eigen::Vector2d::Constant(0.5 * n * res);
  const size_t cells = static_cast<size_t>(n) * n;
  buckets.Build(scratch, origin, res, n);

  dist.assign(cells, std::numeric_limits<float>::infinity());
  if (buckets.empty()) return;
  cv::Mat free_mask(n, n, CV_8U, cv::Scalar(1));
  for (size_t c = 0; c < cells; ++c)
    if (buckets.Occupied(c)) free_mask.data[c] = 0;
  cv::Mat d;
  cv::distanceTransform(free_mask, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  for (int row = 0; row < n; ++row) {
    const float* src = d.ptr<float>(row);
    for (int col = 0; col < n; ++col)
      dist[static_cast<size_t>(row) * n + col] = static_cast<float>(src[col] * res);
  }
}

double DwaPlanner::Field::Distance(const Eigen::Vector2d& q, double exact_below) const {
  const double fx = std::floor((q.x() - origin.x()) / resolution);
  const double fy = std::floor((q.y() - origin.y()) / resolution);
  if (!(fx >= 0 && fy >= 0 && fx < n && fy < n)) return kInf;
  const int cx = static_cast<int>(fx), cy = static_cast<int>(fy);
  const double grid = dist[static_cast<size_t>(cy) * n + cx];
  // q and each point lie within half a cell diagonal of their cell centres.
  const double slack = resolution * std::sqrt(2.0);
  if (grid - slack >= exact_below) return grid;
  const int reach = static_cast<int>(std::ceil(exact_below / resolution)) + 1;
  const double best2 = buckets.NearestSquared(q, reach);
  const double best = std::sqrt(best2);
  return best < exact_below ? best : std::max(exact_below, grid);
}

DwaPlanner::DwaPlanner(const DwaOptions& options) : options_(options) {
  assert(options_.Validate());
}

Result<DwaPlanner> DwaPlanner::Create(const DwaOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return DwaPlanner(options);
}

Result<DwaOutput> DwaPlanner::Compute(const DwaInput& in) {
  if (auto s = CheckInput(in); !s) return std::unexpected(s.error());
  const DwaOptions& o = options_;
  const UnicycleLimits& lim = o.limits;
  const Eigen::Vector2d robot(in.pose.x, in.pose.y);
  const Twist2 cur = ClampVelocity(in.velocity, lim);

  // A single-point path is the straight line from the robot to it.
  Polyline path(in.path->size() == 1 ? std::vector<Eigen::Vector2d>{robot, in.path->front()}
                                     : *in.path);
  const Polyline::Projection here = path.Project(robot);
  const Eigen::Vector2d goal = path.back();
  const double to_goal = (goal - robot).norm();

  DwaOutput out;
  out.distance_to_goal = std::max(path.length() - here.s, to_goal);

  // Obstacle field around the robot, large enough for every simulated footprint and clearance.
  const double collide = o.robot_radius + o.safety_margin;
  const double half = std::max(lim.max_linear * o.sim_time, o.clearance_length) + collide +
                      o.comfort_margin + o.grid_resolution;
  field_.scratch.clear();
  if (in.scan) AppendScanPoints(*in.scan, in.pose, &field_.scratch);
  for (const auto& p : in.obstacles)
    if (p.allFinite()) field_.scratch.push_back(p);
  field_.Build(robot, half, o.grid_resolution);
  out.clearance = field_.Distance(robot, half - o.grid_resolution);

  const Cycle cy = MakeCycle(o, in.pose, cur, path, here.s, out.distance_to_goal, out.clearance);
  if (const auto turn = TurnInPlace(cy, in.goal_theta, goal, to_goal)) {
    out.command = StepVelocity(cur, Twist2{0.0, turn->w}, o.control_period, lim);
    out.rotating = turn->w != 0.0;
    out.state = turn->goal_reached ? DwaOutput::State::kGoalReached : DwaOutput::State::kTracking;
    out.trajectory = PredictedTrajectory(cy, Twist2{0.0, turn->w});
    out.candidates = out.admissible = 1;
    return out;
  }

  std::vector<double> lin, ang;
  WindowSamples(cy, &lin, &ang);
  auto distance = [this](const Eigen::Vector2d& q, double exact_below) {
    return field_.Distance(q, exact_below);
  };
  double best_score = -kInf;
  int best_tier = -1;
  Twist2 best_target;
  for (double v : lin)
    for (double w : ang) {
      const Twist2 target{v, w};
      ++out.candidates;
      const auto c = ScoreCandidate(cy, target, distance, &out.admissible);
      // Within a tier, the best score.
      if (c && (c->tier > best_tier || (c->tier == best_tier && c->score > best_score))) {
        best_tier = c->tier;
        best_score = c->score;
        best_target = target;
      }
    }

  const Twist2 target = best_score == -kInf ? Twist2{} : best_target;
  out.state = best_score == -kInf ? DwaOutput::State::kBlocked : DwaOutput::State::kTracking;
  out.command = StepVelocity(cur, target, o.control_period, lim);
  out.score = best_score == -kInf ? 0.0 : best_score;
  out.trajectory = PredictedTrajectory(cy, target);
  return out;
}

}  // namespace semnav::control
