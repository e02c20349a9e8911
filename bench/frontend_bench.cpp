// The mapping front end per keyframe, as the server's mapping worker runs it
// (server/mapping_worker.cpp ProcessFrame): door signs on every camera frame (detect, read,
// range), and on a keyframe plane extraction (segmentation, refit, hulls, covariances), wall
// lines from the front laser, then the SLAM update (association by JCBB, factors, solve, marginal
// covariances). The frames are the simulated office's: the robot drives from its start down the
// corridor behind the user (0.35 m/s, weaving about its middle) for kDriveSeconds of sim time; the
// camera frames, front scans and odometry are rendered once, untimed, and replayed through a fresh
// front end per iteration. Counters: per-keyframe milliseconds of CPU time (median and p99) of the
// whole front end and of each stage, and signs_frame_p50_ms, the door-sign step on any camera
// frame, for the default plane segmenter (PCL) and the cell segmenter.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/signs/sign_observer.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace {

using namespace semnav;
// Process CPU time (the program runs one thread; OpenCV's or Tesseract's workers count too), so
// the figures do not depend on what else the machine runs.
struct Clock {
  using time_point = double;  // s
  static double now() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  }
};

constexpr double kDriveSeconds = 30.0;  // s of sim time

struct Recorded {
  std::vector<Odometry> odometry;  // since the previous camera frame
  std::shared_ptr<const RgbdFrame> frame;
  std::optional<LaserScan> scan;  // the newest front scan at the frame
};

const std::vector<Recorded>& Drive() {
  static const std::vector<Recorded> drive = [] {
    auto world = sim::ParseWorld(sim::DefaultWorldJson());
    if (!world) std::abort();
    sim::SimulatorOptions o;
    o.enable_skeletons = false;
    auto simulator = sim::Simulator::Create(*world, o);
    if (!simulator) std::abort();
    auto& s = **simulator;
    std::vector<Recorded> out;
    Recorded next;
    std::optional<LaserScan> scan;
    s.SetUserGoal({19.0, 0.5});  // the user walks ahead, down the corridor
    while (s.time() < kDriveSeconds) {
      // Down the corridor's middle line (y = 0.5 m), weaving +-0.3 m about it.
      const Pose2 p = s.true_pose();
      const double y_goal = 0.5 + 0.3 * std::sin(0.25 * s.time());
      s.SetCommand({0.35, std::clamp(1.5 * (y_goal - p.y) - 2.0 * p.theta, -0.5, 0.5)});
      s.Step();
      next.odometry.push_back(s.odometry());
      if (auto f = s.TakeFrontScan()) scan = std::move(*f);
      if (auto f = s.TakeRgbd()) {
        next.frame = std::make_shared<const RgbdFrame>(std::move(*f));
        next.scan = scan;
        out.push_back(std::move(next));
        next = Recorded{};
      }
    }
    const Pose2 end = s.true_pose();
    std::cerr << "drive: " << out.size() << " camera frames, from (2.0, 0.5) to (" << end.x << ", "
              << end.y << "), " << s.contact_count() << " contacts\n";
    return out;
  }();
  return drive;
}

double Ms(double a, double b) { return 1e3 * (b - a); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
}

void BM_MappingFrontEnd(benchmark::State& state, mapping::PlaneSegmenter segmenter) {
  const auto& drive = Drive();
  mapping::PlaneExtractionOptions planes_options;
  planes_options.segmenter = segmenter;
  const mapping::LineExtractionOptions line_options;
  std::vector<double> total, signs, planes, lines, slam_ms, signs_all;
  int keyframes = 0, landmarks = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto slam = slam::SemanticSlam::Create({});
    auto observer = signs::SignObserver::Create(SEMNAV_SOURCE_DIR "/config/sign_detector.yml");
    if (!slam || !observer) {
      state.SkipWithError("cannot create the SLAM or the sign observer");
      return;
    }
    unsigned line_seed = 1;
    keyframes = 0;
    state.ResumeTiming();
    for (const auto& r : drive) {
      for (const auto& o : r.odometry) slam->AddOdometry(o);
      const LaserScan* scan = r.scan ? &*r.scan : nullptr;
      const auto t0 = Clock::now();
      if (!slam->KeyframeStamps().empty()) {
        auto report = observer->Observe(*r.frame, scan);
        if (report && !report->measurements.empty()) {
          std::vector<slam::DoorSignObservation> obs;
          for (const auto& m : report->measurements) obs.push_back(m.ToObservation());
          (void)slam->AddDoorSigns(obs);
        }
      }
      const auto t1 = Clock::now();
      signs_all.push_back(Ms(t0, t1));
      if (!slam->KeyframeDue()) continue;
      auto p = mapping::ExtractPlanes(*r.frame, planes_options);
      const auto t2 = Clock::now();
      std::vector<mapping::LineMeasurement> l;
      if (scan) l = mapping::ExtractLines(*scan, line_options, line_seed++);
      const auto t3 = Clock::now();
      if (!p || !slam->AddKeyframeMeasurements(r.frame->stamp, *p, l)) continue;
      const auto t4 = Clock::now();
      ++keyframes;
      signs.push_back(Ms(t0, t1));
      planes.push_back(Ms(t1, t2));
      lines.push_back(Ms(t2, t3));
      slam_ms.push_back(Ms(t3, t4));
      total.push_back(Ms(t0, t4));
    }
    landmarks = static_cast<int>(slam->Landmarks().size());
  }
  state.counters["frames"] = static_cast<double>(drive.size());
  state.counters["keyframes"] = keyframes;
  state.counters["landmarks"] = landmarks;
  state.counters["p50_ms"] = Percentile(total, 0.5);
  state.counters["p99_ms"] = Percentile(total, 0.99);
  state.counters["planes_p50_ms"] = Percentile(planes, 0.5);
  state.counters["lines_p50_ms"] = Percentile(lines, 0.5);
  state.counters["slam_p50_ms"] = Percentile(slam_ms, 0.5);
  state.counters["slam_p99_ms"] = Percentile(slam_ms, 0.99);
  state.counters["signs_p50_ms"] = Percentile(signs, 0.5);
  state.counters["signs_frame_p50_ms"] = Percentile(signs_all, 0.5);
}
BENCHMARK_CAPTURE(BM_MappingFrontEnd, pcl_planes, mapping::PlaneSegmenter::kPcl)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_MappingFrontEnd, cell_planes, mapping::PlaneSegmenter::kCells)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
