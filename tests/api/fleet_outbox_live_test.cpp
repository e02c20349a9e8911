// Robots on a shared PostgreSQL database (a throw-away server the test stops and starts with
// pg_ctl, storage/testing/pg_test_server.h) while the database is away: label writes through the
// API are still acknowledged (queued durably in the server's --db-outbox file), health says so,
// an acknowledged label survives a SIGKILL of the server, and when the database is back the
// queued labels reach it, the robot's own map and, through the change feed that reconnects, the
// other robot's map.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pg_test_server.h"
#include "semnav/storage/map_store.h"
#include "server_process.h"
#include "test_client.h"

namespace {

using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::testing::ServerProcess;
using semnav::testing::TempDir;
using semnav::testing::WaitSim;

const std::map<std::string, std::string> kJson = {{"Content-Type", "application/json"}};

json Get(HttpClient& http, const std::string& target) {
  const auto r = http.Request("GET", target);
  return r.status == 200 ? json::parse(r.body, nullptr, false) : json();
}

// Starts `robot` on `url` with its outbox and waits for its first keyframe; its landmarks.
json StartMapped(ServerProcess& robot, const std::string& url, const std::string& outbox) {
  json map;
  EXPECT_EQ(robot.Start(url, {"--db-outbox", outbox}), "");
  if (!robot.running()) return map;
  HttpClient http("127.0.0.1", robot.port());
  const auto mapped = semnav::testing::WaitFirstKeyframe(robot, http, &map);
  EXPECT_TRUE(mapped) << "mapped nothing: " << mapped.failure;
  return map;
}

// The labels the database holds for world "office", read past any server.
std::map<int, std::string> StoredLabels(const std::string& url) {
  std::map<int, std::string> out;
  auto store = semnav::storage::OpenMapStore(url);
  EXPECT_TRUE(store) << store.error().message;
  if (!store) return out;
  auto all = (*store)->LoadLandmarks("office");
  EXPECT_TRUE(all) << all.error().message;
  if (all)
    for (const auto& l : *all) out[l.id] = l.label;
  return out;
}

// A throw-away PostgreSQL server with database "building" per test (skipped with a message
// when PostgreSQL's server programs are missing), and a folder for the outbox files.
class FleetOutboxLiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto server = semnav::testing::PgTestServer::Start();
    if (!server && server.error().code == semnav::ErrorCode::kNotFound)
      GTEST_SKIP() << server.error().message;
    ASSERT_TRUE(server) << server.error().message;
    pg_ = std::move(*server);
    auto url = pg_->CreateDatabase("building");
    ASSERT_TRUE(url) << url.error().message;
    url_ = *url;
  }
  void TearDown() override {
    if (pg_ != nullptr) EXPECT_TRUE(pg_->Stop());
  }
  std::unique_ptr<semnav::testing::PgTestServer> pg_;
  std::string url_;
  TempDir dir_{"fleet_outbox"};
};

TEST_F(FleetOutboxLiveTest, AcknowledgedLabelsSurviveSigkillWhileTheDatabaseIsAway) {
  const std::string outbox = (dir_ / "robot.outbox.db").string();

  std::map<int, std::string> taught;
  {
    ServerProcess robot;
    const json map = StartMapped(robot, url_, outbox);
    ASSERT_FALSE(::testing::Test::HasFailure());
    HttpClient http("127.0.0.1", robot.port());
    EXPECT_EQ(Get(http, "/api/v1/health")["database_state"]["state"], "connected");
    for (const auto& l : map["landmarks"]) {
      if (taught.size() == 3) break;
      const int id = l["id"].get<int>();
      taught[id] = "Spot " + std::to_string(id);
    }
    ASSERT_FALSE(taught.empty()) << map.dump();

    ASSERT_TRUE(pg_->Pause());
    for (const auto& [id, label] : taught) {
      const auto r = http.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id),
                                  json{{"label", label}}.dump(), kJson);
      ASSERT_EQ(r.status, 200) << r.body;  // acknowledged: queued durably
      EXPECT_EQ(Get(http, "/api/v1/landmarks/" + std::to_string(id)).value("label", ""), label)
          << "not on the robot's own map";
    }
    const json state = Get(http, "/api/v1/health")["database_state"];
    EXPECT_EQ(state["state"], "unavailable") << state.dump();
    EXPECT_TRUE(state["unavailable_since"].is_string()) << state.dump();
    EXPECT_GE(state["queued_writes"].get<int>(), static_cast<int>(taught.size())) << state.dump();
    EXPECT_NE(state["last_error"].get<std::string>(), "") << state.dump();
    robot.Kill();  // SIGKILL: nothing of the server's shutdown runs
  }

  ASSERT_TRUE(pg_->Resume());
  for (const auto& [id, label] : taught) EXPECT_NE(StoredLabels(url_)[id], label);
  // The server starting again replays its outbox before it loads the map.
  ServerProcess robot;
  StartMapped(robot, url_, outbox);
  ASSERT_FALSE(::testing::Test::HasFailure());
  HttpClient http("127.0.0.1", robot.port());
  const auto stored = StoredLabels(url_);
  for (const auto& [id, label] : taught) {
    EXPECT_EQ(stored.count(id) ? stored.at(id) : "(missing)", label) << "landmark " << id;
    EXPECT_EQ(Get(http, "/api/v1/landmarks/" + std::to_string(id)).value("label", ""), label)
        << "landmark " << id << " on the restarted server's map";
  }
  const json state = Get(http, "/api/v1/health")["database_state"];
  EXPECT_EQ(state["state"], "connected") << state.dump();
  EXPECT_EQ(state["queued_writes"], 0) << state.dump();
  EXPECT_EQ(state["dropped_writes"], 0) << state.dump();
  EXPECT_EQ(robot.Terminate(std::chrono::seconds(30)), 0);
}

// The database restarts while two robots run: a label taught on A meanwhile is acknowledged,
// reaches the database when it is back, and B's map (its change feed reconnects and reloads); a
// label taught on B afterwards reaches A (A's feed reconnected too).
TEST_F(FleetOutboxLiveTest, LabelsTaughtWhileTheDatabaseRestartsReachTheOtherRobot) {
  ServerProcess a, b;
  const json map_a = StartMapped(a, url_, (dir_ / "a.outbox.db").string());
  const json map_b = StartMapped(b, url_, (dir_ / "b.outbox.db").string());
  ASSERT_FALSE(::testing::Test::HasFailure());
  HttpClient http_a("127.0.0.1", a.port());
  HttpClient http_b("127.0.0.1", b.port());
  // Two landmarks on both maps (B restored A's landmarks from the shared database).
  std::vector<int> common;
  for (const auto& la : map_a["landmarks"])
    for (const auto& lb : map_b["landmarks"])
      if (la["id"] == lb["id"] && common.size() < 2) common.push_back(la["id"].get<int>());
  ASSERT_EQ(common.size(), 2u) << "A " << map_a.dump() << " B " << map_b.dump();
  const std::string first = "/api/v1/landmarks/" + std::to_string(common[0]);
  const std::string second = "/api/v1/landmarks/" + std::to_string(common[1]);

  ASSERT_TRUE(pg_->Pause());
  const auto taught = http_a.Request("PATCH", first, R"({"label": "Table"})", kJson);
  ASSERT_EQ(taught.status, 200) << taught.body;
  EXPECT_EQ(Get(http_a, "/api/v1/health")["database_state"]["state"], "unavailable");
  ASSERT_TRUE(pg_->Resume());

  json seen;
  const auto arrived = WaitSim(b, 30.0, [&] {
    seen = Get(http_b, first);
    return seen.value("label", "") == "Table";
  });
  EXPECT_TRUE(arrived) << "the label did not reach robot B: " << arrived.failure << ": "
                       << seen.dump();
  const auto drained = WaitSim(a, 30.0, [&] {
    seen = Get(http_a, "/api/v1/health")["database_state"];
    return seen.value("state", "") == "connected" && seen.value("queued_writes", -1) == 0;
  });
  EXPECT_TRUE(drained) << "A's outbox did not drain: " << drained.failure << ": " << seen.dump();
  EXPECT_EQ(StoredLabels(url_)[common[0]], "Table");

  const auto back = http_b.Request("PATCH", second, R"({"label": "Door"})", kJson);
  ASSERT_EQ(back.status, 200) << back.body;
  const auto reached = WaitSim(a, 30.0, [&] {
    seen = Get(http_a, second);
    return seen.value("label", "") == "Door";
  });
  EXPECT_TRUE(reached) << "B's label did not reach robot A: " << reached.failure << ": "
                       << seen.dump();
  EXPECT_EQ(b.Terminate(std::chrono::seconds(30)), 0);
  EXPECT_EQ(a.Terminate(std::chrono::seconds(30)), 0);
}

}  // namespace
