// People perception benchmarks: laser leg detection on one front scan and torso detection on one
// back scan of the simulated office with people (config/people_detectors.txt parameters).
// Tracking benchmarks may be added to this file as further functions.
#include <benchmark/benchmark.h>

#include <optional>

#include "semnav/core/people/laser_detectors.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace {

struct OfficeScans {
  semnav::LaserScan front, back;
};

// The office after 2 s of sim time (Alice in front of the robot, Dana walking).
const OfficeScans& Scans() {
  static const OfficeScans scans = [] {
    auto world = semnav::sim::ParseWorld(semnav::sim::DefaultWorldJson());
    semnav::sim::SimulatorOptions o;
    o.enable_camera = false;
    o.enable_skeletons = false;
    auto sim = semnav::sim::Simulator::Create(*world, o);
    OfficeScans s;
    while ((*sim)->time() < 2.0) {
      (*sim)->Step();
      if (auto f = (*sim)->TakeFrontScan()) s.front = *f;
      if (auto b = (*sim)->TakeBackScan()) s.back = *b;
    }
    return s;
  }();
  return scans;
}

semnav::people::DetectorParams Params() {
  auto p = semnav::people::LoadDetectorParams(std::string(SEMNAV_SOURCE_DIR) + "/config/people_detectors.txt");
  return p ? *p : semnav::people::DetectorParams{};
}

void BM_LegDetectFrontScan(benchmark::State& state) {
  auto model = Params().Get("legs");
  if (!model) return state.SkipWithError("no legs model");
  auto det = semnav::people::LegDetector::Create({}, *model);
  const auto& scan = Scans().front;
  size_t n = 0;
  for (auto _ : state) {
    auto d = det->Detect(scan);
    n = d.size();
    benchmark::DoNotOptimize(d);
  }
  state.counters["detections"] = static_cast<double>(n);
  state.counters["beams"] = static_cast<double>(scan.ranges.size());
}
BENCHMARK(BM_LegDetectFrontScan)->Unit(benchmark::kMicrosecond);

void BM_TorsoDetectBackScan(benchmark::State& state) {
  auto model = Params().Get("torso");
  if (!model) return state.SkipWithError("no torso model");
  auto det = semnav::people::TorsoDetector::Create({}, *model);
  const auto& scan = Scans().back;
  size_t n = 0;
  for (auto _ : state) {
    auto d = det->Detect(scan);
    n = d.size();
    benchmark::DoNotOptimize(d);
  }
  state.counters["detections"] = static_cast<double>(n);
  state.counters["beams"] = static_cast<double>(scan.ranges.size());
}
BENCHMARK(BM_TorsoDetectBackScan)->Unit(benchmark::kMicrosecond);

}  // namespace
