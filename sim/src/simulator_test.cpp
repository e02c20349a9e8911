#include "semnav/sim/simulator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <future>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

namespace semnav::sim {
namespace {

World MustParse(const std::string& json) {
  auto w = ParseWorld(json);
  EXPECT_TRUE(w.has_value()) << (w ? "" : w.error().message);
  return w ? *w : World{};
}

std::unique_ptr<Simulator> MustCreate(World world, const SimulatorOptions& options) {
  auto sim = Simulator::Create(std::move(world), options);
  EXPECT_TRUE(sim.has_value()) << (sim ? "" : sim.error().message);
  return sim ? std::move(*sim) : nullptr;
}

SimulatorOptions Exact() {
  SimulatorOptions o = SimulatorOptions::Noiseless();
  o.enable_camera = false;
  return o;
}

// Range of the beam closest to `angle` (sensor frame).
double RangeAt(const LaserScan& s, double angle) {
  const long i = std::lround((angle - s.angle_min) / s.angle_increment);
  return s.ranges.at(static_cast<size_t>(i));
}

TEST(SimulatorTest, LaserHitsWallsAtTheAnalyticDistance) {
  // A wall facing the robot at x = 5 and a wall at 45 deg on the line x + y = 6 (left).
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [5, -20], "to": [5, 0.5]}, {"from": [0.5, 5.5], "to": [5.5, 0.5]}]})"),
                        Exact());
  sim->Step();
  auto scan = sim->TakeFrontScan();
  ASSERT_TRUE(scan.has_value());
  EXPECT_FALSE(sim->TakeFrontScan().has_value());  // taken
  ASSERT_EQ(scan->ranges.size(), 1081u);
  EXPECT_NEAR(RangeAt(*scan, 0.0), 4.95, 1e-5);  // ranges are floats
  for (double a : {-0.3, -0.7, -1.1}) {
    const double angle =
        scan->BeamAngle(std::lround((a - scan->angle_min) / scan->angle_increment));
    EXPECT_NEAR(RangeAt(*scan, angle), 4.95 / std::cos(angle), 1e-5) << angle;
  }
  const double perp = 6.0 / std::sqrt(2.0) - 0.05;
  for (double a : {M_PI / 4, 0.6, 1.1}) {
    const double angle =
        scan->BeamAngle(std::lround((a - scan->angle_min) / scan->angle_increment));
    EXPECT_NEAR(RangeAt(*scan, angle), perp / std::cos(angle - M_PI / 4), 1e-5) << angle;
  }
  // Behind the robot there is nothing (270 deg scan ends at +-135 deg).
  EXPECT_TRUE(std::isinf(scan->ranges.front()));
}

// The real leg bags' scanner: their LaserScan header values (angle_min -2.356194, angle_max
// 2.350059, increment 0.00613592, 768 beams, 0.03-11 m).
TEST(SimulatorTest, LegTrackerScannerHasTheBagsGeometry) {
  SimulatorOptions o = Exact();
  o.front_laser = LegTrackerScanner();
  o.front_laser.range_sigma = 0.0;
  ASSERT_TRUE(o.front_laser.Validate());
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [5, -20], "to": [5, 20]}]})"),
                        o);
  std::optional<LaserScan> scan;
  for (int k = 0; k < 20 && !scan; ++k) {
    sim->Step();
    scan = sim->TakeFrontScan();
  }
  ASSERT_TRUE(scan.has_value());
  ASSERT_EQ(scan->ranges.size(), 768u);
  EXPECT_NEAR(scan->angle_min, -2.356194, 1e-6);
  EXPECT_NEAR(scan->angle_increment, 0.00613592, 1e-8);
  EXPECT_NEAR(scan->BeamAngle(767), 2.350059, 1e-6);
  EXPECT_DOUBLE_EQ(scan->range_min, 0.03);
  EXPECT_DOUBLE_EQ(scan->range_max, 11.0);
  EXPECT_NEAR(RangeAt(*scan, 0.0), 4.95, 1e-5);
}

struct Cluster {
  Eigen::Vector2d centroid{0, 0};
  int n = 0;
};

std::vector<Cluster> Clusters(const LaserScan& s, const Pose2& sensor) {
  std::vector<Cluster> out;
  double prev = INFINITY;
  for (size_t i = 0; i < s.ranges.size(); ++i) {
    const double r = s.ranges[i];
    if (!std::isfinite(r)) {
      prev = INFINITY;
      continue;
    }
    if (!std::isfinite(prev) || std::abs(r - prev) > 0.1) out.emplace_back();
    const double a = sensor.theta + s.BeamAngle(i);
    out.back().centroid += Eigen::Vector2d(sensor.x + r * std::cos(a), sensor.y + r * std::sin(a));
    ++out.back().n;
    prev = r;
  }
  for (Cluster& c : out) c.centroid /= c.n;
  return out;
}

TEST(SimulatorTest, FrontLaserSeesTwoLegsAndBackLaserAnEllipticTorso) {
  SimulatorOptions o = Exact();
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "people": [{"id": 1, "name": "u", "user": true, "start": [3, 0, 3.14159265]}]})"),
                        o);
  sim->Step();
  auto front = sim->TakeFrontScan();
  ASSERT_TRUE(front.has_value());
  const auto legs = Clusters(*front, Compose(sim->true_pose(), o.front_laser.mount));
  ASSERT_EQ(legs.size(), 2u);
  for (const Cluster& c : legs) {
    EXPECT_GE(c.n, 3);
    // Hit points lie on the front of a leg circle (r 0.06) centred at (3, +-0.1).
    EXPECT_NEAR(c.centroid.x(), 3.0 - 0.06, 0.02);
    EXPECT_NEAR(std::abs(c.centroid.y()), 0.1, 0.02);
  }
  EXPECT_LT(legs[0].centroid.y() * legs[1].centroid.y(), 0);

  // Turn the robot around: the backward-facing torso laser now looks at the person.
  auto sim2 = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 3.14159265]},
      "people": [{"id": 1, "name": "u", "user": true, "start": [3, 0, 3.14159265]}]})"),
                         o);
  for (int i = 0; i < 4; ++i) sim2->Step();
  auto back = sim2->TakeBackScan();
  ASSERT_TRUE(back.has_value());
  const Pose2 sensor = Compose(sim2->true_pose(), o.back_laser.mount);
  double y_min = 1, y_max = -1;
  int n = 0;
  for (size_t i = 0; i < back->ranges.size(); ++i) {
    const double r = back->ranges[i];
    if (!std::isfinite(r)) continue;
    const double a = sensor.theta + back->BeamAngle(i);
    const double x = sensor.x + r * std::cos(a), y = sensor.y + r * std::sin(a);
    // On the ellipse (semi-axes 0.13 along the facing = map x, 0.22 across).
    EXPECT_NEAR(std::pow((x - 3) / 0.13, 2) + std::pow(y / 0.22, 2), 1.0, 1e-4);
    y_min = std::min(y_min, y);
    y_max = std::max(y_max, y);
    ++n;
  }
  EXPECT_GE(n, 10);
  EXPECT_GT(y_max - y_min, 0.35);
}

TEST(SimulatorTest, CameraDepthOnWallAndFloorIsAnalytic) {
  SimulatorOptions o = SimulatorOptions::Noiseless();
  o.camera.shading = 0;  // gray = albedo exactly
  o.camera.blur_sigma = 0;
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [4, -10], "to": [4, 10], "height": 3.0}]})"),
                        o);
  for (int i = 0; i < 4; ++i) sim->Step();
  auto f = sim->TakeRgbd();
  ASSERT_TRUE(f.has_value());
  const CameraIntrinsics& k = f->intrinsics;
  ASSERT_EQ(f->points.size(), 640u * 480u);
  const Eigen::Isometry3d cam = f->camera_in_base;  // robot at the origin: base = map
  int wall = 0, floor = 0;
  for (int v : {0, 100, 200, 300, 479}) {
    for (int u : {0, 320, 639}) {
      const Eigen::Vector3d ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d d = cam.linear() * ray, c = cam.translation();
      const double t_wall = (3.95 - c.x()) / d.x();
      const double t_floor = d.z() < 0 ? -c.z() / d.z() : INFINITY;
      const double z = std::min(t_wall, t_floor);
      const size_t idx = static_cast<size_t>(v) * k.width + u;
      ASSERT_TRUE(std::isfinite(f->points[idx].z())) << u << "," << v;
      EXPECT_NEAR(f->points[idx].z(), z, 1e-4) << u << "," << v;
      EXPECT_NEAR((f->points[idx].cast<double>() - ray * z).norm(), 0.0, 1e-4);
      if (t_wall < t_floor) {
        ++wall;
        EXPECT_EQ(f->gray[idx], Albedo::kWall);
      } else {
        ++floor;
        EXPECT_EQ(f->gray[idx], Albedo::kFloor);
      }
    }
  }
  EXPECT_GT(wall, 0);
  EXPECT_GT(floor, 0);
}

// A wall 2 m ahead with a door sign facing the robot, optionally a person in between.
std::unique_ptr<Simulator> SignScene(bool occluder, double pan = 0.0) {
  std::string people;
  if (occluder)
    people = R"(, "people": [{"id": 1, "name": "p", "user": true, "start": [1.2, 0.0, 0],
                                 "albedo": 150}])";
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [2.05, -5], "to": [2.05, 5]}],
      "doors": [{"name": "d", "hinge": [2.05, 3.0], "width": 0.9, "closed_angle": 1.5707963,
                 "open_angle": 1.5707963,
                 "sign": {"room": "214", "name": "Robotics Lab", "position": [2.0, 0.0],
                          "facing": 3.1415927, "height": 1.45}}])" +
                                  people + "}"),
                        SimulatorOptions::Noiseless());
  sim->SetCameraPan(pan);
  for (int i = 0; i < 4 + static_cast<int>(pan / (3.0 * 0.025)); ++i) sim->Step();  // pan slews
  return sim;
}

TEST(SimulatorTest, DoorSignTextIsDrawnOnThePlateConsistentWithDepth) {
  auto sim = SignScene(false);
  auto f = sim->TakeRgbd();
  ASSERT_TRUE(f.has_value());
  const auto signs = sim->SignsInView();
  ASSERT_EQ(signs.size(), 1u);
  const SignInView& s = signs[0];
  EXPECT_EQ(s.room, "214");
  EXPECT_NEAR(s.visible_fraction, 1.0, 1e-12);
  EXPECT_NEAR(s.view_angle, std::atan2(0.15, 1.99), 1e-6);  // plate 0.15 m above the camera
  EXPECT_NEAR(s.center.x(), 1.99, 1e-9);  // front face: 1 cm plate on the wall face at x = 2
  // The plate is ~0.25 m x 0.15 m at ~1.99 m: ~72 x 43 px.
  EXPECT_NEAR(s.u1 - s.u0, 0.25 / 1.99 * f->intrinsics.fx, 3);
  const int w = f->intrinsics.width;
  int ink = 0, plate = 0, depth_ok = 0, inside = 0;
  for (int v = s.v0 + 3; v <= s.v1 - 3; ++v)
    for (int u = s.u0 + 3; u <= s.u1 - 3; ++u) {
      const size_t idx = static_cast<size_t>(v) * w + u;
      ink += f->gray[idx] < 110;
      plate += f->gray[idx] > 200;
      ++inside;
      // Depth on the plate: the plane x = 1.99 in the map (base = map, robot at the origin).
      const Eigen::Vector3d p = f->camera_in_base * f->points[idx].cast<double>();
      depth_ok += std::abs(p.x() - 1.99) < 1e-3;
    }
  EXPECT_GT(ink, inside / 20);   // glyph strokes and the frame
  EXPECT_GT(plate, inside / 3);  // light background
  EXPECT_EQ(depth_ok, inside);
  // Around the plate the wall has no ink.
  int dark_outside = 0;
  for (int v = std::max(0, s.v0 - 30); v < s.v0 - 5; ++v)
    for (int u = s.u0; u <= s.u1; ++u)
      dark_outside += f->gray[static_cast<size_t>(v) * w + u] < 150;
  EXPECT_EQ(dark_outside, 0);
}

TEST(SimulatorTest, OccludedDoorSignIsNotDrawnOrReported) {
  auto clear = SignScene(false);
  auto sim = SignScene(true);
  auto f = sim->TakeRgbd();
  auto g = clear->TakeRgbd();
  ASSERT_TRUE(f.has_value() && g.has_value());
  const auto signs = clear->SignsInView();
  ASSERT_EQ(signs.size(), 1u);
  const SignInView& s = signs[0];
  // The person's head and torso cover the plate's pixels: no plate ink there, and the sign
  // is not in view (or only a sliver of it).
  const auto occluded = sim->SignsInView();
  EXPECT_TRUE(occluded.empty() || occluded[0].visible_fraction < 0.5);
  int ink_clear = 0, ink_occluded = 0;
  for (int v = s.v0; v <= s.v1; ++v)
    for (int u = s.u0; u <= s.u1; ++u) {
      const size_t idx = static_cast<size_t>(v) * f->intrinsics.width + u;
      ink_clear += g->gray[idx] < 110;
      ink_occluded += f->gray[idx] < 110;  // the person (albedo 150, skin 185) is brighter
    }
  EXPECT_GT(ink_clear, 20);
  EXPECT_LT(ink_occluded, ink_clear / 4);
}

TEST(SimulatorTest, DoorSignOutsideTheImageIsNotInView) {
  auto sim = SignScene(false, 1.5);  // camera panned left, away from the sign
  EXPECT_TRUE(sim->SignsInView().empty());
}

TEST(SimulatorTest, SignsHallWorldLoadsWithFiveSigns) {
  // The held-out world of the door-sign experiments (tests run from the repo root).
  auto w = LoadWorldFile("sim/worlds/signs_hall.json");
  ASSERT_TRUE(w.has_value()) << w.error().message;
  int signs = 0;
  for (const auto& d : w->doors) signs += d.sign.has_value();
  EXPECT_EQ(signs, 5);
  auto sim = MustCreate(*w, SimulatorOptions::Noiseless());
  ASSERT_NE(sim, nullptr);
}

TEST(SimulatorTest, SkeletonOfAPointingUserFollowsTheArm) {
  SimulatorOptions o = SimulatorOptions::Noiseless();
  o.enable_camera = false;
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "people": [{"id": 7, "name": "u", "user": true, "start": [2.5, 0.3, 3.14159265]},
                 {"id": 8, "name": "far", "start": [9, 0, 0]}]})"),
                        o);
  const Eigen::Vector3d target(1.5, 3.0, 0.75);
  sim->UserPoint(target, 5.0);
  for (int i = 0; i < 8; ++i) sim->Step();
  auto frame = sim->TakeSkeletons();
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->skeletons.size(), 1u);  // the far person is beyond 4.5 m
  const Skeleton& s = frame->skeletons[0];
  EXPECT_EQ(s.user_id, 7);
  const Eigen::Isometry3d cam = frame->camera_in_base;  // base = map at the origin
  const Eigen::Vector3d sh = cam * s[Joint::kRightShoulder], el = cam * s[Joint::kRightElbow],
                        hand = cam * s[Joint::kRightHand], head = cam * s[Joint::kHead];
  const Eigen::Vector3d aim = (target - sh).normalized();
  EXPECT_NEAR((hand - sh).normalized().dot(aim), 1.0, 1e-9);
  EXPECT_NEAR((el - sh).normalized().dot(aim), 1.0, 1e-9);
  EXPECT_NEAR(head.z(), 1.75 - 0.1, 1e-9);
  EXPECT_NEAR(head.x(), 2.5, 1e-9);
  // The left arm hangs down.
  const Eigen::Vector3d lh = cam * s[Joint::kLeftHand], ls = cam * s[Joint::kLeftShoulder];
  EXPECT_LT(lh.z(), ls.z() - 0.5);
  auto truth = sim->people();
  EXPECT_TRUE(truth[0].pointing);
}

TEST(SimulatorTest, OccupancyMarksWallsAndTablesButNotCorridorsOrDoorLeaves) {
  auto world = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  auto sim = MustCreate(*world, Exact());
  const OccupancyGrid g = sim->StaticOccupancy(0.05);
  ASSERT_GT(g.width, 0);
  auto at = [&](double x, double y) {
    const Eigen::Vector2i c = g.CellOf({x, y});
    EXPECT_TRUE(g.InBounds(c.x(), c.y()));
    return g.At(c.x(), c.y());
  };
  EXPECT_EQ(at(10.0, 1.2), OccupancyGrid::kOccupied);  // corridor wall
  EXPECT_EQ(at(22.0, 5.0), OccupancyGrid::kOccupied);  // east wall
  EXPECT_EQ(at(14.5, 4.8), OccupancyGrid::kOccupied);  // under the lab table top
  EXPECT_EQ(at(17.2, 4.5), OccupancyGrid::kOccupied);  // second lab table
  EXPECT_EQ(at(10.0, 0.0), OccupancyGrid::kFree);      // corridor
  EXPECT_EQ(at(20.8, 10.0), OccupancyGrid::kFree);     // vertical corridor leg
  EXPECT_EQ(at(15.9, 4.8), OccupancyGrid::kFree);      // between the tables
  EXPECT_EQ(at(2.0, 0.5), OccupancyGrid::kFree);       // robot start
  EXPECT_EQ(at(3.45, 1.2), OccupancyGrid::kFree);      // open door gap (leaves excluded)
  EXPECT_EQ(at(22.0, 9.95), OccupancyGrid::kFree);     // closed door gap (leaves excluded)
  EXPECT_LT(sim->scene().static_prims().size(), 300u);
}

TEST(SimulatorTest, SameSeedIsIdenticalDifferentSeedDiffers) {
  auto world = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  SimulatorOptions o;
  o.enable_camera = true;
  auto run = [&](std::uint64_t seed, std::vector<float>* ranges, std::vector<float>* depth,
                 Odometry* odom) {
    o.seed = seed;
    auto sim = MustCreate(*world, o);
    sim->SetCommand({0.4, 0.3});
    for (int i = 0; i < 80; ++i) {
      sim->Step();
      if (auto s = sim->TakeFrontScan()) *ranges = s->ranges;
      if (auto f = sim->TakeRgbd()) {
        depth->clear();
        for (size_t p = 0; p < f->points.size(); p += 97) depth->push_back(f->points[p].z());
      }
    }
    *odom = sim->odometry();
  };
  std::vector<float> r1, r2, r3, d1, d2, d3;
  Odometry o1, o2, o3;
  run(5, &r1, &d1, &o1);
  run(5, &r2, &d2, &o2);
  run(6, &r3, &d3, &o3);
  ASSERT_FALSE(r1.empty());
  ASSERT_FALSE(d1.empty());
  EXPECT_EQ(0, std::memcmp(r1.data(), r2.data(), r1.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)));
  EXPECT_EQ(o1.pose.x, o2.pose.x);
  EXPECT_EQ(o1.pose.theta, o2.pose.theta);
  EXPECT_NE(0, std::memcmp(r1.data(), r3.data(), r1.size() * sizeof(float)));
  EXPECT_NE(o1.pose.x, o3.pose.x);
}

// Camera exposures (a driver renders the frame off the stepping thread) give the frame inline
// rendering gives, bit for bit, even when rendered on another thread after the simulator has
// stepped on (people walked, doors swung, the base moved and the mast turned meanwhile).
TEST(SimulatorTest, CameraExposureRendersTheInlineFrameOnAnotherThreadLater) {
  auto world = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  SimulatorOptions inline_options;  // default noise: depth, gray and the noise stream matter
  SimulatorOptions exposed_options = inline_options;
  exposed_options.camera_exposures = true;
  auto a = MustCreate(*world, inline_options);
  auto b = MustCreate(*world, exposed_options);
  std::vector<RgbdFrame> inline_frames;
  std::vector<std::future<RgbdFrame>> exposed_frames;
  std::vector<double> stamps;
  for (int i = 0; i < 40; ++i) {
    for (Simulator* s : {a.get(), b.get()}) {
      s->SetCommand({0.5, 0.4});
      s->SetCameraPan(0.02 * i);
      s->Step();
    }
    EXPECT_FALSE(a->TakeRgbdExposure().has_value());  // inline mode renders in Step
    if (auto f = a->TakeRgbd()) inline_frames.push_back(std::move(*f));
    if (auto e = b->TakeRgbdExposure()) {
      stamps.push_back(e->stamp());
      exposed_frames.push_back(std::async(std::launch::async, [e = std::move(*e)] {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the sim steps on
        return e.Render();
      }));
    }
    EXPECT_FALSE(b->TakeRgbd().has_value());  // the exposure was taken
  }
  ASSERT_EQ(inline_frames.size(), 10u);  // 10 Hz camera, 40 Hz steps, 1 s
  ASSERT_EQ(exposed_frames.size(), inline_frames.size());
  for (size_t i = 0; i < inline_frames.size(); ++i) {
    const RgbdFrame f = exposed_frames[i].get();
    const RgbdFrame& g = inline_frames[i];
    EXPECT_EQ(f.stamp, g.stamp);
    EXPECT_EQ(f.stamp, stamps[i]);
    EXPECT_TRUE(f.camera_in_base.isApprox(g.camera_in_base, 0.0));
    ASSERT_EQ(f.points.size(), g.points.size());
    EXPECT_EQ(0,
              std::memcmp(f.points.data(), g.points.data(), f.points.size() * sizeof(f.points[0])))
        << "frame " << i;
    EXPECT_EQ(f.gray, g.gray) << "frame " << i;
  }
  // The frames differ from each other (the test sees a moving camera, not one frame).
  EXPECT_NE(inline_frames.front().gray, inline_frames.back().gray);
  // TakeRgbd in exposure mode renders the pending exposure inline: the same frame again.
  auto c = MustCreate(*world, exposed_options);
  for (int i = 0; i < 40; ++i) {
    c->SetCommand({0.5, 0.4});
    c->SetCameraPan(0.02 * i);
    c->Step();
    if (auto f = c->TakeRgbd()) {
      EXPECT_EQ(f->gray, inline_frames.at(static_cast<size_t>(i / 4)).gray);
    }
  }
}

// The tiled cast (FrameCaster, the default) against the reference (every ray through the scene's
// grid, Scene::Cast) on poses of the office world facing people and door leaves: the same hit
// (surface, owner, albedo, depth) on every pixel and, with the default noise, the same frames.
TEST(SimulatorTest, TiledCameraCastMatchesTheGridReference) {
  auto world = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  struct View {
    Pose2 start;
    double pan;
  };
  const std::vector<View> views = {
      {{2.0, 0.5, 0.0}, 0.0},       // the start: the user 1.2 m ahead, the corridor's doors
      {{1.0, 0.0, 0.0}, 0.5},       // down the corridor, panned left at the open leaves
      {{9.5, 0.0, -1.5708}, 0.0},   // through the conference-room door: its leaf, Bob and Carol
      {{9.5, -2.5, -1.5708}, 0.3},  // in the conference room at Bob and Carol
      {{13.5, 3.0, 0.5}, 0.0},      // the lab: tables and cans
      {{7.5, 0.3, 3.1416}, -0.4},   // back down the corridor at the user and Dana
  };
  int person_px = 0, leaf_px = 0, sign_px = 0, frames = 0;
  for (const View& view : views) {
    World w = *world;
    w.robot.start = view.start;
    SimulatorOptions reference_options;       // default noise: depth, gray and the noise stream
    reference_options.enable_camera = false;  // rendered below
    reference_options.camera.cast.tile_px = 0;
    SimulatorOptions tiled_options = reference_options;
    tiled_options.camera.cast = FrameCastOptions{};
    auto reference = MustCreate(w, reference_options);
    auto tiled = MustCreate(w, tiled_options);
    ASSERT_TRUE(reference && tiled);
    for (Simulator* s : {reference.get(), tiled.get()}) s->SetCameraPan(view.pan);
    for (int step = 0; step < 60; ++step) {
      for (Simulator* s : {reference.get(), tiled.get()}) s->Step();  // people walk, leaves swing
      if (step % 30 != 29) continue;
      ++frames;
      // Per pixel: the reference's hit against the tiled cast's.
      const Scene& scene = tiled->scene();
      const Pose2 p = tiled->true_pose();
      Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
      base.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      base.translation() = Eigen::Vector3d(p.x, p.y, 0.0);
      const Eigen::Isometry3d cam = base * tiled->CameraInBase();
      const CameraIntrinsics k = tiled->Intrinsics();
      const double range = tiled_options.camera.render_range;
      const FrameCaster caster(scene, cam, k, kSeenByCamera, range, tiled_options.camera.cast);
      int differ = 0;
      for (int v = 0; v < k.height; ++v)
        for (int u = 0; u < k.width; ++u) {
          const Eigen::Vector3d d =
              cam.linear() * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
          Hit want = scene.Cast(cam.translation(), d, 0.0, range, kSeenByCamera, true);
          if (!want.hit()) want.t = INFINITY;
          const Hit got = caster.Cast(u, v, d);
          const bool same = got.kind == want.kind && got.owner == want.owner &&
                            got.albedo == want.albedo && got.t == want.t;
          if (!same && ++differ <= 3)
            ADD_FAILURE() << "pixel " << u << "," << v << ": kind " << int(got.kind) << " vs "
                          << int(want.kind) << ", t " << got.t << " vs " << want.t;
          person_px += want.kind >= SurfaceKind::kPersonLeg;
          leaf_px += want.kind == SurfaceKind::kDoorLeaf;
          sign_px += want.kind == SurfaceKind::kDoorSign;
        }
      EXPECT_EQ(differ, 0) << "view at " << view.start.x << "," << view.start.y << " step " << step;
      // The rendered frames: points and gray bit for bit.
      std::mt19937_64 rng_a(7 + step), rng_b(7 + step);
      const RgbdFrame a = reference->RenderRgbd(&rng_a), b = tiled->RenderRgbd(&rng_b);
      ASSERT_EQ(a.points.size(), b.points.size());
      EXPECT_EQ(
          0, std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(a.points[0])))
          << "view at " << view.start.x << "," << view.start.y << " step " << step;
      EXPECT_EQ(a.gray, b.gray) << "view at " << view.start.x << "," << view.start.y;
    }
  }
  EXPECT_EQ(frames, 12);
  // The views see people, door leaves and signs (several thousand pixels each).
  EXPECT_GT(person_px, 5000);
  EXPECT_GT(leaf_px, 2000);
  EXPECT_GT(sign_px, 200);
  std::cout << "pixels compared: " << frames * 640 * 480 << ", person " << person_px << ", leaf "
            << leaf_px << ", sign " << sign_px << "\n";
}

TEST(SimulatorTest, WalkerReachesItsWaypointAndSpringDoorCloses) {
  auto world = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(world.has_value());
  auto sim = MustCreate(*world, Exact());
  size_t dana = 0;
  for (size_t i = 0; i < world->people.size(); ++i)
    if (world->people[i].name == "Dana") dana = i;
  const Eigen::Vector2d wp = world->people[dana].script[0].to;
  const double expected =
      (wp - Eigen::Vector2d(world->people[dana].start.x, world->people[dana].start.y)).norm() / 1.1;
  bool reached = false;
  bool saw_door_open = false;
  for (int i = 0; i < 1000 && !reached; ++i) {
    sim->Step();
    const auto p = sim->people()[dana];
    if (p.action_index == 1) {
      reached = true;
      EXPECT_NEAR(p.pose.x, wp.x(), 1e-9);
      EXPECT_NEAR(p.pose.y, wp.y(), 1e-9);
      EXPECT_NEAR(sim->time(), expected, 0.05);
    }
    for (const DoorTruth& d : sim->doors())
      if (d.name == "door_211" && i == 0) saw_door_open = !d.closed;
  }
  EXPECT_TRUE(reached);
  EXPECT_TRUE(saw_door_open);
  for (const DoorTruth& d : sim->doors()) {
    if (d.name == "door_211") {
      EXPECT_TRUE(d.closed);  // spring door, nobody holds it
    }
    if (d.name == "door_214") {
      EXPECT_FALSE(d.closed);  // plain door stays open
    }
  }
  // The conversation pair faces each other.
  const auto people = sim->people();
  for (const auto& p : people) {
    if (p.name != "Bob" && p.name != "Carol") continue;
    for (const auto& q : people) {
      if (q.name == p.name || (q.name != "Bob" && q.name != "Carol")) continue;
      EXPECT_NEAR(WrapAngle(std::atan2(q.pose.y - p.pose.y, q.pose.x - p.pose.x) - p.pose.theta),
                  0.0, 1e-6);
    }
  }
}

TEST(SimulatorTest, HeldSpringDoorStaysOpenThenCloses) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "doors": [{"name": "d", "hinge": [3, 2], "width": 0.9, "closed_angle": 0,
                 "open_angle": 1.5707963, "spring": true}],
      "people": [{"id": 1, "name": "u", "user": true, "start": [3, 1.5, 0],
                  "script": [{"action": "hold_door", "door": "d", "duration": 3}]}]})"),
                        Exact());
  EXPECT_TRUE(sim->doors()[0].closed);
  for (int i = 0; i < 80; ++i) sim->Step();  // 2 s
  EXPECT_TRUE(sim->doors()[0].held);
  EXPECT_NEAR(sim->doors()[0].angle, 1.5707963, 1e-6);
  for (int i = 0; i < 120; ++i) sim->Step();  // 5 s: released at 3 s, ~0.8 s to close
  EXPECT_FALSE(sim->doors()[0].held);
  EXPECT_TRUE(sim->doors()[0].closed);
}

TEST(SimulatorTest, HoldDoorWhilePointingThroughIt) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "doors": [{"name": "d", "hinge": [3, 2], "width": 0.9, "closed_angle": 0,
                 "open_angle": 1.5707963, "spring": true}],
      "people": [{"id": 1, "name": "u", "user": true, "start": [4.2, 1.5, 0],
                  "script": [{"action": "hold_door", "door": "d", "duration": 3,
                              "point": [3.45, 4.0, 0.0], "point_duration": 2}]}]})"),
                        Exact());
  for (int i = 0; i < 40; ++i) sim->Step();  // 1 s: holding and pointing, facing the target
  auto p = sim->people()[0];
  EXPECT_EQ(p.holding_door, "d");
  EXPECT_TRUE(p.pointing);
  EXPECT_NEAR(p.pointing_target.y(), 4.0, 1e-9);
  EXPECT_NEAR(WrapAngle(p.pose.theta - std::atan2(4.0 - 1.5, 3.45 - 4.2)), 0.0, 1e-6);
  for (int i = 0; i < 60; ++i) sim->Step();  // 2.5 s: still holding, arm down
  p = sim->people()[0];
  EXPECT_EQ(p.holding_door, "d");
  EXPECT_FALSE(p.pointing);
  EXPECT_TRUE(sim->doors()[0].held);
  for (int i = 0; i < 100; ++i) sim->Step();  // 5 s: released, the spring closed it
  EXPECT_FALSE(sim->people()[0].pointing);
  EXPECT_TRUE(sim->doors()[0].closed);
  EXPECT_FALSE(ParseWorld(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "doors": [{"name": "d", "hinge": [3, 2], "width": 0.9}],
      "people": [{"id": 1, "name": "u", "user": true, "start": [4.2, 1.5, 0],
                  "script": [{"action": "hold_door", "door": "d", "duration": 3,
                              "point": [3.45, 4.0]}]}]})"));
}

// The API's hold: the user holds a spring door open on request (paper Fig. 16), pointing through
// it first; only within reach of the opening, only a door that exists; walking ends it.
TEST(SimulatorTest, UserHoldsADoorOnRequest) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "doors": [{"name": "d", "hinge": [3, 2], "width": 0.9, "closed_angle": 0,
                 "open_angle": 1.5707963, "spring": true}],
      "people": [{"id": 1, "name": "u", "user": true, "start": [3.45, 1.2, 0]}]})"),
                        Exact());
  EXPECT_EQ(sim->UserHoldDoor("nope", 3, std::nullopt, 0).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(sim->UserHoldDoor("d", 0, std::nullopt, 0).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(sim->UserHoldDoor("d", 3, Eigen::Vector3d(NAN, 0, 0), 1).error().code,
            ErrorCode::kInvalidArgument);
  ASSERT_TRUE(sim->UserHoldDoor("d", 3, Eigen::Vector3d(3.45, 4.0, 0.0), 1));
  for (int i = 0; i < 20; ++i) sim->Step();  // 0.5 s: holding, pointing through it
  auto p = sim->people()[0];
  EXPECT_EQ(p.holding_door, "d");
  EXPECT_TRUE(p.pointing);
  EXPECT_NEAR(WrapAngle(p.pose.theta - M_PI / 2), 0.0, 1e-6);
  for (int i = 0; i < 60; ++i) sim->Step();  // 2 s: arm down, still holding, the door open
  EXPECT_FALSE(sim->people()[0].pointing);
  EXPECT_TRUE(sim->doors()[0].held);
  EXPECT_NEAR(sim->doors()[0].angle, 1.5707963, 1e-6);
  for (int i = 0; i < 100; ++i) sim->Step();  // released at 3 s, the spring closes it
  EXPECT_TRUE(sim->doors()[0].closed);
  // Walking away ends a hold early.
  ASSERT_TRUE(sim->UserHoldDoor("d", 30, std::nullopt, 0));
  for (int i = 0; i < 40; ++i) sim->Step();
  EXPECT_TRUE(sim->doors()[0].held);
  sim->SetUserGoal({3.45, -1.0});
  for (int i = 0; i < 100; ++i) sim->Step();
  EXPECT_FALSE(sim->doors()[0].held);
  EXPECT_TRUE(sim->doors()[0].closed);
  // Out of reach (2.2 m from the opening): refused, the door stays closed.
  const auto far = sim->UserHoldDoor("d", 3, std::nullopt, 0);
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, ErrorCode::kFailedPrecondition);
  for (int i = 0; i < 20; ++i) sim->Step();
  EXPECT_FALSE(sim->doors()[0].held);
}

TEST(SimulatorTest, UserGoalWalksTheUser) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "people": [{"id": 1, "name": "u", "user": true, "start": [2, 0, 0]}]})"),
                        Exact());
  sim->SetUserGoal({6, 1});
  for (int i = 0; i < 100; ++i) sim->Step();  // 2.5 s at 1 m/s
  auto p = sim->people()[0];
  EXPECT_TRUE(p.walking);
  EXPECT_NEAR(p.velocity.norm(), 1.0, 1e-9);
  // Walking legs are apart fore-aft at some point of the gait.
  for (int i = 0; i < 200; ++i) sim->Step();
  p = sim->people()[0];
  EXPECT_NEAR(p.pose.x, 6, 1e-9);
  EXPECT_NEAR(p.pose.y, 1, 1e-9);
  EXPECT_FALSE(p.walking);
}

// People do not stop dead: a walk that ends in a wait slows at walk_decel (v = sqrt(2 a d))
// to stand at its target; a walk into another walk keeps its speed through the waypoint.
TEST(SimulatorTest, WalkerSlowsToStandAtTheEndOfAWalk) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "people": [{"id": 1, "name": "u", "user": true, "start": [2, 0, 0],
                  "script": [{"action": "walk", "to": [5, 0], "speed": 1.3},
                             {"action": "walk", "to": [8, 0], "speed": 1.3},
                             {"action": "wait", "duration": 2.0}]}]})"),
                        Exact());
  const double a = SimulatorOptions{}.people.walk_decel;
  ASSERT_GT(a, 0);
  double prev_speed = 0, max_decel = 0, speed_at_5 = 0;
  bool stood = false;
  for (int i = 0; i < 400 && !stood; ++i) {
    sim->Step();
    const auto p = sim->people()[0];
    const double v = p.velocity.norm();
    if (std::abs(p.pose.x - 5.0) < 0.05) speed_at_5 = v;
    if (p.pose.x > 5.1)  // (the step that ends at a waypoint is a short one)
      max_decel = std::max(max_decel, (prev_speed - v) / 0.025);
    if (p.pose.x > 7.0 && p.pose.x < 7.9) EXPECT_LE(v, std::sqrt(2 * a * (8.0 - p.pose.x)) + 0.05);
    stood = p.action_index == 2 && v == 0.0;
    prev_speed = v;
  }
  EXPECT_TRUE(stood);
  EXPECT_NEAR(speed_at_5, 1.3, 1e-9);     // through the first waypoint at full speed
  EXPECT_LE(max_decel, a + 0.1 / 0.025);  // the last 0.1 m/s shuffle stops at once
  const auto p = sim->people()[0];
  EXPECT_NEAR(p.pose.x, 8.0, 1e-9);
}

TEST(SimulatorTest, WalkerSidestepsARobotInItsPath) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [3, 0, 0]},
      "people": [{"id": 1, "name": "u", "user": true, "start": [0, 0, 0],
                  "script": [{"action": "walk", "to": [6, 0], "speed": 1.0}]}]})"),
                        Exact());
  double min_gap = 1e9;
  for (int i = 0; i < 600; ++i) {
    sim->Step();
    const auto p = sim->people()[0];
    min_gap = std::min(min_gap, std::hypot(p.pose.x - 3, p.pose.y));
  }
  const auto p = sim->people()[0];
  EXPECT_EQ(p.action_index, 1);  // reached (6, 0) around the robot
  EXPECT_NEAR(p.pose.x, 6, 1e-9);
  EXPECT_GT(min_gap, 0.3 + 0.25);
  EXPECT_EQ(sim->contact_count(), 0);
}

TEST(SimulatorTest, OdometryExactWithoutNoiseAndBoundedDriftWithNoise) {
  const World world = MustParse(R"({"name": "empty", "robot": {"start": [1, 2, 0.5]}})");
  auto exact = MustCreate(world, Exact());
  SimulatorOptions noisy = Exact();
  noisy.odometry = OdometryNoise{};
  auto drift = MustCreate(world, noisy);
  EXPECT_DOUBLE_EQ(exact->odometry().pose.x, 1.0);
  for (int i = 0; i < 800; ++i) {  // 20 s circle
    exact->SetCommand({0.6, 0.4});
    drift->SetCommand({0.6, 0.4});
    exact->Step();
    drift->Step();
  }
  const Pose2 t = exact->true_pose(), od = exact->odometry().pose;
  EXPECT_NEAR(od.x, t.x, 1e-9);
  EXPECT_NEAR(od.y, t.y, 1e-9);
  EXPECT_NEAR(WrapAngle(od.theta - t.theta), 0.0, 1e-9);
  EXPECT_NEAR(exact->odometry().twist.linear, 0.6, 1e-12);
  const Pose2 t2 = drift->true_pose(), od2 = drift->odometry().pose;
  EXPECT_NEAR(t2.x, t.x, 1e-12);  // noise does not move the true robot
  const double err = std::hypot(od2.x - t2.x, od2.y - t2.y);
  EXPECT_GT(err, 1e-3);
  EXPECT_LT(err, 1.0);  // ~12 m driven, 2% noise
}

TEST(SimulatorTest, BaseRespectsAccelerationLimitsAndStopsAtAWall) {
  auto sim = MustCreate(MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [3, -5], "to": [3, 5]}]})"),
                        Exact());
  const UnicycleLimits lim = sim->options().base_limits;
  double prev = 0.0;
  sim->SetCommand({5.0, 0.0});  // above the limit
  for (int i = 0; i < 400; ++i) {
    sim->Step();
    const double v = sim->true_velocity().linear;
    EXPECT_LE(v, lim.max_linear + 1e-12);
    if (sim->contact_count() == 0) {
      EXPECT_LE(std::abs(v - prev), lim.max_linear_accel * 0.025 + 1e-12);
    }
    prev = v;
  }
  EXPECT_EQ(sim->contact_count(), 1);
  EXPECT_TRUE(sim->in_contact());
  EXPECT_EQ(sim->true_velocity().linear, 0.0);
  EXPECT_LT(sim->true_pose().x, 3.0 - 0.05 - 0.3);
  EXPECT_GT(sim->true_pose().x, 3.0 - 0.05 - 0.3 - 0.03);
  // Backing off clears the contact; driving in again counts a second one.
  sim->SetCommand({-0.3, 0});
  for (int i = 0; i < 40; ++i) sim->Step();
  EXPECT_FALSE(sim->in_contact());
  sim->SetCommand({0.5, 0});
  for (int i = 0; i < 200; ++i) sim->Step();
  EXPECT_EQ(sim->contact_count(), 2);
  // Garbage commands do nothing bad.
  sim->SetCommand({NAN, INFINITY});
  sim->Step();
  EXPECT_TRUE(std::isfinite(sim->true_pose().x));
}

TEST(SimulatorTest, CreateRejectsBadOptionsAndCollidingStart) {
  const World world = MustParse(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [0.1, -5], "to": [0.1, 5]}]})");
  auto bad = Simulator::Create(world, Exact());
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("robot.start"), std::string::npos);
  SimulatorOptions o;
  o.dt = 0;
  EXPECT_FALSE(Simulator::Create(World{}, o).has_value());
  o = SimulatorOptions{};
  o.front_laser.beams = 0;
  EXPECT_FALSE(Simulator::Create(World{}, o).has_value());
  for (auto bad_cast : {FrameCastOptions{-1, 0.05}, FrameCastOptions{257, 0.05},
                        FrameCastOptions{16, 0.0}, FrameCastOptions{16, NAN}}) {
    o = SimulatorOptions{};
    o.camera.cast = bad_cast;
    auto s = Simulator::Create(World{}, o);
    ASSERT_FALSE(s.has_value());
    EXPECT_NE(s.error().message.find("camera.cast"), std::string::npos) << s.error().message;
  }
  o = SimulatorOptions{};
  o.camera.cast.tile_px = 0;  // the reference cast
  EXPECT_TRUE(Simulator::Create(World{}, o).has_value());
  EXPECT_TRUE(Simulator::Create(World{}, SimulatorOptions{}).has_value());
}

TEST(SimulatorTest, CameraPanIsClampedAndSlews) {
  auto sim = MustCreate(World{}, Exact());
  sim->SetCameraPan(10.0);
  sim->Step();
  EXPECT_NEAR(sim->camera_pan(), 3.0 * 0.025, 1e-12);
  for (int i = 0; i < 100; ++i) sim->Step();
  EXPECT_DOUBLE_EQ(sim->camera_pan(), sim->options().camera.pan_max);
}

}  // namespace
}  // namespace semnav::sim
