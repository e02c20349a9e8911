#include "semnav/api/json_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace semnav::api {
namespace {

// Labels are normalized to NFC in every request that carries one, so that "é" typed
// as e + U+0301 and as U+00E9 is one label.
TEST(JsonCodec, LabelsAreNormalizedToNfc) {
  const std::string decomposed = "Cafe\u0301";  // e + COMBINING ACUTE ACCENT
  const std::string composed = "Caf\u00e9";
  auto patch = LabelFromJson(nlohmann::json{{"label", decomposed}});
  ASSERT_TRUE(patch && *patch) << (patch ? "" : patch.error().message);
  EXPECT_EQ(**patch, composed);
  auto start = LabelingRequestFromJson(nlohmann::json{{"label", decomposed}});
  ASSERT_TRUE(start) << start.error().message;
  EXPECT_EQ(start->label, composed);
  auto go = TaskRequestFromJson(nlohmann::json{{"type", "go_to"}, {"label", decomposed}});
  ASSERT_TRUE(go) << go.error().message;
  EXPECT_EQ(go->label, std::optional<std::string>(composed));
  // Hangul jamo compose; an NFC label is unchanged.
  EXPECT_EQ(**LabelFromJson(nlohmann::json{{"label", "\u1112\u1161\u11ab"}}), "\ud55c");
  EXPECT_EQ(**LabelFromJson(nlohmann::json{{"label", composed}}), composed);
}

TEST(JsonCodec, ParseCmdVelAcceptsFiniteNumbers) {
  auto cmd = ParseCmdVel(R"({"linear": 0.5, "angular": -1})");
  ASSERT_TRUE(cmd.has_value()) << cmd.error().message;
  EXPECT_DOUBLE_EQ(cmd->twist.linear, 0.5);
  EXPECT_DOUBLE_EQ(cmd->twist.angular, -1.0);
}

TEST(JsonCodec, ParseCmdVelRejectsBadInput) {
  for (const char* body :
       {"", "{", "[]", "null", "3", R"({"linear": 0.5})", R"({"angular": 0.5})",
        R"({"linear": "1", "angular": 0})", R"({"linear": true, "angular": 0})",
        R"({"linear": null, "angular": 0})", R"({"linear": 1e999, "angular": 0})",
        R"({"linear": 0, "angular": 0, "extra": 1})", R"({"linear": [1], "angular": 0})",
        R"({"linear": NaN, "angular": 0})", R"({"linear": 1e308, "angular": 0})",
        R"({"linear": 0, "angular": -1e308})", R"({"linear": 100.5, "angular": 0})"}) {
    auto cmd = ParseCmdVel(body);
    ASSERT_FALSE(cmd.has_value()) << body;
    EXPECT_EQ(cmd.error().code, ErrorCode::kInvalidArgument) << body;
  }
}

TEST(JsonCodec, CmdVelUpToTheRangeLimitIsAccepted) {
  auto cmd = ParseCmdVel(R"({"linear": 100, "angular": -100})");
  ASSERT_TRUE(cmd.has_value()) << cmd.error().message;
  EXPECT_EQ(cmd->twist.linear, kMaxCmdVel);
  EXPECT_EQ(cmd->twist.angular, -kMaxCmdVel);
}

TEST(JsonCodec, ScanRangesRoundedToMillimetresAndNullWithoutReturn) {
  LaserScan scan;
  scan.stamp = 1.5;
  scan.angle_min = -1.0;
  scan.angle_increment = 0.5;
  scan.range_max = 20.0;
  scan.ranges = {1.23456f, std::numeric_limits<float>::infinity(),
                 std::numeric_limits<float>::quiet_NaN(), 0.0004f};
  const nlohmann::json j = ToJson(scan);
  ASSERT_EQ(j["ranges"].size(), 4u);
  EXPECT_DOUBLE_EQ(j["ranges"][0].get<double>(), 1.235);
  EXPECT_TRUE(j["ranges"][1].is_null());
  EXPECT_TRUE(j["ranges"][2].is_null());
  EXPECT_DOUBLE_EQ(j["ranges"][3].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["angle_increment"].get<double>(), 0.5);
  EXPECT_TRUE(j["mount"].contains("theta"));
}

TEST(JsonCodec, StateShape) {
  StateSnapshot s;
  s.tick = 7;
  s.sim_time = 0.7;
  s.robot_pose = {1.0, 2.0, 0.5};
  s.robot_velocity = {0.2, -0.1};
  s.command = {0.3, 0.0};
  s.estop_engaged = true;
  s.people.push_back({3, 4.0, 5.0, 0.1, 0.2});
  nlohmann::json j = ToJson(s, false);
  EXPECT_EQ(j["tick"], 7);
  EXPECT_DOUBLE_EQ(j["robot"]["pose"]["y"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["robot"]["velocity"]["angular"].get<double>(), -0.1);
  EXPECT_DOUBLE_EQ(j["command"]["linear"].get<double>(), 0.3);
  EXPECT_EQ(j["estop"]["engaged"], true);
  EXPECT_EQ(j["teleop_active"], false);
  EXPECT_EQ(j["people"][0]["track_id"], 3);
  EXPECT_TRUE(j["sim"].is_null());
  EXPECT_TRUE(j["camera"].is_null());
  EXPECT_FALSE(j.contains("scan"));
  EXPECT_EQ(j["robot"]["backend"], "sim");
  EXPECT_EQ(j["robot"]["commands_executed"], true);

  // A real robot: no sim block at all, and the robot block says what the backend does.
  StateSnapshot real = s;
  real.simulated = false;
  real.robot = {"replay", false, "fixed"};
  const nlohmann::json r = ToJson(real, false);
  EXPECT_FALSE(r.contains("sim"));
  EXPECT_EQ(r["simulated"], false);
  EXPECT_EQ(r["robot"]["backend"], "replay");
  EXPECT_EQ(r["robot"]["commands_executed"], false);
  EXPECT_EQ(r["robot"]["pose_source"], "fixed");

  s.camera = CameraView{0.05, -0.02, 1.3, 0.4, 1.0, 0.5, 6.0};
  j = ToJson(s, false);
  EXPECT_DOUBLE_EQ(j["camera"]["yaw"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["camera"]["hfov"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["camera"]["y"].get<double>(), -0.02);
  EXPECT_DOUBLE_EQ(j["camera"]["range_max"].get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(j["camera"]["pan"].get<double>(), 0.0);
  EXPECT_TRUE(j["camera"]["aim_track"].is_null());
  s.camera->pan = 0.4;
  s.camera->aim_track = 5;
  j = ToJson(s, false);
  EXPECT_DOUBLE_EQ(j["camera"]["pan"].get<double>(), 0.4);
  EXPECT_EQ(j["camera"]["aim_track"], 5);

  auto truth = std::make_shared<SimTruth>();
  truth->robot_pose = {1.1, 2.1, 0.4};
  truth->people.push_back({0, "alice", true, 1.0, 1.0, 0.0, 0.0, 0.0});
  s.sim = truth;
  s.robot_pose.x = std::numeric_limits<double>::quiet_NaN();
  j = ToJson(s, true);
  EXPECT_TRUE(j["scan"].is_null());
  EXPECT_TRUE(j["robot"]["pose"]["x"].is_null());
  EXPECT_EQ(j["sim"]["people"][0]["name"], "alice");
  EXPECT_EQ(j["sim"]["people"][0]["is_user"], true);
  EXPECT_DOUBLE_EQ(j["sim"]["robot_pose"]["x"].get<double>(), 1.1);
}

TEST(JsonCodec, GridEventHealthError) {
  OccupancyGrid g;
  g.resolution = 0.1;
  g.origin = {-1.0, -2.0};
  g.width = 2;
  g.height = 1;
  g.cells = {0, 100};
  nlohmann::json j = ToJson(g);
  EXPECT_EQ(j["cells"], nlohmann::json::parse("[0,100]"));
  EXPECT_DOUBLE_EQ(j["origin"]["y"].get<double>(), -2.0);

  j = ToJson(Event{5, 1.0, "estop_engaged", "stop", std::nullopt});
  EXPECT_EQ(j["type"], "event");
  EXPECT_EQ(j["seq"], 5);
  EXPECT_EQ(j["event"], "estop_engaged");
  // A task notice (context-aware following phase change).
  tasks::TaskEvent te;
  te.id = 3;
  te.type = "follow";
  te.state = tasks::TaskState::kExecuting;
  te.notice =
      tasks::TaskNotice{"phase",
                        "labeling_stop: signal -> approach",
                        {{"behavior", "labeling_stop"}, {"from", "signal"}, {"to", "approach"}}};
  Event pe{6, 2.0, "task_phase", "phase", te};
  j = ToJson(pe);
  EXPECT_EQ(j["event"], "task_phase");
  EXPECT_EQ(j["task"]["notice"]["kind"], "phase");
  EXPECT_EQ(j["task"]["notice"]["fields"]["to"], "approach");
  EXPECT_FALSE(
      ToJson(Event{7, 1.0, "task_update", "x", tasks::TaskEvent{}})["task"].contains("notice"));

  HealthInfo h;
  h.version = "0.1.0";
  h.robot.view = {"replay", false, "fixed"};
  h.robot.link = "bag x.bag";
  h.robot.streams.push_back({"front_scan", "/scan", 12, 10.0, 0.05});
  h.robot.streams.push_back({"odometry", "/odom", 0, 0.0, -1.0});
  h.robot.progress = 0.25;
  j = ToJson(h);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["version"], "0.1.0");
  EXPECT_EQ(j["robot"]["backend"], "replay");
  EXPECT_EQ(j["robot"]["commands_executed"], false);
  EXPECT_EQ(j["robot"]["streams"][0]["received"], 12);
  EXPECT_DOUBLE_EQ(j["robot"]["streams"][0]["rate_hz"].get<double>(), 10.0);
  EXPECT_TRUE(j["robot"]["streams"][1]["age_s"].is_null());  // never received
  EXPECT_DOUBLE_EQ(j["robot"]["progress"].get<double>(), 0.25);
  EXPECT_TRUE(j["robot"]["clock_origin"].is_null());
  EXPECT_EQ(j["database_state"]["state"], "connected");
  EXPECT_TRUE(j["database_state"]["unavailable_since"].is_null());
  EXPECT_EQ(j["database_state"]["queued_writes"], 0);
  h.database_state = {"unavailable", "2026-12-25T10:00:00Z", 3, 1, "cannot connect"};
  j = ToJson(h)["database_state"];
  EXPECT_EQ(j["state"], "unavailable");
  EXPECT_EQ(j["unavailable_since"], "2026-12-25T10:00:00Z");
  EXPECT_EQ(j["queued_writes"], 3);
  EXPECT_EQ(j["dropped_writes"], 1);
  EXPECT_EQ(j["last_error"], "cannot connect");
  j = ToJson(HealthInfo{});
  EXPECT_EQ(j["map_agreement"]["state"], "off");  // no --map
  h.map_agreement = {"disagreeing", 0.41, "41% of 900", true, 12};
  j = ToJson(h)["map_agreement"];
  EXPECT_EQ(j["state"], "disagreeing");
  EXPECT_DOUBLE_EQ(j["fraction"].get<double>(), 0.41);
  EXPECT_EQ(j["reason"], "41% of 900");
  EXPECT_EQ(j["writes_held"], true);
  EXPECT_EQ(j["landmarks_held"], 12);

  j = ErrorJson("not_found", "x");
  EXPECT_EQ(j["error"]["code"], "not_found");
  // Invalid UTF-8 must not throw when serialized.
  EXPECT_NO_THROW(Dump(ErrorJson("bad", "\xff\xfe")));
}

TEST(JsonCodec, ConfirmTakesExactlyOneOfLandmarkIdAndCandidateId) {
  auto by_landmark = ConfirmLabelingFromJson(4, nlohmann::json::parse(R"({"landmark_id": 7})"));
  ASSERT_TRUE(by_landmark.has_value()) << by_landmark.error().message;
  EXPECT_EQ(by_landmark->id, 4u);
  EXPECT_EQ(by_landmark->candidate_id, 7);
  EXPECT_TRUE(by_landmark->by_landmark_id);
  auto by_candidate = ConfirmLabelingFromJson(4, nlohmann::json::parse(R"({"candidate_id": 1})"));
  ASSERT_TRUE(by_candidate.has_value()) << by_candidate.error().message;
  EXPECT_EQ(by_candidate->candidate_id, 1);
  EXPECT_FALSE(by_candidate->by_landmark_id);
  for (const char* body :
       {"{}", R"({"landmark_id": 1, "candidate_id": 1})", R"({"candidate_id": -1})",
        R"({"candidate_id": "1"})", R"({"cluster": 1})", "[]"}) {
    auto r = ConfirmLabelingFromJson(4, nlohmann::json::parse(body));
    ASSERT_FALSE(r.has_value()) << body;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << body;
  }
}

TEST(JsonCodec, InitialPoseNeedsFiniteXYAndTheta) {
  auto pose = SetInitialPoseFromJson(nlohmann::json::parse(R"({"x": 1.5, "y": -2, "theta": 7})"));
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  EXPECT_EQ(pose->pose.x, 1.5);
  EXPECT_EQ(pose->pose.y, -2.0);
  EXPECT_NEAR(pose->pose.theta, 7.0 - 2 * M_PI, 1e-12);  // wrapped
  for (const char* body :
       {"{}", R"({"x": 1, "y": 2})", R"({"x": 1, "theta": 0})", R"({"x": "1", "y": 2, "theta": 0})",
        R"({"x": 1e7, "y": 2, "theta": 0})", R"({"x": 1, "y": 2, "theta": 1e4})",
        R"({"x": 1, "y": 2, "theta": 0, "z": 0})", R"({"pose": {"x": 1}})", "[1, 2, 0]"}) {
    auto r = SetInitialPoseFromJson(nlohmann::json::parse(body));
    ASSERT_FALSE(r.has_value()) << body;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << body;
  }
}

TEST(JsonCodec, HoldDoorNeedsADoorAndTakesFiniteTimesAndPoint) {
  auto full = SimUserHoldDoorFromJson(nlohmann::json::parse(
      R"({"door": "door_211", "duration": 16, "point": [8.3, -2.6, 0], "point_duration": 3})"));
  ASSERT_TRUE(full.has_value()) << full.error().message;
  EXPECT_EQ(full->door, "door_211");
  EXPECT_EQ(full->duration, 16.0);
  ASSERT_TRUE(full->point.has_value());
  EXPECT_EQ(full->point->y(), -2.6);
  EXPECT_EQ(full->point_duration, 3.0);
  auto bare = SimUserHoldDoorFromJson(nlohmann::json::parse(R"({"door": "d"})"));
  ASSERT_TRUE(bare.has_value());
  EXPECT_EQ(bare->duration, 10.0);
  EXPECT_FALSE(bare->point.has_value());
  for (const char* body :
       {"{}", R"({"door": ""})", R"({"door": 211})", R"({"door": "d", "duration": 0})",
        R"({"door": "d", "duration": 121})", R"({"door": "d", "duration": "5"})",
        R"({"door": "d", "point": [1, 2]})", R"({"door": "d", "point": [1, 2, 1e7]})",
        R"({"door": "d", "point_duration": -1})", R"({"door": "d", "hold": true})", "[]"}) {
    auto r = SimUserHoldDoorFromJson(nlohmann::json::parse(body));
    ASSERT_FALSE(r.has_value()) << body;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << body;
  }
  EXPECT_FALSE(SimUserHoldDoorFromJson({{"door", std::string(65, 'd')}}).has_value());
}

TEST(JsonCodec, ObjectLandmarkShowsItsCentroidAndModelSummary) {
  slam::Landmark l;
  l.id = 1000000;
  l.kind = slam::LandmarkKind::kObject;
  l.point = {14.3, 4.83, 0.81};
  l.label = "Can";
  auto m = std::make_shared<semantic_map::ObjectModel>();
  m->image_width = 640;
  m->image_height = 480;
  m->roi = {1, 2, 30, 40};
  m->keypoints.resize(3);
  m->descriptor_rows = 3;
  m->descriptor_cols = 32;
  m->descriptors.assign(96, 0);
  m->min = {14.27, 4.8, 0.76};
  m->max = {14.33, 4.86, 0.87};
  l.object = m;
  const nlohmann::json j = ToJson(l);
  EXPECT_EQ(j["kind"], "object");
  EXPECT_EQ(j["label"], "Can");
  EXPECT_DOUBLE_EQ(j["point"][2].get<double>(), 0.81);
  EXPECT_EQ(j["object"]["keypoints"], 3);
  EXPECT_EQ(j["object"]["descriptor_bytes"], 32);
  EXPECT_EQ(j["object"]["descriptor_type"], "orb");
  EXPECT_EQ(j["object"]["image_size"], nlohmann::json::array({640, 480}));
  EXPECT_EQ(j["object"]["roi"], nlohmann::json::array({1, 2, 30, 40}));
  EXPECT_DOUBLE_EQ(j["object"]["box"]["max"][2].get<double>(), 0.87);
  EXPECT_FALSE(j.contains("hull"));
}

TEST(JsonCodec, ObjectCandidatesHaveACandidateIdAndABoxButNoLandmarkId) {
  labeling::LabelingRecord r;
  r.kind = "object";
  labeling::LabelCandidate c;
  c.candidate_id = 1;
  c.has_box = true;
  c.position = {1, 2, 3};
  c.min = {0.9, 1.9, 2.9};
  c.max = {1.1, 2.1, 3.1};
  r.candidates.push_back(c);
  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j["candidates"][0]["candidate_id"], 1);
  EXPECT_TRUE(j["candidates"][0]["landmark_id"].is_null());
  EXPECT_EQ(j["candidates"][0]["position"], nlohmann::json::array({1.0, 2.0, 3.0}));
  EXPECT_DOUBLE_EQ(j["candidates"][0]["box"]["min"][0].get<double>(), 0.9);
}

}  // namespace
}  // namespace semnav::api
