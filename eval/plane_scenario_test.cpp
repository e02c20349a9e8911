// Scenario test of the plane front end on the simulated office: frames rendered from known poses
// must yield the floor, the wall faces and the table top with the world file's geometry. Test
// code: it reads the world (ground truth) to score; the front end itself never does.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "semnav/core/mapping/hull.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav {
namespace {

using mapping::PlaneMeasurement;

struct Frame {
  RgbdFrame rgbd;
  Pose2 pose;
  sim::World world;
};

Frame Render(const Pose2& pose, double pan, std::uint64_t seed) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  EXPECT_TRUE(world.has_value());
  world->robot.start = pose;
  world->people.erase(world->people.begin() + 1, world->people.end());  // keep only the user
  world->people[0].start = {3.2, 0.5, 0.0};                             // far away in the corridor
  sim::SimulatorOptions options;  // default noise
  options.seed = seed;
  auto sim = sim::Simulator::Create(*world, options);
  EXPECT_TRUE(sim.has_value());
  (*sim)->SetCameraPan(pan);
  for (int i = 0; i < 40; ++i) (*sim)->Step();  // let the mast slew
  std::mt19937_64 rng(seed);
  return {(*sim)->RenderRgbd(&rng), (*sim)->true_pose(), *world};
}

// Base-frame plane to the map frame.
Eigen::Vector4d ToMap(const Eigen::Vector4d& p, const Pose2& pose) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d n = r * p.head<3>();
  const Eigen::Vector3d t(pose.x, pose.y, 0.0);
  Eigen::Vector4d out;
  out << n, p[3] - n.dot(t);
  return out;
}

// The face of a wall towards `viewer` as a map-frame plane with its normal towards the viewer.
Eigen::Vector4d WallFace(const sim::Wall& w, const Eigen::Vector2d& viewer) {
  const Eigen::Vector2d dir = (w.to - w.from).normalized();
  Eigen::Vector2d n(-dir.y(), dir.x());
  if (n.dot(viewer - w.from) < 0) n = -n;
  const Eigen::Vector2d on_face = w.from + 0.5 * w.thickness * n;
  return {n.x(), n.y(), 0.0, -n.dot(on_face)};
}

const PlaneMeasurement* Match(const std::vector<PlaneMeasurement>& planes, const Pose2& pose,
                              const Eigen::Vector4d& truth, double max_angle, double max_dist,
                              double* angle = nullptr, double* dist = nullptr) {
  for (const auto& p : planes) {
    const Eigen::Vector4d m = ToMap(p.coefficients, pose);
    const double a = std::acos(std::clamp(m.head<3>().dot(truth.head<3>()), -1.0, 1.0));
    // Offset error at the plane's centroid (map frame).
    const Eigen::Vector3d c = Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()) * p.centroid +
                              Eigen::Vector3d(pose.x, pose.y, 0);
    const double d = std::abs(truth.head<3>().dot(c) + truth[3]);
    if (a <= max_angle && d <= max_dist) {
      if (angle) *angle = a;
      if (dist) *dist = d;
      return &p;
    }
  }
  return nullptr;
}

constexpr double kDeg = M_PI / 180.0;

TEST(PlaneScenario, LabTableTopAndFloor) {
  // In the lab (x 11..19.6, y 1.2..7.2), 2.6 m in front of lab_table_1 (1.6 x 0.8 at 0.75 m).
  const Frame f = Render({14.5, 1.7, M_PI / 2}, 0.0, 3);
  const auto planes = mapping::ExtractPlanes(f.rgbd, mapping::PlaneExtractionOptions{});
  ASSERT_TRUE(planes.has_value()) << planes.error().message;
  for (const auto& p : *planes) {
    const Eigen::Vector4d m = ToMap(p.coefficients, f.pose);
    const Eigen::Vector3d c = Eigen::AngleAxisd(f.pose.theta, Eigen::Vector3d::UnitZ()) * p.centroid +
                              Eigen::Vector3d(f.pose.x, f.pose.y, 0);
    std::printf("plane map [%.3f %.3f %.3f %.3f] inliers %d area %.2f centroid %.2f %.2f %.2f\n", m[0],
                m[1], m[2], m[3], p.inliers, mapping::HullArea(p.hull), c.x(), c.y(), c.z());
  }
  std::printf("pose %.2f %.2f %.2f\n", f.pose.x, f.pose.y, f.pose.theta);
  int wall_pts = 0, finite = 0;
  for (const auto& q : f.rgbd.points) {
    if (!q.allFinite()) continue;
    ++finite;
    const Eigen::Vector3d b = f.rgbd.camera_in_base * q.cast<double>();
    wall_pts += f.pose.y + b.x() > 6.9;
  }
  std::printf("finite %d, beyond y 6.9: %d\n", finite, wall_pts);
  const sim::Table* table = nullptr;
  for (const auto& t : f.world.tables)
    if (t.name == "lab_table_1") table = &t;
  ASSERT_NE(table, nullptr);
  double a = 0, d = 0;
  const auto* top = Match(*planes, f.pose, {0, 0, 1, -table->height}, 2 * kDeg, 0.03, &a, &d);
  ASSERT_NE(top, nullptr) << "no table top";
  std::printf("table: %.2f deg, %.3f m, area %.3f (truth %.3f)\n", a / kDeg, d,
              mapping::HullArea(top->hull), table->size.x() * table->size.y());
  EXPECT_NEAR(mapping::HullArea(top->hull), table->size.x() * table->size.y(),
              0.15 * table->size.x() * table->size.y());
  const auto* floor = Match(*planes, f.pose, {0, 0, 1, 0}, 2 * kDeg, 0.03, &a, &d);
  ASSERT_NE(floor, nullptr) << "no floor";
  std::printf("floor: %.2f deg, %.3f m\n", a / kDeg, d);
  // The back wall is 5.5 m away here (sigma_z ~ 5 cm): beyond what the front end is asked to
  // segment; the wall tests below view walls from <= 3.5 m.
}

const sim::Wall* FindWall(const sim::World& w, double x0, double y0, double x1, double y1) {
  for (const auto& wall : w.walls)
    if (wall.from.isApprox(Eigen::Vector2d(x0, y0)) && wall.to.isApprox(Eigen::Vector2d(x1, y1))) return &wall;
  return nullptr;
}

void ExpectWall(const Frame& f, const std::vector<PlaneMeasurement>& planes, const sim::Wall* w,
                const char* name) {
  ASSERT_NE(w, nullptr) << name;
  double a = 0, d = 0;
  const auto* p = Match(planes, f.pose, WallFace(*w, {f.pose.x, f.pose.y}), 2 * kDeg, 0.03, &a, &d);
  EXPECT_NE(p, nullptr) << "no " << name;
  if (p) std::printf("%s: %.2f deg, %.3f m, %d inliers\n", name, a / kDeg, d, p->inliers);
}

void PrintPlanes(const Frame& f, const std::vector<PlaneMeasurement>& planes) {
  for (const auto& p : planes) {
    const Eigen::Vector4d m = ToMap(p.coefficients, f.pose);
    std::printf("  plane map [%.3f %.3f %.3f %.3f] inliers %d area %.2f\n", m[0], m[1], m[2], m[3],
                p.inliers, mapping::HullArea(p.hull));
  }
}

TEST(PlaneScenario, EastWallFloorAndSecondTable) {
  // Looking at lab_table_2 with the mast panned right towards the east wall x = 19.6 (3 m).
  const Frame f = Render({17.2, 3.0, M_PI / 2}, -0.5, 5);
  const auto planes = mapping::ExtractPlanes(f.rgbd, mapping::PlaneExtractionOptions{});
  ASSERT_TRUE(planes.has_value()) << planes.error().message;
  PrintPlanes(f, *planes);
  ExpectWall(f, *planes, FindWall(f.world, 19.6, 1.2, 19.6, 18.0), "east wall");
  EXPECT_NE(Match(*planes, f.pose, {0, 0, 1, 0}, 2 * kDeg, 0.03), nullptr) << "no floor";
  EXPECT_NE(Match(*planes, f.pose, {0, 0, 1, -0.75}, 2 * kDeg, 0.03), nullptr) << "no table top";
  // skip_floor drops exactly the floor pieces.
  mapping::PlaneExtractionOptions no_floor;
  no_floor.skip_floor = true;
  const auto without = mapping::ExtractPlanes(f.rgbd, no_floor);
  ASSERT_TRUE(without.has_value());
  EXPECT_EQ(Match(*without, f.pose, {0, 0, 1, 0}, 2 * kDeg, 0.03), nullptr);
  EXPECT_NE(Match(*without, f.pose, {0, 0, 1, -0.75}, 2 * kDeg, 0.03), nullptr);
}

TEST(PlaneScenario, BackAndWestWallsOfTheLab) {
  // In the lab's north-west part, facing the back wall y = 7.2 (2.7 m), panned left to the west
  // wall x = 11 (1.5 m).
  const Frame f = Render({12.5, 4.5, M_PI / 2}, 0.25, 9);
  const auto planes = mapping::ExtractPlanes(f.rgbd, mapping::PlaneExtractionOptions{});
  ASSERT_TRUE(planes.has_value()) << planes.error().message;
  PrintPlanes(f, *planes);
  ExpectWall(f, *planes, FindWall(f.world, 0.0, 7.2, 19.6, 7.2), "back wall");
  ExpectWall(f, *planes, FindWall(f.world, 11.0, 1.2, 11.0, 7.2), "west wall");
}

}  // namespace
}  // namespace semnav
