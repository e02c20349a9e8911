// Semantic SLAM speed: one AddKeyframeMeasurements call (prediction, JCBB association, factors,
// sliding-window or full Ceres solve, marginal covariances) on a synthetic room loop: a 6 m x 5 m
// room (4 walls seen as planes + laser lines, two coplanar tables) driven around 0.35 m per
// keyframe with noisy odometry. Each benchmark iteration is one keyframe; the map is rebuilt
// (untimed) every `kf_per_run` keyframes, so the time is averaged over a map growing from empty
// to that many keyframes (full solves included, every SlamOptions::full_solve_every).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "semnav/core/slam/models.h"
#include "semnav/core/slam/semantic_slam.h"

namespace {

using namespace semnav;
using mapping::LineMeasurement;
using mapping::PlaneMeasurement;

struct Surface {
  bool table = false;
  Eigen::Vector2d a, b;  // wall: end points; table: centre, half-size
  Eigen::Vector4d plane;
};

std::vector<Surface> Room() {
  std::vector<Surface> s;
  auto wall = [&](Eigen::Vector2d a, Eigen::Vector2d b) {
    const Eigen::Vector2d d = (b - a).normalized();
    const Eigen::Vector3d n(-d.y(), d.x(), 0);
    s.push_back({false, a, b, Eigen::Vector4d(n.x(), n.y(), 0, -n.head<2>().dot(a))});
  };
  wall({0, 0}, {6, 0});
  wall({6, 0}, {6, 5});
  wall({6, 5}, {0, 5});
  wall({0, 5}, {0, 0});
  s.push_back({true, {2.5, 2.5}, {0.5, 0.3}, {0, 0, 1, -0.75}});
  s.push_back({true, {4.0, 2.5}, {0.5, 0.3}, {0, 0, 1, -0.75}});
  return s;
}

void Measure(const std::vector<Surface>& room, const Eigen::Vector3d& x, std::mt19937* rng,
             std::vector<PlaneMeasurement>* planes, std::vector<LineMeasurement>* lines) {
  std::normal_distribution<double> g;
  const Pose2 inv = Inverse(slam::ToPose(x));
  for (const Surface& s : room) {
    std::vector<Eigen::Vector3d> hull_map;
    Eigen::Vector2d p0, p1;
    if (!s.table) {
      const Eigen::Vector2d d = (s.b - s.a).normalized();
      const double len = (s.b - s.a).norm(), t = d.dot(x.head<2>() - s.a);
      const double dist = std::abs(s.plane.head<2>().dot(x.head<2>()) + s.plane(3));
      if (dist > 3.5) continue;
      const double half = std::sqrt(3.5 * 3.5 - dist * dist);
      const double t0 = std::max(0.0, t - half), t1 = std::min(len, t + half);
      if (t1 - t0 < 0.3) continue;
      p0 = s.a + t0 * d;
      p1 = s.a + t1 * d;
      hull_map = {{p0.x(), p0.y(), 0}, {p1.x(), p1.y(), 0}, {p1.x(), p1.y(), 2.5}, {p0.x(), p0.y(), 2.5}};
    } else {
      if ((s.a - x.head<2>()).norm() > 4.0) continue;
      for (auto [u, v] : {std::pair{-s.b.x(), -s.b.y()}, {s.b.x(), -s.b.y()}, {s.b.x(), s.b.y()},
                          {-s.b.x(), s.b.y()}})
        hull_map.push_back({s.a.x() + u, s.a.y() + v, 0.75});
    }
    PlaneMeasurement pm;
    Eigen::Vector4d z = slam::PredictPlane(x, s.plane).h;
    z.head<3>() += 0.004 * Eigen::Vector3d(g(*rng), g(*rng), g(*rng));
    z.head<3>().normalize();
    z(3) += 0.008 * g(*rng);
    pm.coefficients = z;
    pm.covariance = Eigen::Vector4d(1.6e-5, 1.6e-5, 1.6e-5, 6.4e-5).asDiagonal();
    for (const auto& p : hull_map) {
      const Eigen::Vector2d b = TransformPoint(inv, p.head<2>());
      pm.hull.push_back({b.x(), b.y(), p.z()});
    }
    planes->push_back(pm);
    if (s.table) continue;
    LineMeasurement lm;
    double alpha = std::atan2(z.y(), z.x()), r = -z(3);
    if (r < 0) {
      alpha += M_PI;
      r = -r;
    }
    lm.alpha = WrapAngle(alpha + 0.003 * g(*rng));
    lm.range = r + 0.01 * g(*rng);
    lm.covariance = Eigen::Vector2d(9e-6, 1e-4).asDiagonal();
    lm.from = TransformPoint(inv, p0);
    lm.to = TransformPoint(inv, p1);
    lines->push_back(lm);
  }
}

// Keyframe poses of laps around the room, 0.35 m / 0.3 rad apart.
std::vector<Eigen::Vector3d> LoopPoses(int n) {
  const std::vector<Eigen::Vector2d> loop = {{1, 0.9}, {5.1, 0.9}, {5.1, 4.1}, {1, 4.1}};
  std::vector<Eigen::Vector3d> out;
  Eigen::Vector3d x(1, 0.9, 0);
  for (size_t i = 0; static_cast<int>(out.size()) < n; i = (i + 1) % loop.size()) {
    const Eigen::Vector2d target = loop[(i + 1) % loop.size()];
    double turn = WrapAngle(std::atan2(target.y() - x.y(), target.x() - x.x()) - x.z());
    while (std::abs(turn) > 1e-9) {
      const double d = std::clamp(turn, -0.3, 0.3);
      x.z() = WrapAngle(x.z() + d);
      turn -= d;
      out.push_back(x);
    }
    double dist = (target - x.head<2>()).norm();
    while (dist > 1e-9) {
      const double d = std::min(0.35, dist);
      x.head<2>() += d * Eigen::Vector2d(std::cos(x.z()), std::sin(x.z()));
      dist -= d;
      out.push_back(x);
    }
  }
  out.resize(n);
  return out;
}

void BM_SlamKeyframeUpdate(benchmark::State& state) {
  const int kf_per_run = static_cast<int>(state.range(0));
  const std::vector<Surface> room = Room();
  const std::vector<Eigen::Vector3d> poses = LoopPoses(kf_per_run);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::optional<slam::SemanticSlam> slam;
  int k = kf_per_run;
  Pose2 odo;
  Eigen::Vector3d prev;
  int measurements = 0;
  for (auto _ : state) {
    if (k == kf_per_run) {
      state.PauseTiming();
      slam.emplace(*slam::SemanticSlam::Create({}));
      k = 0;
      odo = slam::ToPose(poses[0]);
      prev = poses[0];
      state.ResumeTiming();
    }
    state.PauseTiming();
    const Eigen::Vector3d& x = poses[k];
    const Pose2 u = Compose(Inverse(slam::ToPose(prev)), slam::ToPose(x));
    const double ds = std::hypot(u.x, u.y);
    odo = Compose(odo, {u.x + 0.03 * ds * g(rng), u.y, u.theta + 0.03 * std::abs(u.theta) * g(rng) +
                                                             0.03 * ds * g(rng)});
    prev = x;
    slam->AddOdometry({static_cast<double>(k), odo, {}});
    std::vector<PlaneMeasurement> planes;
    std::vector<LineMeasurement> lines;
    Measure(room, x, &rng, &planes, &lines);
    measurements += static_cast<int>(planes.size() + lines.size());
    state.ResumeTiming();
    auto s = slam->AddKeyframeMeasurements(static_cast<double>(k), planes, lines);
    benchmark::DoNotOptimize(s);
    if (!s) state.SkipWithError("AddKeyframeMeasurements failed");
    ++k;
  }
  state.counters["measurements_per_kf"] =
      benchmark::Counter(measurements, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SlamKeyframeUpdate)->Arg(60)->Arg(200)->Unit(benchmark::kMillisecond);

}  // namespace
