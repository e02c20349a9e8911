// The --db forms of a real semnav-server: a path is an SQLite file, a postgresql:// URL selects
// PostgreSQL, any other SCHEME://... is refused at start (exit 2, like any bad flag) and nothing
// is created for it in the working directory. And a server on a real PostgreSQL server (started
// by the test, storage/testing/pg_test_server.h) stores its map there and starts again on it.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "pg_test_server.h"
#include "semnav/core/mapping/hull.h"
#include "semnav/storage/map_store.h"
#include "semnav/storage/migrations.h"
#include "server_process.h"
#include "test_client.h"

namespace {

namespace fs = std::filesystem;
using semnav::testing::RunServerToExit;
using semnav::testing::ServerProcess;
using semnav::testing::TempDir;

TEST(FleetDbFlagTest, UnknownSchemeIsRefusedAndCreatesNothing) {
  for (const std::string url : {"mysql://host/semnav", "sqlite://robot.db", "http://db/x"}) {
    SCOPED_TRACE(url);
    const std::string scheme = url.substr(0, url.find("://") + 3);
    const auto run =
        RunServerToExit({"--port", "0", "--no-camera", "--db", url}, std::chrono::seconds(30));
    ASSERT_TRUE(run.code.has_value()) << run.output;
    EXPECT_EQ(*run.code, 2) << run.output;
    EXPECT_NE(run.output.find("--db unknown database scheme '" + scheme + "'"), std::string::npos)
        << run.output;
    EXPECT_NE(run.output.find("postgresql://"), std::string::npos) << run.output;  // the forms
    EXPECT_FALSE(fs::exists(url.substr(0, url.find("://") + 1))) << "a folder was created";
  }
}

// The URL is taken for PostgreSQL, not for a path: an unreachable server fails the start with
// the connection error (exit 2), the message shows the URL without its password, and no folder
// "postgresql:" appears.
TEST(FleetDbFlagTest, PostgresUrlSelectsPostgres) {
  const std::string url = "postgresql://robot:s3cret@127.0.0.1:1/fleet";  // nothing on port 1
  const auto run =
      RunServerToExit({"--port", "0", "--no-camera", "--db", url}, std::chrono::seconds(60));
  ASSERT_TRUE(run.code.has_value()) << run.output;
  EXPECT_EQ(*run.code, 2) << run.output;
  EXPECT_NE(run.output.find("cannot open database 'postgresql://robot@127.0.0.1:1/fleet'"),
            std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("cannot connect"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("s3cret"), std::string::npos) << run.output;
  EXPECT_FALSE(fs::exists("postgresql:"));
}

// A path, even one with a colon in a file name, is an SQLite file.
TEST(FleetDbFlagTest, PlainPathStaysSqlite) {
  TempDir dir("fleet_db");
  const std::string db = (dir / "robot:1.db").string();
  ServerProcess server;
  ASSERT_EQ(server.Start(db, {"--no-camera"}), "");
  EXPECT_EQ(server.Terminate(std::chrono::seconds(30)), 0);
  std::ifstream in(db, std::ios::binary);
  char header[16] = {};
  ASSERT_TRUE(in.read(header, sizeof header)) << db << " was not created";
  EXPECT_EQ(std::string(header, 15), "SQLite format 3");
}

// A throw-away PostgreSQL server for each test (storage/testing/pg_test_server.h; the test is
// skipped when PostgreSQL's server programs are absent) with an empty database "building" at
// url_, stopped after the test.
class FleetPostgresLiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto pg = semnav::testing::PgTestServer::Start();
    if (!pg && pg.error().code == semnav::ErrorCode::kNotFound) GTEST_SKIP() << pg.error().message;
    ASSERT_TRUE(pg) << pg.error().message;
    pg_ = std::move(*pg);
    auto url = pg_->CreateDatabase("building");
    ASSERT_TRUE(url) << url.error().message;
    url_ = *url;
  }
  void TearDown() override {
    if (pg_) EXPECT_TRUE(pg_->Stop());
  }
  std::unique_ptr<semnav::testing::PgTestServer> pg_;
  std::string url_;
};

// The server opens PostgreSQL through the same store interface: it migrates the empty database,
// reports the URL without its password in health, stores the world's occupancy map there, and a
// second start on the migrated database works.
TEST_F(FleetPostgresLiveTest, ServerStoresItsMapInPostgresAndStartsAgainOnIt) {
  const std::string port = std::to_string(pg_->port());
  // trust authentication on the test server: the password is never asked for, only hidden.
  const std::string url = "postgresql://postgres:s3cret@127.0.0.1:" + port + "/building";
  const std::string shown = "postgresql://postgres@127.0.0.1:" + port + "/building";
  TempDir dir("fleet_pg");
  for (int start = 0; start < 2; ++start) {
    SCOPED_TRACE("start " + std::to_string(start + 1));
    ServerProcess server;
    ASSERT_EQ(server.Start(url, {"--no-camera", "--db-outbox", (dir / "outbox.db").string()}), "");
    EXPECT_EQ(server.output().find("s3cret"), std::string::npos) << server.output();
    semnav::api::testing::HttpClient http("127.0.0.1", server.port());
    const auto health = http.Request("GET", "/api/v1/health");
    ASSERT_EQ(health.status, 200) << health.body;
    EXPECT_EQ(nlohmann::json::parse(health.body)["database"], shown) << health.body;
    EXPECT_EQ(health.body.find("s3cret"), std::string::npos);
    EXPECT_EQ(server.Terminate(std::chrono::seconds(30)), 0);
  }
  auto store = semnav::storage::OpenMapStore(url);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_EQ((*store)->backend(), semnav::storage::Backend::kPostgres);
  EXPECT_EQ((*store)->schema_version(), semnav::storage::kSchemaVersion);
  auto map = (*store)->LoadOccupancyMap("office");
  ASSERT_TRUE(map) << map.error().message;
  ASSERT_TRUE(map->has_value()) << "the server stored no occupancy map";
  EXPECT_GT((*map)->width, 0);
  EXPECT_TRUE((*store)->Close());
}

// Teaches `label` on landmark `id_a` of the robot `http_a` serves and waits, at most 5 s of B's
// simulated time, until robot B's landmark `id_b` has it; `*seen` is B's last answer.
semnav::testing::SimWait TeachAndAwait(semnav::api::testing::HttpClient& http_a, int id_a,
                                       ServerProcess& b, semnav::api::testing::HttpClient& http_b,
                                       int id_b, const std::string& label, nlohmann::json* seen) {
  const auto taught = http_a.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id_a),
                                     nlohmann::json{{"label", label}}.dump(),
                                     {{"Content-Type", "application/json"}});
  EXPECT_EQ(taught.status, 200) << taught.body;
  const std::string on_b = "/api/v1/landmarks/" + std::to_string(id_b);
  return semnav::testing::WaitSim(b, 5.0, [&] {
    const auto r = http_b.Request("GET", on_b);
    *seen = nlohmann::json::parse(r.body, nullptr, false);
    return r.status == 200 && seen->value("label", "") == label;
  });
}

// A plane of a robot's map (GET /api/v1/landmarks) as a landmark.
semnav::slam::Landmark PlaneOf(const nlohmann::json& l) {
  semnav::slam::Landmark out;
  out.id = l["id"].get<int>();
  for (int k = 0; k < 4; ++k) out.plane[k] = l["plane"][k].get<double>();
  for (const auto& v : l["hull"])
    out.hull.emplace_back(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  return out;
}

// Whether two plane estimates are of one surface: normals within 0.1 rad, offsets within 0.1 m,
// hulls within 0.3 m of each other in the plane.
bool SameSurface(const semnav::slam::Landmark& a, const semnav::slam::Landmark& b) {
  const double cosang = a.plane.head<3>().normalized().dot(b.plane.head<3>().normalized());
  return cosang > std::cos(0.1) && std::abs(a.plane[3] - b.plane[3]) < 0.1 &&
         semnav::mapping::HullsOverlap(a.hull, b.hull, b.plane, 0.3);
}

// Two robots mapping one office at the same time on one PostgreSQL, with different simulator
// seeds, B started while A maps (so B restores whatever A stored by then, and adds the rest
// itself), their SLAMs' ids and the database's all different: every plane on either robot's map is
// stored in a row of that surface, no row stands for two different planes of one robot, the table
// (or, failing one, another surface both mapped) is one row, and a label taught on A's landmark for
// it reaches B's landmark for it, whatever ids the two robots' SLAMs gave it.
TEST_F(FleetPostgresLiveTest, RobotsMappingOneOfficeShareOneRowPerSurface) {
  using nlohmann::json;
  using semnav::slam::Landmark;
  // The database holds another site's map: the ids it hands out for the office are not the
  // ones the robots' SLAMs count from 0.
  {
    auto site = semnav::storage::OpenMapStore(url_);
    ASSERT_TRUE(site) << site.error().message;
    std::vector<Landmark> lab(5);
    for (int k = 0; k < 5; ++k) {
      lab[k].id = 96 + k;
      lab[k].kind = semnav::slam::LandmarkKind::kPoint;
      lab[k].point = Eigen::Vector3d(k, 0, 1);
    }
    ASSERT_TRUE((*site)->SaveLandmarks("lab", lab));
  }
  ServerProcess a, b;
  TempDir dir("fleet_pg");  // one outbox file per server (a second server on one is refused)
  ASSERT_EQ(a.Start(url_, {"--seed", "1", "--db-outbox", (dir / "a.outbox.db").string()}), "");
  {
    // A point far outside the office, stored after A started: B restores it, so B's SLAM counts
    // its new landmarks from 6 while A's counts from 0 (and the database's from 101).
    auto site = semnav::storage::OpenMapStore(url_);
    ASSERT_TRUE(site) << site.error().message;
    Landmark far;
    far.id = 5;
    far.kind = semnav::slam::LandmarkKind::kPoint;
    far.point = Eigen::Vector3d(80, 80, 1);
    ASSERT_TRUE((*site)->SaveLandmarks("office", {far}));
  }
  ASSERT_EQ(b.Start(url_, {"--seed", "7", "--db-outbox", (dir / "b.outbox.db").string()}), "");
  semnav::api::testing::HttpClient http_a("127.0.0.1", a.port());
  semnav::api::testing::HttpClient http_b("127.0.0.1", b.port());
  json map_a, map_b;
  const auto mapped_a = semnav::testing::WaitFirstKeyframe(a, http_a, &map_a, "?kind=plane");
  const auto mapped_b = semnav::testing::WaitFirstKeyframe(b, http_b, &map_b, "?kind=plane");
  ASSERT_TRUE(mapped_a && mapped_b) << mapped_a.failure << " " << mapped_b.failure;
  std::vector<Landmark> planes[2];
  for (const auto& l : map_a["landmarks"]) planes[0].push_back(PlaneOf(l));
  for (const auto& l : map_b["landmarks"]) planes[1].push_back(PlaneOf(l));
  ASSERT_FALSE(planes[0].empty() || planes[1].empty()) << map_a.dump() << map_b.dump();

  auto store = semnav::storage::OpenMapStore(url_);
  ASSERT_TRUE(store) << store.error().message;
  auto loaded = (*store)->LoadLandmarks("office");
  ASSERT_TRUE(loaded) << loaded.error().message;
  std::vector<Landmark> rows;
  for (const auto& l : *loaded)
    if (l.kind == semnav::slam::LandmarkKind::kPlane) rows.push_back(l);
  const auto rows_of = [&](const Landmark& p) {
    std::vector<int> ids;
    for (const auto& r : rows)
      if (SameSurface(p, r)) ids.push_back(r.id);
    return ids;
  };
  for (int robot = 0; robot < 2; ++robot) {
    for (const auto& p : planes[robot])
      EXPECT_FALSE(rows_of(p).empty()) << "plane " << p.id << " of robot "
                                       << "AB"[robot] << " is in no row of its surface";
    for (const auto& r : rows) {
      std::vector<const Landmark*> mine;
      for (const auto& p : planes[robot])
        if (SameSurface(p, r)) mine.push_back(&p);
      for (std::size_t i = 1; i < mine.size(); ++i)
        EXPECT_TRUE(SameSurface(*mine[0], *mine[i]))
            << "row " << r.id << " stands for planes " << mine[0]->id << " and " << mine[i]->id
            << " of robot "
            << "AB"[robot];
    }
  }

  // The surface both robots mapped: the table top if they both have it, else any.
  const Landmark* target_a = nullptr;
  const Landmark* target_b = nullptr;
  for (const auto& p : planes[0]) {
    for (const auto& q : planes[1]) {
      if (!SameSurface(p, q)) continue;
      const bool table = p.plane[2] > 0.95 && -p.plane[3] > 0.4 && -p.plane[3] < 1.2;
      if (target_a == nullptr || table) target_a = &p, target_b = &q;
    }
  }
  ASSERT_NE(target_a, nullptr) << "no surface on both maps: " << map_a.dump() << map_b.dump();
  const auto target_rows = rows_of(*target_a);
  ASSERT_EQ(target_rows.size(), 1u) << "the surface of A's plane " << target_a->id << " (B's "
                                    << target_b->id << ") is stored more than once";
  EXPECT_GT(target_rows[0], 100) << "a row of the office under an id the database did not hand out";
  EXPECT_NE(target_rows[0], target_a->id) << "A's SLAM id is its row's: the mapping is not used";
  EXPECT_NE(target_a->id, target_b->id) << "the two SLAMs gave the surface one id";
  // Whether B started before A stored anything (B associated its landmarks with A's rows) or
  // after (B restored them: its ids are the rows'), for the record.
  RecordProperty("ids", "A " + std::to_string(target_a->id) + ", B " +
                            std::to_string(target_b->id) + ", row " +
                            std::to_string(target_rows[0]) +
                            (b.output().find("restored 1 landmarks") != std::string::npos
                                 ? " (B restored only the far point: B associated)"
                                 : " (B restored A's rows)"));

  json seen;
  const auto arrived = TeachAndAwait(http_a, target_a->id, b, http_b, target_b->id, "Table", &seen);
  EXPECT_TRUE(arrived) << "the label did not reach robot B's landmark: " << arrived.failure << ": "
                       << seen.dump();
  auto row = (*store)->LoadLandmarks("office");
  ASSERT_TRUE(row) << row.error().message;
  for (const auto& l : *row)
    if (l.id == target_rows[0]) EXPECT_EQ(l.label, "Table");
  EXPECT_TRUE((*store)->Close());
  EXPECT_EQ(b.Terminate(std::chrono::seconds(30)), 0);
  EXPECT_EQ(a.Terminate(std::chrono::seconds(30)), 0);
}

// Two robots on one PostgreSQL: robot B starts on the map robot A stored (its landmarks
// restored), a label taught on A reaches B's API through LISTEN/NOTIFY within a bound of
// simulated time, and B's go_to {"label": ...} accepts it.
TEST_F(FleetPostgresLiveTest, LabelTaughtOnOneRobotIsOnTheOthersMapAndGoTo) {
  using nlohmann::json;
  // Starts `robot` on the shared database and waits for its first keyframe; its landmarks.
  TempDir dir("fleet_pg");
  const auto start_mapped = [&](ServerProcess& robot, const std::string& name) {
    json map;
    // One outbox file per server (a second server on one is refused).
    EXPECT_EQ(robot.Start(url_, {"--db-outbox", (dir / (name + ".outbox.db")).string()}), "")
        << name;
    if (!robot.running()) return map;
    semnav::api::testing::HttpClient http("127.0.0.1", robot.port());
    const auto mapped = semnav::testing::WaitFirstKeyframe(robot, http, &map);
    EXPECT_TRUE(mapped) << name << " mapped nothing: " << mapped.failure;
    return map;
  };
  ServerProcess a, b;
  const json map_a = start_mapped(a, "robot A");
  const json map_b = start_mapped(b, "robot B");
  ASSERT_FALSE(::testing::Test::HasFailure());
  semnav::api::testing::HttpClient http_a("127.0.0.1", a.port());
  semnav::api::testing::HttpClient http_b("127.0.0.1", b.port());
  // A plane on both robots' maps (B restored A's landmarks from the shared database).
  std::set<int> on_b;
  for (const auto& l : map_b["landmarks"]) on_b.insert(l["id"].get<int>());
  int id = -1;
  for (const auto& l : map_a["landmarks"])
    if (l["kind"] == "plane" && on_b.count(l["id"].get<int>())) id = l["id"].get<int>();
  ASSERT_GE(id, 0) << "no plane on both maps: A " << map_a.dump() << " B " << map_b.dump();
  json seen;
  const auto arrived = TeachAndAwait(http_a, id, b, http_b, id, "Table", &seen);
  ASSERT_TRUE(arrived) << "the label did not reach robot B: " << arrived.failure << ": "
                       << seen.dump();
  const auto go = http_b.Request("POST", "/api/v1/tasks", R"({"type": "go_to", "label": "Table"})",
                                 {{"Content-Type", "application/json"}});
  EXPECT_EQ(go.status, 202) << go.body;
  const json task = json::parse(go.body, nullptr, false);
  if (task.contains("id"))
    http_b.Request("POST", "/api/v1/tasks/" + std::to_string(task["id"].get<int>()) + "/cancel", "",
                   {{"Content-Type", "application/json"}});
  EXPECT_EQ(b.Terminate(std::chrono::seconds(30)), 0);
  EXPECT_EQ(a.Terminate(std::chrono::seconds(30)), 0);
}

}  // namespace
