// Tests of the human-aware global planner (paper section 6.1.2): static plan on the social cost
// layer, start/goal handling, and the Social Force Model refinement.
#include "semnav/core/nav/human_aware_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "human_test_util.h"

namespace semnav::nav {
namespace {

constexpr double kPi = std::numbers::pi;

// An open room w_m x h_m (m) with a one-cell wall around it, origin at (0, 0).
std::shared_ptr<OccupancyGrid> Room(double w_m, double h_m, double res = 0.05) {
  auto g = std::make_shared<OccupancyGrid>();
  g->resolution = res;
  g->width = static_cast<int>(std::round(w_m / res));
  g->height = static_cast<int>(std::round(h_m / res));
  g->cells.assign(static_cast<size_t>(g->width) * g->height, OccupancyGrid::kFree);
  for (int r = 0; r < g->height; ++r)
    for (int c = 0; c < g->width; ++c)
      if (r == 0 || c == 0 || r == g->height - 1 || c == g->width - 1)
        g->cells[r * g->width + c] = OccupancyGrid::kOccupied;
  return g;
}

void FillRect(OccupancyGrid& g, double x0, double y0, double x1, double y1, std::int8_t v) {
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Eigen::Vector2d p = g.CellCenter(c, r);
      if (p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1) g.cells[r * g.width + c] = v;
    }
}

using testing::Person;

HumanAwarePlanner MakePlanner(std::shared_ptr<OccupancyGrid> map,
                              const HumanAwarePlannerOptions& o = {}) {
  auto p = HumanAwarePlanner::Create(map, o);
  EXPECT_TRUE(p) << p.error().message;
  return std::move(*p);
}

double MinDistance(const std::vector<Eigen::Vector2d>& path, const Eigen::Vector2d& q) {
  double best = 1e9;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d a = path[i], d = path[i + 1] - a;
    const double t =
        d.squaredNorm() > 0 ? std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0;
    best = std::min(best, (a + t * d - q).norm());
  }
  return best;
}

bool SegmentsIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                       const Eigen::Vector2d& d) {
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a), d3 = cross(d - c, a - c),
               d4 = cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

bool CrossesSegment(const std::vector<Eigen::Vector2d>& path, const Eigen::Vector2d& c,
                    const Eigen::Vector2d& d) {
  for (size_t i = 0; i + 1 < path.size(); ++i)
    if (SegmentsIntersect(path[i], path[i + 1], c, d)) return true;
  return false;
}

// Every path point lies in a free cell of the planner's inflated grid.
void ExpectCollisionFree(const HumanAwarePlanner& p, const std::vector<Eigen::Vector2d>& path,
                         bool skip_ends = false) {
  const auto& t = p.traversability();
  for (size_t i = skip_ends ? 1 : 0; i + (skip_ends ? 1 : 0) < path.size(); ++i) {
    const Eigen::Vector2i c = p.map().CellOf(path[i]);
    ASSERT_TRUE(t.InBounds(c));
    EXPECT_FALSE(t.Blocked(c)) << "point " << i << " " << path[i].transpose();
  }
}

TEST(HumanAwarePlannerTest, CreateValidates) {
  EXPECT_FALSE(HumanAwarePlanner::Create(nullptr, {}));
  auto bad = std::make_shared<OccupancyGrid>();
  bad->width = 10;
  bad->height = 10;  // cells missing
  EXPECT_FALSE(HumanAwarePlanner::Create(bad, {}));
  HumanAwarePlannerOptions o;
  o.robot_speed = 0.0;
  auto e = HumanAwarePlanner::Create(Room(4, 4), o);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().code, ErrorCode::kInvalidArgument);
  o = {};
  o.social.safety_sigma = -1.0;
  EXPECT_FALSE(HumanAwarePlanner::Create(Room(4, 4), o));
  EXPECT_TRUE(HumanAwarePlannerOptions{}.Validate());
}

TEST(HumanAwarePlannerTest, WithoutPeopleThePathIsShortest) {
  auto map = Room(12, 8);
  FillRect(*map, 5.0, 0.0, 5.5, 6.0, OccupancyGrid::kOccupied);  // a wall with a gap at the top
  const auto planner = MakePlanner(map);
  const Eigen::Vector2d start = map->CellCenter(20, 20), goal = map->CellCenter(200, 30);
  auto plan = planner.Plan(start, goal, {});
  ASSERT_TRUE(plan) << plan.error().message;
  // Same as the plain A* on the same inflated grid without a cost layer (optimal length).
  auto ref = PlanGridPath(planner.traversability(), map->CellOf(start), map->CellOf(goal));
  ASSERT_TRUE(ref);
  EXPECT_NEAR(plan->cost, ref->length, 1e-9);
  EXPECT_NEAR(plan->static_length, ref->length, 1e-9);
  EXPECT_EQ(plan->static_path.front(), start);
  EXPECT_EQ(plan->static_path.back(), goal);
  EXPECT_FALSE(plan->refined);
  EXPECT_EQ(plan->dynamic_path, plan->static_path);
  EXPECT_NEAR(plan->length, plan->static_length, 1e-12);
  EXPECT_TRUE(plan->groups.empty());
  ExpectCollisionFree(planner, plan->static_path);

  // Known optimal length in the open room: 10 cells right and 4 up = 6 + 4 sqrt(2) cells.
  auto open = MakePlanner(Room(6, 6));
  const Eigen::Vector2d a = Room(6, 6)->CellCenter(30, 30), b = Room(6, 6)->CellCenter(40, 34);
  auto p2 = open.Plan(a, b, {});
  ASSERT_TRUE(p2);
  EXPECT_NEAR(p2->static_length, 0.05 * (6 + 4 * std::sqrt(2.0)), 1e-9);
  EXPECT_NEAR(p2->cost, p2->static_length, 1e-9);  // admissible heuristic, exact objective
}

// Independent reference: Bellman-Ford sweeps (relax every legal move until nothing changes) on
// the planner's inflated grid with the social layer, same edge model as the planner.
double ReferenceCost(const TraversabilityGrid& g, const std::vector<double>& layer,
                     Eigen::Vector2i s, Eigen::Vector2i t, const GridAStarOptions& o) {
  static const Eigen::Vector2i kMoves[8] = {{1, 0}, {-1, 0}, {0, 1},  {0, -1},
                                            {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  auto free = [&](const Eigen::Vector2i& c) { return g.InBounds(c) && !g.Blocked(c); };
  std::vector<double> d(g.blocked.size(), std::numeric_limits<double>::infinity());
  d[g.Index(s)] = 0.0;
  for (bool changed = true; changed;) {
    changed = false;
    for (int idx = 0; idx < g.width * g.height; ++idx) {
      if (!std::isfinite(d[idx])) continue;
      const Eigen::Vector2i u(idx % g.width, idx / g.width);
      for (const auto& m : kMoves) {
        const bool diag = m.x() != 0 && m.y() != 0;
        if (!free(u + m) ||
            (diag && !(free({u.x() + m.x(), u.y()}) && free({u.x(), u.y() + m.y()}))))
          continue;
        const double step = (diag ? std::sqrt(2.0) : 1.0) * g.resolution;
        const size_t v = g.Index(u + m);
        const double nd =
            d[idx] + o.length_weight * step + o.cost_weight * step * 0.5 * (layer[idx] + layer[v]);
        if (nd < d[v] - 1e-12) d[v] = nd, changed = true;
      }
    }
  }
  return d[g.Index(t)];
}

TEST(HumanAwarePlannerTest, StaticPlanIsOptimalWithSocialCosts) {
  // A* with the Euclidean heuristic scaled by length_weight stays admissible on the social layer
  // (costs >= 0): its objective equals an exhaustive Dijkstra's, for several weightings.
  auto map = Room(4.0, 2.5, 0.1);
  FillRect(*map, 1.9, 0.0, 2.1, 1.2, OccupancyGrid::kOccupied);
  const std::vector<Human> people{Person(1.2, 1.5, 0.0), Person(2.6, 1.6, kPi),
                                  Person(3.2, 0.6, 1.0)};
  for (const auto& [lw, cw] : {std::pair{1.0, 1.0}, {2.0, 0.5}, {0.5, 3.0}}) {
    HumanAwarePlannerOptions o;
    o.astar.length_weight = lw;
    o.astar.cost_weight = cw;
    o.refine = false;
    const auto planner = MakePlanner(map, o);
    const Eigen::Vector2d s = map->CellCenter(5, 5), g = map->CellCenter(34, 19);
    auto plan = planner.Plan(s, g, people);
    ASSERT_TRUE(plan) << plan.error().message;
    const double ref =
        ReferenceCost(planner.traversability(), SocialCostLayer(*map, people, o.social),
                      map->CellOf(s), map->CellOf(g), o.astar);
    EXPECT_NEAR(plan->cost, ref, 1e-9) << lw << " " << cw;
  }
}

TEST(HumanAwarePlannerTest, AvoidsPersonalSpaceWhenDetourIsCheap) {
  auto map = Room(12, 8);
  const auto planner = MakePlanner(map);
  const Eigen::Vector2d start(1.0, 4.0), goal(11.0, 4.0);
  const Human p = Person(6.0, 4.0, kPi / 2);
  auto bare = planner.Plan(start, goal, {});
  auto plan = planner.Plan(start, goal, {p});
  ASSERT_TRUE(bare && plan);
  EXPECT_LT(MinDistance(bare->static_path, p.position), 0.05);  // straight through without cost
  const double clearance = MinDistance(plan->static_path, p.position);
  EXPECT_GT(clearance, 1.2) << "passes inside the personal space";
  // The detour is cheap: far less than the safety cost of walking straight through (~6 m).
  EXPECT_LT(plan->static_length - bare->static_length, 1.5);
  double through = 0.0;
  for (double x = 1.0; x < 11.0; x += 0.001) through += 0.001 * SafetyCost({x, 4.0}, {p}, {});
  EXPECT_LT(plan->cost, bare->static_length + through);
  EXPECT_TRUE(plan->groups.empty());
  EXPECT_FALSE(plan->refined);  // a single person is no group
}

TEST(HumanAwarePlannerTest, DoesNotCrossBetweenFacingPair) {
  auto map = Room(14, 10);
  const Eigen::Vector2d start(1.0, 5.0), goal(13.0, 5.0);
  const double gap = 2.0;  // m between the two people, across the straight line
  const Human a = Person(7.0, 5.0 - gap / 2, kPi / 2, 1),
              b = Person(7.0, 5.0 + gap / 2, -kPi / 2, 2);
  HumanAwarePlannerOptions o;
  o.refine = false;
  auto plan = MakePlanner(map, o).Plan(start, goal, {a, b});
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_FALSE(CrossesSegment(plan->static_path, a.position, b.position));
  // With the disturbance term off, the safety cost alone is cheaper to cross between them: the
  // disturbance term is what keeps the path out.
  o.social.disturbance_weight = 0.0;
  auto safety_only = MakePlanner(map, o).Plan(start, goal, {a, b});
  ASSERT_TRUE(safety_only);
  EXPECT_TRUE(CrossesSegment(safety_only->static_path, a.position, b.position));
  // The same pair back to back is a weaker group: crossing costs less than when facing.
  const std::vector<Eigen::Vector2d> line{start, goal};
  EXPECT_GT(
      DisturbanceCost({7.0, 5.0}, {a, b}, o.social),
      DisturbanceCost({7.0, 5.0},
                      {Person(7.0, 5.0 - gap / 2, -kPi / 2), Person(7.0, 5.0 + gap / 2, kPi / 2)},
                      o.social));
}

TEST(HumanAwarePlannerTest, StartHuggingWallSnapsGoalDoesNotFarAway) {
  auto map = Room(6, 4);
  const auto planner = MakePlanner(map);
  // 0.12 m from the left wall's inner face: inside the 0.3 m inflation.
  const Eigen::Vector2d start(0.05 + 0.12, 2.0), goal(5.0, 2.0);
  ASSERT_TRUE(planner.traversability().Blocked(map->CellOf(start)));
  auto plan = planner.Plan(start, goal, {});
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_TRUE(plan->start_snapped);
  EXPECT_EQ(plan->static_path.front(), start);
  EXPECT_FALSE(planner.traversability().Blocked(map->CellOf(plan->static_path[1])));
  ExpectCollisionFree(planner, plan->static_path, /*skip_ends=*/true);
  // A goal slightly inside the inflation snaps too ...
  auto near_goal = planner.Plan({3.0, 2.0}, {5.95 - 0.2, 2.0}, {});
  ASSERT_TRUE(near_goal) << near_goal.error().message;
  EXPECT_TRUE(near_goal->goal_snapped);
  // ... but one deep in the inflation (more than goal_snap_radius from a free cell) does not.
  FillRect(*map, 2.5, 0.0, 3.5, 4.0, OccupancyGrid::kOccupied);
  const auto walled = MakePlanner(map);
  auto in_wall = walled.Plan({1.0, 2.0}, {3.0, 2.0}, {});
  ASSERT_FALSE(in_wall);
  EXPECT_EQ(in_wall.error().code, ErrorCode::kNotFound);
  EXPECT_NE(in_wall.error().message.find("goal"), std::string::npos);
  EXPECT_NE(in_wall.error().message.find("blocked"), std::string::npos);
  // Behind the wall: unreachable.
  auto unreachable = walled.Plan({1.0, 2.0}, {5.0, 2.0}, {});
  ASSERT_FALSE(unreachable);
  EXPECT_EQ(unreachable.error().code, ErrorCode::kNotFound);
  EXPECT_NE(unreachable.error().message.find("unreachable"), std::string::npos);
  auto start_in_wall = walled.Plan({3.0, 2.0}, {1.0, 2.0}, {});
  ASSERT_FALSE(start_in_wall);
  EXPECT_NE(start_in_wall.error().message.find("start"), std::string::npos);
}

TEST(HumanAwarePlannerTest, InvalidInputs) {
  auto map = Room(6, 4);
  const auto planner = MakePlanner(map);
  auto out = planner.Plan({-1.0, 2.0}, {3.0, 2.0}, {});
  ASSERT_FALSE(out);
  EXPECT_EQ(out.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(planner.Plan({1.0, 2.0}, {30.0, 2.0}, {}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(planner.Plan({std::nan(""), 2.0}, {3.0, 2.0}, {}).error().code,
            ErrorCode::kInvalidArgument);
  Human h = Person(2.0, 2.0, 0.0);
  h.velocity.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(planner.Plan({1.0, 2.0}, {3.0, 2.0}, {h}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(planner.Plan({1.0, 2.0}, {3.0, 2.0}, {}, {{std::nan(""), 0.0}}).error().code,
            ErrorCode::kInvalidArgument);
}

TEST(HumanAwarePlannerTest, ExtraObstaclesBlockForThisPlanOnly) {
  auto map = Room(10, 6);
  FillRect(*map, 4.0, 0.0, 6.0, 2.4, OccupancyGrid::kOccupied);  // two routes: below y=2.4 is
  FillRect(*map, 4.0, 3.6, 6.0, 6.0, OccupancyGrid::kOccupied);  // wall, a 1.2 m gap between
  const auto planner = MakePlanner(map);
  const Eigen::Vector2d s(1.0, 3.0), g(9.0, 3.0);
  auto open = planner.Plan(s, g, {});
  ASSERT_TRUE(open);
  // A line of laser hits across the gap closes it.
  std::vector<Eigen::Vector2d> hits;
  for (double y = 2.4; y <= 3.6; y += 0.05) hits.emplace_back(5.0, y);
  auto closed = planner.Plan(s, g, {}, hits);
  ASSERT_FALSE(closed);
  EXPECT_EQ(closed.error().code, ErrorCode::kNotFound);
  auto again = planner.Plan(s, g, {});  // not remembered
  ASSERT_TRUE(again);
  EXPECT_NEAR(again->static_length, open->static_length, 1e-12);
}

TEST(HumanAwarePlannerTest, RefinesNearGroupsAndStaysCollisionFree) {
  // A 3 m wide corridor with a facing pair standing at its upper side.
  auto map = Room(16, 3.1);
  const auto planner = MakePlanner(map);
  const Eigen::Vector2d start(1.0, 1.5), goal(15.0, 1.5);
  const std::vector<Human> people{Person(7.0, 2.3, 0.0, 1), Person(8.2, 2.3, kPi, 2)};
  auto plan = planner.Plan(start, goal, people);
  ASSERT_TRUE(plan) << plan.error().message;
  ASSERT_EQ(plan->groups.size(), 1u);
  EXPECT_EQ(plan->groups[0].members, (std::vector<int>{0, 1}));
  EXPECT_TRUE(plan->refined);
  ASSERT_FALSE(plan->sections.empty());
  for (const auto& s : plan->sections) {
    EXPECT_LT(s.begin, s.end);
    EXPECT_TRUE(s.replaced) << s.note;
  }
  EXPECT_EQ(plan->dynamic_path.front(), start);
  EXPECT_EQ(plan->dynamic_path.back(), goal);
  EXPECT_NE(plan->dynamic_path, plan->static_path);
  ExpectCollisionFree(planner, plan->dynamic_path);
  EXPECT_NEAR(plan->length, PathLength(plan->dynamic_path), 1e-12);
  // The simulated robot keeps its distance from the pair too.
  for (const auto& h : people) EXPECT_GT(MinDistance(plan->dynamic_path, h.position), 0.55);
  // Refinement off: the dynamic path is the static one.
  HumanAwarePlannerOptions o;
  o.refine = false;
  auto plain = MakePlanner(map, o).Plan(start, goal, people);
  ASSERT_TRUE(plain);
  EXPECT_FALSE(plain->refined);
  EXPECT_EQ(plain->dynamic_path, plain->static_path);
  EXPECT_EQ(plain->static_path, plan->static_path);
}

TEST(HumanAwarePlannerTest, FailedSimulationKeepsStaticSection) {
  auto map = Room(16, 3.1);
  HumanAwarePlannerOptions o;
  // Walls exert no force and people push hard: the simulated robot is shoved into the inflated
  // obstacles (or cannot arrive), and the static section must be kept. The Euclidean heuristic's
  // optimal path (the default) runs along the lower wall for the whole section, so the push
  // reaches the inflation (the octile one's path of equal cost stays mid-room until just before
  // the pair).
  o.sfm.obstacle_strength = 0.0;
  o.sfm.interaction_strength = 1e4;
  o.astar.heuristic = GridHeuristic::kEuclidean;
  const auto planner = MakePlanner(map, o);
  const std::vector<Human> people{Person(7.0, 2.3, 0.0, 1), Person(8.2, 2.3, kPi, 2)};
  auto plan = planner.Plan({1.0, 1.5}, {15.0, 1.5}, people);
  ASSERT_TRUE(plan);
  EXPECT_TRUE(plan->refined);
  ASSERT_FALSE(plan->sections.empty());
  EXPECT_FALSE(plan->sections[0].replaced);
  EXPECT_NE(plan->sections[0].note.find("static section kept"), std::string::npos);
  EXPECT_EQ(plan->dynamic_path, plan->static_path);
}

}  // namespace
}  // namespace semnav::nav
