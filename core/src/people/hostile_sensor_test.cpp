// Perception with hostile sensor data: NaN / inf / negative / huge ranges, empty scans,
// NaN scan geometry, all-NaN and zero-size RGB-D frames, NaN detections. The leg and torso
// detectors, line extraction, plane extraction and the tracker must not crash and must not emit
// non-finite outputs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/people/laser_detectors.h"
#include "semnav/core/people/tracker.h"

namespace semnav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

LaserScan Scan(std::vector<float> ranges) {
  LaserScan s;
  s.angle_min = -M_PI / 2;
  s.angle_increment = ranges.size() > 1 ? M_PI / static_cast<double>(ranges.size() - 1) : 0.01;
  s.range_min = 0.05;
  s.range_max = 30.0;
  s.ranges = std::move(ranges);
  return s;
}

// Hostile scans: empty, one beam, all NaN / +inf / -inf / 0 / negative / huge, a mix of valid
// and invalid beams (a person-like blob among NaNs), and valid ranges with NaN geometry.
std::vector<LaserScan> HostileScans() {
  std::vector<LaserScan> out;
  out.push_back(Scan({}));
  out.push_back(Scan({1.0f}));
  for (float v : {kNaN, kInf, -kInf, 0.0f, -1.0f, 1e30f, std::numeric_limits<float>::max(),
                  std::numeric_limits<float>::denorm_min()})
    out.push_back(Scan(std::vector<float>(720, v)));
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, 5);
  std::vector<float> mixed(720);
  for (size_t i = 0; i < mixed.size(); ++i) {
    const float choices[] = {kNaN, kInf, -kInf, -3.0f, 2.0f + 0.001f * static_cast<float>(i % 7),
                             1e30f};
    mixed[i] = choices[pick(rng)];
  }
  // A leg-sized blob of valid returns in the middle of the garbage.
  for (int i = 350; i < 362; ++i) mixed[i] = 1.5f + 0.02f * std::abs(i - 356) / 6.0f;
  out.push_back(Scan(mixed));
  LaserScan geometry = Scan(std::vector<float>(720, 2.0f));
  geometry.angle_increment = std::nan("");
  out.push_back(geometry);
  geometry = Scan(std::vector<float>(720, 2.0f));
  geometry.angle_min = std::numeric_limits<double>::infinity();
  out.push_back(geometry);
  geometry = Scan(std::vector<float>(720, 2.0f));
  geometry.mount = {std::nan(""), 0.0, std::nan("")};
  out.push_back(geometry);
  geometry = Scan(std::vector<float>(720, 2.0f));
  geometry.angle_increment = 0.0;  // every beam in one direction
  out.push_back(geometry);
  return out;
}

people::FeatureModel Model(const char* name) {
  auto params = people::LoadDetectorParams(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(params.has_value()) << params.error().message;
  auto model = params->Get(name);
  EXPECT_TRUE(model.has_value());
  return *model;
}

void ExpectFinite(const people::Detection& d) {
  EXPECT_TRUE(std::isfinite(d.stamp) || d.stamp == 0.0);
  EXPECT_TRUE(d.position.allFinite()) << d.position.transpose();
  EXPECT_TRUE(d.covariance.allFinite());
  EXPECT_FALSE(std::isnan(d.score));
}

// Accepted candidates and people of every hostile scan are finite.
template <typename Detector>
void ExpectFiniteOnHostileScans(const Detector& detector) {
  int i = 0;
  for (const auto& scan : HostileScans()) {
    SCOPED_TRACE(i++);
    for (const auto& c : detector.Candidates(scan)) {
      if (c.accepted) {
        EXPECT_TRUE(c.position.allFinite());
      }
    }
    for (const auto& d : detector.Detect(scan)) ExpectFinite(d);
  }
}

TEST(HostileSensorData, LegDetectorNeverEmitsNonFinitePeople) {
  auto detector = people::LegDetector::Create({}, Model("legs"));
  ASSERT_TRUE(detector.has_value()) << detector.error().message;
  ExpectFiniteOnHostileScans(*detector);
}

TEST(HostileSensorData, TorsoDetectorNeverEmitsNonFinitePeople) {
  auto detector = people::TorsoDetector::Create({}, Model("torso"));
  ASSERT_TRUE(detector.has_value()) << detector.error().message;
  ExpectFiniteOnHostileScans(*detector);
}

TEST(HostileSensorData, LineExtractionNeverEmitsNonFiniteLines) {
  int i = 0;
  for (const auto& scan : HostileScans()) {
    SCOPED_TRACE(i++);
    for (const auto& l : mapping::ExtractLines(scan, {}, 42)) {
      EXPECT_TRUE(l.from.allFinite() && l.to.allFinite());
      EXPECT_TRUE(std::isfinite(l.alpha) && std::isfinite(l.range));
      EXPECT_TRUE(l.covariance.allFinite());
    }
  }
  // FitLine on NaN / duplicate points.
  mapping::LineMeasurement m;
  const Eigen::Vector2d nan2(std::nan(""), 0.0);
  EXPECT_FALSE(mapping::FitLine({nan2, nan2, nan2}, 0.01, &m));
  EXPECT_FALSE(mapping::FitLine({}, 0.01, &m));
  EXPECT_FALSE(mapping::FitLine({{1, 1}, {1, 1}, {1, 1}}, 0.01, &m));
}

TEST(HostileSensorData, PlaneExtractionHandlesNaNAndEmptyFrames) {
  RgbdFrame frame;
  frame.intrinsics.width = 160;
  frame.intrinsics.height = 120;
  frame.intrinsics.fx = frame.intrinsics.fy = 130.0;
  frame.intrinsics.cx = 80.0;
  frame.intrinsics.cy = 60.0;
  const Eigen::Vector3f nan3 = Eigen::Vector3f::Constant(kNaN);
  const Eigen::Vector3f inf3 = Eigen::Vector3f::Constant(kInf);
  mapping::PlaneExtractionOptions options;

  frame.points.assign(160 * 120, nan3);  // all NaN: no planes
  auto planes = mapping::ExtractPlanes(frame, options);
  ASSERT_TRUE(planes.has_value()) << planes.error().message;
  EXPECT_TRUE(planes->empty());

  frame.points.assign(160 * 120, inf3);  // all inf
  planes = mapping::ExtractPlanes(frame, options);
  if (planes) {
    EXPECT_TRUE(planes->empty());
  }

  // A wall 2 m ahead with every other row NaN and some inf points.
  frame.points.clear();
  for (int v = 0; v < 120; ++v) {
    for (int u = 0; u < 160; ++u) {
      const float z = 2.0f;
      Eigen::Vector3f p((u - 80.0f) * z / 130.0f, (v - 60.0f) * z / 130.0f, z);
      if (v % 2) p = nan3;
      if ((u * 7 + v) % 97 == 0) p = inf3;
      frame.points.push_back(p);
    }
  }
  planes = mapping::ExtractPlanes(frame, options);
  if (planes) {
    for (const auto& pl : *planes) {
      EXPECT_TRUE(pl.coefficients.allFinite());
      EXPECT_TRUE(pl.covariance.allFinite());
      EXPECT_TRUE(pl.centroid.allFinite());
      for (const auto& h : pl.hull) EXPECT_TRUE(h.allFinite());
    }
  }

  // Zero-size and inconsistent frames are errors, not crashes.
  frame.intrinsics.width = 0;
  frame.intrinsics.height = 0;
  frame.points.clear();
  planes = mapping::ExtractPlanes(frame, options);
  if (planes) {
    EXPECT_TRUE(planes->empty());
  }
  frame.intrinsics.width = 160;
  frame.intrinsics.height = 120;
  frame.points.assign(10, nan3);  // size mismatch
  EXPECT_FALSE(mapping::ExtractPlanes(frame, options).has_value());
  EXPECT_FALSE(mapping::ExtractPlanesOrganized(-1, 5, {}, options).has_value());
  auto none = mapping::ExtractPlanesOrganized(0, 0, {}, options);
  if (none) {
    EXPECT_TRUE(none->empty());
  }

  // RANSAC / least squares on NaN clouds.
  std::vector<Eigen::Vector3f> nan_cloud(500, nan3);
  auto ransac = mapping::FitPlaneRansac(nan_cloud, {}, 1);
  if (ransac) {
    EXPECT_TRUE(ransac->coefficients.allFinite());
  }
  EXPECT_FALSE(mapping::FitPlaneRansac({}, {}, 1).has_value());
  std::vector<Eigen::Vector3d> nan_cloud_d(50, Eigen::Vector3d::Constant(std::nan("")));
  auto ls = mapping::FitPlaneLeastSquares(nan_cloud_d, Eigen::Vector3d::Zero(), 0.01, 1000);
  if (ls) {
    EXPECT_TRUE(ls->coefficients.allFinite());
  }
}

TEST(HostileSensorData, TrackerIgnoresNonFiniteDetectionsAndStamps) {
  people::PeopleTracker tracker;
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  people::Detection good;
  good.position = {2.0, 0.0};
  for (int k = 0; k < 40; ++k) {
    const double t = 0.05 * k;
    std::vector<people::Detection> dets;
    good.stamp = t;
    dets.push_back(good);
    people::Detection bad = good;
    bad.position = {nan, 1.0};
    dets.push_back(bad);
    bad.position = {inf, -inf};
    dets.push_back(bad);
    bad = good;
    bad.position = {4.0, 4.0};
    bad.covariance = Eigen::Matrix2d::Constant(nan);
    dets.push_back(bad);
    bad.covariance = Eigen::Matrix2d::Zero();  // singular
    bad.position = {-3.0, 2.0};
    dets.push_back(bad);
    Pose2 robot{0.0, 0.0, 0.0};
    if (k == 20) robot = {nan, 0.0, nan};  // one bad localization
    tracker.Update(t, robot, dets);
    if (k == 25) tracker.Predict(nan);
    if (k == 26) tracker.Update(inf, {0, 0, 0}, {good});
  }
  bool found = false;
  for (const auto& t : tracker.AllTracks()) {
    EXPECT_TRUE(t.state.allFinite()) << t.id << ": " << t.state.transpose();
    EXPECT_TRUE(t.covariance.allFinite()) << t.id;
    EXPECT_TRUE(std::isfinite(t.heading)) << t.id;
    if (t.confirmed && (t.position() - Eigen::Vector2d(2.0, 0.0)).norm() < 0.3) found = true;
  }
  EXPECT_TRUE(found) << "the real person must still be tracked";
}

}  // namespace
}  // namespace semnav
