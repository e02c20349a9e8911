// semnav-server on real ROS map_server maps (../shared/data/maps: navigation2's tb3_sandbox and
// depot, skipped when absent): `--map FILE.yaml --simulate-map X,Y,YAW` makes the map the
// metric map for planning and the simulated world (its occupied and unknown cells as walls).
// Through the API: the served map is the file's, a go_to pose task plans on free cells of it
// (the robot's body clear of every wall cell) from the robot's start to the goal, and the
// simulated robot arrives, within a bound of simulated time.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "semnav/mapio/ros_map.h"
#include "server_process.h"
#include "test_client.h"

namespace {

using json = nlohmann::json;
using semnav::OccupancyGrid;
using semnav::api::testing::HttpClient;
using semnav::testing::ServerProcess;

const std::string kMaps = "../shared/data/maps/";

struct MapDrive {
  std::string map;                     // file stem in kMaps
  double start_x, start_y, start_yaw;  // m, m, rad: the robot's start (--simulate-map)
  double goal_x, goal_y, goal_yaw;     // m, m, rad: the go_to pose
  double sim_bound;                    // s of simulated time the drive may take
};

json Get(HttpClient& http, const std::string& target) {
  const auto r = http.Request("GET", target, "", {}, std::chrono::seconds(30));
  EXPECT_TRUE(r.ok) << target << ": " << r.error;
  EXPECT_EQ(r.status, 200) << target << ": " << r.body;
  return json::parse(r.body, nullptr, false);
}

double Distance(const json& pose, double x, double y) {
  return std::hypot(pose["x"].get<double>() - x, pose["y"].get<double>() - y);
}

// The task without its paths (for failure messages).
std::string Brief(json task) {
  task["feedback"].erase("paths");
  return task.dump();
}

double AngleDiff(double a, double b) { return std::abs(std::remainder(a - b, 2 * M_PI)); }

bool Ended(const json& task) {
  const std::string s = task["state"];
  return s == "succeeded" || s == "aborted" || s == "canceled";
}

void DriveOnMap(const MapDrive& d) {
  const std::string yaml = kMaps + d.map + ".yaml";
  if (!std::filesystem::exists(yaml)) GTEST_SKIP() << yaml << " absent";
  auto grid = semnav::mapio::LoadRosMap(yaml);
  ASSERT_TRUE(grid.has_value()) << grid.error().message;

  std::ostringstream start;
  start << d.start_x << "," << d.start_y << "," << d.start_yaw;
  ServerProcess server;
  // Unpaced: the simulation runs as fast as the machine allows; every bound is in sim time.
  ASSERT_EQ(server.Start("", {"--map", yaml, "--simulate-map", start.str(), "--no-camera",
                              "--realtime-factor", "0"}),
            "");
  EXPECT_NE(server.output().find("metric map from " + yaml), std::string::npos) << server.output();
  HttpClient http("127.0.0.1", server.port());

  // The metric map served is the file's, cell for cell.
  const json map = Get(http, "/api/v1/map");
  ASSERT_EQ(map["width"], grid->width);
  ASSERT_EQ(map["height"], grid->height);
  EXPECT_DOUBLE_EQ(map["resolution"].get<double>(), grid->resolution);
  EXPECT_DOUBLE_EQ(map["origin"]["x"].get<double>(), grid->origin.x());
  EXPECT_DOUBLE_EQ(map["origin"]["y"].get<double>(), grid->origin.y());
  ASSERT_EQ(map["cells"].size(), grid->cells.size());
  long differ = 0;
  for (std::size_t i = 0; i < grid->cells.size(); ++i)
    differ += map["cells"][i].get<int>() != grid->cells[i];
  EXPECT_EQ(differ, 0) << "cells of /api/v1/map differ from " << yaml;

  // The simulated robot stands at the start on the map.
  EXPECT_EQ(Get(http, "/api/v1/health")["world"], d.map);
  const json state0 = Get(http, "/api/v1/state");
  EXPECT_LT(Distance(state0["sim"]["robot_pose"], d.start_x, d.start_y), 0.01);
  EXPECT_EQ(state0["sim"]["contacts"], 0);

  std::ostringstream body;
  body << R"({"type": "go_to", "pose": {"x": )" << d.goal_x << R"(, "y": )" << d.goal_y
       << R"(, "theta": )" << d.goal_yaw << "}}";
  const auto created =
      http.Request("POST", "/api/v1/tasks", body.str(), {{"content-type", "application/json"}});
  ASSERT_EQ(created.status, 202) << created.body;
  const json record = json::parse(created.body);
  const std::string id = std::to_string(record["id"].get<long>());
  const double t0 = record["created"].get<double>();

  // Until the task ends, or sim time passes the bound (the loop runs unpaced).
  json task, path = json::array();
  for (;;) {
    task = Get(http, "/api/v1/tasks/" + id);
    ASSERT_TRUE(task.is_object());
    const json& p = task["feedback"]["paths"];
    if (path.empty() && p.contains("static_path")) path = p["static_path"];  // the first plan
    if (Ended(task)) break;
    const json state = Get(http, "/api/v1/state");
    ASSERT_LT(state["sim_time"].get<double>() - t0, d.sim_bound)
        << "not arrived within " << d.sim_bound << " s of sim time: " << Brief(task);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(task["state"], "succeeded") << Brief(task);
  EXPECT_EQ(task["reason"], "arrived") << Brief(task);
  EXPECT_LT(task["updated"].get<double>() - t0, d.sim_bound);
  std::cout << d.map << ": " << task["state"] << " after " << task["updated"].get<double>() - t0
            << " s of sim time (bound " << d.sim_bound << " s)" << std::endl;

  // The plan: from the start to the goal, every pose on a free cell of the file's map with no
  // wall cell (occupied or unknown) within kBody: the planner inflates the map by the robot's
  // 0.3 m radius, cell centre to cell centre; kBody leaves a cell's half-diagonal for that.
  constexpr double kBody = 0.25;  // m
  ASSERT_GE(path.size(), 2u) << Brief(task);
  EXPECT_LT(Distance(path.front(), d.start_x, d.start_y), 0.3);
  EXPECT_LT(Distance(path.back(), d.goal_x, d.goal_y), 0.1);
  long off_free = 0, near_wall = 0;
  const int reach = static_cast<int>(std::ceil(kBody / grid->resolution));
  for (const json& p : path) {
    const Eigen::Vector2d at(p["x"].get<double>(), p["y"].get<double>());
    const auto c = grid->CellOf(at);
    if (!grid->InBounds(c.x(), c.y()) || grid->At(c.x(), c.y()) != OccupancyGrid::kFree) {
      ++off_free;
      continue;
    }
    bool near = false;
    for (int row = c.y() - reach; row <= c.y() + reach && !near; ++row)
      for (int col = c.x() - reach; col <= c.x() + reach && !near; ++col)
        near = grid->InBounds(col, row) && grid->At(col, row) != OccupancyGrid::kFree &&
               (grid->CellCenter(col, row) - at).norm() < kBody;
    near_wall += near;
  }
  EXPECT_EQ(off_free, 0) << "of " << path.size() << " planned poses off the free cells";
  EXPECT_EQ(near_wall, 0) << "of " << path.size() << " planned poses within " << kBody
                          << " m of a wall cell";

  // Arrived: the robot's own pose within DWA's 0.1 m goal tolerance (+ a tick of motion), the
  // simulator's truth within that plus the odometry drift (< 1% of the distance driven), and
  // the base never touched a wall.
  const json state = Get(http, "/api/v1/state");
  const double straight = std::hypot(d.goal_x - d.start_x, d.goal_y - d.start_y);
  EXPECT_LT(Distance(state["robot"]["pose"], d.goal_x, d.goal_y), 0.15) << state["robot"].dump();
  EXPECT_LT(AngleDiff(state["robot"]["pose"]["theta"].get<double>(), d.goal_yaw), 0.1);
  EXPECT_LT(Distance(state["sim"]["robot_pose"], d.goal_x, d.goal_y), 0.15 + 0.02 * straight)
      << state["sim"].dump();
  EXPECT_EQ(state["sim"]["contacts"], 0);
  EXPECT_EQ(server.Terminate(std::chrono::seconds(10)), 0);
}

// The TurtleBot3 sandbox: a hexagonal arena 5.6 m across with nine round pillars (0.35 m) 1.1 m
// apart, made for a robot of about 0.1 m radius. For this 0.3 m robot the gaps between the
// pillars and the passages round them leave 0.37-0.42 m from their middle to a wall cell, and
// the people tracker takes every pillar for a person (a 0.3 m body DWA keeps clear of): drives
// among the pillars stall (measured: to the north band or the east side 2 of 2, 1.15 m south
// 0.63 m from the west pillars 5 of 8). So the drive stays in the west pocket, 0.88 m from the
// pillars: facing east, it turns, drives 1 m south and ends facing west (~8 s of sim time).
TEST(MapLive, Tb3SandboxGoToPose) {
  DriveOnMap({"tb3_sandbox", -2.1, 0.5, 0.0, -2.1, -0.5, 3.14, 30.0});
}

// The depot: a 30 x 15 m warehouse with shelves and pillars; from the south-west corner to the
// middle between the pillar rows, round the pillar at (7.5, 4) that blocks the straight line
// (~20 m, ~32 s of sim time).
TEST(MapLive, DepotGoToPose) { DriveOnMap({"depot", 2.0, 2.0, 0.0, 21.0, 8.75, 0.0, 90.0}); }

// The flag's refusals: exit 2 with the reason, before anything runs.
TEST(MapLive, SimulateMapFlagErrors) {
  const auto refused = [](const std::vector<std::string>& args, const std::string& why) {
    auto r = semnav::testing::RunServerToExit(args, std::chrono::seconds(30));
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(why), std::string::npos) << r.output;
  };
  refused({"--simulate-map", "1,2,0"}, "--simulate-map needs --map FILE.yaml");
  refused({"--simulate-map", "1,2", "--map", "m.yaml"}, "--simulate-map must be X,Y,YAW");
  refused({"--simulate-map", "1,2,x", "--map", "m.yaml"}, "--simulate-map must be X,Y,YAW");
  refused({"--simulate-map", "1,2,0", "--map", "m.yaml", "--world", "w.json"},
          "--simulate-map and --world both give the simulated world");
  refused({"--simulate-map", "1,2,0", "--map", "m.yaml", "--robot", "replay", "--bag", "b.bag"},
          "--simulate-map is the simulator's");
  const std::string yaml = kMaps + "tb3_sandbox.yaml";
  if (!std::filesystem::exists(yaml)) GTEST_SKIP() << yaml << " absent";
  semnav::testing::TempDir dir("map_flags");
  // Outside the arena (unknown cells are walls) and on a pillar.
  refused(
      {"--map", yaml, "--simulate-map", "-6,0,0", "--db", (dir / "t.db").string(), "--port", "0"},
      "robot_start (-6, 0) is within 0.3 m of the wall cell");
  refused({"--map", yaml, "--simulate-map", "0.03,0.03,0", "--db", (dir / "t.db").string(),
           "--port", "0"},
          "robot_start (0.03, 0.03) is within 0.3 m of the wall cell");
}

}  // namespace
