#include "semnav/core/nav/grid_astar.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>

#include "semnav/core/nav/movingai.h"

namespace semnav::nav {
namespace {

const double kSqrt2 = std::sqrt(2.0);

// Rows listed top to bottom as grid rows 0..H-1; '#' blocked.
TraversabilityGrid FromRows(const std::vector<std::string>& rows, double resolution = 1.0) {
  TraversabilityGrid g;
  g.height = static_cast<int>(rows.size());
  g.width = static_cast<int>(rows[0].size());
  g.resolution = resolution;
  for (const auto& r : rows)
    for (char c : r) g.blocked.push_back(c == '#' ? 1 : 0);
  return g;
}

// Checks that a path is connected, free, and respects the corner rule; returns its length.
double CheckPath(const TraversabilityGrid& g, const GridPath& p, bool corner_cutting = false) {
  double len = 0.0;
  for (size_t i = 0; i < p.cells.size(); ++i) {
    EXPECT_TRUE(g.InBounds(p.cells[i]));
    EXPECT_FALSE(g.Blocked(p.cells[i]));
    if (i == 0) continue;
    const Eigen::Vector2i a = p.cells[i - 1], d = p.cells[i] - a;
    EXPECT_LE(std::abs(d.x()), 1);
    EXPECT_LE(std::abs(d.y()), 1);
    EXPECT_FALSE(d.x() == 0 && d.y() == 0);
    if (d.x() != 0 && d.y() != 0) {
      const bool f1 = !g.Blocked({a.x() + d.x(), a.y()}), f2 = !g.Blocked({a.x(), a.y() + d.y()});
      if (corner_cutting) {
        EXPECT_TRUE(f1 || f2);
      } else {
        EXPECT_TRUE(f1 && f2) << "corner cut at step " << i;
      }
      len += kSqrt2;
    } else {
      len += 1.0;
    }
  }
  return len * g.resolution;
}

// Independent reference: plain O(n^2) Dijkstra with the same edge model.
double ReferenceCost(const TraversabilityGrid& g, Eigen::Vector2i s, Eigen::Vector2i t,
                     const GridAStarOptions& o) {
  const int n = g.width * g.height;
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  std::vector<bool> done(n, false);
  d[g.Index(s)] = 0.0;
  for (int it = 0; it < n; ++it) {
    int u = -1;
    for (int i = 0; i < n; ++i)
      if (!done[i] && (u < 0 || d[i] < d[u])) u = i;
    if (u < 0 || !std::isfinite(d[u])) break;
    done[u] = true;
    const Eigen::Vector2i cu(u % g.width, u / g.width);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const Eigen::Vector2i cv = cu + Eigen::Vector2i(dx, dy);
        if (!g.InBounds(cv) || g.Blocked(cv)) continue;
        if (dx != 0 && dy != 0) {
          const Eigen::Vector2i h(cu.x() + dx, cu.y()), v(cu.x(), cu.y() + dy);
          if (g.Blocked(h) || g.Blocked(v)) continue;
        }
        const double step = (dx != 0 && dy != 0 ? kSqrt2 : 1.0) * g.resolution;
        double c = o.length_weight * step;
        if (!g.cost.empty()) c += o.cost_weight * step * 0.5 * (g.cost[u] + g.cost[g.Index(cv)]);
        d[g.Index(cv)] = std::min(d[g.Index(cv)], d[u] + c);
      }
  }
  return d[g.Index(t)];
}

TEST(GridAStar, StraightLine) {
  const auto g = FromRows({"..........", ".........."}, 0.5);
  auto p = PlanGridPath(g, {0, 0}, {9, 0});
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->cells.size(), 10u);
  EXPECT_NEAR(p->length, 4.5, 1e-12);
  EXPECT_NEAR(p->cost, 4.5, 1e-12);
  EXPECT_NEAR(CheckPath(g, *p), 4.5, 1e-12);
  for (const auto& c : p->cells) EXPECT_EQ(c.y(), 0);
}

TEST(GridAStar, Diagonal) {
  const auto g = FromRows({".....", ".....", ".....", ".....", "....."});
  auto p = PlanGridPath(g, {0, 0}, {4, 4});
  ASSERT_TRUE(p);
  EXPECT_EQ(p->cells.size(), 5u);
  EXPECT_NEAR(p->length, 4 * kSqrt2, 1e-12);
  for (size_t i = 0; i < p->cells.size(); ++i) EXPECT_EQ(p->cells[i], Eigen::Vector2i(i, i));
}

TEST(GridAStar, StartEqualsGoal) {
  const auto g = FromRows({"...", "..."});
  auto p = PlanGridPath(g, {1, 1}, {1, 1});
  ASSERT_TRUE(p);
  EXPECT_EQ(p->cells.size(), 1u);
  EXPECT_EQ(p->length, 0.0);
}

TEST(GridAStar, AroundAWall) {
  const auto g =
      FromRows({"...#...", "...#...", "...#...", "...#...", "...#...", "...#...", "......."});
  auto p = PlanGridPath(g, {0, 0}, {6, 0});
  ASSERT_TRUE(p);
  // Down to (2,6) (no corner cut past the wall's end), across to (4,6), back up.
  EXPECT_NEAR(p->length, 4 * kSqrt2 + 10.0, 1e-9);
  EXPECT_NEAR(CheckPath(g, *p), p->length, 1e-9);
  EXPECT_NEAR(p->cost, ReferenceCost(g, {0, 0}, {6, 0}, {}), 1e-9);
}

TEST(GridAStar, NoCornerCutting) {
  const auto g = FromRows({".#.", "...", "..."});
  auto p = PlanGridPath(g, {0, 0}, {1, 1});
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->length, 2.0, 1e-12);  // via (0,1): (0,0)->(1,1) would clip (1,0)
  CheckPath(g, *p);
  GridAStarOptions cut;
  cut.allow_corner_cutting = true;
  auto q = PlanGridPath(g, {0, 0}, {1, 1}, cut);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->length, kSqrt2, 1e-12);
  // Two cells touching at a corner: no way through, even with corner cutting.
  const auto d = FromRows({".#", "#."});
  EXPECT_EQ(PlanGridPath(d, {0, 0}, {1, 1}).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(PlanGridPath(d, {0, 0}, {1, 1}, cut).error().code, ErrorCode::kNotFound);
}

TEST(GridAStar, UnreachableAndBadInputs) {
  const auto g = FromRows({"..#..", "..#..", "..#.."});
  auto p = PlanGridPath(g, {0, 0}, {4, 2});
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(PlanGridPath(g, {2, 0}, {4, 2}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(PlanGridPath(g, {0, 0}, {2, 1}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(PlanGridPath(g, {-1, 0}, {0, 1}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(PlanGridPath(g, {0, 0}, {5, 0}).error().code, ErrorCode::kInvalidArgument);
  GridAStarOptions bad;
  bad.length_weight = 0.0;
  EXPECT_FALSE(bad.Validate());
  EXPECT_EQ(PlanGridPath(g, {0, 0}, {1, 0}, bad).error().code, ErrorCode::kInvalidArgument);
  bad = {};
  bad.cost_weight = -1.0;
  EXPECT_FALSE(bad.Validate());
  EXPECT_TRUE(GridAStarOptions{}.Validate());
  auto neg = g;
  neg.cost.assign(15, 0.0);
  neg.cost[3] = -1.0;
  EXPECT_EQ(PlanGridPath(neg, {0, 0}, {1, 0}).error().code, ErrorCode::kInvalidArgument);
  neg.cost[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(PlanGridPath(neg, {0, 0}, {1, 0}).error().code, ErrorCode::kInvalidArgument);
  neg.cost[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(PlanGridPath(neg, {0, 0}, {1, 0}).error().code, ErrorCode::kInvalidArgument);
  neg.cost[3] = 0.0;
  EXPECT_TRUE(PlanGridPath(neg, {0, 0}, {1, 0}));
  auto wrong = g;
  wrong.cost.assign(3, 0.0);
  EXPECT_EQ(PlanGridPath(wrong, {0, 0}, {1, 0}).error().code, ErrorCode::kInvalidArgument);
}

TEST(GridAStar, CostLayerMakesItDetour) {
  auto g = FromRows({"...........", "...........", "...........", "...........", "..........."});
  g.cost.assign(g.blocked.size(), 0.0);
  for (int r = 0; r < 4; ++r) g.cost[g.Index({5, r})] = 100.0;
  GridAStarOptions no_cost;
  no_cost.cost_weight = 0.0;
  auto straight = PlanGridPath(g, {0, 1}, {10, 1}, no_cost);
  ASSERT_TRUE(straight);
  EXPECT_NEAR(straight->length, 10.0, 1e-12);
  auto p = PlanGridPath(g, {0, 1}, {10, 1});
  ASSERT_TRUE(p);
  EXPECT_GT(p->length, 10.0 + 1e-6);
  bool through_gap = false;
  for (const auto& c : p->cells) {
    if (c.x() == 5) {
      EXPECT_EQ(c.y(), 4);
      through_gap = true;
    }
  }
  EXPECT_TRUE(through_gap);
  EXPECT_NEAR(p->cost, p->length, 1e-9);  // the detour touches no costly cell
  EXPECT_NEAR(p->cost, ReferenceCost(g, {0, 1}, {10, 1}, {}), 1e-9);
}

// Both heuristics, and open-list bucket widths from a hundredth of a step (most entries pass
// through the overflow list beyond the bucket ring) to far wider than any path (one bucket: a
// plain heap), give the reference's minimal cost. Grids of two sizes alternate, so the reused
// per-thread search state must tell the searches apart.
TEST(GridAStar, MatchesReferenceOnRandomGridsWithCosts) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solved = 0;
  const double widths[] = {0.25, 0.01, 1e6};
  for (int trial = 0; trial < 60; ++trial) {
    TraversabilityGrid g;
    g.width = trial % 2 ? 17 : 31;
    g.height = trial % 2 ? 13 : 23;
    g.resolution = 0.25;
    for (int i = 0; i < g.width * g.height; ++i) {
      g.blocked.push_back(u(rng) < 0.25 ? 1 : 0);
      g.cost.push_back(u(rng) < 0.3 ? 5.0 * u(rng) : 0.0);
    }
    const Eigen::Vector2i s(0, 0), t(g.width - 1, g.height - 1);
    g.blocked[g.Index(s)] = g.blocked[g.Index(t)] = 0;
    GridAStarOptions o;
    o.length_weight = 0.5 + u(rng);
    o.cost_weight = trial % 4 == 0 ? 0.0 : 2.0 * u(rng);
    const double ref = ReferenceCost(g, s, t, o);
    for (const GridHeuristic h : {GridHeuristic::kEuclidean, GridHeuristic::kOctile})
      for (const double width : widths) {
        o.heuristic = h;
        o.bucket_width = width;
        auto p = PlanGridPath(g, s, t, o);
        if (!std::isfinite(ref)) {
          ASSERT_FALSE(p);
          EXPECT_EQ(p.error().code, ErrorCode::kNotFound);
          continue;
        }
        ASSERT_TRUE(p) << p.error().message;
        EXPECT_NEAR(p->cost, ref, 1e-9) << "trial " << trial << " width " << width;
        EXPECT_NEAR(CheckPath(g, *p), p->length, 1e-9);
        ++solved;
      }
  }
  EXPECT_GT(solved, 60);
}

// Grids of one size whose blocked masks differ follow one another (and the corner rule flips):
// each search must use its own grid's moves, not those of the search before on this thread.
TEST(GridAStar, SameSizeGridsWithOtherObstaclesAreSearchedOnTheirOwnMasks) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solved = 0;
  for (int trial = 0; trial < 40; ++trial) {
    TraversabilityGrid g;
    g.width = 19;
    g.height = 15;
    for (int i = 0; i < g.width * g.height; ++i) g.blocked.push_back(u(rng) < 0.3 ? 1 : 0);
    const Eigen::Vector2i s(0, 0), t(g.width - 1, g.height - 1);
    g.blocked[g.Index(s)] = g.blocked[g.Index(t)] = 0;
    GridAStarOptions o;
    o.allow_corner_cutting = trial % 3 == 0;
    auto p = PlanGridPath(g, s, t, o);
    if (o.allow_corner_cutting) {
      if (p) CheckPath(g, *p, true);
      continue;  // ReferenceCost follows the Moving AI corner rule only
    }
    const double ref = ReferenceCost(g, s, t, o);
    if (!std::isfinite(ref)) {
      ASSERT_FALSE(p);
      continue;
    }
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_NEAR(p->cost, ref, 1e-9) << "trial " << trial;
    EXPECT_NEAR(CheckPath(g, *p), p->length, 1e-9);
    ++solved;
  }
  EXPECT_GT(solved, 5);
}

// Finite but huge costs: the only way is through a cell of cost 1e300, whose f lies far beyond
// every bucket of the open list (the search must still reach the goal); an edge between two cells
// of the largest finite cost overflows to +inf and blocks like an obstacle.
TEST(GridAStar, HugeCostsStillFindTheOnlyWay) {
  auto g = FromRows({".....", "#####"});
  g.cost.assign(g.blocked.size(), 0.0);
  g.cost[g.Index({2, 0})] = 1e300;
  auto p = PlanGridPath(g, {0, 0}, {4, 0});
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->cells.size(), 5u);
  EXPECT_GE(p->cost, 1e300);
  g.cost[g.Index({2, 0})] = g.cost[g.Index({3, 0})] = std::numeric_limits<double>::max();
  EXPECT_EQ(PlanGridPath(g, {0, 0}, {4, 0}).error().code, ErrorCode::kNotFound);
}

TEST(GridAStar, OptionsValidateHeuristicAndBucketWidth) {
  GridAStarOptions o;
  o.bucket_width = 0.0;
  EXPECT_FALSE(o.Validate());
  o.bucket_width = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(o.Validate());
  o = {};
  o.heuristic = static_cast<GridHeuristic>(7);
  EXPECT_FALSE(o.Validate());
  const auto g = FromRows({"...", "..."});
  EXPECT_EQ(PlanGridPath(g, {0, 0}, {2, 1}, o).error().code, ErrorCode::kInvalidArgument);
}

// The octile heuristic is exact on an obstacle-free grid: the search stays near one shortest path
// (rounding in f = g + h splits some ties), where the Euclidean one expands a wide band.
TEST(GridAStar, OctileExpandsLittleMoreThanThePathInOpenSpace) {
  TraversabilityGrid g;
  g.width = g.height = 40;
  g.blocked.assign(1600, 0);
  GridAStarOptions o;
  o.heuristic = GridHeuristic::kOctile;
  auto p = PlanGridPath(g, {2, 3}, {37, 21}, o);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->length, 18 * kSqrt2 + 17, 1e-9);
  EXPECT_LE(p->expansions, 2 * static_cast<int>(p->cells.size()));
  o.heuristic = GridHeuristic::kEuclidean;
  auto e = PlanGridPath(g, {2, 3}, {37, 21}, o);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->cost, p->cost, 1e-9);
  EXPECT_GT(e->expansions, 3 * p->expansions);
}

TEST(GridAStar, InflationBlocksNarrowGap) {
  OccupancyGrid og;
  og.resolution = 0.1;
  og.origin = {-1.0, -0.5};
  og.width = 20;
  og.height = 11;
  og.cells.assign(og.width * og.height, OccupancyGrid::kFree);
  for (int r = 0; r < og.height; ++r)
    if (r < 4 || r > 6) og.cells[r * og.width + 10] = OccupancyGrid::kOccupied;  // gap 0.3 m
  const Eigen::Vector2d s(-0.85, 0.05), t(0.85, 0.05);
  OccupancyPlanOptions o;
  auto p0 = PlanOnOccupancyGrid(og, s, t, o);
  ASSERT_TRUE(p0) << p0.error().message;
  o.inflation_radius = 0.1;  // one cell: only the gap's middle row stays free
  auto p1 = PlanOnOccupancyGrid(og, s, t, o);
  ASSERT_TRUE(p1) << p1.error().message;
  for (const auto& c : p1->cells)
    if (c.x() == 10) {
      EXPECT_EQ(c.y(), 5);
    }
  o.inflation_radius = 0.2;
  auto p2 = PlanOnOccupancyGrid(og, s, t, o);
  ASSERT_FALSE(p2);
  EXPECT_EQ(p2.error().code, ErrorCode::kNotFound);
  // Unknown cells are blocked too.
  for (int r = 4; r <= 6; ++r) og.cells[r * og.width + 10] = OccupancyGrid::kUnknown;
  auto pu = PlanOnOccupancyGrid(og, s, t, {});
  ASSERT_FALSE(pu);
  EXPECT_EQ(pu.error().code, ErrorCode::kNotFound);
  o.inflation_radius = -1.0;
  EXPECT_FALSE(o.Validate());
  EXPECT_EQ(PlanOnOccupancyGrid(og, s, t, o).error().code, ErrorCode::kInvalidArgument);
}

TEST(MovingAi, ParsersHandleCrlfAndRejectGarbage) {
  auto m = ParseMovingAiMap("type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.G@\r\nTOW\r\n");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->width, 3);
  EXPECT_EQ(m->height, 2);
  EXPECT_EQ(m->blocked, (std::vector<std::uint8_t>{0, 0, 1, 1, 1, 1}));
  EXPECT_FALSE(ParseMovingAiMap("type octile\nheight 3\nwidth 3\nmap\n...\n...\n"));
  auto s = ParseMovingAiScenario("version 1\r\n2\tx.map\t3\t2\t0\t1\t1\t0\t1.41421356\r\n");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->size(), 1u);
  EXPECT_EQ((*s)[0].bucket, 2);
  EXPECT_EQ((*s)[0].start, Eigen::Vector2i(0, 1));
  EXPECT_EQ((*s)[0].goal, Eigen::Vector2i(1, 0));
  EXPECT_NEAR((*s)[0].optimal_length, 1.41421356, 1e-12);
  EXPECT_FALSE(ParseMovingAiScenario("version 1\n2\tx.map\t3\t2\t0\t1\n"));
  EXPECT_EQ(LoadMovingAiMap("/nonexistent.map").error().code, ErrorCode::kIo);
}

void CheckBenchmark(const std::string& map_file, const std::string& scen_file, size_t expected) {
  const std::filesystem::path dir = "../shared/data/movingai";
  if (!std::filesystem::exists(dir / map_file) || !std::filesystem::exists(dir / scen_file))
    GTEST_SKIP() << "Moving AI data absent at " << dir;
  auto map = LoadMovingAiMap((dir / map_file).string());
  ASSERT_TRUE(map) << map.error().message;
  auto scen = LoadMovingAiScenario((dir / scen_file).string());
  ASSERT_TRUE(scen) << scen.error().message;
  ASSERT_EQ(scen->size(), expected);
  double max_err = 0.0;
  GridAStarOptions octile;
  octile.heuristic = GridHeuristic::kOctile;
  for (const auto& pr : *scen) {
    ASSERT_EQ(pr.map_width, map->width);
    ASSERT_EQ(pr.map_height, map->height);
    for (const GridAStarOptions& o : {GridAStarOptions{}, octile}) {
      auto p = PlanGridPath(*map, pr.start, pr.goal, o);
      ASSERT_TRUE(p) << p.error().message;
      EXPECT_NEAR(p->length, pr.optimal_length, 1e-4)
          << map_file << " " << pr.start.transpose() << " -> " << pr.goal.transpose();
      EXPECT_NEAR(p->cost, p->length, 1e-9);
      EXPECT_NEAR(CheckPath(*map, *p), p->length, 1e-9);
      max_err = std::max(max_err, std::abs(p->length - pr.optimal_length));
    }
  }
  ::testing::Test::RecordProperty("max_abs_error", std::to_string(max_err));
}

TEST(MovingAi, ArenaOptimalLengths) { CheckBenchmark("arena.map", "arena.map.scen", 160); }

TEST(MovingAi, Random32OptimalLengths) {
  CheckBenchmark("random-32-32-20.map", "random-32-32-20-random-1.scen", 409);
}

}  // namespace
}  // namespace semnav::nav
