// Grid A* (core/nav/grid_astar.h) vs Boost Graph Library astar_search on the same 8-connected
// grid graph, edge costs and heuristic (Euclidean, the paper's, or octile): the Moving AI maps
// under ../shared/data/movingai (arena 49x49 with 160 scenario queries, random-32-32-20 with
// 409) with an empty cost layer and with a synthetic cost layer. Setup checks that both planners
// return the same cost on every query with either heuristic (aborts otherwise).
// Human-aware planner (core/nav/human_aware_planner.h, paper 6.1.2): a 1000x1000 office grid
// (0.05 m cells, rooms + corridors) with 10 people: SocialCostLayer, the static search on that
// layer (ours vs BGL astar_search on the same graph, edge costs and heuristic),
// HumanAwarePlanner::Plan without and with the SFM refinement.
// Counters: expansions (ours) or examined vertices (BGL) per query.
#include <benchmark/benchmark.h>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/astar_search.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "semnav/core/nav/grid_astar.h"
#include "semnav/core/nav/human_aware_planner.h"
#include "semnav/core/nav/movingai.h"

namespace {

using namespace semnav::nav;
using Graph = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS, boost::no_property,
                                    boost::property<boost::edge_weight_t, double>>;
using Vertex = boost::graph_traits<Graph>::vertex_descriptor;

struct MapFixture {
  const char* name;
  TraversabilityGrid grid;  // with the synthetic cost layer
  std::vector<MovingAiProblem> problems;
  Graph graph[2];  // [0]: no cost layer, [1]: with the cost layer
};

void BuildGraph(const TraversabilityGrid& g, bool with_cost, const GridAStarOptions& o,
                Graph& graph) {
  for (size_t i = 0; i < static_cast<size_t>(g.width) * g.height; ++i) boost::add_vertex(graph);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Eigen::Vector2i u(c, r);
      if (g.Blocked(u)) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const Eigen::Vector2i v(c + dx, r + dy);
          if (!g.InBounds(v) || g.Blocked(v)) continue;
          if (dx != 0 && dy != 0 && (g.Blocked({c + dx, r}) || g.Blocked({c, r + dy}))) continue;
          const double step = (dx != 0 && dy != 0 ? std::sqrt(2.0) : 1.0) * g.resolution;
          double w = o.length_weight * step;
          if (with_cost)
            w += o.cost_weight * step * 0.5 * (g.cost[g.Index(u)] + g.cost[g.Index(v)]);
          boost::add_edge(g.Index(u), g.Index(v), w, graph);
        }
    }
}

struct FoundGoal {};
struct GoalVisitor : boost::default_astar_visitor {
  Vertex goal;
  long* examined;
  GoalVisitor(Vertex g, long* n) : goal(g), examined(n) {}
  void examine_vertex(Vertex u, const Graph&) const {
    ++*examined;
    if (u == goal) throw FoundGoal{};
  }
};

// The same heuristic as PlanGridPath's (grid_astar.cpp).
struct GridHeuristicFn : boost::astar_heuristic<Graph, double> {
  int width;
  Eigen::Vector2i goal;
  double scale;
  bool octile;
  GridHeuristicFn(int w, Eigen::Vector2i g, double s, bool oct)
      : width(w), goal(g), scale(s), octile(oct) {}
  double operator()(Vertex v) const {
    const double dx = std::abs(static_cast<int>(v % width) - goal.x()),
                 dy = std::abs(static_cast<int>(v / width) - goal.y());
    if (octile) return scale * (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
    return scale * std::sqrt(dx * dx + dy * dy);
  }
};

double BglCost(const Graph& graph, const TraversabilityGrid& g, const MovingAiProblem& p,
               const GridAStarOptions& o, std::vector<double>& dist, std::vector<Vertex>& pred,
               long* examined) {
  const Vertex s = g.Index(p.start), t = g.Index(p.goal);
  dist.assign(boost::num_vertices(graph), std::numeric_limits<double>::infinity());
  pred.resize(boost::num_vertices(graph));
  try {
    boost::astar_search(graph, s,
                        GridHeuristicFn(g.width, p.goal, o.length_weight * g.resolution,
                                        o.heuristic == GridHeuristic::kOctile),
                        boost::visitor(GoalVisitor(t, examined))
                            .distance_map(boost::make_iterator_property_map(
                                dist.begin(), boost::get(boost::vertex_index, graph)))
                            .predecessor_map(boost::make_iterator_property_map(
                                pred.begin(), boost::get(boost::vertex_index, graph))));
  } catch (const FoundGoal&) {
  }
  return dist[t];
}

GridAStarOptions WithHeuristic(GridAStarOptions o, int octile) {
  o.heuristic = octile ? GridHeuristic::kOctile : GridHeuristic::kEuclidean;
  return o;
}

void InitMap(MapFixture& f, const char* map_file, const char* scen_file) {
  const std::string dir = std::string(SEMNAV_SHARED_DATA) + "/movingai/";
  auto map = LoadMovingAiMap(dir + map_file);
  auto scen = LoadMovingAiScenario(dir + scen_file);
  if (!map || !scen) {
    std::fprintf(stderr, "nav_bench: Moving AI data absent under %s\n", dir.c_str());
    std::exit(1);
  }
  f.name = map_file;
  f.grid = *map;
  f.problems = *scen;
  // Synthetic cost layer: smooth bumps, >= 0 (stands in for safety/disturbance costs).
  f.grid.cost.resize(f.grid.blocked.size());
  for (int r = 0; r < f.grid.height; ++r)
    for (int c = 0; c < f.grid.width; ++c)
      f.grid.cost[f.grid.Index({c, r})] = 1.0 + std::sin(0.3 * c) * std::cos(0.25 * r);
  for (int k = 0; k < 2; ++k) {
    BuildGraph(f.grid, k == 1, GridAStarOptions{}, f.graph[k]);
    TraversabilityGrid g = f.grid;
    if (k == 0) g.cost.clear();
    std::vector<double> dist;
    std::vector<Vertex> pred;
    long examined = 0;
    for (int octile = 0; octile < 2; ++octile) {
      const GridAStarOptions o = WithHeuristic({}, octile);
      for (const auto& p : f.problems) {
        auto mine = PlanGridPath(g, p.start, p.goal, o);
        const double theirs = BglCost(f.graph[k], g, p, o, dist, pred, &examined);
        if (!mine || std::abs(mine->cost - theirs) > 1e-9) {
          std::fprintf(stderr,
                       "nav_bench: planners disagree on %s (cost layer %d, octile %d): %g vs %g\n",
                       map_file, k, octile, mine ? mine->cost : -1.0, theirs);
          std::exit(1);
        }
      }
    }
  }
}

// Arg 0 of the grid benchmarks: the map.
const MapFixture& GetMap(int which) {
  static MapFixture f[2];  // built in place: BGL graphs are not copied
  static const bool initialized =
      (InitMap(f[0], "arena.map", "arena.map.scen"),
       InitMap(f[1], "random-32-32-20.map", "random-32-32-20-random-1.scen"), true);
  (void)initialized;
  return f[which];
}

std::string GridLabel(const MapFixture& f, const benchmark::State& state) {
  return std::string(f.name) + (state.range(1) ? ", cost layer" : ", no cost layer") +
         (state.range(2) ? ", octile" : ", Euclidean");
}

// Args: map (0 arena, 1 random-32-32-20), cost layer (0/1), heuristic (0 Euclidean, 1 octile).
void BM_GridAStar(benchmark::State& state) {
  const MapFixture& f = GetMap(static_cast<int>(state.range(0)));
  TraversabilityGrid g = f.grid;
  if (state.range(1) == 0) g.cost.clear();
  const GridAStarOptions o = WithHeuristic({}, static_cast<int>(state.range(2)));
  size_t i = 0;
  long expansions = 0;
  for (auto _ : state) {
    const auto& p = f.problems[i++ % f.problems.size()];
    auto r = PlanGridPath(g, p.start, p.goal, o);
    if (r) expansions += r->expansions;
    benchmark::DoNotOptimize(r);
  }
  state.counters["expansions"] = static_cast<double>(expansions) / static_cast<double>(i);
  state.SetLabel(GridLabel(f, state));
}

void BM_BglAStar(benchmark::State& state) {
  const MapFixture& f = GetMap(static_cast<int>(state.range(0)));
  TraversabilityGrid g = f.grid;
  if (state.range(1) == 0) g.cost.clear();
  const GridAStarOptions o = WithHeuristic({}, static_cast<int>(state.range(2)));
  std::vector<double> dist;
  std::vector<Vertex> pred;
  size_t i = 0;
  long examined = 0;
  for (auto _ : state) {
    const auto& p = f.problems[i++ % f.problems.size()];
    benchmark::DoNotOptimize(BglCost(f.graph[state.range(1)], g, p, o, dist, pred, &examined));
  }
  state.counters["expansions"] = static_cast<double>(examined) / static_cast<double>(i);
  state.SetLabel(GridLabel(f, state));
}

void GridArgs(benchmark::internal::Benchmark* b) {
  b->ArgsProduct({{0, 1}, {0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond);
}
BENCHMARK(BM_GridAStar)->Apply(GridArgs);
BENCHMARK(BM_BglAStar)->Apply(GridArgs);

// ---- Human-aware planner on a 1000x1000 office ----

// 50 m x 50 m: 3 m corridors on a 10 m lattice, a 6.6 m room with 0.2 m walls and a 1 m door in
// every block, outer wall.
std::shared_ptr<semnav::OccupancyGrid> BigOffice() {
  auto g = std::make_shared<semnav::OccupancyGrid>();
  g->resolution = 0.05;
  g->width = g->height = 1000;
  g->cells.assign(1000 * 1000, semnav::OccupancyGrid::kFree);
  auto set = [&](double x0, double y0, double x1, double y1) {
    for (int r = static_cast<int>(y0 / 0.05); r < static_cast<int>(y1 / 0.05); ++r)
      for (int c = static_cast<int>(x0 / 0.05); c < static_cast<int>(x1 / 0.05); ++c)
        if (g->InBounds(c, r)) g->cells[r * 1000 + c] = semnav::OccupancyGrid::kOccupied;
  };
  set(0, 0, 50, 0.2), set(0, 49.8, 50, 50), set(0, 0, 0.2, 50), set(49.8, 0, 50, 50);
  for (int bx = 0; bx < 5; ++bx)
    for (int by = 0; by < 5; ++by) {
      const double x0 = 10 * bx + 1.7, y0 = 10 * by + 1.7, x1 = x0 + 6.6, y1 = y0 + 6.6;
      if (x1 > 49.8 || y1 > 49.8) continue;
      set(x0, y0, x1, y0 + 0.2), set(x0, y1 - 0.2, x1, y1), set(x0, y0, x0 + 0.2, y1);
      set(x1 - 0.2, y0, x1, y1);
      const double door = x0 + 2.8;  // 1 m door in the lower wall
      for (int r = static_cast<int>(y0 / 0.05); r < static_cast<int>((y0 + 0.2) / 0.05) + 1; ++r)
        for (int c = static_cast<int>(door / 0.05); c < static_cast<int>((door + 1.0) / 0.05); ++c)
          g->cells[r * 1000 + c] = semnav::OccupancyGrid::kFree;
    }
  return g;
}

struct HumanAwareFixture {
  std::shared_ptr<semnav::OccupancyGrid> map;
  std::optional<HumanAwarePlanner> planner;
  std::vector<Human> people;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> queries;  // start, goal (m)
  TraversabilityGrid grid;                                           // inflated + social layer
  Graph graph;
};

Human Person(double x, double y, double theta) {
  Human h;
  h.position = {x, y};
  h.orientation = theta;
  return h;
}

void InitHumanAware(HumanAwareFixture& f) {
  f.map = BigOffice();
  auto p = HumanAwarePlanner::Create(f.map, {});
  if (!p) std::exit(1);
  f.planner.emplace(std::move(*p));
  const double pi = 3.14159265358979323846;
  // Two talking pairs, a trio and three walkers/standers in the corridors (centres at 10k + 0.35
  // .. 1.65 between blocks, i.e. x or y in [8.3, 11.7] + 10k), one person in a room.
  f.people = {Person(20.0, 19.4, 0.0),    Person(21.3, 19.4, pi),     Person(29.4, 30.0, -pi / 2),
              Person(29.4, 28.7, pi / 2), Person(39.0, 40.6, 0.0),    Person(40.2, 40.6, pi),
              Person(39.6, 39.6, pi / 2), Person(10.0, 25.0, pi / 2), Person(35.0, 10.5, pi),
              Person(14.0, 14.0, 0.0)};
  f.people[7].velocity = {0.0, 1.0};
  f.queries = {{{0.9, 0.9}, {49.0, 49.0}}, {{0.9, 49.0}, {49.0, 0.9}}, {{5.0, 5.0}, {44.0, 35.0}}};
  // The static search input the planner builds: inflated grid + the social cost layer.
  f.grid = f.planner->traversability();
  f.grid.cost = SocialCostLayer(*f.map, f.people, f.planner->options().social);
  BuildGraph(f.grid, true, f.planner->options().astar, f.graph);
  std::vector<double> dist;
  std::vector<Vertex> pred;
  long examined = 0;
  bool any_refined = false;
  for (const auto& [s, g] : f.queries) {
    MovingAiProblem pr;
    pr.start = f.map->CellOf(s);
    pr.goal = f.map->CellOf(g);
    auto plan = f.planner->Plan(s, g, f.people);
    for (int octile = 0; octile < 2; ++octile) {
      const GridAStarOptions o = WithHeuristic(f.planner->options().astar, octile);
      auto mine = PlanGridPath(f.grid, pr.start, pr.goal, o);
      const double theirs = BglCost(f.graph, f.grid, pr, o, dist, pred, &examined);
      if (!mine || !plan || std::abs(mine->cost - theirs) > 1e-6 ||
          std::abs(plan->cost - theirs) > 1e-6) {
        std::fprintf(stderr,
                     "nav_bench: human-aware planners disagree (octile %d): %g / %g vs BGL %g\n",
                     octile, mine ? mine->cost : -1.0, plan ? plan->cost : -1.0, theirs);
        std::exit(1);
      }
    }
    any_refined = any_refined || plan->refined;
  }
  if (!any_refined) {
    std::fprintf(stderr, "nav_bench: no office query passes near a group (no refinement)\n");
    std::exit(1);
  }
}

const HumanAwareFixture& GetHumanAware() {
  static HumanAwareFixture f;
  static const bool initialized = (InitHumanAware(f), true);
  (void)initialized;
  return f;
}

void BM_SocialCostLayer(benchmark::State& state) {
  const auto& f = GetHumanAware();
  for (auto _ : state) {
    auto layer = SocialCostLayer(*f.map, f.people, f.planner->options().social);
    benchmark::DoNotOptimize(layer.data());
  }
  state.SetLabel("1000x1000, 10 people");
}
BENCHMARK(BM_SocialCostLayer)->Unit(benchmark::kMillisecond);

std::string OfficeLabel(const benchmark::State& state) {
  return std::string("1000x1000 office, social layer") +
         (state.range(0) ? ", octile" : ", Euclidean");
}

// Search only, on the precomputed layer: ours. Arg: heuristic (0 Euclidean, 1 octile).
void BM_OfficeStaticAStar(benchmark::State& state) {
  const auto& f = GetHumanAware();
  const GridAStarOptions o =
      WithHeuristic(f.planner->options().astar, static_cast<int>(state.range(0)));
  size_t i = 0;
  long expansions = 0;
  for (auto _ : state) {
    const auto& [s, g] = f.queries[i++ % f.queries.size()];
    auto r = PlanGridPath(f.grid, f.map->CellOf(s), f.map->CellOf(g), o);
    if (r) expansions += r->expansions;
    benchmark::DoNotOptimize(r);
  }
  state.counters["expansions"] = static_cast<double>(expansions) / static_cast<double>(i);
  state.SetLabel(OfficeLabel(state));
}
BENCHMARK(BM_OfficeStaticAStar)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Search only, same graph, edge costs and heuristic: BGL astar_search.
void BM_OfficeStaticBglAStar(benchmark::State& state) {
  const auto& f = GetHumanAware();
  const GridAStarOptions o =
      WithHeuristic(f.planner->options().astar, static_cast<int>(state.range(0)));
  std::vector<double> dist;
  std::vector<Vertex> pred;
  size_t i = 0;
  long examined = 0;
  for (auto _ : state) {
    const auto& [s, g] = f.queries[i++ % f.queries.size()];
    MovingAiProblem pr;
    pr.start = f.map->CellOf(s);
    pr.goal = f.map->CellOf(g);
    benchmark::DoNotOptimize(BglCost(f.graph, f.grid, pr, o, dist, pred, &examined));
  }
  state.counters["expansions"] = static_cast<double>(examined) / static_cast<double>(i);
  state.SetLabel(OfficeLabel(state));
}
BENCHMARK(BM_OfficeStaticBglAStar)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// HumanAwarePlanner::Plan: layer + search (+ SFM refinement near groups when Arg = 1).
void BM_HumanAwarePlan(benchmark::State& state) {
  const auto& f = GetHumanAware();
  HumanAwarePlannerOptions o = f.planner->options();
  o.refine = state.range(0) == 1;
  auto planner = HumanAwarePlanner::Create(f.map, o);
  size_t i = 0, refined = 0, n = 0;
  for (auto _ : state) {
    const auto& [s, g] = f.queries[i++ % f.queries.size()];
    auto r = planner->Plan(s, g, f.people);
    refined += r && r->refined;
    ++n;
    benchmark::DoNotOptimize(r);
  }
  state.counters["refined_fraction"] = n ? static_cast<double>(refined) / n : 0.0;
  state.SetLabel(o.refine ? "static + SFM refinement" : "static only");
}
BENCHMARK(BM_HumanAwarePlan)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
