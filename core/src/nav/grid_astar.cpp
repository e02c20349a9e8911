#include "semnav/core/nav/grid_astar.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <queue>
#include <string>
#include <vector>

namespace semnav::nav {

Status GridAStarOptions::Validate() const {
  if (!std::isfinite(length_weight) || length_weight <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "length_weight must be finite and > 0");
  if (!std::isfinite(cost_weight) || cost_weight < 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "cost_weight must be finite and >= 0");
  return OkStatus();
}

Status OccupancyPlanOptions::Validate() const {
  if (!std::isfinite(inflation_radius) || inflation_radius < 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "inflation_radius must be finite and >= 0");
  return astar.Validate();
}

namespace {

std::string CellStr(const Eigen::Vector2i& c) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "(%d, %d)", c.x(), c.y());
  return buf;
}

Status ValidateGrid(const TraversabilityGrid& g) {
  if (g.width <= 0 || g.height <= 0)
    return MakeError(ErrorCode::kInvalidArgument, "grid must have positive width and height");
  if (!std::isfinite(g.resolution) || g.resolution <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "grid resolution must be finite and > 0");
  const size_t n = static_cast<size_t>(g.width) * static_cast<size_t>(g.height);
  if (g.blocked.size() != n)
    return MakeError(ErrorCode::kInvalidArgument, "blocked mask size != width*height");
  if (!g.cost.empty()) {
    if (g.cost.size() != n)
      return MakeError(ErrorCode::kInvalidArgument, "cost layer size != width*height");
    for (double c : g.cost)
      if (!std::isfinite(c) || c < 0.0)
        return MakeError(ErrorCode::kInvalidArgument, "cost layer values must be finite and >= 0");
  }
  return OkStatus();
}

struct QueueEntry {
  double f;
  double g;
  std::int32_t index;
  // Min-heap on f; ties broken towards larger g (deeper nodes, fewer expansions).
  bool operator>(const QueueEntry& o) const { return f > o.f || (f == o.f && g < o.g); }
};

Status CheckEndpoints(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                      const Eigen::Vector2i& goal) {
  if (!grid.InBounds(start))
    return MakeError(ErrorCode::kInvalidArgument, "start " + CellStr(start) + " out of bounds");
  if (!grid.InBounds(goal))
    return MakeError(ErrorCode::kInvalidArgument, "goal " + CellStr(goal) + " out of bounds");
  if (grid.Blocked(start))
    return MakeError(ErrorCode::kInvalidArgument, "start " + CellStr(start) + " is blocked");
  if (grid.Blocked(goal))
    return MakeError(ErrorCode::kInvalidArgument, "goal " + CellStr(goal) + " is blocked");
  return OkStatus();
}

const double kDiag = std::sqrt(2.0);

// The state of an A* search over the grid's cells (row-major indices).
struct SearchTree {
  std::vector<double> g;             // cost from the start; +inf: not reached
  std::vector<std::int32_t> parent;  // -1: none
  std::vector<std::uint8_t> closed;
  int expansions = 0;
};

// A* over the 8-connected grid from start until the goal is expanded (or the open set empties).
SearchTree SearchGrid(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                      const Eigen::Vector2i& goal, const GridAStarOptions& options) {
  const int w = grid.width;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(grid.height);
  const double res = grid.resolution;
  const bool has_cost = !grid.cost.empty() && options.cost_weight > 0.0;
  SearchTree t{std::vector<double>(n, std::numeric_limits<double>::infinity()),
               std::vector<std::int32_t>(n, -1), std::vector<std::uint8_t>(n, 0), 0};
  std::vector<double>& g = t.g;

  auto heuristic = [&](int col, int row) {
    const double dx = col - goal.x(), dy = row - goal.y();
    return options.length_weight * res * std::sqrt(dx * dx + dy * dy);
  };
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};

  std::priority_queue<QueueEntry, std::vector<QueueEntry>, std::greater<>> open;
  const auto si = static_cast<std::int32_t>(grid.Index(start));
  const auto gi = static_cast<std::int32_t>(grid.Index(goal));
  g[si] = 0.0;
  open.push({heuristic(start.x(), start.y()), 0.0, si});
  auto free_at = [&](int col, int row) {
    return col >= 0 && row >= 0 && col < w && row < grid.height &&
           grid.blocked[static_cast<size_t>(row) * w + col] == 0;
  };

  while (!open.empty()) {
    const QueueEntry top = open.top();
    open.pop();
    if (t.closed[top.index]) continue;
    t.closed[top.index] = 1;
    ++t.expansions;
    if (top.index == gi) break;
    const int col = top.index % w, row = top.index / w;
    for (int k = 0; k < 8; ++k) {
      const int nc = col + kDx[k], nr = row + kDy[k];
      if (!free_at(nc, nr)) continue;
      const bool diagonal = k >= 4;
      if (diagonal) {
        const bool a = free_at(col + kDx[k], row), b = free_at(col, row + kDy[k]);
        if (options.allow_corner_cutting ? !(a || b) : !(a && b)) continue;
      }
      const auto ni = static_cast<std::int32_t>(static_cast<size_t>(nr) * w + nc);
      if (t.closed[ni]) continue;
      const double step = (diagonal ? kDiag : 1.0) * res;
      double edge = options.length_weight * step;
      if (has_cost)
        edge += options.cost_weight * step * 0.5 * (grid.cost[top.index] + grid.cost[ni]);
      const double ng = g[top.index] + edge;
      if (ng < g[ni]) {
        g[ni] = ng;
        t.parent[ni] = top.index;
        open.push({ng + heuristic(nc, nr), ng, ni});
      }
    }
  }
  return t;
}

}  // namespace

Result<GridPath> PlanGridPath(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                              const Eigen::Vector2i& goal, const GridAStarOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (auto s = ValidateGrid(grid); !s) return std::unexpected(s.error());
  if (auto s = CheckEndpoints(grid, start, goal); !s) return std::unexpected(s.error());

  const SearchTree tree = SearchGrid(grid, start, goal, options);
  const auto gi = static_cast<std::int32_t>(grid.Index(goal));
  if (!tree.closed[gi])
    return MakeError(ErrorCode::kNotFound,
                     "no path from " + CellStr(start) + " to " + CellStr(goal));

  const int w = grid.width;
  GridPath path;
  path.cost = tree.g[gi];
  path.expansions = tree.expansions;
  for (std::int32_t i = gi; i != -1; i = tree.parent[i]) path.cells.emplace_back(i % w, i / w);
  std::reverse(path.cells.begin(), path.cells.end());
  for (size_t i = 1; i < path.cells.size(); ++i) {
    const Eigen::Vector2i d = path.cells[i] - path.cells[i - 1];
    path.length += (d.x() != 0 && d.y() != 0 ? kDiag : 1.0) * grid.resolution;
  }
  return path;
}

TraversabilityGrid InflateOccupancy(const OccupancyGrid& grid, double inflation_radius) {
  TraversabilityGrid t;
  t.width = grid.width;
  t.height = grid.height;
  t.resolution = grid.resolution;
  const size_t n = static_cast<size_t>(grid.width) * static_cast<size_t>(grid.height);
  t.blocked.assign(n, 0);
  if (grid.cells.size() != n) return t;  // PlanOnOccupancyGrid reports the mismatch
  const double r_cells = grid.resolution > 0.0 ? inflation_radius / grid.resolution : 0.0;
  const int reach = static_cast<int>(std::floor(r_cells + 1e-9));
  std::vector<Eigen::Vector2i> disc;
  for (int dy = -reach; dy <= reach; ++dy)
    for (int dx = -reach; dx <= reach; ++dx)
      if (dx * dx + dy * dy <= r_cells * r_cells + 1e-9) disc.emplace_back(dx, dy);
  for (int row = 0; row < grid.height; ++row)
    for (int col = 0; col < grid.width; ++col) {
      const std::int8_t v = grid.At(col, row);
      if (v >= 0 && v < 50) continue;
      for (const auto& d : disc) {
        const int c = col + d.x(), r = row + d.y();
        if (grid.InBounds(c, r)) t.blocked[static_cast<size_t>(r) * grid.width + c] = 1;
      }
    }
  return t;
}

Result<GridPath> PlanOnOccupancyGrid(const OccupancyGrid& grid, const Eigen::Vector2d& start,
                                     const Eigen::Vector2d& goal,
                                     const OccupancyPlanOptions& options,
                                     const std::vector<double>& cost_layer) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (grid.width <= 0 || grid.height <= 0 ||
      grid.cells.size() != static_cast<size_t>(grid.width) * static_cast<size_t>(grid.height))
    return MakeError(ErrorCode::kInvalidArgument, "occupancy grid size mismatch");
  if (!std::isfinite(grid.resolution) || grid.resolution <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "occupancy grid resolution must be > 0");
  TraversabilityGrid t = InflateOccupancy(grid, options.inflation_radius);
  t.cost = cost_layer;
  return PlanGridPath(t, grid.CellOf(start), grid.CellOf(goal), options.astar);
}

}  // namespace semnav::nav
