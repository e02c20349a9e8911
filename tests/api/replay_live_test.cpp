// semnav-server --robot replay end to end: the outdoor leg_tracker bag (../shared/data/laser,
// skipped when absent) played unpaced through the robot loop, read back through the API.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "server_process.h"
#include "test_client.h"

namespace {

using json = nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::testing::kExitTimeout;
using semnav::testing::ServerProcess;
using Clock = std::chrono::steady_clock;

// How long the unpaced replay may go without progress (health robot.progress) before the test
// calls it hung: its progress is CPU-bound, so no bound on the whole replay fits every machine.
constexpr auto kStallTimeout = std::chrono::minutes(2);

const std::string kOutdoor = "../shared/data/laser/person_following_outdoor_1.bag";

json Get(HttpClient& http, const std::string& target) {
  const auto r = http.Request("GET", target);
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, 200) << target << ": " << r.body;
  return json::parse(r.body, nullptr, false);
}

bool HasNote(const json& robot, const std::string& part) {
  if (!robot.is_object() || !robot.contains("notes")) return false;
  for (const auto& n : robot["notes"])
    if (n.get<std::string>().find(part) != std::string::npos) return true;
  return false;
}

TEST(ReplayLive, OutdoorBagThroughTheServer) {
  if (!std::filesystem::exists(kOutdoor)) GTEST_SKIP() << kOutdoor << " absent";
  ServerProcess server;
  ASSERT_EQ(server.Start("", {"--robot", "replay", "--bag", kOutdoor, "--ros-config",
                              "config/ros_replay_leg_tracker_outdoor.yaml", "--rate", "0"}),
            "");
  EXPECT_NE(server.output().find("replaying " + kOutdoor), std::string::npos) << server.output();
  HttpClient http("127.0.0.1", server.port());

  // Unpaced, the 12 minutes of scans take seconds of CPU; the wait fails only when the replay
  // stops progressing for kStallTimeout of wall time, or the server exits.
  json robot;
  double progress = -1.0;
  auto progressed = Clock::now();
  while (Clock::now() - progressed < kStallTimeout) {
    ASSERT_TRUE(server.Alive()) << "the server exited (" << server.exit_status() << ")";
    const json health = Get(http, "/api/v1/health");
    if (health.is_object()) robot = health["robot"];
    if (HasNote(robot, "bag ended")) break;
    if (robot.is_object() && robot["progress"].is_number() &&
        robot["progress"].get<double>() > progress) {
      progress = robot["progress"].get<double>();
      progressed = Clock::now();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(HasNote(robot, "bag ended"))
      << "the replay made no progress for "
      << std::chrono::duration_cast<std::chrono::seconds>(kStallTimeout).count()
      << " s of wall time (hung): " << robot.dump(1);
  EXPECT_EQ(robot["backend"], "replay");
  EXPECT_EQ(robot["link"], "bag " + kOutdoor);
  EXPECT_EQ(robot["commands_executed"], false);
  EXPECT_EQ(robot["pose_source"], "fixed");
  EXPECT_EQ(robot["progress"], 1.0);
  EXPECT_NEAR(robot["clock_origin"].get<double>(), 1400160093.078495, 1e-5);  // first receipt
  ASSERT_EQ(robot["streams"].size(), 1u);
  EXPECT_EQ(robot["streams"][0]["name"], "front_scan");
  EXPECT_EQ(robot["streams"][0]["received"], 7170);  // every scan of the bag

  const json state = Get(http, "/api/v1/state");
  EXPECT_EQ(state["robot"]["backend"], "replay");
  EXPECT_EQ(state["robot"]["pose_source"], "fixed");
  EXPECT_EQ(state["robot"]["pose"]["x"], 0.0);
  EXPECT_TRUE(state["people"].is_array());
  // No simulator behind a replay.
  EXPECT_EQ(state["simulated"], false);
  EXPECT_EQ(http.Request("POST", "/api/v1/sim/user/walk", R"({"x": 1, "y": 0})",
                         {{"content-type", "application/json"}})
                .status,
            404);
  EXPECT_EQ(server.Terminate(kExitTimeout), 0);
}

TEST(ReplayLive, FlagErrors) {
  auto r = semnav::testing::RunServerToExit({"--robot", "replay"}, std::chrono::seconds(10));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--robot replay needs --bag"), std::string::npos) << r.output;
  r = semnav::testing::RunServerToExit({"--loop"}, std::chrono::seconds(10));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("need --robot replay"), std::string::npos) << r.output;
  r = semnav::testing::RunServerToExit({"--robot", "replay", "--bag", "no/such.bag", "--port", "0"},
                                       std::chrono::seconds(10));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bag no/such.bag does not exist"), std::string::npos) << r.output;
  r = semnav::testing::RunServerToExit(
      {"--robot", "replay", "--bag", "x.bag", "--ros-config", "config/no_such.yaml", "--port", "0"},
      std::chrono::seconds(10));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("cannot load --ros-config"), std::string::npos) << r.output;
}

}  // namespace
