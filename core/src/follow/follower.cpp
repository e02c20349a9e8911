#include "semnav/core/follow/follower.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "semnav/core/scan_points.h"

namespace semnav::follow {

namespace {

constexpr float kFar = 1e9f;          // clearance of a cell with no obstacle near
constexpr double kNearPenalty = 0.6;  // g factor for a node within the safety margin

// m: how far a cell's grid clearance (distance between the cell centres of the robot and of the
// obstacle point) can be from the exact one -- both points lie within half a cell diagonal of
// their cell centres.
double GridSlack(double cell) { return cell * std::sqrt(2.0); }

bool FinitePose(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// Evenly spaced samples of [lo, hi]; the midpoint when n == 1.
void Samples(double lo, double hi, int n, std::vector<double>* out) {
  out->clear();
  if (n <= 1 || hi - lo < 1e-9) {
    out->push_back(0.5 * (lo + hi));
    return;
  }
  for (int i = 0; i < n; ++i) out->push_back(lo + (hi - lo) * i / (n - 1));
}

Status CheckInput(const FollowInput& in) {
  if (!FinitePose(in.robot_pose) || !std::isfinite(in.robot_velocity.linear) ||
      !std::isfinite(in.robot_velocity.angular) || !std::isfinite(in.stamp))
    return MakeError(ErrorCode::kInvalidArgument, "robot pose, velocity and stamp must be finite");
  if (!in.target.state.allFinite() || !std::isfinite(in.target.stamp))
    return MakeError(ErrorCode::kInvalidArgument, "target track state must be finite");
  return OkStatus();
}

bool Usable(const people::Track& p) { return p.state.allFinite() && std::isfinite(p.stamp); }

// The people at every slice end, as the plan checks them.
struct PeopleForecast {
  // [slice][person], index 0 = now; per slice the target first, then the usable others.
  std::vector<std::vector<Eigen::Vector2d>> people_at;
  // [slice]: the goal's person (the walking velocity when given).
  std::vector<Eigen::Vector2d> target_at;
  // Per person (same order as people_at[k]): how far ahead of its position it comes to a stand
  // when braking as hard as assumed (person_decel for the target, bystander_decel for the
  // others; zero when they may stop dead).
  std::vector<Eigen::Vector2d> stop_ahead;
};

PeopleForecast ForecastPeople(const FollowInput& in, const people::Track& walker,
                              const FollowerOptions& o) {
  const int D = o.depth;
  PeopleForecast f;
  f.people_at.resize(D + 1);
  f.target_at.resize(D + 1);
  auto person_stop = [&](const people::Track& p, double decel) -> Eigen::Vector2d {
    const Eigen::Vector2d v = p.velocity();
    if (!(decel > 0)) return Eigen::Vector2d::Zero();
    return v * (v.norm() / (2.0 * decel));
  };
  f.stop_ahead.push_back(person_stop(in.target, o.person_decel));
  for (const auto& p : in.others)
    if (Usable(p)) f.stop_ahead.push_back(person_stop(p, o.bystander_decel));
  for (int k = 0; k <= D; ++k) {
    const double t = in.stamp + k * o.slice;
    f.target_at[k] = walker.PredictPosition(t - walker.stamp);
    f.people_at[k].push_back(in.target.PredictPosition(t - in.target.stamp));
    for (const auto& p : in.others)
      if (Usable(p)) f.people_at[k].push_back(p.PredictPosition(t - p.stamp));
  }
  return f;
}

// The action samples of a node moving at `vel`: its dynamic window over one slice; stopping (and
// not turning) stays possible when the window contains it.
void ActionSamples(const FollowerOptions& o, const Twist2& vel, bool root, std::vector<double>* lin,
                   std::vector<double>* ang) {
  const double dv = o.limits.max_linear_accel * o.slice;
  const double dw = o.limits.max_angular_accel * o.slice;
  Samples(std::max(o.limits.min_linear, vel.linear - dv),
          std::min(o.limits.max_linear, vel.linear + dv),
          root ? o.root_linear_samples : o.linear_samples, lin);
  Samples(std::max(-o.limits.max_angular, vel.angular - dw),
          std::min(o.limits.max_angular, vel.angular + dw),
          root ? o.root_angular_samples : o.angular_samples, ang);
  auto add_zero = [](std::vector<double>* s) {
    if (s->front() < 0 && s->back() > 0 &&
        std::none_of(s->begin(), s->end(), [](double x) { return std::abs(x) < 1e-9; }))
      s->push_back(0.0);
  };
  add_zero(lin);
  add_zero(ang);
}

// The thresholds of the slice checks (FollowerOptions, squared where compared squared).
struct SliceChecks {
  float hard_r;  // m, the contact radius
  float near_r;  // m, the safety margin's radius (penalized)
  double clear2, stop2, bystander_stop2;
  double inv_2a;     // 1 / (2 max_linear_accel)
  int min_substeps;  // at least one check per 0.1 s
};

SliceChecks MakeSliceChecks(const FollowerOptions& o) {
  const float hard_r = static_cast<float>(o.robot_radius + o.contact_margin);
  const float near_r =
      static_cast<float>(std::max<double>(hard_r, o.robot_radius + o.safety_margin));
  return {hard_r,
          near_r,
          o.person_clearance * o.person_clearance,
          o.stop_clearance * o.stop_clearance,
          o.bystander_stop_clearance * o.bystander_stop_clearance,
          0.5 / o.limits.max_linear_accel,
          std::max(1, static_cast<int>(std::ceil(o.slice / 0.1 - 1e-9)))};
}

// True when the robot at r (from `last`, with the braking point `stop`) at sub-step fraction a
// (from a0) of the slice conflicts with a person, interpolated between `from` and `to`.
bool PersonConflict(const SliceChecks& sc, const Eigen::Vector2d& r, const Pose2& last,
                    const Eigen::Vector2d& stop, double a, double a0,
                    const std::vector<Eigen::Vector2d>& from,
                    const std::vector<Eigen::Vector2d>& to,
                    const std::vector<Eigen::Vector2d>& stop_ahead) {
  for (size_t pi = 0; pi < to.size(); ++pi) {
    const Eigen::Vector2d pk = (1 - a) * from[pi] + a * to[pi];
    const Eigen::Vector2d to_p = pk - r;
    const double d2 = to_p.squaredNorm();
    // Not closing in inside the clearance (whoever moves: the robot yields) ...
    if (d2 < sc.clear2) {
      const Eigen::Vector2d p0 = (1 - a0) * from[pi] + a0 * to[pi];
      if (d2 < (p0 - Eigen::Vector2d(last.x, last.y)).squaredNorm()) return true;
    }
    // ... and always able to brake short of where a person braking here stands.
    const Eigen::Vector2d ps = pk + stop_ahead[pi];
    const double s2 = (ps - stop).squaredNorm();
    if (s2 < (pi == 0 ? sc.stop2 : sc.bystander_stop2) && s2 < (ps - r).squaredNorm()) return true;
  }
  return false;
}

// A node the slice starts from: pose, velocity and the heading's cosine and sine.
struct SliceStart {
  Pose2 pose;
  Twist2 vel;
  double c, s;
};

struct SliceOutcome {
  Pose2 end;
  bool hard = false;        // into the contact radius (or deeper inside it)
  bool near = false;        // within the safety margin somewhere
  bool person_hit = false;  // conflicts with a person (PersonConflict)
};

// Drives `cmd` for one slice from `p`: the velocity ramps from the start's to cmd at the
// acceleration limits (reached within the slice by construction of the samples), with the checks
// at every sub-step. `contact_clearance(x, y)` is PersonFollower::ContactClearanceAt.
template <class ContactClearance>
SliceOutcome SimulateSlice(const FollowerOptions& o, const SliceChecks& sc, const SliceStart& p,
                           const Twist2& cmd, const std::vector<Eigen::Vector2d>& people_from,
                           const std::vector<Eigen::Vector2d>& people_to,
                           const std::vector<Eigen::Vector2d>& stop_ahead,
                           const ContactClearance& contact_clearance) {
  const double v = cmd.linear, w = cmd.angular;
  const double vmax = std::max(std::abs(v), std::abs(p.vel.linear));
  const int n =
      std::max(sc.min_substeps, static_cast<int>(std::ceil(vmax * o.slice / o.check_step)));
  const double dt = o.slice / n;
  const double step_v = o.limits.max_linear_accel * dt;
  const double step_w = o.limits.max_angular_accel * dt;
  SliceOutcome out;
  float clear_prev = contact_clearance(p.pose.x, p.pose.y);
  // Exact arcs per sub-step (mean velocity); the heading is carried as a unit vector and rotated
  // by a series expansion (|angle| <= max_angular * dt is small).
  Pose2& end = out.end;
  end = p.pose;
  double hc = p.c, hs = p.s, th = p.pose.theta;
  Twist2 cur = p.vel;
  for (int j = 1; j <= n && !out.hard && !out.person_hit; ++j) {
    const Twist2 prev = cur;
    const Pose2 last = end;
    cur.linear += std::clamp(v - cur.linear, -step_v, step_v);
    cur.angular += std::clamp(w - cur.angular, -step_w, step_w);
    const double vm = 0.5 * (prev.linear + cur.linear);
    const double wm = 0.5 * (prev.angular + cur.angular);
    const double da = wm * dt, da2 = da * da;
    const double rc = 1 - da2 * (0.5 - da2 / 24), rs = da * (1 - da2 * (1.0 / 6 - da2 / 120));
    const double nc = hc * rc - hs * rs, ns = hs * rc + hc * rs;
    if (std::abs(wm) < 1e-9) {
      end.x += vm * dt * hc;
      end.y += vm * dt * hs;
    } else {
      const double rad = vm / wm;
      end.x += rad * (ns - hs);
      end.y -= rad * (nc - hc);
    }
    hc = nc;
    hs = ns;
    th += da;
    // Contact: into the contact radius, or deeper inside it. A robot that already is inside
    // (the map and the laser disagree by the odometry drift, e.g. in a 0.9 m doorway) may move
    // along or out, rather than find every action a collision there. The clearance is exact
    // near contact (the command gate's rule), so no plan grazes a door post the gate refuses.
    const float c = contact_clearance(end.x, end.y);
    out.hard = c <= sc.hard_r && c < clear_prev - 1e-4f;
    out.near = out.near || c <= sc.near_r;
    clear_prev = c;
    // People, interpolated along the slice.
    const Eigen::Vector2d r(end.x, end.y);
    const Eigen::Vector2d h(hc, hs);
    const Eigen::Vector2d stop =
        r + h * (cur.linear * (o.reaction_time + std::abs(cur.linear) * sc.inv_2a));
    const double a = static_cast<double>(j) / n, a0 = static_cast<double>(j - 1) / n;
    out.person_hit = PersonConflict(sc, r, last, stop, a, a0, people_from, people_to, stop_ahead);
  }
  end.theta = WrapAngle(th);
  return out;
}

}  // namespace

Status FollowerOptions::Validate() const {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (auto s = limits.Validate(); !s) return s;
  if (!pos(slice)) return bad("slice must be > 0");
  if (depth < 1 || depth > 8) return bad("depth must be in 1..8");
  if (root_linear_samples < 1 || root_angular_samples < 1 || linear_samples < 1 ||
      angular_samples < 1)
    return bad("sample counts must be >= 1");
  if (!(std::isfinite(discount) && discount > 0 && discount <= 1))
    return bad("discount must be in (0, 1]");
  if (!nonneg(behind_distance)) return bad("behind_distance must be >= 0");
  if (!std::isfinite(right_offset)) return bad("right_offset must be finite");
  if (!pos(goal_sigma)) return bad("goal_sigma must be > 0");
  if (!(nonneg(side_goal_weight) && side_goal_weight <= 1))
    return bad("side_goal_weight must be in [0, 1]");
  if (!(nonneg(facing_weight) && facing_weight <= 1)) return bad("facing_weight must be in [0, 1]");
  if (!nonneg(standing_speed)) return bad("standing_speed must be >= 0");
  if (!pos(robot_radius)) return bad("robot_radius must be > 0");
  if (!nonneg(safety_margin)) return bad("safety_margin must be >= 0");
  if (!nonneg(contact_margin)) return bad("contact_margin must be >= 0");
  if (!nonneg(person_clearance)) return bad("person_clearance must be >= 0");
  if (!nonneg(stop_clearance)) return bad("stop_clearance must be >= 0");
  if (!nonneg(bystander_stop_clearance)) return bad("bystander_stop_clearance must be >= 0");
  if (!nonneg(reaction_time)) return bad("reaction_time must be >= 0");
  if (!nonneg(person_decel)) return bad("person_decel must be >= 0");
  if (!nonneg(bystander_decel)) return bad("bystander_decel must be >= 0");
  if (!nonneg(person_scan_radius)) return bad("person_scan_radius must be >= 0");
  if (!pos(cell)) return bad("cell must be > 0");
  if (!(pos(window) && window / cell <= 2000)) return bad("window must be > 0 and <= 2000 cells");
  if (!pos(check_step)) return bad("check_step must be > 0");
  return OkStatus();
}

double GoalValue(const FollowerOptions& o, const Pose2& q, const Eigen::Vector2d& p,
                 double person_heading) {
  const Eigen::Vector2d fwd(std::cos(person_heading), std::sin(person_heading));
  const Eigen::Vector2d left(-fwd.y(), fwd.x());
  const Eigen::Vector2d behind = p - o.behind_distance * fwd;
  const Eigen::Vector2d side = behind - o.right_offset * left;
  const Eigen::Vector2d r(q.x, q.y);
  const double k = -0.5 / (o.goal_sigma * o.goal_sigma);
  // max(exp(k d1^2), w exp(k d2^2)) with a single exp.
  const double e1 = k * (r - behind).squaredNorm();
  const double e2 = o.side_goal_weight > 0
                        ? k * (r - side).squaredNorm() + std::log(o.side_goal_weight)
                        : -std::numeric_limits<double>::infinity();
  const double g_pos = std::exp(std::max(e1, e2));
  const Eigen::Vector2d to_p = p - r;
  double facing = 1.0;
  const double n = to_p.norm();
  if (n > 1e-6)
    facing = 0.5 * (1.0 + (to_p.x() * std::cos(q.theta) + to_p.y() * std::sin(q.theta)) / n);
  const double g = g_pos * ((1.0 - o.facing_weight) + o.facing_weight * facing);
  return std::clamp(g, 0.0, 1.0);
}

double PersonHeading(const people::Track& t, double last, double standing_speed) {
  const Eigen::Vector2d v = t.velocity();
  if (v.allFinite() && v.norm() > standing_speed) return std::atan2(v.y(), v.x());
  return last;
}

PersonFollower::PersonFollower(const FollowerOptions& options) : options_(options) {}

Result<PersonFollower> PersonFollower::Create(const FollowerOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return PersonFollower(options);
}

void PersonFollower::BuildObstacles(const FollowInput& in,
                                    const std::vector<Eigen::Vector2d>& people_now) {
  const double res = options_.cell;
  win_n_ = static_cast<int>(std::ceil(options_.window / res));
  win_origin_ = Eigen::Vector2d(in.robot_pose.x, in.robot_pose.y) -
                Eigen::Vector2d::Constant(0.5 * win_n_ * res);
  clearance_.assign(static_cast<size_t>(win_n_) * win_n_, kFar);

  const double hard_r = options_.robot_radius + options_.contact_margin;
  // Stamped out to where the exact contact check takes over (ContactClearanceAt): a cell left
  // unstamped is farther than the contact radius from every obstacle point.
  const double near_r =
      std::max({hard_r + GridSlack(res), options_.robot_radius + options_.safety_margin});
  const int rc = static_cast<int>(std::ceil(near_r / res));
  struct Off {
    int dx, dy;
    float d;
  };
  std::vector<Off> disk;
  for (int dy = -rc; dy <= rc; ++dy)
    for (int dx = -rc; dx <= rc; ++dx) {
      const double d = std::hypot(dx * res, dy * res);
      if (d <= near_r) disk.push_back({dx, dy, static_cast<float>(d)});
    }
  scratch_.clear();
  auto stamp = [&](const Eigen::Vector2d& p) {
    scratch_.push_back(p);
    const int cx = static_cast<int>(std::floor((p.x() - win_origin_.x()) / res));
    const int cy = static_cast<int>(std::floor((p.y() - win_origin_.y()) / res));
    if (cx < -rc || cy < -rc || cx >= win_n_ + rc || cy >= win_n_ + rc) return;
    for (const auto& o : disk) {
      const int x = cx + o.dx, y = cy + o.dy;
      if (x < 0 || y < 0 || x >= win_n_ || y >= win_n_) continue;
      float& c = clearance_[static_cast<size_t>(y) * win_n_ + x];
      c = std::min(c, o.d);
    }
  };

  if (in.scan) {
    std::vector<Eigen::Vector2d> points;
    AppendScanPoints(*in.scan, in.robot_pose, &points);
    const double pr2 = options_.person_scan_radius * options_.person_scan_radius;
    for (const auto& p : points) {
      bool person = false;
      for (const auto& q : people_now) person = person || (p - q).squaredNorm() < pr2;
      if (!person) stamp(p);
    }
  }

  last_map_ignored_ = false;
  if (in.map && in.map->width > 0 && in.map->height > 0 &&
      in.map->cells.size() == static_cast<size_t>(in.map->width) * in.map->height &&
      std::isfinite(in.map->resolution) && in.map->resolution > 0) {
    const OccupancyGrid& g = *in.map;
    const Eigen::Vector2i lo = g.CellOf(win_origin_);
    const Eigen::Vector2i hi = g.CellOf(win_origin_ + Eigen::Vector2d::Constant(win_n_ * res));
    // If the grid says the robot stands inside an obstacle, the pose estimate and the map
    // disagree (drift): the laser alone is trusted this cycle.
    const Eigen::Vector2d robot(in.robot_pose.x, in.robot_pose.y);
    std::vector<Eigen::Vector2d> occupied;
    bool contradicts = false;
    for (int row = std::max(lo.y(), 0); row <= std::min(hi.y(), g.height - 1); ++row)
      for (int col = std::max(lo.x(), 0); col <= std::min(hi.x(), g.width - 1); ++col) {
        if (g.At(col, row) != OccupancyGrid::kOccupied) continue;
        const Eigen::Vector2d c = g.CellCenter(col, row);
        contradicts = contradicts || (c - robot).norm() < options_.robot_radius;
        occupied.push_back(c);
      }
    if (contradicts) {
      last_map_ignored_ = true;
    } else {
      for (const auto& c : occupied) stamp(c);
    }
  }

  // The points by window cell, for the exact distances near contact.
  buckets_.Build(scratch_, win_origin_, res, win_n_);
}

float PersonFollower::ClearanceAt(double x, double y) const {
  const int cx = static_cast<int>(std::floor((x - win_origin_.x()) / options_.cell));
  const int cy = static_cast<int>(std::floor((y - win_origin_.y()) / options_.cell));
  if (cx < 0 || cy < 0 || cx >= win_n_ || cy >= win_n_) return kFar;
  return clearance_[static_cast<size_t>(cy) * win_n_ + cx];
}

float PersonFollower::ContactClearanceAt(double x, double y) const {
  const float grid = ClearanceAt(x, y);
  const double res = options_.cell;
  const double exact_below = options_.robot_radius + options_.contact_margin + GridSlack(res);
  if (grid > exact_below) return grid;
  const int reach = static_cast<int>(std::ceil(exact_below / res)) + 1;
  const double best2 = buckets_.NearestSquared(Eigen::Vector2d(x, y), reach);
  return std::isfinite(best2) ? static_cast<float>(std::sqrt(best2)) : grid;
}

Result<FollowPlan> PersonFollower::Plan(const FollowInput& in) {
  if (auto s = CheckInput(in); !s) return std::unexpected(s.error());
  const FollowerOptions& o = options_;
  // The goal's person: the walking velocity when given (finite), else the tracker's.
  people::Track walker = in.target;
  if (in.target_walk_velocity && in.target_walk_velocity->allFinite())
    walker.state.tail<2>() = *in.target_walk_velocity;
  const double heading = PersonHeading(
      walker, std::isfinite(in.target_heading) ? in.target_heading : 0.0, o.standing_speed);

  const int D = o.depth;
  const PeopleForecast people = ForecastPeople(in, walker, o);
  BuildObstacles(in, people.people_at[0]);

  FollowPlan plan;
  plan.person_heading = heading;
  plan.map_ignored = last_map_ignored_;
  plan.person_prediction = people.target_at;

  nodes_.clear();
  nodes_.push_back({in.robot_pose, ClampVelocity(in.robot_velocity, o.limits), 0.0, -1, -1});
  size_t level_begin = 0, level_end = 1;
  std::vector<double> lin, ang;
  const SliceChecks checks = MakeSliceChecks(o);
  auto contact_clearance = [this](double x, double y) { return ContactClearanceAt(x, y); };
  double weight = 1.0;
  int reached = 0;
  size_t last_begin = 0, last_end = 1;
  for (int k = 1; k <= D; ++k) {
    const bool root = k == 1;
    for (size_t ni = level_begin; ni < level_end; ++ni) {
      const Node parent = nodes_[ni];
      const SliceStart start{parent.pose, parent.vel, std::cos(parent.pose.theta),
                             std::sin(parent.pose.theta)};
      ActionSamples(o, parent.vel, root, &lin, &ang);
      for (double v : lin)
        for (double w : ang) {
          const Twist2 cmd{v, w};
          const SliceOutcome s =
              SimulateSlice(o, checks, start, cmd, people.people_at[k - 1], people.people_at[k],
                            people.stop_ahead, contact_clearance);
          ++plan.nodes;
          if (s.hard || s.person_hit) continue;
          double g = GoalValue(o, s.end, people.target_at[k], heading);
          if (s.near) g *= kNearPenalty;
          const int root_action = root ? static_cast<int>(nodes_.size()) : parent.root_action;
          nodes_.push_back(
              {s.end, cmd, parent.utility + weight * g, static_cast<int>(ni), root_action});
        }
    }
    level_begin = level_end;
    level_end = nodes_.size();
    if (level_begin == level_end) break;
    last_begin = level_begin;
    last_end = level_end;
    reached = k;
    weight *= o.discount;
  }

  if (reached == 0) {
    // Every first action collides: brake as hard as the limits allow.
    plan.blocked = true;
    plan.command = StepVelocity(in.robot_velocity, Twist2{0.0, 0.0}, o.slice, o.limits);
    plan.trajectory = {in.robot_pose};
    return plan;
  }
  // Best path among those reaching the deepest level searched.
  size_t best = last_begin;
  for (size_t i = last_begin; i < last_end; ++i)
    if (nodes_[i].utility > nodes_[best].utility) best = i;
  const double best_u = nodes_[best].utility;
  std::vector<Pose2> rev;
  for (int i = static_cast<int>(best); i >= 0; i = nodes_[i].parent) rev.push_back(nodes_[i].pose);
  plan.trajectory.assign(rev.rbegin(), rev.rend());
  plan.command = nodes_[nodes_[best].root_action].vel;
  plan.utility = best_u;
  return plan;
}

}  // namespace semnav::follow
