// Mapping front-end speed (paper §3.1 plane landmarks, §3 wall lines), in one program:
//  - Planes/<cloud>/semnav: semnav::mapping::ExtractPlanesOrganized (the cell segmenter,
//    then the refit, hulls and covariances) on each of the 5 organized 640x480 PCL clouds in
//    ../shared/data/pcd, with the real-data options of `semnav-eval planes` (eval/planes.cpp:
//    1000 min inliers; the smoothing and curvature options there are PCL's);
//  - Planes/<cloud>/pcl_full: PCL's plain pipeline on the same cloud (IntegralImageNormalEstimation
//    AVERAGE_3D_GRADIENT, the method semnav uses, same depth-change factor and smoothing window,
//    + OrganizedMultiPlaneSegmentation::segmentAndRefine with the same min inliers / angular /
//    distance / curvature thresholds), i.e. semnav minus the point copy, refit and hulls;
//  - Planes/<cloud>/pcl_normals and Planes/<cloud>/pcl_segment: the two PCL steps timed alone
//    (segmentation on normals computed once outside the timed loop);
//  - Lines/sim_front_scan: ExtractLines (default options) on the front laser scan the simulator
//    renders from the default office world's start pose.
// The four plane cases of a cloud run back to back so their ratio sees the same machine load.
// Counters: planes / regions found (a sanity check that both sides do the same work).
// Without the shared data (SEMNAV_SHARED_DATA undefined or the directory missing) the plane
// cases SkipWithError. Run: build/bench/semnav_mapping_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace {

using semnav::mapping::PlaneExtractionOptions;

constexpr std::array<const char*, 5> kClouds = {
    "table_scene_mug_stereo_textured.pcd", "milk_cartoon_all_small_clorox.pcd",
    "frame_20121214T142255.814212.pcd", "frame_20121214T142256.068683.pcd",
    "frame_20121214T142256.332395.pcd"};

// Same as RunPlanes in eval/planes.cpp (keep in sync).
PlaneExtractionOptions EvalRealDataOptions() {
  PlaneExtractionOptions opt;
  opt.normal_smoothing_size = 10.0f;
  opt.depth_dependent_smoothing = false;
  opt.min_inliers = 1000;
  opt.max_curvature = 0.02;
  opt.segmenter = semnav::mapping::PlaneSegmenter::kCells;  // the PCL cases build their own
  return opt;
}

struct Cloud {
  pcl::PointCloud<pcl::PointXYZ>::Ptr pcl;
  std::vector<Eigen::Vector3f> points;  // what semnav takes (as semnav-eval builds it)
  pcl::PointCloud<pcl::Normal>::Ptr normals;  // for the segmentation-only case
  std::string error;
};

pcl::PointCloud<pcl::Normal>::Ptr ComputeNormals(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud,
                                                 const PlaneExtractionOptions& o) {
  auto normals = pcl::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
  ne.setMaxDepthChangeFactor(o.normal_max_depth_change);
  ne.setNormalSmoothingSize(o.normal_smoothing_size);
  ne.setDepthDependentSmoothing(o.depth_dependent_smoothing);
  ne.setInputCloud(cloud);
  ne.compute(*normals);
  return normals;
}

size_t Segment(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud,
               const pcl::PointCloud<pcl::Normal>::ConstPtr& normals, const PlaneExtractionOptions& o) {
  pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label> mps;
  mps.setMinInliers(static_cast<unsigned>(o.min_inliers));
  mps.setAngularThreshold(o.angular_threshold);
  mps.setDistanceThreshold(o.distance_threshold);
  mps.setMaximumCurvature(o.max_curvature);
  mps.setInputNormals(normals);
  mps.setInputCloud(cloud);
  std::vector<pcl::PlanarRegion<pcl::PointXYZ>, Eigen::aligned_allocator<pcl::PlanarRegion<pcl::PointXYZ>>>
      regions;
  std::vector<pcl::ModelCoefficients> coefficients;
  std::vector<pcl::PointIndices> inliers, label_indices, boundary_indices;
  auto labels = pcl::make_shared<pcl::PointCloud<pcl::Label>>();
  mps.segmentAndRefine(regions, coefficients, inliers, labels, label_indices, boundary_indices);
  benchmark::DoNotOptimize(regions.data());
  benchmark::DoNotOptimize(inliers.data());
  benchmark::ClobberMemory();
  return regions.size();
}

// Loaded once per file (the benchmark function is called several times per case).
const Cloud& GetCloud(int i) {
  static std::map<int, Cloud> cache;
  if (auto it = cache.find(i); it != cache.end()) return it->second;
  Cloud c;
#ifdef SEMNAV_SHARED_DATA
  const std::filesystem::path path = std::filesystem::path(SEMNAV_SHARED_DATA) / "pcd" / kClouds[static_cast<size_t>(i)];
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  if (!std::filesystem::exists(path)) {
    c.error = "shared data missing: " + path.string();
  } else if (pcl::io::loadPCDFile(path.string(), *cloud) != 0) {
    c.error = "cannot load " + path.string();
  } else if (cloud->height <= 1 || cloud->size() != static_cast<size_t>(cloud->width) * cloud->height) {
    c.error = "not an organized cloud: " + path.string();
  } else {
    c.pcl = cloud;
    c.points.reserve(cloud->size());
    for (const auto& p : cloud->points) c.points.emplace_back(p.x, p.y, p.z);
    c.normals = ComputeNormals(cloud, EvalRealDataOptions());
  }
#else
  c.error = "SEMNAV_SHARED_DATA not defined at compile time";
#endif
  return cache.emplace(i, std::move(c)).first->second;
}

void BM_SemnavPlanes(benchmark::State& state, int i) {
  const Cloud& c = GetCloud(i);
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto opt = EvalRealDataOptions();
  const int w = static_cast<int>(c.pcl->width), h = static_cast<int>(c.pcl->height);
  size_t planes = 0;
  for (auto _ : state) {
    auto out = semnav::mapping::ExtractPlanesOrganized(w, h, c.points, opt);
    benchmark::DoNotOptimize(out);
    if (!out) {
      state.SkipWithError(out.error().message.c_str());
      break;
    }
    planes = out->size();
  }
  state.counters["planes"] = static_cast<double>(planes);
}

void BM_PclFull(benchmark::State& state, int i) {
  const Cloud& c = GetCloud(i);
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto opt = EvalRealDataOptions();
  size_t regions = 0;
  for (auto _ : state) {
    auto normals = ComputeNormals(c.pcl, opt);
    benchmark::DoNotOptimize(normals->points.data());
    regions = Segment(c.pcl, normals, opt);
  }
  state.counters["planes"] = static_cast<double>(regions);
}

void BM_PclNormals(benchmark::State& state, int i) {
  const Cloud& c = GetCloud(i);
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto opt = EvalRealDataOptions();
  for (auto _ : state) {
    auto normals = ComputeNormals(c.pcl, opt);
    benchmark::DoNotOptimize(normals->points.data());
    benchmark::ClobberMemory();
  }
}

void BM_PclSegment(benchmark::State& state, int i) {
  const Cloud& c = GetCloud(i);
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto opt = EvalRealDataOptions();
  size_t regions = 0;
  for (auto _ : state) regions = Segment(c.pcl, c.normals, opt);
  state.counters["planes"] = static_cast<double>(regions);
}

void BM_ExtractLines(benchmark::State& state) {
  auto world = semnav::sim::ParseWorld(semnav::sim::DefaultWorldJson());
  if (!world) {
    state.SkipWithError(world.error().message.c_str());
    return;
  }
  semnav::sim::SimulatorOptions so;
  so.enable_camera = false;  // the laser does not depend on it; saves the RGB-D render
  so.enable_skeletons = false;
  auto sim = semnav::sim::Simulator::Create(*world, so);
  if (!sim) {
    state.SkipWithError(sim.error().message.c_str());
    return;
  }
  std::optional<semnav::LaserScan> scan;
  for (int k = 0; k < 10 && !scan; ++k) {  // no command: the base stays at the start pose
    (*sim)->Step();
    scan = (*sim)->TakeFrontScan();
  }
  if (!scan) {
    state.SkipWithError("simulator produced no front scan in 10 steps");
    return;
  }
  const semnav::mapping::LineExtractionOptions lo;
  size_t lines = 0;
  for (auto _ : state) {
    auto out = semnav::mapping::ExtractLines(*scan, lo, /*seed=*/1);
    benchmark::DoNotOptimize(out);
    lines = out.size();
  }
  state.counters["lines"] = static_cast<double>(lines);
  state.counters["beams"] = static_cast<double>(scan->ranges.size());
}

// Registered at static initialization (before benchmark_main's main): named by cloud file.
const bool kRegistered = [] {
  for (int i = 0; i < static_cast<int>(kClouds.size()); ++i) {
    const std::string stem = std::filesystem::path(kClouds[static_cast<size_t>(i)]).stem().string();
    const std::string base = "Planes/" + stem + "/";
    benchmark::RegisterBenchmark((base + "semnav").c_str(), BM_SemnavPlanes, i)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((base + "pcl_full").c_str(), BM_PclFull, i)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((base + "pcl_normals").c_str(), BM_PclNormals, i)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((base + "pcl_segment").c_str(), BM_PclSegment, i)->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("Lines/sim_front_scan", BM_ExtractLines)->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
