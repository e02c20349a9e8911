// Simulator speed: one Step() with the lasers only (people, doors, base, both lasers), and one
// RGB-D camera frame (640x480) of the default office world.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace {

std::unique_ptr<semnav::sim::Simulator> MakeSim(bool camera, int tile_px = -1) {
  auto world = semnav::sim::ParseWorld(semnav::sim::DefaultWorldJson());
  if (!world) std::abort();
  semnav::sim::SimulatorOptions o;
  if (tile_px >= 0) o.camera.cast.tile_px = tile_px;
  o.enable_camera = camera;
  o.enable_skeletons = camera;
  auto sim = semnav::sim::Simulator::Create(*world, o);
  if (!sim) std::abort();
  return std::move(*sim);
}

void BM_StepLasersOnly(benchmark::State& state) {
  auto sim = MakeSim(false);
  sim->SetCommand({0.3, 0.1});
  for (auto _ : state) {
    sim->Step();
    auto s = sim->TakeFrontScan();
    benchmark::DoNotOptimize(s);
    auto b = sim->TakeBackScan();
    benchmark::DoNotOptimize(b);
  }
}
BENCHMARK(BM_StepLasersOnly)->Unit(benchmark::kMicrosecond);

void BM_FrontLaserScan(benchmark::State& state) {
  auto sim = MakeSim(false);
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    auto s = sim->RenderLaser(sim->options().front_laser, &rng);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_FrontLaserScan)->Unit(benchmark::kMicrosecond);

// Camera looking down the corridor at the user (start pose) and into the lab (tables, cans).
void BM_CameraFrame(benchmark::State& state) {
  auto sim = MakeSim(true);
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    auto f = sim->RenderRgbd(&rng);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_CameraFrame)->Unit(benchmark::kMillisecond);

// The same frame by tile size (camera.cast.tile_px); 0 is the reference, every ray through the
// scene's grid.
void BM_CameraFrameByTile(benchmark::State& state) {
  auto sim = MakeSim(true, static_cast<int>(state.range(0)));
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    auto f = sim->RenderRgbd(&rng);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_CameraFrameByTile)->Arg(0)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

void BM_SkeletonFrame(benchmark::State& state) {
  auto sim = MakeSim(true);
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    auto f = sim->RenderSkeletons(&rng);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_SkeletonFrame)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
