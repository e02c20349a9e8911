#include "semnav/sim/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "semnav/sim/simulator.h"

namespace semnav::sim {
namespace {

constexpr const char* kMinimal = R"({"name": "w", "robot": {"start": [0, 0, 0]}})";

TEST(WorldTest, ParsesMinimalWorld) {
  auto w = ParseWorld(kMinimal);
  ASSERT_TRUE(w.has_value()) << w.error().message;
  EXPECT_EQ(w->name, "w");
  EXPECT_DOUBLE_EQ(w->robot.radius, 0.3);
  EXPECT_TRUE(w->walls.empty());
}

// Out-of-range numbers are refused with the field named, never truncated or cast
// with overflow (1e300 coordinates, 64-bit integers, a world too large for its grids).
TEST(WorldTest, OutOfRangeNumbersAreRefusedNamingTheField) {
  const auto error = [](const std::string& text) {
    auto w = ParseWorld(text);
    return w ? std::string("accepted") : w.error().message;
  };
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [0, 0], "to": [1e300, 0]}]})"),
            "walls[0].to[0]: must be within +-1e+06 (got 1e+300)");
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0], "radius": 1e300}})"),
            "robot.radius: must be within +-1e+06 (got 1e+300)");
  // 2^32 + 100 would be truncated to 100 by a cast to int.
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [0, 0], "to": [1, 0], "albedo": 4294967396}]})"),
            "walls[0].albedo: must be an integer in -2147483648..2147483647 (got 4294967396)");
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [0, 0], "to": [1, 0], "albedo": -9223372036854775808}]})"),
            "walls[0].albedo: must be an integer in -2147483648..2147483647 (got "
            "-9223372036854775808)");
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [0, 0], "to": [1, 0], "albedo": 18446744073709551615}]})"),
            "walls[0].albedo: must be an integer in -2147483648..2147483647 (got "
            "18446744073709551615)");
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [-9e5, 0], "to": [9e5, 0]}]})"),
            "world: spans 1.8e+06 m in x (from walls[0].from to walls[0].to); at most 500 m");
  // Within the limits: accepted.
  EXPECT_EQ(error(R"({"name": "w", "robot": {"start": [0, 0, 0]},
      "walls": [{"from": [-240, 0], "to": [240, 0], "albedo": 200}]})"),
            "accepted");
}

TEST(WorldTest, DefaultWorldIsTheFileOnDiskAndHasTheProjectFeatures) {
  std::ifstream in(SEMNAV_SIM_OFFICE_JSON_PATH);
  ASSERT_TRUE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(DefaultWorldJson(), ss.str());

  auto w = ParseWorld(DefaultWorldJson());
  ASSERT_TRUE(w.has_value()) << w.error().message;
  ASSERT_NE(w->user(), nullptr);
  int spring = 0, signs = 0;
  bool robotics_lab = false;
  for (const Door& d : w->doors) {
    spring += d.spring;
    if (d.sign) {
      ++signs;
      robotics_lab |= d.sign->room == "214" && d.sign->name == "Robotics Lab";
    }
  }
  EXPECT_EQ(spring, 1);
  EXPECT_GE(signs, 3);
  EXPECT_TRUE(robotics_lab);
  // Two separate lab tables at the same height, two cans a few cm apart on one of them.
  ASSERT_GE(w->tables.size(), 2u);
  EXPECT_DOUBLE_EQ(w->tables[0].height, w->tables[1].height);
  ASSERT_EQ(w->objects.size(), 2u);
  EXPECT_EQ(w->objects[0].on_table, w->objects[1].on_table);
  const double gap = (w->objects[0].center - w->objects[1].center).norm() - w->objects[0].radius -
                     w->objects[1].radius;
  EXPECT_GT(gap, 0.01);
  EXPECT_LT(gap, 0.08);
  EXPECT_DOUBLE_EQ(w->objects[0].base, w->tables[0].height);
  EXPECT_EQ(w->groups.size(), 1u);
}

TEST(WorldTest, GarbageIsAnError) {
  for (const char* text : {"", "{", "nonsense", "[1,2,3]", "42", "{\"name\": 3}", "\xff\xfe\x00"}) {
    auto w = ParseWorld(text);
    ASSERT_FALSE(w.has_value()) << text;
    EXPECT_EQ(w.error().code, ErrorCode::kInvalidArgument);
  }
}

TEST(WorldTest, ErrorsNameTheBadField) {
  struct Case {
    const char* json;
    const char* field;
  };
  const Case cases[] = {
      {R"({"robot": {"start": [0,0,0]}})", "name: missing"},
      {R"({"name": "w"})", "robot: missing"},
      {R"({"name": "w", "robot": {"start": [0,0]}})", "robot.start"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "walls": [{"from": [0,0]}]})",
       "walls[0].to: missing"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "walls": [{"from": [0,0], "to": [1,0],
         "height": "tall"}]})",
       "walls[0].height: must be a number"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "walls": {}})", "walls: must be an array"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "tables": [{"name": "t", "center": [0,0],
         "size": [1, -1]}]})",
       "tables[0].size"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "objects": [{"name": "c", "center": [0,0],
         "on_table": "nope"}]})",
       "objects[0].on_table"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "people": [{"id": 1, "name": "a",
         "start": [0,0,0]}]})",
       "exactly one"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "people": [{"id": 1, "name": "a",
         "user": true, "start": [0,0,0], "script": [{"action": "dance"}]}]})",
       "people[0].script[0].action"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "people": [{"id": 1, "name": "a",
         "user": true, "start": [0,0,0], "script": [{"action": "hold_door", "door": "x",
         "duration": 1}]}]})",
       "people[0].script[0].door"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "doors": [{"name": "d", "hinge": [0,0],
         "width": 0.9, "closed_angle": 0}]})",
       "doors[0].open_angle: missing"},
      {R"({"name": "w", "robot": {"start": [0,0,0]}, "people": [{"id": 1, "name": "a",
         "user": true, "start": [0,0,0]}], "groups": [{"members": [1, 7]}]})",
       "groups[0].members"},
      {R"({"name": "w", "robot": {"start": [0,0,1e999]}})", ""},
  };
  for (const Case& c : cases) {
    auto w = ParseWorld(c.json);
    ASSERT_FALSE(w.has_value()) << c.json;
    EXPECT_EQ(w.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(w.error().message.find(c.field), std::string::npos)
        << "message '" << w.error().message << "' lacks '" << c.field << "'";
  }
}

TEST(WorldTest, MissingFileIsIoError) {
  auto w = LoadWorldFile("/nonexistent/dir/world.json");
  ASSERT_FALSE(w.has_value());
  EXPECT_EQ(w.error().code, ErrorCode::kIo);
  auto ok = LoadWorldFile(SEMNAV_SIM_OFFICE_JSON_PATH);
  EXPECT_TRUE(ok.has_value());
}

// A 12 x 10 grid of 0.5 m cells, origin (-1, -2): a wall ring round the border, a 2 x 3 block
// of wall cells, one unknown cell and one cell of occupancy 40 (below the threshold: floor).
OccupancyGrid RingGrid() {
  OccupancyGrid g;
  g.resolution = 0.5;
  g.origin = {-1.0, -2.0};
  g.width = 12;
  g.height = 10;
  g.cells.assign(static_cast<size_t>(g.width * g.height), OccupancyGrid::kFree);
  const auto set = [&](int col, int row, std::int8_t v) { g.cells[row * g.width + col] = v; };
  for (int c = 0; c < g.width; ++c) set(c, 0, 100), set(c, g.height - 1, 100);
  for (int r = 0; r < g.height; ++r) set(0, r, 100), set(g.width - 1, r, 100);
  for (int r = 5; r < 8; ++r)
    for (int c = 7; c < 9; ++c) set(c, r, 100);
  set(2, 7, OccupancyGrid::kUnknown);
  set(3, 2, 40);
  return g;
}

// True if p lies inside the box of wall w (walls are exact boxes about their centre line).
bool InWall(const Wall& w, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = (w.to - w.from).normalized();
  const double along = (p - w.from).dot(d),
               across = std::abs(d.x() * (p - w.from).y() - d.y() * (p - w.from).x());
  return along > 0 && along < (w.to - w.from).norm() && across < 0.5 * w.thickness;
}

GridWorldOptions StartAt(double x, double y) {
  GridWorldOptions o;
  o.robot_start = {x, y, 0.0};
  return o;
}

TEST(GridWorldTest, WallBoxesCoverExactlyTheWallCells) {
  const OccupancyGrid g = RingGrid();
  for (bool unknown_is_wall : {true, false}) {
    GridWorldOptions o = StartAt(1.0, 0.0);
    o.unknown_is_wall = unknown_is_wall;
    auto w = WorldFromOccupancyGrid(g, o);
    ASSERT_TRUE(w.has_value()) << w.error().message;
    EXPECT_EQ(w->name, "map");
    EXPECT_EQ(w->robot.start.x, 1.0);
    EXPECT_TRUE(w->people.empty());
    for (const Wall& wall : w->walls) EXPECT_EQ(wall.height, o.wall_height);
    // Rows 0 and 9 are one box each, each side column one box over rows 1-8 (the same run in
    // every row), the block one box (3 rows of the same run), the unknown cell one.
    EXPECT_EQ(w->walls.size(), 2u + 2u + 1u + (unknown_is_wall ? 1u : 0u));
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const std::int8_t v = g.At(c, r);
        const bool wall = v == OccupancyGrid::kUnknown ? unknown_is_wall : v >= 65;
        int inside = 0;
        for (const Wall& box : w->walls) inside += InWall(box, g.CellCenter(c, r));
        EXPECT_EQ(inside, wall ? 1 : 0) << "cell " << c << ", " << r;
      }
  }
}

TEST(GridWorldTest, StartMustBeClearFloorOnTheGrid) {
  const OccupancyGrid g = RingGrid();
  const auto message = [&](double x, double y) {
    auto w = WorldFromOccupancyGrid(g, StartAt(x, y));
    EXPECT_FALSE(w.has_value()) << x << ", " << y;
    return w ? std::string() : w.error().message;
  };
  EXPECT_NE(message(20.0, 0.0).find("off the grid"), std::string::npos);
  EXPECT_NE(message(2.8, 0.8).find("of the wall cell at (2.75, 0.75)"), std::string::npos);
  EXPECT_NE(message(-0.3, 0.0).find("within 0.3 m of the wall cell"), std::string::npos);
  // 0.35 m from the block's edge at x = 2.5: clear of it, and of the border.
  EXPECT_TRUE(WorldFromOccupancyGrid(g, StartAt(2.15, 0.75)).has_value());
  GridWorldOptions o = StartAt(1.0, 0.0);
  o.max_walls = 5;
  auto w = WorldFromOccupancyGrid(g, o);
  ASSERT_FALSE(w.has_value());
  EXPECT_NE(w.error().message.find("more than 5 wall boxes"), std::string::npos);
  o = StartAt(1.0, 0.0);
  o.wall_height = 0.0;
  EXPECT_FALSE(WorldFromOccupancyGrid(g, o).has_value());
  OccupancyGrid broken = g;
  broken.cells.pop_back();
  EXPECT_FALSE(WorldFromOccupancyGrid(broken, StartAt(1.0, 0.0)).has_value());
}

// The simulator on a grid world: its lasers see the wall cells where the grid has them.
TEST(GridWorldTest, SimulatorLaserSeesTheWallCells) {
  auto w = WorldFromOccupancyGrid(RingGrid(), StartAt(1.0, 1.0));
  ASSERT_TRUE(w.has_value()) << w.error().message;
  SimulatorOptions so = SimulatorOptions::Noiseless();
  so.enable_camera = false;
  auto sim = Simulator::Create(std::move(*w), so);
  ASSERT_TRUE(sim.has_value()) << sim.error().message;
  (*sim)->Step();
  auto scan = (*sim)->TakeFrontScan();
  ASSERT_TRUE(scan.has_value());
  const auto range = [&](double angle) {
    return scan->ranges.at(
        static_cast<size_t>(std::lround((angle - scan->angle_min) / scan->angle_increment)));
  };
  EXPECT_NEAR(range(0.0), 1.5, 1e-4);        // ahead: the block's face at x = 2.5
  EXPECT_NEAR(range(M_PI / 2), 1.5, 1e-4);   // left: the border row 9 starts at y = 2.5
  EXPECT_NEAR(range(-M_PI / 2), 2.5, 1e-4);  // right: row 0 ends at y = -1.5
}

}  // namespace
}  // namespace semnav::sim
