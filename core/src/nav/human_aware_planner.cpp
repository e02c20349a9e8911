// Human-aware global planner: static A* on the social cost layer + Social Force Model refinement
// (paper section 6.1.2, Fig. 12 and Fig. 13).
#include "semnav/core/nav/human_aware_planner.h"

#include <algorithm>
#include <functional>
#include <queue>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>

namespace semnav::nav {

namespace {

bool FinitePos(double v) { return std::isfinite(v) && v > 0.0; }
bool FiniteNonNeg(double v) { return std::isfinite(v) && v >= 0.0; }

std::string PointStr(const Eigen::Vector2d& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f)", p.x(), p.y());
  return buf;
}

// Cell offsets within radius (m), sorted by distance.
std::vector<Eigen::Vector2i> Disc(double radius, double res) {
  const double r = radius / res;
  const int k = static_cast<int>(std::floor(r + 1e-9));
  std::vector<Eigen::Vector2i> d;
  for (int dy = -k; dy <= k; ++dy)
    for (int dx = -k; dx <= k; ++dx)
      if (dx * dx + dy * dy <= r * r + 1e-9) d.emplace_back(dx, dy);
  std::stable_sort(d.begin(), d.end(),
                   [](const auto& a, const auto& b) { return a.squaredNorm() < b.squaredNorm(); });
  return d;
}

// Nearest free cell to c within the offsets (sorted by distance), if any.
std::optional<Eigen::Vector2i> NearestFree(const TraversabilityGrid& g, const Eigen::Vector2i& c,
                                           const std::vector<Eigen::Vector2i>& offsets) {
  for (const auto& d : offsets) {
    const Eigen::Vector2i q = c + d;
    if (g.InBounds(q) && !g.Blocked(q)) return q;
  }
  return std::nullopt;
}

// First blocked point along the polyline (sampled at half a cell), if any.
std::optional<Eigen::Vector2d> FirstBlocked(const OccupancyGrid& map, const TraversabilityGrid& g,
                                            const std::vector<Eigen::Vector2d>& path) {
  const double step = 0.5 * g.resolution;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d d = path[i + 1] - path[i];
    const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / step)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector2d p = path[i] + (static_cast<double>(k) / n) * d;
      const Eigen::Vector2i c = map.CellOf(p);
      if (!g.InBounds(c) || g.Blocked(c)) return p;
    }
  }
  return std::nullopt;
}

// Where a person is predicted to be after dt seconds (no interactions): towards the goal at the
// person's speed, else constant velocity (or standing).
Eigen::Vector2d PredictPerson(const Human& h, double dt, double speed) {
  if (h.goal) {
    const Eigen::Vector2d d = *h.goal - h.position;
    const double n = d.norm();
    if (n <= speed * dt || n < 1e-9) return *h.goal;
    return h.position + (speed * dt / n) * d;
  }
  return h.position + dt * h.velocity;
}

// Runs [b, e] of path points near a group region, extended by refine_margin of arc length
// (`arc`: the points' cumulative arc length); overlapping runs merged.
std::vector<std::pair<int, int>> RunsNearGroups(const std::vector<Eigen::Vector2d>& sp,
                                                const std::vector<double>& arc,
                                                const std::vector<HumanGroup>& groups,
                                                const HumanAwarePlannerOptions& o) {
  const int n = static_cast<int>(sp.size());
  std::vector<std::pair<int, int>> runs;
  for (int i = 0; i < n; ++i) {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& gr : groups) d = std::min(d, DistanceToPolygon(sp[i], gr.region));
    if (d > o.refine_distance) continue;
    int b = i, e = i;
    while (b > 0 && arc[i] - arc[b - 1] <= o.refine_margin) --b;
    while (e + 1 < n && arc[e + 1] - arc[i] <= o.refine_margin) ++e;
    if (!runs.empty() && b <= runs.back().second)
      runs.back().second = std::max(runs.back().second, e);
    else
      runs.emplace_back(b, e);
  }
  return runs;
}

// The simulated robot of the section sp[b..e]: from sp[b] along the static path's waypoints to
// the rejoin point sp[e].
SfmAgent RobotAgent(const std::vector<Eigen::Vector2d>& sp, const std::vector<double>& arc, int b,
                    int e, const HumanAwarePlannerOptions& o) {
  SfmAgent robot;
  robot.position = sp[b];
  robot.velocity = o.robot_speed * (sp[b + 1] - sp[b]).normalized();
  robot.goal = sp[e];
  robot.desired_speed = o.robot_speed;
  robot.radius = std::max(o.robot_radius, 1e-3);
  robot.is_robot = true;
  robot.goal_tolerance = o.rejoin_tolerance;
  for (double next = arc[b] + o.waypoint_spacing; next < arc[e]; next += o.waypoint_spacing) {
    const int k =
        static_cast<int>(std::lower_bound(arc.begin() + b, arc.begin() + e, next) - arc.begin());
    robot.waypoints.push_back(sp[k]);
  }
  return robot;
}

// Person h as a simulated agent from t0 (when the robot is predicted at the section's start):
// towards its goal, walking on (beyond the horizon) or standing.
SfmAgent PersonAgent(const Human& h, double t0, double horizon, const HumanAwarePlannerOptions& o) {
  SfmAgent a;
  a.radius = o.person_radius;
  const double speed = h.velocity.norm();
  if (h.goal) {
    a.desired_speed = speed > o.standing_speed ? speed : o.sfm.desired_speed;
    a.goal = *h.goal;
    a.position = PredictPerson(h, t0, a.desired_speed);
    a.velocity = h.velocity;
  } else if (speed > o.standing_speed) {
    a.desired_speed = speed;
    a.position = PredictPerson(h, t0, speed);
    a.goal = a.position + (horizon + 1.0) * h.velocity;
    a.velocity = h.velocity;
  } else {
    a.desired_speed = 0.0;
    a.position = a.goal = h.position;
  }
  return a;
}

}  // namespace

Status HumanAwarePlannerOptions::Validate() const {
  if (!FiniteNonNeg(robot_radius))
    return MakeError(ErrorCode::kInvalidArgument, "robot_radius must be finite >= 0");
  if (auto s = astar.Validate(); !s) return s;
  if (auto s = social.Validate(); !s) return s;
  if (auto s = sfm.Validate(); !s) return s;
  if (!FiniteNonNeg(refine_distance) || !FiniteNonNeg(refine_margin) ||
      !FiniteNonNeg(start_snap_radius) || !FiniteNonNeg(goal_snap_radius) ||
      !FiniteNonNeg(standing_speed))
    return MakeError(ErrorCode::kInvalidArgument,
                     "refine_distance, refine_margin, snap radii and standing_speed must be finite "
                     ">= 0");
  if (!FinitePos(robot_speed) || !FinitePos(waypoint_spacing) || !FinitePos(person_radius) ||
      !FinitePos(rejoin_tolerance))
    return MakeError(ErrorCode::kInvalidArgument,
                     "robot_speed, rejoin_tolerance, waypoint_spacing and person_radius must be "
                     "finite > 0");
  if (!std::isfinite(horizon_factor) || horizon_factor < 1.0)
    return MakeError(ErrorCode::kInvalidArgument, "horizon_factor must be finite >= 1");
  if (!FiniteNonNeg(clearance_weight) || !FinitePos(clearance_distance))
    return MakeError(ErrorCode::kInvalidArgument,
                     "clearance_weight must be finite >= 0 and clearance_distance finite > 0");
  return OkStatus();
}

std::vector<double> DistanceToOccupied(const OccupancyGrid& map) {
  // Multi-source Dijkstra over 8-neighbours carrying each cell's nearest occupied cell: exact to
  // within a fraction of a cell for the distances that matter here (< 1 m).
  const int w = map.width, h = map.height;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(static_cast<size_t>(w) * h, inf);
  std::vector<Eigen::Vector2i> nearest(dist.size(), Eigen::Vector2i(-1, -1));
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (map.At(c, r) >= 50 || map.At(c, r) < 0) {
        const int i = r * w + c;
        dist[i] = 0.0;
        nearest[i] = {c, r};
        open.push({0.0, i});
      }
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > dist[i]) continue;
    const int c = i % w, r = i / w;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if ((dr == 0 && dc == 0) || !map.InBounds(c + dc, r + dr)) continue;
        const int j = (r + dr) * w + (c + dc);
        const double nd = (Eigen::Vector2i(c + dc, r + dr) - nearest[i]).cast<double>().norm();
        if (nd < dist[j]) {
          dist[j] = nd;
          nearest[j] = nearest[i];
          open.push({nd, j});
        }
      }
  }
  for (double& d : dist) d *= map.resolution;
  return dist;
}

double PathLength(const std::vector<Eigen::Vector2d>& path) {
  double len = 0.0;
  for (size_t i = 1; i < path.size(); ++i) len += (path[i] - path[i - 1]).norm();
  return len;
}

HumanAwarePlanner::HumanAwarePlanner(std::shared_ptr<const OccupancyGrid> map,
                                     TraversabilityGrid grid,
                                     const HumanAwarePlannerOptions& options)
    : map_(std::move(map)), grid_(std::move(grid)), options_(options) {
  inflation_disc_ = Disc(options_.robot_radius, map_->resolution);
  if (options_.clearance_weight > 0) {
    clearance_cost_ = DistanceToOccupied(*map_);
    for (double& d : clearance_cost_) {
      const double gap = d - options_.robot_radius;
      d = gap >= options_.clearance_distance
              ? 0.0
              : options_.clearance_weight * (1.0 - std::max(0.0, gap) / options_.clearance_distance);
    }
  }
}

Result<HumanAwarePlanner> HumanAwarePlanner::Create(std::shared_ptr<const OccupancyGrid> map,
                                                    const HumanAwarePlannerOptions& options) {
  if (!map) return MakeError(ErrorCode::kInvalidArgument, "map is null");
  if (map->width <= 0 || map->height <= 0 ||
      map->cells.size() != static_cast<size_t>(map->width) * static_cast<size_t>(map->height))
    return MakeError(ErrorCode::kInvalidArgument, "occupancy grid size mismatch");
  if (!FinitePos(map->resolution) || !map->origin.allFinite())
    return MakeError(ErrorCode::kInvalidArgument,
                     "occupancy grid resolution must be > 0 and its origin finite");
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  TraversabilityGrid grid = InflateOccupancy(*map, options.robot_radius);
  return HumanAwarePlanner(std::move(map), std::move(grid), options);
}

Result<HumanAwarePlan> HumanAwarePlanner::Plan(
    const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const std::vector<Human>& people,
    const std::vector<Eigen::Vector2d>& extra_obstacles) const {
  if (!start.allFinite() || !goal.allFinite())
    return MakeError(ErrorCode::kInvalidArgument, "start and goal must be finite");
  for (const auto& h : people)
    if (!h.position.allFinite() || !h.velocity.allFinite() || !std::isfinite(h.orientation) ||
        (h.goal && !h.goal->allFinite()))
      return MakeError(ErrorCode::kInvalidArgument,
                       "person " + std::to_string(h.id) + " has a non-finite state");
  for (const auto& p : extra_obstacles)
    if (!p.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "non-finite extra obstacle");
  const OccupancyGrid& map = *map_;
  const Eigen::Vector2i sc = map.CellOf(start), gc = map.CellOf(goal);
  if (!grid_.InBounds(sc))
    return MakeError(ErrorCode::kInvalidArgument,
                     "start " + PointStr(start) + " is outside the map");
  if (!grid_.InBounds(gc))
    return MakeError(ErrorCode::kInvalidArgument, "goal " + PointStr(goal) + " is outside the map");

  TraversabilityGrid t;
  t.width = grid_.width;
  t.height = grid_.height;
  t.resolution = grid_.resolution;
  t.blocked = grid_.blocked;
  for (const auto& p : extra_obstacles) {
    const Eigen::Vector2i c = map.CellOf(p);
    for (const auto& d : inflation_disc_)
      if (t.InBounds(c + d)) t.blocked[t.Index(c + d)] = 1;
  }

  HumanAwarePlan plan;
  Eigen::Vector2i s = sc, g = gc;
  if (t.Blocked(sc)) {
    auto f = NearestFree(t, sc, Disc(options_.start_snap_radius, map.resolution));
    if (!f)
      return MakeError(ErrorCode::kNotFound,
                       "start " + PointStr(start) + " is blocked (no free cell within " +
                           std::to_string(options_.start_snap_radius) + " m)");
    s = *f;
    plan.start_snapped = true;
  }
  if (t.Blocked(gc)) {
    auto f = NearestFree(t, gc, Disc(options_.goal_snap_radius, map.resolution));
    if (!f)
      return MakeError(ErrorCode::kNotFound, "goal " + PointStr(goal) +
                                                 " is blocked (no free cell within " +
                                                 std::to_string(options_.goal_snap_radius) + " m)");
    g = *f;
    plan.goal_snapped = true;
  }
  t.cost = SocialCostLayer(map, people, options_.social);
  if (!clearance_cost_.empty())
    for (size_t i = 0; i < t.cost.size(); ++i) t.cost[i] += clearance_cost_[i];
  auto path = PlanGridPath(t, s, g, options_.astar);
  if (!path) {
    if (path.error().code == ErrorCode::kNotFound)
      return MakeError(ErrorCode::kNotFound,
                       "goal " + PointStr(goal) + " is unreachable from start " + PointStr(start));
    return std::unexpected(path.error());
  }
  plan.cost = path->cost;
  plan.expansions = path->expansions;
  plan.static_path.push_back(start);
  for (size_t i = 0; i < path->cells.size(); ++i) {
    if (i == 0 && !plan.start_snapped) continue;
    if (i + 1 == path->cells.size() && !plan.goal_snapped) continue;
    plan.static_path.push_back(map.CellCenter(path->cells[i].x(), path->cells[i].y()));
  }
  plan.static_path.push_back(goal);
  plan.groups = FindGroups(people, options_.social);
  plan.dynamic_path = plan.static_path;
  if (options_.refine && !plan.groups.empty()) Refine(people, extra_obstacles, t, plan);
  plan.static_length = PathLength(plan.static_path);
  plan.length = PathLength(plan.dynamic_path);
  return plan;
}

void HumanAwarePlanner::Refine(const std::vector<Human>& people,
                               const std::vector<Eigen::Vector2d>& extra_obstacles,
                               const TraversabilityGrid& grid, HumanAwarePlan& plan) const {
  const auto& sp = plan.static_path;
  const int n = static_cast<int>(sp.size());
  std::vector<double> arc(n, 0.0);
  for (int i = 1; i < n; ++i) arc[i] = arc[i - 1] + (sp[i] - sp[i - 1]).norm();
  const SfmObstacles obstacles{map_.get(), extra_obstacles};
  std::vector<Eigen::Vector2d> out;
  int copied = 0;  // static points [0, copied) are in out
  for (auto [b, e] : RunsNearGroups(sp, arc, plan.groups, options_)) {
    if (e <= b) continue;
    RefinedSection sec{b, e, false, ""};
    const double t0 = arc[b] / options_.robot_speed;  // when the robot is predicted at sp[b]
    const double len = arc[e] - arc[b];
    const double horizon = options_.horizon_factor * len / options_.robot_speed + 5.0;
    std::vector<SfmAgent> agents{RobotAgent(sp, arc, b, e, options_)};
    for (const auto& h : people) agents.push_back(PersonAgent(h, t0, horizon, options_));
    auto sim = SimulateSocialForces(agents, obstacles, horizon, options_.sfm);
    plan.refined = true;
    if (!sim) {
      sec.note = "simulation failed: " + sim.error().message + "; static section kept";
    } else if (!(*sim)[0].reached_goal) {
      char buf[128];
      std::snprintf(buf, sizeof buf,
                    "simulated robot did not reach the rejoin point within %.1f s; static section "
                    "kept",
                    horizon);
      sec.note = buf;
    } else {
      const SfmTrajectory& tr = (*sim)[0];
      std::vector<Eigen::Vector2d> rep{sp[b]};
      for (size_t k = 1; k < tr.positions.size() && tr.times[k] <= tr.reach_time; ++k)
        if ((tr.positions[k] - rep.back()).norm() >= map_->resolution)
          rep.push_back(tr.positions[k]);
      rep.push_back(sp[e]);
      if (auto bad = FirstBlocked(*map_, grid, rep)) {
        sec.note = "simulated robot path enters the inflated obstacles at " + PointStr(*bad) +
                   "; static section kept";
      } else {
        out.insert(out.end(), sp.begin() + copied, sp.begin() + b);
        out.insert(out.end(), rep.begin(), rep.end() - 1);  // sp[e] is copied next
        copied = e;
        sec.replaced = true;
      }
    }
    plan.sections.push_back(sec);
  }
  out.insert(out.end(), sp.begin() + copied, sp.end());
  plan.dynamic_path = std::move(out);
}

}  // namespace semnav::nav
