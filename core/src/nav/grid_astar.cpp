#include "semnav/core/nav/grid_astar.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace semnav::nav {

Status GridAStarOptions::Validate() const {
  if (!std::isfinite(length_weight) || length_weight <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "length_weight must be finite and > 0");
  if (!std::isfinite(cost_weight) || cost_weight < 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "cost_weight must be finite and >= 0");
  if (!std::isfinite(bucket_width) || bucket_width <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "bucket_width must be finite and > 0");
  if (heuristic != GridHeuristic::kEuclidean && heuristic != GridHeuristic::kOctile)
    return MakeError(ErrorCode::kInvalidArgument, "heuristic must be kEuclidean or kOctile");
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
    // On the bit patterns, an OR over all cells that GCC vectorizes with SSE2: bit 63 of the
    // first term is set iff the exponent is all ones (inf, NaN), of the second iff the sign is
    // set and the magnitude nonzero (negative; -0.0 passes, as 0.0 >= -0.0).
    std::uint64_t bad = 0;
    for (double c : g.cost) {
      const auto b = std::bit_cast<std::uint64_t>(c);
      const std::uint64_t magnitude = b & 0x7FFFFFFFFFFFFFFFull;
      bad |= ((b & 0x7FF0000000000000ull) + 0x0010000000000000ull) |
             (b & (magnitude + 0x7FFFFFFFFFFFFFFFull));
    }
    if (bad >> 63)
      return MakeError(ErrorCode::kInvalidArgument, "cost layer values must be finite and >= 0");
  }
  return OkStatus();
}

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

struct OpenEntry {
  double f;
  double g;
  std::int32_t index;
};

// Pops first: lower f; among equal f the larger g (deeper nodes, fewer expansions); among equal
// f and g the lower cell index (a total order: the same search pops in the same order whatever
// the bucket width).
inline bool PopsBefore(const OpenEntry& a, const OpenEntry& b) {
  if (a.f != b.f) return a.f < b.f;  // nearly always decides (real-valued f)
  if (a.g != b.g) return a.g > b.g;
  return a.index < b.index;
}

// The open list: a bucket queue over f (bucket width `width`, f is non-decreasing in pop order
// with a consistent heuristic) whose current bucket is kept sorted, popped from its back, so
// entries pop in exactly PopsBefore order while a push to a later bucket is an append. Buckets
// are narrow, so a bucket holds a few entries when it becomes current (sorted once, then) and a
// push into the current bucket (an insertion near its back, f rising) is rare. Buckets beyond
// the ring go to an overflow list, moved into the ring when it reaches them.
class OpenList {
 public:
  void Clear(double base, double width) {
    // Buckets below cur_ were emptied by Advance; only (cur_, hi_] can hold entries.
    for (size_t b = cur_ + 1; b <= hi_ && b - cur_ <= kRing; ++b) ring_[b & (kRing - 1)].clear();
    current_.clear();
    overflow_.clear();
    base_ = base;
    inv_width_ = 1.0 / width;
    cur_ = hi_ = 0;
    count_ = 0;
    overflow_min_ = kNone;
  }
  bool Empty() const { return count_ == 0; }
  [[gnu::always_inline]] void Push(const OpenEntry& e) {
    ++count_;
    const size_t b = Bucket(e.f);
    if (b <= cur_) {
      InsertCurrent(e);
    } else if (b - cur_ < kRing) {
      ring_[b & (kRing - 1)].push_back(e);
      hi_ = std::max(hi_, b);
    } else {
      overflow_.push_back(e);
      overflow_min_ = std::min(overflow_min_, b);
    }
  }
  // Precondition: !Empty().
  [[gnu::always_inline]] OpenEntry Pop() {
    if (current_.empty()) Advance();
    --count_;
    const OpenEntry e = current_.back();
    current_.pop_back();
    return e;
  }

 private:
  static constexpr size_t kRing = 4096;  // power of two
  static constexpr size_t kNone = std::numeric_limits<size_t>::max();

  size_t Bucket(double f) const {
    const double b = (f - base_) * inv_width_;
    // Clamped without branches: f below base_ by rounding -> 0; f far beyond any ring (a huge
    // finite cost) -> one overflow bucket, sorted exactly when it is reached.
    return static_cast<size_t>(std::min(std::max(b, 0.0), 1e18));
  }
  [[gnu::noinline]] void InsertCurrent(const OpenEntry& e) {
    // current_ is sorted so that each entry pops before the ones in front of it.
    auto at =
        std::upper_bound(current_.begin(), current_.end(), e,
                         [](const OpenEntry& a, const OpenEntry& b) { return PopsBefore(b, a); });
    current_.insert(at, e);
  }
  // Makes the next non-empty bucket current. Precondition: current_ empty, count_ > 0.
  [[gnu::noinline]] void Advance() {
    for (;;) {
      if (count_ == overflow_.size()) cur_ = overflow_min_ - 1;  // ring empty: skip to overflow
      ++cur_;
      if (overflow_min_ != kNone && overflow_min_ - cur_ < kRing) {
        std::vector<OpenEntry> keep;
        overflow_min_ = kNone;
        for (const OpenEntry& e : overflow_) {
          const size_t b = Bucket(e.f);
          if (b - cur_ < kRing) {
            ring_[b & (kRing - 1)].push_back(e);
            hi_ = std::max(hi_, b);
          } else {
            keep.push_back(e);
            overflow_min_ = std::min(overflow_min_, b);
          }
        }
        overflow_.swap(keep);
      }
      auto& bucket = ring_[cur_ & (kRing - 1)];
      if (bucket.empty()) continue;
      current_.swap(bucket);  // the emptied current_ keeps its capacity for the bucket
      std::sort(current_.begin(), current_.end(),
                [](const OpenEntry& a, const OpenEntry& b) { return PopsBefore(b, a); });
      return;
    }
  }

  std::vector<OpenEntry> ring_[kRing];
  std::vector<OpenEntry> current_;
  std::vector<OpenEntry> overflow_;
  double base_ = 0.0, inv_width_ = 1.0;
  size_t cur_ = 0, hi_ = 0, count_ = 0, overflow_min_ = kNone;
};

// Moves k = 0..7: E, W, S, N (orthogonal), then SE, NE, SW, NW; a diagonal k needs the
// orthogonal moves kSide1[k], kSide2[k] free (or one of them with corner cutting).
constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};

// Bit k set: move k from (col, row) is allowed (target in bounds, free, corner rule met).
// interior: the cell is not on the grid's border.
inline unsigned AllowedMoves(const TraversabilityGrid& grid, int col, int row, std::int32_t index,
                             bool interior, bool corner_cutting) {
  const int w = grid.width;
  const std::uint8_t* b = grid.blocked.data();
  unsigned f = 0;
  if (interior) {
    const std::uint8_t* c = b + index;
    f = (c[1] == 0) | (c[-1] == 0) << 1 | (c[w] == 0) << 2 | (c[-w] == 0) << 3 |
        (c[w + 1] == 0) << 4 | (c[1 - w] == 0) << 5 | (c[w - 1] == 0) << 6 | (c[-w - 1] == 0) << 7;
  } else {
    for (int k = 0; k < 8; ++k) {
      const int nc = col + kDx[k], nr = row + kDy[k];
      if (nc >= 0 && nr >= 0 && nc < w && nr < grid.height &&
          b[static_cast<size_t>(nr) * w + nc] == 0)
        f |= 1u << k;
    }
  }
  const unsigned e = f & 1u, wv = (f >> 1) & 1u, s = (f >> 2) & 1u, n = (f >> 3) & 1u;
  const unsigned se = corner_cutting ? (e | s) : (e & s), ne = corner_cutting ? (e | n) : (e & n),
                 sw = corner_cutting ? (wv | s) : (wv & s),
                 nw = corner_cutting ? (wv | n) : (wv & n);
  return f & (0x0Fu | se << 4 | ne << 5 | sw << 6 | nw << 7);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

// Two doubles, and the lanes of their comparisons (GCC/Clang vector extensions: SSE2 on x86-64,
// plain code elsewhere).
using V2d = double __attribute__((vector_size(16)));
using V2l = long long __attribute__((vector_size(16)));

// The memory of the searches on one thread, kept between them: grown to the largest grid
// searched (18 bytes per cell). g[i] is +inf for a cell the search has not reached, -inf once it
// is expanded, its best cost so far while open: a relaxation is one comparison (ng < g[i]), a
// popped entry is current iff its g equals the cell's. A search resets only the cells the
// previous one reached (`touched`).
struct Workspace {
  std::vector<double> g;
  std::vector<std::int32_t> parent;   // valid where g is not +inf
  std::vector<std::int32_t> touched;  // [0, touched_count): the cells whose g is not +inf
  size_t touched_count = 0;
  OpenList open;
  // The allowed moves (AllowedMoves) of every cell of the last blocked mask searched, and a
  // copy of that mask: recomputed only when the mask (compared by content), its width or the
  // corner rule changes.
  std::vector<std::uint8_t> moves;
  std::vector<std::uint8_t> moves_blocked;
  int moves_width = 0;
  bool moves_corner_cutting = false;
  // The heuristic's per-column and per-row terms for the current goal.
  std::vector<double> column_term, row_term;

  const std::uint8_t* Moves(const TraversabilityGrid& grid, bool corner_cutting) {
    if (grid.width != moves_width || corner_cutting != moves_corner_cutting ||
        grid.blocked != moves_blocked) {
      moves_blocked = grid.blocked;
      moves_width = grid.width;
      moves_corner_cutting = corner_cutting;
      moves.resize(grid.blocked.size());
      const int w = grid.width;
      for (int row = 0; row < grid.height; ++row)
        for (int col = 0; col < w; ++col) {
          const auto i = static_cast<std::int32_t>(static_cast<size_t>(row) * w + col);
          const bool interior = col > 0 && row > 0 && col + 1 < w && row + 1 < grid.height;
          moves[i] =
              static_cast<std::uint8_t>(AllowedMoves(grid, col, row, i, interior, corner_cutting));
        }
    }
    return moves.data();
  }

  // Readies an n-cell grid for a new search.
  void Begin(size_t n, double f_start, double bucket_width) {
    for (size_t i = 0; i < touched_count; ++i) g[touched[i]] = kInf;
    touched_count = 0;
    if (g.size() < n) {
      g.resize(n, kInf);
      parent.resize(n);
      touched.resize(n);
    }
    open.Clear(f_start, bucket_width);
  }
};

// Not inlined: the searches then reach the workspace through the returned reference, not through
// the thread-local's address (a __tls_get_addr call at each use in a shared library).
[[gnu::noinline]] Workspace& ThreadWorkspace() {
  thread_local Workspace w;
  return w;
}

struct SearchResult {
  int expansions = 0;
  bool found = false;  // the goal was expanded
  double cost = 0.0;   // the goal's g
};

// A* over the 8-connected grid from start until the goal is expanded (or the open set empties);
// the path is in ws.parent. Instantiated per cost layer (with / without) and heuristic so the
// inner loop carries no option branches.
template <bool kHasCost, bool kOctile>
SearchResult SearchGrid(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                        const Eigen::Vector2i& goal, const GridAStarOptions& options,
                        Workspace& ws) {
  const int w = grid.width;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(grid.height);
  const double res = grid.resolution;
  const double* cost = grid.cost.data();
  const bool corner_cutting = options.allow_corner_cutting;

  // Per move: index offset, length term and cost-layer factor of the edge (the same products as
  // length_weight * step + cost_weight * step * 0.5 * (c_u + c_v)).
  std::int32_t d_index[8];
  double length_term[8], cost_factor[8];
  for (int k = 0; k < 8; ++k) {
    d_index[k] = kDy[k] * w + kDx[k];
    const double step = (k >= 4 ? kDiag : 1.0) * res;
    length_term[k] = options.length_weight * step;
    cost_factor[k] = options.cost_weight * step * 0.5;
  }
  const double h_scale = options.length_weight * res;
  const int gx = goal.x(), gy = goal.y();
  // Per column and row: the distance to the goal's, in cells (the octile heuristic) or squared
  // (Euclidean), as the heuristic would compute it.
  ws.column_term.resize(static_cast<size_t>(w));
  ws.row_term.resize(static_cast<size_t>(grid.height));
  for (int c = 0; c < w; ++c) {
    const double dx = std::abs(c - gx);
    ws.column_term[c] = kOctile ? dx : dx * dx;
  }
  for (int r = 0; r < grid.height; ++r) {
    const double dy = std::abs(r - gy);
    ws.row_term[r] = kOctile ? dy : dy * dy;
  }
  const double* column_term = ws.column_term.data();
  const double* row_term = ws.row_term.data();
  auto heuristic = [&](int col, int row) {
    const double a = column_term[col], b = row_term[row];
    if constexpr (kOctile) return h_scale * (std::max(a, b) + (kDiag - 1.0) * std::min(a, b));
    return h_scale * std::sqrt(a + b);
  };
  // row = index / w without a division: exact while index < 2^26 (the product's error stays far
  // below the 0.5 / w margin of (index + 0.5) / w from an integer).
  const double inv_w = 1.0 / w;

  const double h_start = heuristic(start.x(), start.y());
  ws.Begin(n, h_start, options.bucket_width * options.length_weight * res);
  const std::uint8_t* allowed_moves = ws.Moves(grid, corner_cutting);
  double* g = ws.g.data();
  std::int32_t* parent = ws.parent.data();
  std::int32_t* touched = ws.touched.data();
  size_t touched_count = 0;
  const auto si = static_cast<std::int32_t>(grid.Index(start));
  const auto gi = static_cast<std::int32_t>(grid.Index(goal));
  g[si] = 0.0;
  parent[si] = -1;
  touched[touched_count++] = si;
  ws.open.Push({h_start, 0.0, si});
  SearchResult result;
  while (!ws.open.Empty()) {
    const OpenEntry top = ws.open.Pop();
    const std::int32_t ui = top.index;
    if (top.g != g[ui]) continue;  // superseded by a cheaper entry, or the cell is expanded
    const double gu = top.g;
    g[ui] = -kInf;
    ++result.expansions;
    if (ui == gi) {
      result.found = true;
      result.cost = gu;
      break;
    }
    const int row = n < (size_t{1} << 26) ? static_cast<int>((ui + 0.5) * inv_w) : ui / w;
    const int col = ui - row * w;
    const double cu = kHasCost ? cost[ui] : 0.0;
    // The eight moves are tested without branches, then the improved neighbours written and
    // pushed in move order. An edge cost overflowing to +inf reaches nothing.
    const bool interior = col > 0 && row > 0 && col + 1 < w && row + 1 < grid.height;
    const unsigned moves = allowed_moves[ui];
    double ng[8];
    unsigned improved = 0;
    if (interior) {
      // All eight neighbours are in the grid: read at fixed offsets from the cell and its rows
      // above and below, then keep the allowed moves.
      const double* gc = g + ui;
      const double* gn[8] = {gc + 1,     gc - 1,     gc + w,     gc - w,
                             gc + w + 1, gc - w + 1, gc + w - 1, gc - w - 1};
      // Without a cost layer cc points into g (never read through).
      const double* cc = kHasCost ? cost + ui : gc;
      const double* cn[8] = {cc + 1,     cc - 1,     cc + w,     cc - w,
                             cc + w + 1, cc - w + 1, cc + w - 1, cc - w - 1};
      // Moves in pairs (k, k + 1), two lanes of one vector: the same operations in the same
      // order as the scalar loop below, so the same costs. lanes: bit k set where move k
      // improves.
      V2l lanes = {0, 0};
#pragma GCC unroll 4
      for (int k = 0; k < 8; k += 2) {
        V2d edge = {length_term[k], length_term[k + 1]};
        if constexpr (kHasCost) {
          const V2d cv = {*cn[k], *cn[k + 1]};
          const V2d factor = {cost_factor[k], cost_factor[k + 1]};
          edge += factor * (cu + cv);
        }
        const V2d ngv = gu + edge;
        ng[k] = ngv[0];
        ng[k + 1] = ngv[1];
        const V2d gv = {*gn[k], *gn[k + 1]};
        const V2l bits = {1ll << k, 2ll << k};
        lanes |= (ngv < gv) & bits;
      }
      improved = static_cast<unsigned>(lanes[0] | lanes[1]);
      improved &= moves;
    } else {
      // A disallowed move reads the expanded cell itself, whose g is -inf.
#pragma GCC unroll 8
      for (int k = 0; k < 8; ++k) {
        const std::int32_t ni = ui + (d_index[k] & -static_cast<std::int32_t>((moves >> k) & 1u));
        double edge = length_term[k];
        if constexpr (kHasCost) edge += cost_factor[k] * (cu + cost[ni]);
        ng[k] = gu + edge;
        improved |= static_cast<unsigned>(ng[k] < g[ni]) << k;
      }
    }
    for (; improved; improved &= improved - 1) {
      const int k = __builtin_ctz(improved);
      const std::int32_t ni = ui + d_index[k];
      touched[touched_count] = ni;
      touched_count += g[ni] == kInf;
      g[ni] = ng[k];
      parent[ni] = ui;
      ws.open.Push({ng[k] + heuristic(col + kDx[k], row + kDy[k]), ng[k], ni});
    }
  }
  ws.touched_count = touched_count;
  return result;
}

SearchResult SearchGrid(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                        const Eigen::Vector2i& goal, const GridAStarOptions& options,
                        Workspace& ws) {
  const bool has_cost = !grid.cost.empty() && options.cost_weight > 0.0;
  const bool octile = options.heuristic == GridHeuristic::kOctile;
  if (has_cost)
    return octile ? SearchGrid<true, true>(grid, start, goal, options, ws)
                  : SearchGrid<true, false>(grid, start, goal, options, ws);
  return octile ? SearchGrid<false, true>(grid, start, goal, options, ws)
                : SearchGrid<false, false>(grid, start, goal, options, ws);
}

}  // namespace

Result<GridPath> PlanGridPath(const TraversabilityGrid& grid, const Eigen::Vector2i& start,
                              const Eigen::Vector2i& goal, const GridAStarOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (auto s = ValidateGrid(grid); !s) return std::unexpected(s.error());
  if (auto s = CheckEndpoints(grid, start, goal); !s) return std::unexpected(s.error());

  Workspace& ws = ThreadWorkspace();
  const SearchResult r = SearchGrid(grid, start, goal, options, ws);
  if (!r.found)
    return MakeError(ErrorCode::kNotFound,
                     "no path from " + CellStr(start) + " to " + CellStr(goal));

  const int w = grid.width;
  GridPath path;
  path.cost = r.cost;
  path.expansions = r.expansions;
  for (std::int32_t i = static_cast<std::int32_t>(grid.Index(goal)); i != -1; i = ws.parent[i])
    path.cells.emplace_back(i % w, i / w);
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
