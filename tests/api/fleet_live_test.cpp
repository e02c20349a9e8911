// The --db forms of a real semnav-server: a path is an SQLite file, a postgresql:// URL selects
// PostgreSQL, any other SCHEME://... is refused at start (exit 2, like any bad flag) and nothing
// is created for it in the working directory. And a server on a real PostgreSQL server (started
// by the test, storage/testing/pg_test_server.h) stores its map there and starts again on it.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "pg_test_server.h"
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

// The server opens PostgreSQL through the same store interface: it migrates the empty database,
// reports the URL without its password in health, stores the world's occupancy map there, and a
// second start on the migrated database works.
TEST(FleetPostgresLiveTest, ServerStoresItsMapInPostgresAndStartsAgainOnIt) {
  auto pg = semnav::testing::PgTestServer::Start();
  if (!pg && pg.error().code == semnav::ErrorCode::kNotFound) GTEST_SKIP() << pg.error().message;
  ASSERT_TRUE(pg) << pg.error().message;
  ASSERT_TRUE((*pg)->CreateDatabase("fleet"));
  const std::string port = std::to_string((*pg)->port());
  // trust authentication on the test server: the password is never asked for, only hidden.
  const std::string url = "postgresql://postgres:s3cret@127.0.0.1:" + port + "/fleet";
  const std::string shown = "postgresql://postgres@127.0.0.1:" + port + "/fleet";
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
  EXPECT_TRUE((*pg)->Stop());
}

// Two robots on one PostgreSQL: robot B starts on the map robot A stored (its landmarks
// restored), a label taught on A reaches B's API through LISTEN/NOTIFY within a bound of
// simulated time, and B's go_to {"label": ...} accepts it.
TEST(FleetPostgresLiveTest, LabelTaughtOnOneRobotIsOnTheOthersMapAndGoTo) {
  auto pg = semnav::testing::PgTestServer::Start();
  if (!pg && pg.error().code == semnav::ErrorCode::kNotFound) GTEST_SKIP() << pg.error().message;
  ASSERT_TRUE(pg) << pg.error().message;
  auto url = (*pg)->CreateDatabase("building");
  ASSERT_TRUE(url) << url.error().message;
  using nlohmann::json;
  // Starts `robot` on the shared database and waits for its first keyframe; its landmarks.
  TempDir dir("fleet_pg");
  const auto start_mapped = [&](ServerProcess& robot, const std::string& name) {
    json map;
    // One outbox file per server (a second server on one is refused).
    EXPECT_EQ(robot.Start(*url, {"--db-outbox", (dir / (name + ".outbox.db")).string()}), "")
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
  const std::string target = "/api/v1/landmarks/" + std::to_string(id);
  const auto taught = http_a.Request("PATCH", target, R"({"label": "Table"})",
                                     {{"Content-Type", "application/json"}});
  ASSERT_EQ(taught.status, 200) << taught.body;
  json seen;
  const auto arrived = semnav::testing::WaitSim(b, 5.0, [&] {
    const auto r = http_b.Request("GET", target);
    seen = json::parse(r.body, nullptr, false);
    return r.status == 200 && seen.value("label", "") == "Table";
  });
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
  EXPECT_TRUE((*pg)->Stop());
}

}  // namespace
