// A shared building frame on a real semnav-server: the office's own occupancy grid (exported
// through GET /api/v1/map/grid.yaml + grid.pgm) as --map, the robot's start given with
// --initial-pose. A robot started with a wrong pose believes it, sees its scans disagree with
// the map, says so in health and writes no landmark or label to its database; placed at its
// true pose with POST /api/v1/initial_pose its scans agree and the landmarks it held are written,
// in the building's frame. Every wait is bounded in simulated time.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "pg_test_server.h"
#include "semnav/mapio/ros_map.h"
#include "semnav/storage/map_store.h"
#include "server_process.h"
#include "test_client.h"

namespace {

using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::testing::RunServerToExit;
using semnav::testing::ServerProcess;
using semnav::testing::TempDir;
using semnav::testing::WaitSim;

json Get(HttpClient& http, const std::string& target) {
  const auto r = http.Request("GET", target);
  EXPECT_EQ(r.status, 200) << target << ": " << r.body;
  return json::parse(r.body, nullptr, false);
}

semnav::api::testing::HttpResult Post(HttpClient& http, const std::string& target,
                                      const std::string& body) {
  return http.Request("POST", target, body, {{"content-type", "application/json"}});
}

std::string PoseArg(double x, double y, double theta) {
  std::ostringstream s;
  s.precision(17);
  s << x << "," << y << "," << theta;
  return s.str();
}

std::string PoseJson(double x, double y, double theta) {
  std::ostringstream s;
  s.precision(17);
  s << R"({"x": )" << x << R"(, "y": )" << y << R"(, "theta": )" << theta << "}";
  return s.str();
}

// The landmarks the server's database holds for `world` (read beside the running server).
std::vector<semnav::slam::Landmark> Stored(const std::string& db, const std::string& world) {
  auto store = semnav::storage::OpenMapStore(db);
  EXPECT_TRUE(store) << store.error().message;
  if (!store) return {};
  auto landmarks = (*store)->LoadLandmarks(world);
  EXPECT_TRUE(landmarks) << landmarks.error().message;
  (void)(*store)->Close();
  return landmarks ? *landmarks : std::vector<semnav::slam::Landmark>{};
}

// Distance (m) from `p` to the nearest occupied cell centre of `g` within 1 m, else +inf.
double ToWall(const semnav::OccupancyGrid& g, const Eigen::Vector2d& p) {
  const Eigen::Vector2i c = g.CellOf(p);
  const int reach = static_cast<int>(std::ceil(1.0 / g.resolution));
  double best = std::numeric_limits<double>::infinity();
  for (int r = c.y() - reach; r <= c.y() + reach; ++r)
    for (int q = c.x() - reach; q <= c.x() + reach; ++q)
      if (g.InBounds(q, r) && g.At(q, r) >= 65)
        best = std::min(best, (g.CellCenter(q, r) - p).norm());
  return best;
}

// The office's occupancy grid as a ROS map file (dir/grid.yaml + grid.pgm), from a server of the
// office itself; `*truth` the simulated robot's true start, `*grid` the map as loaded back.
void ExportOffice(const TempDir& dir, json* truth, std::optional<semnav::OccupancyGrid>* grid) {
  ServerProcess office;
  ASSERT_EQ(office.Start("", {"--no-camera"}), "");
  HttpClient http("127.0.0.1", office.port());
  const auto yaml = http.Request("GET", "/api/v1/map/grid.yaml");
  const auto pgm = http.Request("GET", "/api/v1/map/grid.pgm");
  ASSERT_EQ(yaml.status, 200) << yaml.body;
  ASSERT_EQ(pgm.status, 200);
  std::ofstream(dir / "grid.yaml") << yaml.body;
  std::ofstream(dir / "grid.pgm", std::ios::binary) << pgm.body;
  *truth = Get(http, "/api/v1/state")["sim"]["robot_pose"];
  ASSERT_EQ(office.Terminate(std::chrono::seconds(30)), 0);
  auto loaded = semnav::mapio::LoadRosMap((dir / "grid.yaml").string());
  ASSERT_TRUE(loaded) << loaded.error().message;
  *grid = std::move(*loaded);
}

TEST(FrameLive, InitialPoseFlagErrors) {
  for (const std::string bad : {"1,2", "1,2,x", "1,2,3,4", ""}) {
    SCOPED_TRACE(bad);
    const auto run = RunServerToExit({"--port", "0", "--no-camera", "--initial-pose", bad},
                                     std::chrono::seconds(30));
    ASSERT_TRUE(run.code.has_value()) << run.output;
    EXPECT_EQ(*run.code, 2) << run.output;
    EXPECT_NE(run.output.find("--initial-pose must be X,Y,THETA (m, m, rad)"), std::string::npos)
        << run.output;
  }
}

TEST(FrameLive, WrongStartPoseWritesNothingUntilPlacedAtItsTruePose) {
  TempDir dir("frame_live");
  json truth;
  std::optional<semnav::OccupancyGrid> grid;
  ASSERT_NO_FATAL_FAILURE(ExportOffice(dir, &truth, &grid));
  const std::string map_file = (dir / "grid.yaml").string();
  const double tx = truth["x"], ty = truth["y"], tth = truth["theta"];
  // 1 m off along x and 0.3 rad off: a wrong start in the building.
  const double wx = tx + 1.0, wy = ty, wth = tth + 0.3;

  ServerProcess robot;
  // Paced (sim time never runs ahead of wall time): the held landmarks are written by the
  // label-writer thread, off the simulation's clock, and the waits below are in sim time.
  ASSERT_EQ(robot.Start("", {"--map", map_file, "--initial-pose", PoseArg(wx, wy, wth)}), "");
  HttpClient http("127.0.0.1", robot.port());
  json health;
  const auto agreement = [&] {
    health = Get(http, "/api/v1/health");
    return health["map_agreement"];
  };
  // The robot believes the pose it was given ...
  const json pose0 = Get(http, "/api/v1/state")["robot"]["pose"];
  EXPECT_NEAR(pose0["x"].get<double>(), wx, 0.05) << pose0;
  EXPECT_NEAR(pose0["y"].get<double>(), wy, 0.05) << pose0;
  // ... its scans disagree with the map: health says so within 5 s of simulated time ...
  const auto disagreeing =
      WaitSim(robot, 5.0, [&] { return agreement()["state"] == "disagreeing"; });
  ASSERT_TRUE(disagreeing) << disagreeing.failure << "\n" << health.dump();
  EXPECT_TRUE(health["map_agreement"]["writes_held"].get<bool>()) << health.dump();
  EXPECT_LT(health["map_agreement"]["fraction"].get<double>(), 0.6) << health.dump();
  EXPECT_NE(health["map_agreement"]["reason"].get<std::string>().find("occupied map cell"),
            std::string::npos)
      << health.dump();
  // ... it maps (its own landmarks on its API) but writes none of them.
  json landmarks;
  const auto mapped = semnav::testing::WaitFirstKeyframe(robot, http, &landmarks);
  ASSERT_TRUE(mapped) << mapped.failure;
  ASSERT_GT(landmarks["landmarks"].size(), 0u) << landmarks.dump();
  const auto held =
      WaitSim(robot, 5.0, [&] { return agreement()["landmarks_held"].get<std::size_t>() > 0; });
  ASSERT_TRUE(held) << held.failure << "\n" << health.dump();
  EXPECT_EQ(agreement()["state"], "disagreeing") << health.dump();
  std::cout << "wrong start: " << health["map_agreement"].dump() << "\n";
  EXPECT_TRUE(Stored(robot.db_path(), "office").empty()) << "landmarks written while disagreeing";
  // A label is refused with a 409 naming why; so is a labeling session.
  const int id = landmarks["landmarks"][0]["id"];
  const auto label = http.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id),
                                  R"({"label": "Wall"})", {{"content-type", "application/json"}});
  EXPECT_EQ(label.status, 409) << label.body;
  EXPECT_NE(label.body.find("do not agree with the building's map"), std::string::npos)
      << label.body;
  const auto session = Post(http, "/api/v1/labeling", R"({"label": "Table", "kind": "plane"})");
  EXPECT_EQ(session.status, 409) << session.body;

  // Bad placements are refused, naming the field.
  for (const std::string bad :
       {R"({"x": 1, "y": 2})", R"({"x": 1, "y": 2, "theta": "a"})",
        R"({"x": 1, "y": 2, "theta": 0, "z": 0})", R"([1, 2, 0])", "not json"}) {
    const auto r = Post(http, "/api/v1/initial_pose", bad);
    EXPECT_EQ(r.status, 400) << bad << ": " << r.body;
    EXPECT_NE(r.body.find("\"error\""), std::string::npos) << r.body;
  }

  // Placed at its true pose (as with RViz's 2D Pose Estimate) ...
  const auto placed = Post(http, "/api/v1/initial_pose", PoseJson(tx, ty, tth));
  ASSERT_EQ(placed.status, 200) << placed.body;
  const json pose1 = Get(http, "/api/v1/state")["robot"]["pose"];
  EXPECT_NEAR(pose1["x"].get<double>(), tx, 0.05) << pose1;
  EXPECT_NEAR(pose1["y"].get<double>(), ty, 0.05) << pose1;
  // ... its scans agree ...
  const auto agreeing = WaitSim(robot, 5.0, [&] { return agreement()["state"] == "agreeing"; });
  ASSERT_TRUE(agreeing) << agreeing.failure << "\n" << health.dump();
  EXPECT_GE(health["map_agreement"]["fraction"].get<double>(), 0.8) << health.dump();
  EXPECT_FALSE(health["map_agreement"]["writes_held"].get<bool>());
  // ... and the held landmarks are written, in the building's frame: as the API shows them, the
  // wall lines on the map's walls.
  std::vector<semnav::slam::Landmark> stored;
  const auto written = WaitSim(robot, 5.0, [&] {
    stored = Stored(robot.db_path(), "office");
    return !stored.empty() && agreement()["landmarks_held"] == 0;
  });
  ASSERT_TRUE(written) << written.failure << "\n" << health.dump();
  const json shown = Get(http, "/api/v1/landmarks")["landmarks"];
  int lines = 0, on_walls = 0;
  for (const auto& l : stored) {
    if (l.kind != semnav::slam::LandmarkKind::kLine) continue;
    ++lines;
    const Eigen::Vector2d mid = 0.5 * (l.line_from + l.line_to);
    on_walls += ToWall(*grid, mid) < 0.25;
    for (const auto& s : shown) {
      if (s["id"] != l.id) continue;
      EXPECT_NEAR(s["line"]["from"][0].get<double>(), l.line_from.x(), 1e-3) << s.dump();
      EXPECT_NEAR(s["line"]["from"][1].get<double>(), l.line_from.y(), 1e-3) << s.dump();
    }
  }
  std::cout << "placed: " << health["map_agreement"].dump() << "; " << stored.size()
            << " landmarks stored, " << on_walls << " of " << lines
            << " wall lines on the map's walls\n";
  ASSERT_GT(lines, 0) << "no wall line was stored";
  EXPECT_GE(on_walls, (lines * 4 + 4) / 5) << on_walls << " of " << lines << " lines on the walls";
  // Labels go through now.
  const auto label2 = http.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id),
                                   R"({"label": "Wall"})", {{"content-type", "application/json"}});
  EXPECT_EQ(label2.status, 200) << label2.body;
  EXPECT_EQ(robot.Terminate(std::chrono::seconds(30)), 0);
}

// Two robots of one building on one PostgreSQL database: robot A, started at its true pose,
// maps and stores its landmarks; robot B, started on that database 1 m and 0.3 rad off, restores
// them, maps beside them and is refused a label, and leaves every stored landmark as it was.
TEST(FramePostgresLiveTest, MisplacedRobotLeavesTheSharedMapAsItWas) {
  auto pg = semnav::testing::PgTestServer::Start();
  if (!pg && pg.error().code == semnav::ErrorCode::kNotFound) GTEST_SKIP() << pg.error().message;
  ASSERT_TRUE(pg) << pg.error().message;
  auto url = (*pg)->CreateDatabase("building");
  ASSERT_TRUE(url) << url.error().message;
  TempDir dir("frame_pg");
  json truth;
  std::optional<semnav::OccupancyGrid> grid;
  ASSERT_NO_FATAL_FAILURE(ExportOffice(dir, &truth, &grid));
  const std::string map_file = (dir / "grid.yaml").string();
  const double tx = truth["x"], ty = truth["y"], tth = truth["theta"];

  std::vector<semnav::slam::Landmark> before;
  {
    ServerProcess a;
    // Paced, as above; an outbox file of the test's own.
    ASSERT_EQ(a.Start(*url, {"--map", map_file, "--initial-pose", PoseArg(tx, ty, tth),
                             "--db-outbox", (dir / "a.outbox.db").string()}),
              "");
    HttpClient http("127.0.0.1", a.port());
    json landmarks;
    ASSERT_TRUE(semnav::testing::WaitFirstKeyframe(a, http, &landmarks));
    const auto stored = WaitSim(a, 5.0, [&] {
      before = Stored(*url, "office");
      return Get(http, "/api/v1/health")["map_agreement"]["state"] == "agreeing" &&
             before.size() == landmarks["landmarks"].size();
    });
    ASSERT_TRUE(stored) << stored.failure << " (" << before.size() << " stored)";
    EXPECT_EQ(a.Terminate(std::chrono::seconds(30)), 0);
  }
  ASSERT_FALSE(before.empty());

  ServerProcess b;
  ASSERT_EQ(b.Start(*url, {"--map", map_file, "--initial-pose", PoseArg(tx + 1.0, ty, tth + 0.3),
                           "--db-outbox", (dir / "b.outbox.db").string()}),
            "");
  EXPECT_NE(b.output().find("restored " + std::to_string(before.size()) + " landmarks"),
            std::string::npos)
      << b.output();
  HttpClient http("127.0.0.1", b.port());
  json health, landmarks;
  const auto disagreeing = WaitSim(b, 5.0, [&] {
    health = Get(http, "/api/v1/health");
    return health["map_agreement"]["state"] == "disagreeing";
  });
  ASSERT_TRUE(disagreeing) << disagreeing.failure << "\n" << health.dump();
  ASSERT_TRUE(semnav::testing::WaitFirstKeyframe(b, http, &landmarks));
  const int id = before.front().id;
  const auto label = http.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id),
                                  R"({"label": "Wall"})", {{"content-type", "application/json"}});
  EXPECT_EQ(label.status, 409) << label.body;
  // What it mapped (the restored landmarks it refined, the ones it added) is held.
  const auto held = WaitSim(b, 5.0, [&] {
    health = Get(http, "/api/v1/health");
    return health["map_agreement"]["landmarks_held"].get<std::size_t>() > 0;
  });
  EXPECT_TRUE(held) << held.failure << "\n" << health.dump();
  std::cout << "misplaced robot B: " << landmarks["landmarks"].size() << " landmarks on its API, "
            << health["map_agreement"].dump() << "\n";
  EXPECT_EQ(b.Terminate(std::chrono::seconds(30)), 0);

  // The shared map is as robot A left it, landmark for landmark.
  const auto after = Stored(*url, "office");
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    SCOPED_TRACE("landmark " + std::to_string(after[i].id));
    EXPECT_EQ(after[i].id, before[i].id);
    EXPECT_EQ(after[i].label, before[i].label);
    EXPECT_EQ(after[i].observations, before[i].observations);
    EXPECT_EQ(after[i].point, before[i].point);
    EXPECT_EQ(after[i].plane, before[i].plane);
    EXPECT_EQ(after[i].line_from, before[i].line_from);
    EXPECT_EQ(after[i].line_to, before[i].line_to);
  }
  EXPECT_TRUE((*pg)->Stop());
}

}  // namespace
