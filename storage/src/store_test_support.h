// Test data and comparisons shared by the storage tests (database_test.cpp: SQLite only;
// map_store_test.cpp: every backend).
#pragma once

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "semnav/storage/map_store.h"

namespace semnav::storage {

inline OccupancyGrid MakeGrid(int w, int h, unsigned seed) {
  OccupancyGrid g;
  g.resolution = 0.05;
  g.origin = Eigen::Vector2d(-3.25, 1.125);
  g.width = w;
  g.height = h;
  std::mt19937 rng(seed);
  const std::int8_t values[] = {OccupancyGrid::kFree, OccupancyGrid::kOccupied,
                                OccupancyGrid::kUnknown, 37};
  for (int i = 0; i < w * h; ++i) g.cells.push_back(values[rng() % 4]);
  return g;
}

inline void ExpectSameGrid(const OccupancyGrid& a, const OccupancyGrid& b) {
  EXPECT_EQ(a.resolution, b.resolution);
  EXPECT_EQ(a.origin.x(), b.origin.x());
  EXPECT_EQ(a.origin.y(), b.origin.y());
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.cells, b.cells);
}

inline std::vector<double> ToVec(const Eigen::VectorXd& v) {
  return {v.data(), v.data() + v.size()};
}

inline slam::Landmark MakePlane(int id) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPlane;
  l.plane = Eigen::Vector4d(0.0, -0.6, 0.8, -0.0).normalized();
  l.plane[3] = 1.0 / 3.0 + id;
  l.hull = {{1.0 / 3.0, -2.5, 0.7},
            {1e-300, 4.9406564584124654e-324, -0.0},
            {12345.678901234567, 7.0, -1e17}};
  l.covariance_diag = Eigen::Vector4d(1e-6, 2.5e-5, std::nextafter(1.0, 2.0), 0.01);
  l.first_seen = 12.125 + id;
  l.last_seen = 99.0 / 7.0 + id;
  l.observations = 17 + id;
  return l;
}

inline slam::Landmark MakeLine(int id) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kLine;
  l.line_from = Eigen::Vector2d(-1.0 / 7.0, 2.0);
  l.line_to = Eigen::Vector2d(3.0, 0.1 + id);
  l.line_alpha = -3.0;
  l.line_range = 2.718281828459045;
  l.covariance_diag = Eigen::Vector2d(3e-4, 1e-3);
  l.first_seen = 1.0;
  l.last_seen = 2.0;
  l.observations = 3;
  return l;
}

inline slam::Landmark MakePoint(int id) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPoint;
  l.point = Eigen::Vector3d(4.5, -0.1, 1.6);
  // covariance_diag left empty (before the first covariance computation)
  l.first_seen = 5.0;
  l.last_seen = 5.0;
  l.observations = 1;
  l.label = "door 3.14";
  return l;
}

inline void ExpectSameLandmark(const slam::Landmark& a, const slam::Landmark& b) {
  SCOPED_TRACE("landmark " + std::to_string(a.id));
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.kind, b.kind);
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.plane[k]), std::bit_cast<std::uint64_t>(b.plane[k]));
  ASSERT_EQ(a.hull.size(), b.hull.size());
  for (std::size_t i = 0; i < a.hull.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(a.hull[i][k]),
                std::bit_cast<std::uint64_t>(b.hull[i][k]));
    }
  }
  EXPECT_EQ(a.line_from.x(), b.line_from.x());
  EXPECT_EQ(a.line_from.y(), b.line_from.y());
  EXPECT_EQ(a.line_to.x(), b.line_to.x());
  EXPECT_EQ(a.line_to.y(), b.line_to.y());
  EXPECT_EQ(a.line_alpha, b.line_alpha);
  EXPECT_EQ(a.line_range, b.line_range);
  EXPECT_EQ(a.point.x(), b.point.x());
  EXPECT_EQ(a.point.y(), b.point.y());
  EXPECT_EQ(a.point.z(), b.point.z());
  EXPECT_EQ(ToVec(a.covariance_diag), ToVec(b.covariance_diag));
  EXPECT_EQ(a.first_seen, b.first_seen);
  EXPECT_EQ(a.last_seen, b.last_seen);
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.label, b.label);
}

inline void ExpectSameLandmarks(const std::vector<slam::Landmark>& a,
                                const std::vector<slam::Landmark>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ExpectSameLandmark(a[i], b[i]);
}

inline std::vector<slam::Landmark> Load(const MapStore& db, const std::string& world) {
  auto r = db.LoadLandmarks(world);
  EXPECT_TRUE(r) << r.error().message;
  return r ? *r : std::vector<slam::Landmark>{};
}

inline slam::Landmark MakeObject(int id) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kObject;
  l.point = {14.31, 4.83, 0.81};
  l.label = "Can";
  l.first_seen = l.last_seen = 12.5;
  l.observations = 1;
  auto m = std::make_shared<semantic_map::ObjectModel>();
  m->label = "Can";
  m->stamp = 12.5;
  m->image_width = 640;
  m->image_height = 480;
  m->roi = {273, 323, 322, 397};
  for (int k = 0; k < 40; ++k) {
    m->keypoints.push_back(
        {280.25f + k, 330.5f + 0.5f * k, 31.f * (1 + k % 3), 3.5f * k, 1e-4f * (k + 1), k % 4});
  }
  m->descriptor_rows = 40;
  m->descriptor_cols = 32;
  for (int k = 0; k < 40 * 32; ++k)
    m->descriptors.push_back(static_cast<std::uint8_t>((k * 37) % 256));
  m->centroid = l.point;
  m->min = {14.28, 4.81, 0.765};
  m->max = {14.34, 4.85, 0.872};
  l.object = m;
  return l;
}

}  // namespace semnav::storage
