// Grid A* (core/nav/grid_astar.h) vs Boost Graph Library astar_search on the same 8-connected
// grid graph, edge costs and Euclidean heuristic: the Moving AI arena map and its 160 scenario
// queries (../shared/data/movingai), with an empty cost layer and with a synthetic cost layer.
// Setup checks that both planners return the same cost on every query (aborts otherwise).
#include <benchmark/benchmark.h>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/astar_search.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "semnav/core/nav/grid_astar.h"
#include "semnav/core/nav/movingai.h"

namespace {

using namespace semnav::nav;
using Graph = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS, boost::no_property,
                                    boost::property<boost::edge_weight_t, double>>;
using Vertex = boost::graph_traits<Graph>::vertex_descriptor;

struct Fixture {
  TraversabilityGrid grid;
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
          if (with_cost) w += o.cost_weight * step * 0.5 * (g.cost[g.Index(u)] + g.cost[g.Index(v)]);
          boost::add_edge(g.Index(u), g.Index(v), w, graph);
        }
    }
}

struct FoundGoal {};
struct GoalVisitor : boost::default_astar_visitor {
  Vertex goal;
  explicit GoalVisitor(Vertex g) : goal(g) {}
  void examine_vertex(Vertex u, const Graph&) const {
    if (u == goal) throw FoundGoal{};
  }
};

struct EuclidHeuristic : boost::astar_heuristic<Graph, double> {
  int width;
  Eigen::Vector2i goal;
  double scale;
  EuclidHeuristic(int w, Eigen::Vector2i g, double s) : width(w), goal(g), scale(s) {}
  double operator()(Vertex v) const {
    const double dx = static_cast<int>(v % width) - goal.x(), dy = static_cast<int>(v / width) - goal.y();
    return scale * std::sqrt(dx * dx + dy * dy);
  }
};

double BglCost(const Graph& graph, const TraversabilityGrid& g, const MovingAiProblem& p,
               const GridAStarOptions& o, std::vector<double>& dist, std::vector<Vertex>& pred) {
  const Vertex s = g.Index(p.start), t = g.Index(p.goal);
  dist.assign(boost::num_vertices(graph), std::numeric_limits<double>::infinity());
  pred.resize(boost::num_vertices(graph));
  try {
    boost::astar_search(graph, s, EuclidHeuristic(g.width, p.goal, o.length_weight * g.resolution),
                        boost::visitor(GoalVisitor(t))
                            .distance_map(boost::make_iterator_property_map(
                                dist.begin(), boost::get(boost::vertex_index, graph)))
                            .predecessor_map(boost::make_iterator_property_map(
                                pred.begin(), boost::get(boost::vertex_index, graph))));
  } catch (const FoundGoal&) {
  }
  return dist[t];
}

void Init(Fixture& f) {
  {
    const std::string dir = std::string(SEMNAV_SHARED_DATA) + "/movingai/";
    auto map = LoadMovingAiMap(dir + "arena.map");
    auto scen = LoadMovingAiScenario(dir + "arena.map.scen");
    if (!map || !scen) {
      std::fprintf(stderr, "nav_bench: Moving AI arena data absent under %s\n", dir.c_str());
      std::exit(1);
    }
    f.grid = *map;
    f.problems = *scen;
    // Synthetic cost layer: smooth bumps, >= 0 (stands in for safety/disturbance costs).
    f.grid.cost.resize(f.grid.blocked.size());
    for (int r = 0; r < f.grid.height; ++r)
      for (int c = 0; c < f.grid.width; ++c)
        f.grid.cost[f.grid.Index({c, r})] = 1.0 + std::sin(0.3 * c) * std::cos(0.25 * r);
    const GridAStarOptions o;
    for (int k = 0; k < 2; ++k) {
      BuildGraph(f.grid, k == 1, o, f.graph[k]);
      TraversabilityGrid g = f.grid;
      if (k == 0) g.cost.clear();
      std::vector<double> dist;
      std::vector<Vertex> pred;
      for (const auto& p : f.problems) {
        auto mine = PlanGridPath(g, p.start, p.goal, o);
        const double theirs = BglCost(f.graph[k], g, p, o, dist, pred);
        if (!mine || std::abs(mine->cost - theirs) > 1e-9) {
          std::fprintf(stderr, "nav_bench: planners disagree (cost layer %d): %g vs %g\n", k,
                       mine ? mine->cost : -1.0, theirs);
          std::exit(1);
        }
      }
    }
  }
}

const Fixture& Get() {
  static Fixture f;  // built in place: BGL graphs are not copied
  static const bool initialized = (Init(f), true);
  (void)initialized;
  return f;
}

void BM_GridAStar(benchmark::State& state) {
  const Fixture& f = Get();
  TraversabilityGrid g = f.grid;
  if (state.range(0) == 0) g.cost.clear();
  size_t i = 0;
  for (auto _ : state) {
    const auto& p = f.problems[i++ % f.problems.size()];
    auto r = PlanGridPath(g, p.start, p.goal);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(state.range(0) ? "arena, cost layer" : "arena, no cost layer");
}
BENCHMARK(BM_GridAStar)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_BglAStar(benchmark::State& state) {
  const Fixture& f = Get();
  TraversabilityGrid g = f.grid;
  if (state.range(0) == 0) g.cost.clear();
  const GridAStarOptions o;
  std::vector<double> dist;
  std::vector<Vertex> pred;
  size_t i = 0;
  for (auto _ : state) {
    const auto& p = f.problems[i++ % f.problems.size()];
    benchmark::DoNotOptimize(BglCost(f.graph[state.range(0)], g, p, o, dist, pred));
  }
  state.SetLabel(state.range(0) ? "arena, cost layer" : "arena, no cost layer");
}
BENCHMARK(BM_BglAStar)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
