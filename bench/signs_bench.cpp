// Door signs (paper 3.2): the HOG + SVM detector over the pyramid of one 640x480 camera frame, the
// Tesseract reading of one detected plate, and the whole SignObserver step (detect, read,
// measure), on a simulated office frame looking at sign 214 from 1.35 m. Uses the shipped model.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "semnav/core/signs/sign_observer.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace {

const semnav::RgbdFrame& Frame() {
  static const semnav::RgbdFrame frame = [] {
    auto world = semnav::sim::ParseWorld(semnav::sim::DefaultWorldJson());
    if (!world) std::abort();
    world->robot.start = {14.25, -0.2, 0.0};
    world->people.clear();
    auto sim = semnav::sim::Simulator::Create(*world, {});
    if (!sim) std::abort();
    (*sim)->SetCameraPan(1.5708);
    for (int i = 0; i < 40; ++i) (*sim)->Step();
    std::mt19937_64 rng(1);
    return (*sim)->RenderRgbd(&rng);
  }();
  return frame;
}

semnav::signs::SignObserver& Observer() {
  static semnav::signs::SignObserver observer = [] {
    auto o = semnav::signs::SignObserver::Create(SEMNAV_SOURCE_DIR "/config/sign_detector.yml");
    if (!o) std::abort();
    return std::move(*o);
  }();
  return observer;
}

void BM_DetectSigns(benchmark::State& state) {
  const auto view = semnav::signs::ViewOf(Frame());
  for (auto _ : state) {
    auto d = Observer().detector().Detect(view, Observer().options().detector);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DetectSigns)->Unit(benchmark::kMillisecond);

// The same search, only the windows the frame's depth allows (SignSearchGateOptions).
void BM_DetectSignsDepthGated(benchmark::State& state) {
  const auto view = semnav::signs::ViewOf(Frame());
  for (auto _ : state) {
    auto d = Observer().detector().Detect(
        view, Observer().options().detector,
        semnav::signs::MakeSignSearchGate(Frame(), Observer().options().gate));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DetectSignsDepthGated)->Unit(benchmark::kMillisecond);

void BM_ReadSign(benchmark::State& state) {
  auto d =
      Observer().detector().Detect(semnav::signs::ViewOf(Frame()), Observer().options().detector);
  if (!d || d->empty()) {
    state.SkipWithError("no sign detected in the bench frame");
    return;
  }
  const auto b = d->front().box;
  const auto patch = semnav::signs::Crop(semnav::signs::ViewOf(Frame()),
                                         {b.x - b.width * 15 / 100, b.y - b.height * 15 / 100,
                                          b.width * 130 / 100, b.height * 130 / 100});
  auto reader = semnav::signs::SignReader::Create();
  if (!reader) std::abort();
  for (auto _ : state) {
    auto r = reader->Read(patch.View());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ReadSign)->Unit(benchmark::kMillisecond);

void BM_ObserveFrame(benchmark::State& state) {
  for (auto _ : state) {
    auto r = Observer().Observe(Frame());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ObserveFrame)->Unit(benchmark::kMillisecond);

void BM_ObserveFrameUngated(benchmark::State& state) {
  semnav::signs::SignObserverOptions o;
  o.gate.enabled = false;
  auto observer =
      semnav::signs::SignObserver::Create(SEMNAV_SOURCE_DIR "/config/sign_detector.yml", o);
  if (!observer) std::abort();
  for (auto _ : state) {
    auto r = observer->Observe(Frame());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ObserveFrameUngated)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
