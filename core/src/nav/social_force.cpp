// Social Force Model (Helbing & Molnar 1995) for the dynamic path refinement of paper section
// 6.1.2.
#include "semnav/core/nav/social_force.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace semnav::nav {

namespace {

bool FinitePos(double v) { return std::isfinite(v) && v > 0.0; }
bool FiniteNonNeg(double v) { return std::isfinite(v) && v >= 0.0; }

// Semi-minor axis b of the elliptical equipotential and its gradient w.r.t. r_ab.
// Returns false when degenerate (a on b's near-future path, or coincident).
bool EllipseB(const Eigen::Vector2d& r, const Eigen::Vector2d& v_b, double step_time, double& b,
              Eigen::Vector2d* grad) {
  const double speed = v_b.norm();
  const double s = speed * step_time;
  const Eigen::Vector2d y = speed > 0.0 ? Eigen::Vector2d(r - s * v_b / speed) : r;
  const double nr = r.norm(), ny = y.norm();
  const double sum = nr + ny;
  const double twob2 = sum * sum - s * s;
  if (nr < 1e-12 || ny < 1e-12 || twob2 <= 1e-24) {
    b = 0.0;
    return false;
  }
  b = 0.5 * std::sqrt(twob2);
  if (grad) *grad = sum * (r / nr + y / ny) / (4.0 * b);
  return true;
}

}  // namespace

Status SocialForceOptions::Validate() const {
  if (!FinitePos(relaxation_time) || !FinitePos(desired_speed) || !FinitePos(time_step))
    return MakeError(ErrorCode::kInvalidArgument,
                     "relaxation_time, desired_speed and time_step must be finite > 0");
  if (!std::isfinite(max_speed_factor) || max_speed_factor < 1.0)
    return MakeError(ErrorCode::kInvalidArgument, "max_speed_factor must be finite >= 1");
  if (!FiniteNonNeg(interaction_strength) || !FinitePos(interaction_range) ||
      !FiniteNonNeg(step_time))
    return MakeError(ErrorCode::kInvalidArgument,
                     "interaction_strength, step_time must be finite >= 0, interaction_range > 0");
  if (!FiniteNonNeg(obstacle_strength) || !FinitePos(obstacle_range))
    return MakeError(ErrorCode::kInvalidArgument,
                     "obstacle_strength must be finite >= 0, obstacle_range > 0");
  if (!std::isfinite(view_angle) || view_angle < 0.0 || view_angle > 3.14159265358979323846)
    return MakeError(ErrorCode::kInvalidArgument, "view_angle must be in [0, pi]");
  if (!std::isfinite(out_of_view_weight) || out_of_view_weight < 0.0 || out_of_view_weight > 1.0)
    return MakeError(ErrorCode::kInvalidArgument, "out_of_view_weight must be in [0, 1]");
  if (!FinitePos(interaction_cutoff) || !FinitePos(obstacle_cutoff) || !FinitePos(goal_tolerance) ||
      !FinitePos(waypoint_tolerance))
    return MakeError(ErrorCode::kInvalidArgument,
                     "interaction_cutoff, obstacle_cutoff, goal_tolerance and waypoint_tolerance "
                     "must be finite > 0");
  return OkStatus();
}

double InteractionPotential(const Eigen::Vector2d& r_ab, const Eigen::Vector2d& v_b,
                            double radius_sum, const SocialForceOptions& o) {
  double b;
  EllipseB(r_ab, v_b, o.step_time, b, nullptr);
  return o.interaction_strength * std::exp(-(b - radius_sum) / o.interaction_range);
}

Eigen::Vector2d InteractionForce(const Eigen::Vector2d& r_ab, const Eigen::Vector2d& v_b,
                                 double radius_sum, const SocialForceOptions& o) {
  double b;
  Eigen::Vector2d grad;
  if (!EllipseB(r_ab, v_b, o.step_time, b, &grad)) {
    // a lies on b's path within s (b = 0, gradient undefined): push straight away from b.
    const double n = r_ab.norm();
    if (n < 1e-12) return Eigen::Vector2d::Zero();
    grad = r_ab / n;
  }
  const double v = o.interaction_strength * std::exp(-(b - radius_sum) / o.interaction_range);
  return (v / o.interaction_range) * grad;  // -dV/dr = (V / sigma) db/dr
}

double ObstaclePotential(const Eigen::Vector2d& x, const Eigen::Vector2d& q, double obstacle_radius,
                         const SocialForceOptions& o) {
  const double d = (x - q).norm() - obstacle_radius;
  return o.obstacle_strength * std::exp(-d / o.obstacle_range);
}

Eigen::Vector2d ObstacleForce(const Eigen::Vector2d& x, const Eigen::Vector2d& q,
                              double obstacle_radius, const SocialForceOptions& o) {
  const Eigen::Vector2d d = x - q;
  const double n = d.norm();
  if (n < 1e-12) return Eigen::Vector2d::Zero();
  return (ObstaclePotential(x, q, obstacle_radius, o) / o.obstacle_range) * (d / n);
}

namespace {

// Nearest obstacle of each "border" around an agent: the nearest obstacle (grid cell or point),
// then the nearest ones whose direction differs by more than 80 degrees from every accepted one
// (HM95 take the nearest point of each border B; a grid has no borders, so a wall is the set of
// obstacles seen in about the same direction). The grid cells are visited in the order of the
// offsets (by squared norm), found through per-row lists of obstacle columns rather than by
// testing every offset.
class ObstacleQuery {
 public:
  ObstacleQuery(const SfmObstacles& obs, const SocialForceOptions& o) : obs_(obs), o_(o) {
    if (obs_.grid && obs_.grid->resolution > 0.0 && obs_.grid->width > 0 &&
        obs_.grid->cells.size() ==
            static_cast<size_t>(obs_.grid->width) * static_cast<size_t>(obs_.grid->height)) {
      const double res = obs_.grid->resolution;
      const double reach = o.obstacle_cutoff + res;
      const int k = static_cast<int>(std::ceil(reach / res));
      for (int dy = -k; dy <= k; ++dy)
        for (int dx = -k; dx <= k; ++dx)
          if ((dx * dx + dy * dy) * res * res <= reach * reach) offsets_.emplace_back(dx, dy);
      std::sort(offsets_.begin(), offsets_.end(),
                [](const auto& a, const auto& b) { return a.squaredNorm() < b.squaredNorm(); });
      k_ = k;
      rank_.assign(static_cast<size_t>(2 * k + 1) * (2 * k + 1), -1);
      for (size_t i = 0; i < offsets_.size(); ++i)
        rank_[RankSlot(offsets_[i].x(), offsets_[i].y())] = static_cast<int>(i);
      rows_.resize(obs_.grid->height);
      row_ready_.assign(obs_.grid->height, 0);
      grid_ok_ = true;
    }
  }

  Eigen::Vector2d Force(const Eigen::Vector2d& x) const {
    const double res = grid_ok_ ? obs_.grid->resolution : 0.0;
    const double reach = o_.obstacle_cutoff;
    // Candidate points, sorted by distance: extra points within reach.
    std::vector<std::pair<double, Eigen::Vector2d>> pts;
    for (const auto& q : obs_.points) {
      const double d = (q - x).norm();
      if (d <= reach) pts.emplace_back(d, q);
    }
    std::sort(pts.begin(), pts.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    Eigen::Vector2d accepted[8];
    double accepted_r[8];
    int n_acc = 0;
    auto consider = [&](const Eigen::Vector2d& q, double d, double q_radius) {
      if (n_acc >= 8 || d - q_radius > reach || d < 1e-12) return;
      const Eigen::Vector2d u = (q - x) / d;
      for (int i = 0; i < n_acc; ++i)
        if (u.dot((accepted[i] - x).normalized()) > std::cos(80.0 * 3.14159265358979 / 180.0))
          return;
      accepted[n_acc] = q;
      accepted_r[n_acc++] = q_radius;
    };
    size_t pi = 0;
    if (grid_ok_) {
      const OccupancyGrid& g = *obs_.grid;
      const Eigen::Vector2i c = g.CellOf(x);
      // The obstacle cells among the offsets, in the offsets' order: from each row's sorted
      // obstacle columns within reach, ordered by their offset's rank.
      ranks_.clear();
      for (int dy = -k_; dy <= k_; ++dy) {
        const int row = c.y() + dy;
        if (row < 0 || row >= g.height) continue;
        const std::vector<int>& cols = ObstacleColumns(row);
        for (auto it = std::lower_bound(cols.begin(), cols.end(), c.x() - k_);
             it != cols.end() && *it <= c.x() + k_; ++it) {
          const int r = rank_[RankSlot(*it - c.x(), dy)];
          if (r >= 0) ranks_.push_back(r);
        }
      }
      std::sort(ranks_.begin(), ranks_.end());
      for (const int r : ranks_) {
        const int col = c.x() + offsets_[r].x(), row = c.y() + offsets_[r].y();
        const Eigen::Vector2d q = g.CellCenter(col, row);
        const double d = (q - x).norm();
        while (pi < pts.size() && pts[pi].first <= d) {
          consider(pts[pi].second, pts[pi].first, 0.0);
          ++pi;
        }
        consider(q, d, 0.5 * res);
      }
    }
    for (; pi < pts.size(); ++pi) consider(pts[pi].second, pts[pi].first, 0.0);
    Eigen::Vector2d f = Eigen::Vector2d::Zero();
    for (int i = 0; i < n_acc; ++i) f += ObstacleForce(x, accepted[i], accepted_r[i], o_);
    return f;
  }

 private:
  size_t RankSlot(int dx, int dy) const {
    return static_cast<size_t>(dy + k_) * (2 * k_ + 1) + static_cast<size_t>(dx + k_);
  }
  // Sorted columns of the occupied (>= 50) and unknown (< 0) cells of a row, built on first use.
  const std::vector<int>& ObstacleColumns(int row) const {
    if (!row_ready_[row]) {
      const OccupancyGrid& g = *obs_.grid;
      const std::int8_t* cells = g.cells.data() + static_cast<size_t>(row) * g.width;
      for (int col = 0; col < g.width; ++col)
        if (cells[col] < 0 || cells[col] >= 50) rows_[row].push_back(col);
      row_ready_[row] = 1;
    }
    return rows_[row];
  }

  const SfmObstacles& obs_;
  const SocialForceOptions& o_;
  std::vector<Eigen::Vector2i> offsets_;  // cell offsets within reach, by squared norm
  int k_ = 0;                             // offsets_ span [-k_, k_] in both axes
  std::vector<int> rank_;                 // (2 k_ + 1)^2: index into offsets_, -1 outside
  mutable std::vector<std::vector<int>> rows_;
  mutable std::vector<std::uint8_t> row_ready_;
  mutable std::vector<int> ranks_;  // scratch of Force
  bool grid_ok_ = false;
};

std::vector<Eigen::Vector2d> Forces(const std::vector<SfmAgent>& agents,
                                    const std::vector<Eigen::Vector2d>& targets,
                                    const std::vector<double>& desired, const ObstacleQuery& query,
                                    const SocialForceOptions& o) {
  const size_t n = agents.size();
  std::vector<Eigen::Vector2d> acc(n, Eigen::Vector2d::Zero());
  const double cos_view = std::cos(o.view_angle);
  for (size_t a = 0; a < n; ++a) {
    const SfmAgent& A = agents[a];
    Eigen::Vector2d e = targets[a] - A.position;
    const double dist = e.norm();
    e = dist > 1e-9 ? Eigen::Vector2d(e / dist) : Eigen::Vector2d::Zero();
    acc[a] = (desired[a] * e - A.velocity) / o.relaxation_time;
    for (size_t b = 0; b < n; ++b) {
      if (b == a) continue;
      const SfmAgent& B = agents[b];
      const Eigen::Vector2d r = A.position - B.position;
      const double radius_sum = A.radius + B.radius;
      if (r.norm() - radius_sum - B.velocity.norm() * o.step_time > o.interaction_cutoff) continue;
      const Eigen::Vector2d f = InteractionForce(r, B.velocity, radius_sum, o);
      double w = 1.0;
      // In view when b lies within view_angle of the desired direction (e . -f >= |f| cos phi).
      if (!A.is_robot && e.squaredNorm() > 0.0 && -e.dot(f) < f.norm() * cos_view)
        w = o.out_of_view_weight;
      acc[a] += w * f;
    }
    acc[a] += query.Force(A.position);
  }
  return acc;
}

}  // namespace

std::vector<Eigen::Vector2d> SocialForces(const std::vector<SfmAgent>& agents,
                                          const std::vector<Eigen::Vector2d>& targets,
                                          const SfmObstacles& obstacles,
                                          const SocialForceOptions& o) {
  const ObstacleQuery query(obstacles, o);
  std::vector<double> desired;
  for (const auto& a : agents) desired.push_back(a.desired_speed);
  return Forces(agents, targets, desired, query, o);
}

Result<std::vector<SfmTrajectory>> SimulateSocialForces(const std::vector<SfmAgent>& agents,
                                                        const SfmObstacles& obstacles,
                                                        double horizon,
                                                        const SocialForceOptions& o) {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  if (!FiniteNonNeg(horizon))
    return MakeError(ErrorCode::kInvalidArgument, "horizon must be finite >= 0");
  for (const auto& a : agents) {
    bool ok = a.position.allFinite() && a.velocity.allFinite() && a.goal.allFinite() &&
              FinitePos(a.radius) && FiniteNonNeg(a.desired_speed) &&
              std::isfinite(a.goal_tolerance);
    for (const auto& w : a.waypoints) ok = ok && w.allFinite();
    if (!ok)
      return MakeError(ErrorCode::kInvalidArgument,
                       "agent state must be finite with radius > 0 and desired_speed >= 0");
  }
  for (const auto& p : obstacles.points)
    if (!p.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "non-finite obstacle point");

  const size_t n = agents.size();
  std::vector<SfmAgent> state = agents;
  std::vector<size_t> next_wp(n, 0);
  std::vector<bool> arrived(n, false);
  std::vector<double> desired(n), vmax(n);
  for (size_t i = 0; i < n; ++i) {
    desired[i] = agents[i].desired_speed;
    // Standing agents (v0 = 0) may still be pushed up to the pedestrian maximum.
    vmax[i] = o.max_speed_factor *
              (agents[i].desired_speed > 0.0 ? agents[i].desired_speed : o.desired_speed);
  }
  std::vector<SfmTrajectory> out(n);
  auto record = [&](double t) {
    for (size_t i = 0; i < n; ++i) {
      out[i].positions.push_back(state[i].position);
      out[i].times.push_back(t);
    }
  };
  const ObstacleQuery query(obstacles, o);
  std::vector<Eigen::Vector2d> targets(n);
  const int steps = static_cast<int>(std::ceil(horizon / o.time_step - 1e-9));
  record(0.0);
  for (int k = 0; k <= steps; ++k) {
    const double t = k * o.time_step;
    for (size_t i = 0; i < n; ++i) {
      SfmAgent& a = state[i];
      const double tol = a.goal_tolerance >= 0.0 ? a.goal_tolerance : o.goal_tolerance;
      if (!arrived[i] && (a.position - a.goal).norm() <= tol) {
        arrived[i] = true;
        desired[i] = 0.0;
        out[i].reached_goal = true;
        out[i].reach_time = t;
      }
      while (next_wp[i] < a.waypoints.size() &&
             (a.position - a.waypoints[next_wp[i]]).norm() <= o.waypoint_tolerance)
        ++next_wp[i];
      targets[i] = next_wp[i] < a.waypoints.size() ? a.waypoints[next_wp[i]] : a.goal;
    }
    if (k == steps) break;
    const std::vector<Eigen::Vector2d> acc = Forces(state, targets, desired, query, o);
    for (size_t i = 0; i < n; ++i) {
      SfmAgent& a = state[i];
      a.velocity += o.time_step * acc[i];
      const double speed = a.velocity.norm();
      if (speed > vmax[i]) a.velocity *= vmax[i] / speed;
      a.position += o.time_step * a.velocity;
    }
    record(t + o.time_step);
  }
  return out;
}

}  // namespace semnav::nav
