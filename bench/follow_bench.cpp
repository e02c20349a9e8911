// Person following speed: one planning cycle of the tree-search follower (must stay well inside
// the 25 ms control period on one core) and one tracker update per scan.
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <random>

#include "semnav/core/follow/follower.h"
#include "semnav/core/people/tracker.h"

namespace {

using namespace semnav;

// A 3 m wide corridor along +x seen by a 270 deg, 1081-beam scan from the origin.
LaserScan CorridorScan() {
  LaserScan s;
  s.angle_min = -2.35619449;
  s.angle_increment = 0.00436332313;
  s.range_min = 0.1;
  s.range_max = 30.0;
  s.ranges.resize(1081);
  for (size_t i = 0; i < s.ranges.size(); ++i) {
    const double a = s.BeamAngle(i);
    const double sy = std::sin(a);
    double r = std::numeric_limits<double>::infinity();
    if (std::abs(sy) > 1e-6) r = 1.5 / std::abs(sy);
    s.ranges[i] = static_cast<float>(std::min(r, 30.0));
  }
  return s;
}

// A 20 x 20 m grid (5 cm cells) centred on the origin, occupied where `occupied(cell centre)`.
template <typename Pred>
OccupancyGrid GridWhere(Pred occupied) {
  OccupancyGrid g;
  g.resolution = 0.05;
  g.origin = {-10, -10};
  g.width = g.height = 400;
  g.cells.assign(400 * 400, OccupancyGrid::kFree);
  for (int row = 0; row < 400; ++row)
    for (int col = 0; col < 400; ++col)
      if (occupied(g.CellCenter(col, row))) g.cells[row * 400 + col] = OccupancyGrid::kOccupied;
  return g;
}

OccupancyGrid CorridorGrid() {
  return GridWhere([](const Eigen::Vector2d& c) { return std::abs(std::abs(c.y()) - 1.5) < 0.05; });
}

// Plans `in` once per iteration; reports the tree's size.
void RunPlans(benchmark::State& state, const follow::FollowInput& in) {
  follow::PersonFollower follower;
  std::int64_t nodes = 0;
  for (auto _ : state) {
    auto plan = follower.Plan(in);
    benchmark::DoNotOptimize(plan);
    nodes = plan ? plan->nodes : 0;
  }
  state.counters["nodes"] = static_cast<double>(nodes);
}

void PlanCycle(benchmark::State& state, bool with_obstacles) {
  const LaserScan scan = CorridorScan();
  const OccupancyGrid grid = CorridorGrid();
  follow::FollowInput in;
  in.robot_pose = {0, 0, 0};
  in.robot_velocity = {0.7, 0.1};
  in.target.state << 1.2, 0.1, 0.9, 0.05;
  in.target.confirmed = true;
  if (with_obstacles) {
    in.scan = &scan;
    in.map = &grid;
  }
  RunPlans(state, in);
}
void BM_FollowPlan(benchmark::State& state) { PlanCycle(state, true); }
void BM_FollowPlanNoObstacles(benchmark::State& state) { PlanCycle(state, false); }
BENCHMARK(BM_FollowPlan)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FollowPlanNoObstacles)->Unit(benchmark::kMillisecond);

// The robot in a 0.9 m door opening (wall across x = 0, 0.1 m thick), the person 1.5 m ahead in
// the room: most tree nodes lie within the contact check's exact range of the frame.
void BM_FollowPlanDoorway(benchmark::State& state) {
  const OccupancyGrid g = GridWhere(
      [](const Eigen::Vector2d& c) { return std::abs(c.x()) < 0.05 && std::abs(c.y()) > 0.45; });
  follow::FollowInput in;
  in.robot_pose = {0, 0.05, 0.05};
  in.robot_velocity = {0.3, 0.0};
  in.target.state << 1.5, 0.1, 0.5, 0.0;
  in.target.confirmed = true;
  in.map = &g;
  RunPlans(state, in);
}
BENCHMARK(BM_FollowPlanDoorway)->Unit(benchmark::kMillisecond);

// One tracker update with 5 people and 3 clutter detections per scan.
void BM_TrackerUpdate(benchmark::State& state) {
  people::PeopleTracker tracker;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.03);
  std::uniform_real_distribution<double> u(-8, 8);
  double t = 0;
  for (auto _ : state) {
    std::vector<people::Detection> ds;
    for (int i = 0; i < 5; ++i) {
      people::Detection d;
      d.position = {1.0 + i + 0.5 * t + n(rng), -2.0 + i + n(rng)};
      ds.push_back(d);
    }
    for (int i = 0; i < 3; ++i) {
      people::Detection d;
      d.position = {u(rng), u(rng)};
      ds.push_back(d);
    }
    benchmark::DoNotOptimize(tracker.Update(t, {0, 0, 0}, ds));
    t += 0.025;
  }
  state.counters["tracks"] = static_cast<double>(tracker.Tracks().size());
}
BENCHMARK(BM_TrackerUpdate)->Unit(benchmark::kMicrosecond);

}  // namespace
