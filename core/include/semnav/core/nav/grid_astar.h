// Static grid planner (Cosgun & Christensen, section 6.1.2 "Human-aware path planning"): A* on an
// 8-connected grid (the paper's Euclidean heuristic by default, the octile one as an option); cost
// = length_weight * path length + cost_weight * (line integral of a per-cell cost layer), the layer
// later carrying the safety and disturbance costs. Cells are (col, row) indices into a row-major
// grid.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::nav {

// The A* heuristic, times length_weight: both are admissible and consistent lower bounds of the
// cost to the goal (the cost layer is >= 0), so both give a minimal-cost path. The paper names
// the Euclidean one; the octile distance is the exact obstacle-free distance on the 8-connected
// grid, a tighter bound, so the search expands fewer cells (measured: semnav_nav_bench). It is
// not the default: among paths of equal cost it returns others (hugging a wall later, say), and
// the go_to task's recoveries were tuned on the Euclidean search's paths (with octile,
// GoToTask.AbortsWhenTheWayIsBlocked aborts without its back-off).
enum class GridHeuristic {
  kEuclidean,  // straight-line distance
  kOctile,     // max(|dx|, |dy|) + (sqrt 2 - 1) min(|dx|, |dy|) cells
};

struct GridAStarOptions {
  // false: a diagonal move needs both orthogonal neighbours free (Moving AI convention).
  // true: a diagonal move needs at least one of them free (never squeezes between two blocked
  // cells that touch at a corner).
  bool allow_corner_cutting = false;
  double length_weight = 1.0;  // cost per metre of path length; > 0
  double cost_weight = 1.0;    // weight of the per-cell cost layer (cost per metre); >= 0
  GridHeuristic heuristic = GridHeuristic::kEuclidean;
  // Width of the open list's buckets over f, in units of one straight step's length cost
  // (length_weight * resolution); > 0. Speed only: entries pop in exact f order either way.
  double bucket_width = 0.05;
  Status Validate() const;
};

// What the planner searches. blocked: width*height, row-major (index row*width + col), nonzero
// = not traversable. cost: empty (no layer) or width*height finite values >= 0, per metre.
struct TraversabilityGrid {
  int width = 0;            // cells
  int height = 0;           // cells
  double resolution = 1.0;  // m per cell
  std::vector<std::uint8_t> blocked;
  std::vector<double> cost;

  bool InBounds(const Eigen::Vector2i& c) const {
    return c.x() >= 0 && c.y() >= 0 && c.x() < width && c.y() < height;
  }
  size_t Index(const Eigen::Vector2i& c) const {
    return static_cast<size_t>(c.y()) * static_cast<size_t>(width) + static_cast<size_t>(c.x());
  }
  bool Blocked(const Eigen::Vector2i& c) const { return blocked[Index(c)] != 0; }
};

struct GridPath {
  std::vector<Eigen::Vector2i> cells;  // start ... goal, consecutive cells 8-adjacent
  double cost = 0.0;                   // objective value of the path
  double length = 0.0;                 // m (cells * resolution)
  int expansions = 0;                  // nodes expanded by the search
};

// Optimal path from start to goal. Errors: kInvalidArgument for invalid options, a malformed
// grid (sizes, resolution, negative/non-finite cost), start or goal out of bounds or blocked;
// kNotFound when the goal is unreachable. With an empty cost layer the path has minimal length.
// Each thread keeps its search state between calls (18 bytes per cell of the largest grid it
// searched: g, parent and the reached cells, plus the allowed moves of the last blocked mask and
// a copy of it), so a call touches only the cells it reaches and compares the blocked mask once
// (the moves are recomputed when it changes).
Result<GridPath> PlanGridPath(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                              const Eigen::Vector2i& goal, const GridAStarOptions& options = {});

struct OccupancyPlanOptions {
  double inflation_radius = 0.0;  // m, >= 0: cells whose centre lies within this distance of an
                                  // occupied/unknown cell's centre are blocked too
  GridAStarOptions astar;
  Status Validate() const;
};

// Traversability of an occupancy grid: occupied (>= 50) and unknown (< 0) cells blocked, then
// inflated by inflation_radius. cost is left empty.
TraversabilityGrid InflateOccupancy(const OccupancyGrid& grid, double inflation_radius);

// Plans between the cells containing two map-frame points (m) on an inflated occupancy grid.
// cost_layer: empty or grid.width*grid.height, as TraversabilityGrid::cost.
Result<GridPath> PlanOnOccupancyGrid(const OccupancyGrid& grid, const Eigen::Vector2d& start,
                                     const Eigen::Vector2d& goal,
                                     const OccupancyPlanOptions& options = {},
                                     const std::vector<double>& cost_layer = {});

}  // namespace semnav::nav
