// HttpServer against a test-double Backend: every endpoint, every error mapping, static files,
// the WebSocket stream and shutdown with clients attached.
#include "semnav/api/http_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "access.h"
#include "fake_backend.h"
#include "semnav/api/json_codec.h"
#include "semnav/core/semantic_map/label.h"
#include "test_client.h"

namespace semnav::api {
namespace {

using nlohmann::json;
using testing::HttpClient;
using testing::HttpResult;
using testing::WsClient;
using testing::WsMessage;

using testing::FakeBackend;

class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() / ("semnav_api_test_" + std::to_string(rd()));
    std::filesystem::create_directories(dir_ / "www" / "sub");
    Write(dir_ / "www" / "index.html", "<html>viewer</html>");
    Write(dir_ / "www" / "app.js", "console.log(1);");
    Write(dir_ / "www" / "style.css", "body{}");
    Write(dir_ / "www" / "logo.png", std::string("\x89PNG\r\n", 6));
    Write(dir_ / "www" / "sub" / "icon.svg", "<svg/>");
    Write(dir_ / "secret.txt", "top secret");
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  static void Write(const std::filesystem::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  }
  void StartServer(ServerOptions options = {}) {
    options.port = 0;
    if (options.web_root.empty()) options.web_root = (dir_ / "www").string();
    auto server = HttpServer::Start(backend_, options);
    ASSERT_TRUE(server.has_value()) << server.error().message;
    server_ = std::move(*server);
    client_ = std::make_unique<HttpClient>("127.0.0.1", server_->port());
  }
  HttpResult Get(const std::string& target) { return client_->Request("GET", target); }
  HttpResult Post(const std::string& target, const std::string& body) {
    return client_->Request("POST", target, body, {{"Content-Type", "application/json"}});
  }
  // Asserts the standard error shape and returns the code.
  static std::string ErrorCodeOf(const HttpResult& r) {
    json j = json::parse(r.body, nullptr, false);
    if (j.is_discarded() || !j.contains("error") || !j["error"]["code"].is_string() ||
        !j["error"]["message"].is_string()) {
      ADD_FAILURE() << "not an error body: " << r.body;
      return "";
    }
    return j["error"]["code"];
  }

  std::filesystem::path dir_;
  FakeBackend backend_;
  std::unique_ptr<HttpServer> server_;
  std::unique_ptr<HttpClient> client_;
};

TEST_F(HttpServerTest, OptionsValidate) {
  EXPECT_TRUE(ServerOptions{}.Validate().has_value());
  auto bad = [](auto mutate) {
    ServerOptions o;
    mutate(o);
    return o.Validate();
  };
  EXPECT_FALSE(bad([](ServerOptions& o) { o.host = "not a host"; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.body_limit = 0; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.request_timeout = -1; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.stream_rate_hz = std::nan(""); }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.threads = 0; }).has_value());
  auto r = HttpServer::Start(backend_, [] {
    ServerOptions o;
    o.threads = 0;
    return o;
  }());
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST_F(HttpServerTest, PortInUseIsUnavailable) {
  StartServer();
  ServerOptions o;
  o.port = server_->port();
  auto second = HttpServer::Start(backend_, o);
  ASSERT_FALSE(second.has_value());
  EXPECT_EQ(second.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(Get("/api/v1/health").status, 200);  // the first one is unaffected
}

TEST_F(HttpServerTest, Health) {
  StartServer();
  HttpResult r = Get("/api/v1/health");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["content-type"], "application/json");
  json j = json::parse(r.body);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["version"], "test");
  EXPECT_EQ(j["world"], "fake");
  EXPECT_DOUBLE_EQ(j["loop_rate_hz"].get<double>(), 50.0);

  HttpResult head = client_->Request("HEAD", "/api/v1/health");
  ASSERT_TRUE(head.ok) << head.error;
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.body.empty());
  EXPECT_EQ(head.headers["content-length"], std::to_string(r.body.size()));
}

TEST_F(HttpServerTest, StateWithAndWithoutScan) {
  StartServer();
  HttpResult r = Get("/api/v1/state");
  ASSERT_EQ(r.status, 200) << r.body;
  json j = json::parse(r.body);
  EXPECT_EQ(j["tick"], 42);
  EXPECT_DOUBLE_EQ(j["robot"]["pose"]["theta"].get<double>(), 0.25);
  EXPECT_EQ(j["people"][0]["track_id"], 7);
  EXPECT_TRUE(j["sim"].is_null());
  EXPECT_FALSE(j.contains("scan"));

  r = Get("/api/v1/state?scan=1");
  ASSERT_EQ(r.status, 200);
  j = json::parse(r.body);
  ASSERT_TRUE(j["scan"].is_object());
  EXPECT_EQ(j["scan"]["ranges"].size(), 300u);
  EXPECT_TRUE(j["scan"]["ranges"][5].is_null());
  EXPECT_DOUBLE_EQ(j["scan"]["ranges"][0].get<double>(), 2.0);
}

TEST_F(HttpServerTest, Map) {
  StartServer();
  HttpResult r = Get("/api/v1/map");
  ASSERT_EQ(r.status, 200);
  json j = json::parse(r.body);
  EXPECT_EQ(j["width"], 4);
  EXPECT_EQ(j["height"], 3);
  EXPECT_DOUBLE_EQ(j["origin"]["x"].get<double>(), -1.0);
  ASSERT_EQ(j["cells"].size(), 12u);
  EXPECT_EQ(j["cells"][2], 100);
  EXPECT_EQ(j["cells"][3], -1);
  EXPECT_EQ(Get("/api/v1/map").body, r.body);  // cached encoding is identical
}

TEST_F(HttpServerTest, CmdVelIsSubmitted) {
  StartServer();
  HttpResult r = Post("/api/v1/cmd_vel", R"({"linear": 0.4, "angular": -0.2})");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body), json::parse(R"({"ok":true})"));
  auto cmds = backend_.commands();
  ASSERT_EQ(cmds.size(), 1u);
  ASSERT_TRUE(std::holds_alternative<CmdVel>(cmds[0]));
  EXPECT_DOUBLE_EQ(std::get<CmdVel>(cmds[0]).twist.linear, 0.4);
  EXPECT_DOUBLE_EQ(std::get<CmdVel>(cmds[0]).twist.angular, -0.2);
}

TEST_F(HttpServerTest, CmdVelBadBodies) {
  StartServer();
  HttpResult r = Post("/api/v1/cmd_vel", R"({"linear": 0.4,)");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(ErrorCodeOf(r), "invalid_json");
  for (const char* body :
       {R"({"linear": 1e999, "angular": 0})", R"({"linear": "fast", "angular": 0})",
        R"({"linear": 0.1})", R"({"linear": 0, "angular": 0, "lateral": 1})", R"([0.1, 0.2])"}) {
    r = Post("/api/v1/cmd_vel", body);
    EXPECT_EQ(r.status, 400) << body;
    const std::string code = ErrorCodeOf(r);
    EXPECT_TRUE(code == "invalid_argument" || code == "invalid_json") << body << " -> " << code;
  }
  EXPECT_TRUE(backend_.commands().empty());  // nothing reached the robot loop
  EXPECT_EQ(Get("/api/v1/health").status, 200);
}

TEST_F(HttpServerTest, TasksCreateGetListCancel) {
  StartServer();
  HttpResult r = Post("/api/v1/tasks", R"({"type": "follow"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const json created = json::parse(r.body);
  EXPECT_EQ(created["type"], "follow");
  EXPECT_EQ(created["state"], "accepted");
  const auto id = created["id"].get<std::uint64_t>();
  EXPECT_DOUBLE_EQ(created["feedback"]["values"]["distance_m"].get<double>(), 1.25);
  EXPECT_EQ(created["feedback"]["paths"]["planned_trajectory"].size(), 2u);
  EXPECT_EQ(created["feedback"]["strings"]["phase"], "approach");
  ASSERT_EQ(created["feedback"]["scored_poses"].size(), 1u);
  EXPECT_DOUBLE_EQ(created["feedback"]["scored_poses"][0]["score"].get<double>(), 0.75);
  EXPECT_EQ(created["feedback"]["scored_poses"][0]["valid"], true);
  auto cmds = backend_.commands();
  ASSERT_EQ(cmds.size(), 1u);
  ASSERT_TRUE(std::holds_alternative<StartTask>(cmds[0]));
  EXPECT_FALSE(std::get<StartTask>(cmds[0]).request.person_id.has_value());

  r = Get("/api/v1/tasks/" + std::to_string(id));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["id"], id);
  r = Get("/api/v1/tasks");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["tasks"].size(), 1u);

  r = Post("/api/v1/tasks/" + std::to_string(id) + "/cancel", "");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["state"], "canceled");
  r = Post("/api/v1/tasks/" + std::to_string(id) + "/cancel", "");
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(Post("/api/v1/tasks/999/cancel", "").status, 404);
  EXPECT_EQ(Get("/api/v1/tasks/999").status, 404);
  EXPECT_EQ(Get("/api/v1/tasks/abc").status, 404);
  EXPECT_EQ(Get("/api/v1/tasks/1/explode").status, 404);
  EXPECT_EQ(client_->Request("DELETE", "/api/v1/tasks").status, 405);
  EXPECT_EQ(Get("/api/v1/tasks/1/cancel").status, 405);
}

TEST_F(HttpServerTest, LandmarksListFilterAndById) {
  StartServer();
  HttpResult r = Get("/api/v1/landmarks");
  ASSERT_EQ(r.status, 200) << r.body;
  json j = json::parse(r.body);
  EXPECT_EQ(j["version"], 3);
  ASSERT_EQ(j["landmarks"].size(), 2u);
  EXPECT_EQ(j["trajectory"].size(), 2u);
  EXPECT_EQ(j["landmarks"][0]["kind"], "plane");
  EXPECT_EQ(j["landmarks"][0]["hull"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["landmarks"][0]["plane"][3].get<double>(), -0.75);
  EXPECT_EQ(j["landmarks"][1]["line"]["to"][0], 3.0);
  j = json::parse(Get("/api/v1/landmarks?kind=line").body);
  ASSERT_EQ(j["landmarks"].size(), 1u);
  EXPECT_EQ(j["landmarks"][0]["id"], 9);
  j = json::parse(Get("/api/v1/landmarks?label=Table").body);
  ASSERT_EQ(j["landmarks"].size(), 1u);
  EXPECT_EQ(j["landmarks"][0]["label"], "Table");
  EXPECT_EQ(json::parse(Get("/api/v1/landmarks?label=Nope").body)["landmarks"].size(), 0u);
  EXPECT_EQ(Get("/api/v1/landmarks?kind=sofa").status, 400);
  r = Get("/api/v1/landmarks?kind=door_sign");  // a known kind, none mapped here
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["landmarks"].size(), 0u);
  r = Get("/api/v1/landmarks?kind=object");  // likewise (objects are labeled by pointing)
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["landmarks"].size(), 0u);
  r = Get("/api/v1/landmarks/4");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["label"], "Table");
  EXPECT_EQ(Get("/api/v1/landmarks/5").status, 404);
  EXPECT_EQ(Get("/api/v1/landmarks/x").status, 404);
  EXPECT_EQ(Post("/api/v1/landmarks", "{}").status, 405);
}

// The unknown-fields policy applied to query strings; ?scan= and ?label= values are checked.
TEST_F(HttpServerTest, UnknownOrMalformedQueryParametersAre400) {
  StartServer();
  for (const char* target :
       {"/api/v1/health?x=1", "/api/v1/state?scan=1&bogus=2", "/api/v1/state?scan=NaN",
        "/api/v1/state?scan=", "/api/v1/landmarks?kind=plane&sort=id",
        "/api/v1/landmarks?label=%FF", "/api/v1/landmarks?label=%C0%AF",
        "/api/v1/landmarks?label=%ED%A0%80", "/api/v1/tasks?limit=3", "/api/v1/map?format=png"}) {
    HttpResult r = Get(target);
    EXPECT_EQ(r.status, 400) << target << ": " << r.body;
    EXPECT_EQ(ErrorCodeOf(r), "invalid_argument") << target;
  }
  for (const char* target : {"/api/v1/state?scan=0", "/api/v1/state?scan=true", "/api/v1/state?",
                             "/api/v1/landmarks?label=K%C3%BCche&kind=plane", "/index.html?v=3"}) {
    EXPECT_EQ(Get(target).status, 200) << target;
  }
}

TEST_F(HttpServerTest, LandmarkLabelPatchAndDelete) {
  StartServer();
  auto patch = [&](const std::string& target, const std::string& body) {
    return client_->Request("PATCH", target, body, {{"Content-Type", "application/json"}});
  };
  HttpResult r = patch("/api/v1/landmarks/9", R"({"label": "  Hallway "})");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["label"], "Hallway");
  EXPECT_EQ(json::parse(r.body)["id"], 9);
  EXPECT_EQ(json::parse(Get("/api/v1/landmarks/9").body)["label"], "Hallway");
  EXPECT_EQ(json::parse(Get("/api/v1/landmarks?label=Hallway").body)["landmarks"].size(), 1u);

  r = client_->Request("DELETE", "/api/v1/landmarks/9/label");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["label"], "");
  r = patch("/api/v1/landmarks/4", R"({"label": null})");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(Get("/api/v1/landmarks/4").body)["label"], "");

  // Bad requests: 4xx JSON errors, nothing changes.
  ASSERT_EQ(patch("/api/v1/landmarks/4", R"({"label": "Table"})").status, 200);
  for (const char* body : {R"({})", R"({"label": 3})", R"({"label": "   "})",
                           R"({"label": "a", "x": 1})", R"(["Table"])", R"({"label": ")"}) {
    r = patch("/api/v1/landmarks/4", body);
    EXPECT_EQ(r.status, 400) << body;
    EXPECT_TRUE(json::parse(r.body)["error"].contains("message")) << body;
  }
  EXPECT_EQ(json::parse(Get("/api/v1/landmarks/4").body)["label"], "Table");
  EXPECT_EQ(patch("/api/v1/landmarks/5", R"({"label": "Desk"})").status, 404);
  EXPECT_EQ(client_->Request("DELETE", "/api/v1/landmarks/5/label").status, 404);
  EXPECT_EQ(client_->Request("POST", "/api/v1/landmarks/4/label").status, 405);
  EXPECT_EQ(client_->Request("DELETE", "/api/v1/landmarks/4").status, 405);
  EXPECT_EQ(Get("/api/v1/landmarks/4/hull").status, 404);
}

TEST_F(HttpServerTest, SocialCostLayer) {
  StartServer();
  HttpResult r = Get("/api/v1/nav/costs");
  ASSERT_EQ(r.status, 200) << r.body;
  json j = json::parse(r.body);
  EXPECT_EQ(j["width"], 4);
  EXPECT_EQ(j["cells"].size(), 12u);
  EXPECT_EQ(j["cells"][5], 100);
  EXPECT_DOUBLE_EQ(j["max_cost"].get<double>(), 2.5);
  EXPECT_EQ(Post("/api/v1/nav/costs", "{}").status, 405);
}

TEST_F(HttpServerTest, GoToTaskBodies) {
  StartServer();
  for (const char* body :
       {R"({"type": "go_to"})", R"({"type": "go_to", "label": "Table", "landmark_id": 4})",
        R"({"type": "go_to", "label": 7})", R"({"type": "go_to", "landmark_id": -2})",
        R"({"type": "go_to", "pose": {"x": 1}})",
        R"({"type": "go_to", "pose": {"x": 1, "y": 1e300}})",
        R"({"type": "go_to", "pose": {"x": 1, "y": 2, "z": 0}})",
        R"({"type": "go_to", "pose": [1, 2]})",
        R"({"type": "go_to", "person_id": 3, "label": "Table"})",
        R"({"type": "follow", "label": "Table"})"}) {
    HttpResult r = Post("/api/v1/tasks", body);
    EXPECT_EQ(r.status, 400) << body;
    EXPECT_EQ(ErrorCodeOf(r), "invalid_argument") << body;
  }
}

TEST_F(HttpServerTest, TaskBadBodies) {
  StartServer();
  EXPECT_EQ(Post("/api/v1/tasks", R"({"type": )").status, 400);
  for (const char* body :
       {R"({})", R"({"type": 3})", R"({"type": "follow", "person_id": "x"})",
        R"({"type": "follow", "person_id": -1})", R"({"type": "follow", "speed": 2})",
        R"(["follow"])", R"({"type": "follow", "context_aware": "no"})",
        R"({"type": "follow", "context_aware": 1})",
        R"({"type": "go_to", "label": "Table", "context_aware": false})"}) {
    HttpResult r = Post("/api/v1/tasks", body);
    EXPECT_EQ(r.status, 400) << body;
    EXPECT_EQ(ErrorCodeOf(r), "invalid_argument") << body;
  }
  EXPECT_TRUE(backend_.commands().empty());
  // The loop rejects an unknown type.
  HttpResult r = Post("/api/v1/tasks", R"({"type": "dance"})");
  EXPECT_EQ(r.status, 400);
  r = Post("/api/v1/tasks", R"({"type": "follow", "person_id": 7})");
  ASSERT_EQ(r.status, 202);
  auto cmds = backend_.commands();
  EXPECT_EQ(std::get<StartTask>(cmds.back()).request.person_id.value(), 7);
  EXPECT_TRUE(std::get<StartTask>(cmds.back()).request.context_aware);  // default on
  r = Post("/api/v1/tasks", R"({"type": "follow", "context_aware": false})");
  ASSERT_EQ(r.status, 202) << r.body;
  cmds = backend_.commands();
  EXPECT_FALSE(std::get<StartTask>(cmds.back()).request.context_aware);
}

TEST_F(HttpServerTest, EstopBlocksCmdVelUntilReleased) {
  StartServer();
  HttpResult r = client_->Request("POST", "/api/v1/estop");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["engaged"], true);
  r = Post("/api/v1/cmd_vel", R"({"linear": 0.4, "angular": 0})");
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(ErrorCodeOf(r), "failed_precondition");
  r = client_->Request("DELETE", "/api/v1/estop");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["engaged"], false);
  EXPECT_EQ(Post("/api/v1/cmd_vel", R"({"linear": 0.4, "angular": 0})").status, 200);
}

TEST_F(HttpServerTest, BackendErrorCodesMapToHttp) {
  StartServer();
  const std::vector<std::tuple<ErrorCode, int, std::string>> cases = {
      {ErrorCode::kInvalidArgument, 400, "invalid_argument"},
      {ErrorCode::kNotFound, 404, "not_found"},
      {ErrorCode::kFailedPrecondition, 409, "failed_precondition"},
      {ErrorCode::kConflict, 409, "conflict"},
      {ErrorCode::kUnavailable, 503, "unavailable"},
      {ErrorCode::kIo, 500, ErrorCodeName(ErrorCode::kIo)},
      {ErrorCode::kInternal, 500, "internal"}};
  for (const auto& [code, status, name] : cases) {
    backend_.ForceAnswer(Error{code, "forced"});
    HttpResult r = Post("/api/v1/cmd_vel", R"({"linear": 0, "angular": 0})");
    EXPECT_EQ(r.status, status) << name;
    EXPECT_EQ(ErrorCodeOf(r), name);
  }
}

TEST_F(HttpServerTest, StuckRobotLoopGives503) {
  ServerOptions o;
  o.command_timeout = 0.3;
  StartServer(o);
  backend_.SetAnswering(false);
  HttpResult r = Post("/api/v1/cmd_vel", R"({"linear": 0, "angular": 0})");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(ErrorCodeOf(r), "unavailable");
  backend_.SetAnswering(true);
  EXPECT_EQ(Post("/api/v1/cmd_vel", R"({"linear": 0, "angular": 0})").status, 200);
}

TEST_F(HttpServerTest, PendingCommandDoesNotBlockTheIoThread) {
  ServerOptions o;
  o.threads = 1;
  o.command_timeout = 2.0;
  StartServer(o);
  backend_.SetAnswering(false);
  std::atomic<bool> post_done{false};
  int post_status = 0;
  std::thread poster([&] {
    HttpClient c("127.0.0.1", server_->port());
    post_status =
        c.Request("POST", "/api/v1/estop", "", {}, std::chrono::milliseconds(10000)).status;
    post_done = true;
  });
  while (backend_.commands().empty()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  // The only io thread is free to serve others while the command waits for the loop.
  EXPECT_EQ(Get("/api/v1/health").status, 200);
  EXPECT_FALSE(post_done.load());
  poster.join();
  EXPECT_EQ(post_status, 503);
}

TEST_F(HttpServerTest, NotFoundAndMethodNotAllowed) {
  StartServer();
  HttpResult r = Get("/api/v1/nope");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(ErrorCodeOf(r), "not_found");
  r = Get("/nope.html");
  EXPECT_EQ(r.status, 404);
  r = Get("/api/v1/cmd_vel");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(ErrorCodeOf(r), "method_not_allowed");
  EXPECT_EQ(r.headers["allow"], "POST");
  r = client_->Request("PUT", "/api/v1/estop", "{}");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.headers["allow"], "POST, DELETE");
  r = Post("/api/v1/state", "{}");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.headers["allow"], "GET, HEAD");
  r = Get("/api/v1/stream");  // no upgrade
  EXPECT_EQ(r.status, 426);
  EXPECT_EQ(Get("/api/v1/health").status, 200);
}

TEST_F(HttpServerTest, BodyOverLimitIs413AndServerKeepsServing) {
  ServerOptions o;
  o.body_limit = 1024;
  StartServer(o);
  HttpResult r = Post("/api/v1/cmd_vel", std::string(100 * 1024, ' '));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(ErrorCodeOf(r), "payload_too_large");
  EXPECT_EQ(Get("/api/v1/health").status, 200);
  // Just under the limit is fine (and then rejected only for its content).
  r = Post("/api/v1/cmd_vel", R"({"linear": 0, "angular": 0})" + std::string(900, ' '));
  EXPECT_EQ(r.status, 200) << r.body;
}

TEST_F(HttpServerTest, MalformedRequestIs400) {
  StartServer();
  HttpClient raw("127.0.0.1", server_->port());
  HttpResult r = raw.Raw("GARBAGE\r\n\r\n");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(ErrorCodeOf(r), "bad_request");
  r = raw.Raw("GET /api/v1/health HTTP/1.1\r\nHost: x\r\nContent-Length: zz\r\n\r\n");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(Get("/api/v1/health").status, 200);
}

TEST_F(HttpServerTest, KeepAliveReusesOneConnection) {
  StartServer();
  for (int i = 0; i < 5; ++i) {
    HttpResult r = Get("/api/v1/state");
    ASSERT_EQ(r.status, 200);
    EXPECT_TRUE(r.keep_alive);
  }
  EXPECT_EQ(Get("/api/v1/nope").status, 404);  // errors keep the connection too
  EXPECT_EQ(Get("/api/v1/health").status, 200);
  EXPECT_EQ(client_->connections(), 1);
}

TEST_F(HttpServerTest, StaticFiles) {
  StartServer();
  HttpResult r = Get("/");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<html>viewer</html>");
  EXPECT_EQ(r.headers["content-type"], "text/html; charset=utf-8");
  r = Get("/app.js");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["content-type"], "text/javascript; charset=utf-8");
  r = Get("/style.css");
  EXPECT_EQ(r.headers["content-type"], "text/css; charset=utf-8");
  r = Get("/logo.png");
  EXPECT_EQ(r.headers["content-type"], "image/png");
  EXPECT_EQ(r.body.size(), 6u);
  r = Get("/sub/icon.svg");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["content-type"], "image/svg+xml");
  r = Post("/index.html", "x");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(Get("/missing.js").status, 404);
}

TEST_F(HttpServerTest, PathTraversalRefused) {
  StartServer();
  for (const char* target : {"/../secret.txt", "/sub/../../secret.txt", "/%2e%2e/secret.txt",
                             "/..%2fsecret.txt", "/sub/%2E%2E/%2E%2E/secret.txt", "/%00", "/%zz"}) {
    HttpResult r = Get(target);
    ASSERT_TRUE(r.ok) << target << ": " << r.error;
    EXPECT_TRUE(r.status == 400 || r.status == 404) << target << " -> " << r.status;
    EXPECT_EQ(r.body.find("top secret"), std::string::npos) << target;
  }
  EXPECT_EQ(Get("/").status, 200);
}

TEST_F(HttpServerTest, NoWebRootMeansNoStaticFiles) {
  ServerOptions o;
  o.port = 0;
  auto server = HttpServer::Start(backend_, o);
  ASSERT_TRUE(server.has_value());
  HttpClient c("127.0.0.1", (*server)->port());
  EXPECT_EQ(c.Request("GET", "/").status, 404);
  EXPECT_EQ(c.Request("GET", "/api/v1/health").status, 200);
  o.web_root = (dir_ / "does-not-exist").string();
  EXPECT_FALSE(HttpServer::Start(backend_, o).has_value());
}

TEST_F(HttpServerTest, StreamPushesStateAndEvents) {
  StartServer();
  WsClient ws("127.0.0.1", server_->port());
  std::string error;
  ASSERT_TRUE(ws.Connect("/api/v1/stream", &error)) << error;

  // States are pushed at stream_rate_hz (10 Hz) of wall time: this checks the wall-clock push
  // rate, a sixth of it, so a loaded machine's scheduling delays do not fail it.
  int states = 0;
  const auto window_end = std::chrono::steady_clock::now() + std::chrono::milliseconds(3000);
  while (std::chrono::steady_clock::now() < window_end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        window_end - std::chrono::steady_clock::now());
    WsMessage m = ws.Read(std::max(left, std::chrono::milliseconds(1)));
    if (m.kind == WsMessage::kTimeout) break;
    ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
    json j = json::parse(m.text);
    ASSERT_EQ(j["type"], "state");
    EXPECT_EQ(j["tick"], 42);
    ASSERT_TRUE(j["scan"].is_object());
    EXPECT_EQ(j["scan"]["ranges"].size(), 300u);
    ++states;
  }
  EXPECT_GE(states, 5);

  // Messages from the client are ignored; the stream goes on.
  ASSERT_TRUE(ws.Send("hello?"));
  backend_.Emit("estop_engaged", "emergency stop engaged");
  bool got_event = false;
  for (int i = 0; i < 50 && !got_event; ++i) {
    WsMessage m = ws.Read(std::chrono::milliseconds(2000));
    ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
    json j = json::parse(m.text);
    if (j["type"] == "event") {
      EXPECT_EQ(j["seq"], 1);
      EXPECT_EQ(j["event"], "estop_engaged");
      EXPECT_EQ(j["message"], "emergency stop engaged");
      got_event = true;
    }
  }
  EXPECT_TRUE(got_event);

  // A second client only sees events emitted after it connected.
  WsClient late("127.0.0.1", server_->port());
  ASSERT_TRUE(late.Connect("/api/v1/stream", &error)) << error;
  backend_.Emit("estop_released", "released");
  bool late_event = false;
  for (int i = 0; i < 50 && !late_event; ++i) {
    WsMessage m = late.Read(std::chrono::milliseconds(2000));
    ASSERT_EQ(m.kind, WsMessage::kText);
    json j = json::parse(m.text);
    if (j["type"] == "event") {
      EXPECT_EQ(j["seq"], 2);
      late_event = true;
    }
  }
  EXPECT_TRUE(late_event);
}

TEST_F(HttpServerTest, UpgradeOnOtherPathRefused) {
  StartServer();
  WsClient ws("127.0.0.1", server_->port());
  EXPECT_FALSE(ws.Connect("/api/v1/state"));
  EXPECT_EQ(Get("/api/v1/health").status, 200);
}

TEST_F(HttpServerTest, StopClosesConnectedClients) {
  StartServer();
  WsClient ws("127.0.0.1", server_->port());
  ASSERT_TRUE(ws.Connect("/api/v1/stream"));
  ASSERT_EQ(ws.Read(std::chrono::milliseconds(2000)).kind, WsMessage::kText);
  ASSERT_EQ(Get("/api/v1/health").status, 200);  // leaves an idle keep-alive connection

  // Stop from another thread while this one keeps reading (as a browser would).
  std::thread stopper([this] {
    const auto t0 = std::chrono::steady_clock::now();
    server_->Stop();
    std::cout << "Stop() took "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
              << " s\n";
  });
  // Drain what was queued; the stream must end with a close frame, not hang.
  WsMessage m;
  for (int i = 0; i < 50; ++i) {
    m = ws.Read(std::chrono::milliseconds(3000));
    if (m.kind != WsMessage::kText) break;
  }
  stopper.join();
  EXPECT_EQ(m.kind, WsMessage::kClosed) << m.text;
  server_->Stop();                         // idempotent
  EXPECT_FALSE(Get("/api/v1/health").ok);  // nothing listens any more
}

TEST_F(HttpServerTest, StopWithUnresponsiveClientStillEndsTheConnection) {
  StartServer();
  WsClient ws("127.0.0.1", server_->port());
  ASSERT_TRUE(ws.Connect("/api/v1/stream"));
  server_->Stop();  // the client does not read meanwhile: no close handshake possible
  WsMessage m;
  for (int i = 0; i < 50; ++i) {
    m = ws.Read(std::chrono::milliseconds(3000));
    if (m.kind != WsMessage::kText) break;
  }
  EXPECT_NE(m.kind, WsMessage::kTimeout);  // closed or reset, but not left hanging
}

// ---- access control --------------------------------------------------------------------------
constexpr const char* kToken = "0123456789abcdef0123456789abcdef";

TEST_F(HttpServerTest, AccessOptionsValidate) {
  auto bad = [](auto mutate) {
    ServerOptions o;
    mutate(o);
    return o.Validate();
  };
  EXPECT_FALSE(bad([](ServerOptions& o) { o.api_token = "short"; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.api_token = "0123456789 abcdef0"; }).has_value());
  EXPECT_TRUE(bad([](ServerOptions& o) { o.api_token = kToken; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.allowed_origins = {"example.org"}; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.allowed_origins = {"https://a.org/"}; }).has_value());
  EXPECT_TRUE(
      bad([](ServerOptions& o) { o.allowed_origins = {"https://a.org:8443"}; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.max_connections = 0; }).has_value());
  EXPECT_FALSE(bad([](ServerOptions& o) { o.ticket_ttl = 0; }).has_value());
  EXPECT_EQ(GenerateApiToken().size(), 64u);
  EXPECT_NE(GenerateApiToken(), GenerateApiToken());
  EXPECT_TRUE(IsLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_FALSE(IsLoopbackHost("0.0.0.0"));
}

TEST_F(HttpServerTest, TokenIsRequiredForTheApiButNotForHealthOrTheWebClient) {
  ServerOptions o;
  o.api_token = kToken;
  StartServer(o);
  const std::map<std::string, std::string> auth = {
      {"Authorization", std::string("Bearer ") + kToken}};
  HttpResult r = Get("/api/v1/state");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(ErrorCodeOf(r), "unauthorized");
  EXPECT_EQ(r.headers["www-authenticate"], "Bearer realm=\"semnav\"");
  r = Post("/api/v1/estop", "");
  EXPECT_EQ(r.status, 401);
  EXPECT_TRUE(backend_.commands().empty());  // the refused command never reached the robot
  for (const char* wrong : {"Bearer 0123456789abcdef0123456789abcdeF", "Bearer ", "Basic abc",
                            "Bearer 0123456789abcdef0123456789abcdef0", kToken}) {
    EXPECT_EQ(client_->Request("POST", "/api/v1/estop", "", {{"Authorization", wrong}}).status, 401)
        << wrong;
  }
  EXPECT_EQ(client_->Request("GET", "/api/v1/state", "", auth).status, 200);
  EXPECT_EQ(client_->Request("POST", "/api/v1/estop", "", auth).status, 200);
  EXPECT_EQ(backend_.commands().size(), 1u);
  EXPECT_EQ(client_
                ->Request("GET", "/api/v1/state", "",
                          {{"Authorization", std::string("bearer  ") + kToken}})
                .status,
            200);
  EXPECT_EQ(Get("/api/v1/health").status, 200);  // liveness stays open
  EXPECT_EQ(Get("/").status, 200);               // the web client's files hold no data
  EXPECT_EQ(Get("/api/v1/nope").status, 401);    // no endpoint discovery without the token
}

TEST_F(HttpServerTest, OpenReadsLeaveGetOpenButNotCommands) {
  ServerOptions o;
  o.api_token = kToken;
  o.open_reads = true;
  StartServer(o);
  EXPECT_EQ(Get("/api/v1/state").status, 200);
  EXPECT_EQ(Get("/api/v1/landmarks").status, 200);
  EXPECT_EQ(Post("/api/v1/estop", "").status, 401);
  EXPECT_EQ(Post("/api/v1/tasks", R"({"type":"follow"})").status, 401);
}

TEST_F(HttpServerTest, StreamNeedsTokenOrSingleUseTicket) {
  ServerOptions o;
  o.api_token = kToken;
  o.ticket_ttl = 0.5;
  StartServer(o);
  const std::map<std::string, std::string> auth = {
      {"Authorization", std::string("Bearer ") + kToken}};
  const std::map<std::string, std::string> upgrade = {
      {"Connection", "Upgrade"},
      {"Upgrade", "websocket"},
      {"Sec-WebSocket-Version", "13"},
      {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}};
  HttpClient raw("127.0.0.1", server_->port());
  EXPECT_EQ(raw.Request("GET", "/api/v1/stream", "", upgrade).status, 401);
  {
    WsClient ws("127.0.0.1", server_->port());
    EXPECT_FALSE(ws.Connect("/api/v1/stream"));
  }
  {
    WsClient ws("127.0.0.1", server_->port());
    ASSERT_TRUE(ws.Connect("/api/v1/stream", nullptr, auth));
    EXPECT_EQ(ws.Read(std::chrono::milliseconds(2000)).kind, WsMessage::kText);
  }
  EXPECT_EQ(Post("/api/v1/auth/ticket", "").status, 401);  // tickets need the token
  HttpResult r = client_->Request("POST", "/api/v1/auth/ticket", "", auth);
  ASSERT_EQ(r.status, 200) << r.body;
  const std::string ticket = json::parse(r.body)["ticket"];
  EXPECT_EQ(ticket.size(), 32u);
  EXPECT_DOUBLE_EQ(json::parse(r.body)["expires_in"].get<double>(), 0.5);
  {
    WsClient ws("127.0.0.1", server_->port());
    ASSERT_TRUE(ws.Connect("/api/v1/stream?ticket=" + ticket));
    EXPECT_EQ(ws.Read(std::chrono::milliseconds(2000)).kind, WsMessage::kText);
  }
  {
    WsClient ws("127.0.0.1", server_->port());  // single use
    EXPECT_FALSE(ws.Connect("/api/v1/stream?ticket=" + ticket));
  }
  // A ticket is not a token for REST, and it expires.
  r = client_->Request("POST", "/api/v1/auth/ticket", "", auth);
  const std::string late = json::parse(r.body)["ticket"];
  EXPECT_EQ(Get("/api/v1/state?ticket=" + late).status, 401);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  WsClient ws("127.0.0.1", server_->port());
  EXPECT_FALSE(ws.Connect("/api/v1/stream?ticket=" + late));
}

TEST_F(HttpServerTest, ForeignOriginsCannotCommandOrOpenTheStream) {
  ServerOptions o;
  o.allowed_origins = {"https://ops.example.org"};
  StartServer(o);  // no token: the Origin policy applies on loopback too
  const std::string own = "http://127.0.0.1:" + std::to_string(server_->port());
  auto post = [&](const std::string& origin) {
    return client_->Request("POST", "/api/v1/estop", "", {{"Origin", origin}});
  };
  HttpResult r = post("https://evil.example.com");
  EXPECT_EQ(r.status, 403);
  EXPECT_EQ(ErrorCodeOf(r), "forbidden_origin");
  EXPECT_TRUE(backend_.commands().empty());
  EXPECT_EQ(post("null").status, 403);
  EXPECT_EQ(post("http://127.0.0.1:1").status, 403);  // another port is another origin
  EXPECT_EQ(post(own).status, 200);
  EXPECT_EQ(client_->Request("DELETE", "/api/v1/estop", "", {{"Origin", "https://OPS.example.org"}})
                .status,
            200);
  // Reads are not refused (the browser's same-origin policy keeps the answer from the page),
  // and nothing grants other origins access to them.
  r = client_->Request("GET", "/api/v1/state", "", {{"Origin", "https://evil.example.com"}});
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers.count("access-control-allow-origin"), 0u);
  {
    WsClient ws("127.0.0.1", server_->port());
    EXPECT_FALSE(ws.Connect("/api/v1/stream", nullptr, {{"Origin", "https://evil.example.com"}}));
  }
  {
    WsClient ws("127.0.0.1", server_->port());
    ASSERT_TRUE(ws.Connect("/api/v1/stream", nullptr, {{"Origin", own}}));
    EXPECT_EQ(ws.Read(std::chrono::milliseconds(2000)).kind, WsMessage::kText);
  }
  const std::map<std::string, std::string> upgrade = {
      {"Connection", "Upgrade"},
      {"Upgrade", "websocket"},
      {"Sec-WebSocket-Version", "13"},
      {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="},
      {"Origin", "https://evil.example.com"}};
  HttpClient raw("127.0.0.1", server_->port());
  EXPECT_EQ(raw.Request("GET", "/api/v1/stream", "", upgrade).status, 403);
}

TEST_F(HttpServerTest, ConnectionLimitAnswers503AndRecovers) {
  ServerOptions o;
  o.max_connections = 3;
  StartServer(o);
  std::vector<std::unique_ptr<HttpClient>> held;
  for (int i = 0; i < 3; ++i) {
    held.push_back(std::make_unique<HttpClient>("127.0.0.1", server_->port()));
    ASSERT_EQ(held.back()->Request("GET", "/api/v1/health").status, 200);  // kept alive
  }
  // client_ has not connected yet: its connection is the fourth.
  HttpResult r = Get("/api/v1/health");
  EXPECT_EQ(r.status, 503) << r.error;
  EXPECT_EQ(ErrorCodeOf(r), "too_many_connections");
  held.pop_back();  // one closes: a new connection is served again
  bool served = false;
  for (int i = 0; i < 50 && !served; ++i) {
    HttpClient c("127.0.0.1", server_->port());
    served = c.Request("GET", "/api/v1/health").status == 200;
    if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(served);
}

TEST(TicketStoreTest, SingleUseExpiringAndBounded) {
  using internal::TicketStore;
  TicketStore store(std::chrono::seconds(10), /*capacity=*/2);
  const auto t0 = TicketStore::Clock::time_point{} + std::chrono::hours(1);
  const std::string a = store.Issue(t0);
  EXPECT_FALSE(store.Redeem("nope", t0));
  EXPECT_TRUE(store.Redeem(a, t0 + std::chrono::seconds(9)));
  EXPECT_FALSE(store.Redeem(a, t0 + std::chrono::seconds(9)));
  const std::string b = store.Issue(t0);
  EXPECT_FALSE(store.Redeem(b, t0 + std::chrono::seconds(10)));  // expired
  const std::string c = store.Issue(t0), d = store.Issue(t0 + std::chrono::seconds(1)),
                    e = store.Issue(t0 + std::chrono::seconds(2));
  EXPECT_FALSE(store.Redeem(c, t0));  // the oldest was dropped when full
  EXPECT_TRUE(store.Redeem(d, t0 + std::chrono::seconds(2)));
  EXPECT_TRUE(store.Redeem(e, t0 + std::chrono::seconds(2)));
}

TEST(AccessTest, BearerOriginAndConstantTimeCompare) {
  using namespace internal;
  EXPECT_EQ(BearerToken("Bearer abc").value_or(""), "abc");
  EXPECT_EQ(BearerToken("bearer   abc ").value_or(""), "abc");
  EXPECT_FALSE(BearerToken("Bearerabc"));
  EXPECT_FALSE(BearerToken("Bearer a b"));
  EXPECT_FALSE(BearerToken("Basic abc"));
  EXPECT_FALSE(BearerToken(""));
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_FALSE(ConstantTimeEquals("", "a"));
  EXPECT_TRUE(OriginAllowed("http://robot:8080", "robot:8080", {}));
  EXPECT_TRUE(OriginAllowed("https://ROBOT:8080", "robot:8080", {}));
  EXPECT_FALSE(OriginAllowed("http://robot:8081", "robot:8080", {}));
  EXPECT_FALSE(OriginAllowed("http://robot:8080.evil.com", "robot:8080", {}));
  EXPECT_FALSE(OriginAllowed("null", "robot:8080", {}));
  EXPECT_FALSE(OriginAllowed("http://robot:8080", "", {}));
  EXPECT_TRUE(OriginAllowed("https://ops.example.org", "robot", {"https://ops.example.org"}));
}

TEST(AccessTest, LoopbackOrAllowedHost) {
  using internal::LoopbackOrAllowedHost;
  const std::vector<std::string> allowed = {"https://ops.example.org:8443"};
  for (const char* host : {"127.0.0.1", "127.0.0.1:8080", "localhost", "LOCALHOST:1", "[::1]",
                           "[::1]:8080", "ops.example.org", "ops.example.org:443"})
    EXPECT_TRUE(LoopbackOrAllowedHost(host, allowed)) << host;
  for (const char* host : {"", "evil.example", "evil.example:8080", "127.0.0.1.evil.example",
                           "localhost.", "::1", "[::1", "[::1]x", "127.0.0.1:", "127.0.0.1:80a",
                           "127.0.0.1:123456", "127.0.0.2", "example.org"})
    EXPECT_FALSE(LoopbackOrAllowedHost(host, allowed)) << host;
  EXPECT_FALSE(LoopbackOrAllowedHost("ops.example.org", {}));
}

}  // namespace
}  // namespace semnav::api
