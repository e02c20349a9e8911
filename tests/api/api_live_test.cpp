// The REST/WebSocket API against the real semnav-server process (built-in office simulation):
// start it on a free port, exercise every endpoint, and check it exits cleanly on SIGTERM.
//
// Contract mode (CTest api_contract_prism): with SEMNAV_PRISM (the prism-cli binary) and
// SEMNAV_OPENAPI (openapi.yaml) set, the suite starts one `prism proxy --errors` in front of a
// fixed server port, and every HTTP request of the tests goes through it, so Prism checks each
// request and response against openapi.yaml (a response violation turns into a Prism 500). After
// each test, Prism's log must hold no error besides the refusals the test asked for: requests
// outside the contract (malformed bodies, unknown paths) go to the server directly and, once more,
// through Prism, which must refuse them itself (the spec is as strict as the server). WebSocket
// frames bypass Prism (it proxies no upgrades).
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "server_process.h"
#include "test_client.h"

namespace {

using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::api::testing::HttpResult;
using semnav::api::testing::WsClient;
using semnav::api::testing::WsMessage;
using semnav::testing::kExitTimeout;
using semnav::testing::ServerProcess;
using semnav::testing::SimWait;
using Clock = std::chrono::steady_clock;

constexpr auto kStartupTimeout = std::chrono::seconds(60);  // a loaded 2-core build machine

// A free TCP port on 127.0.0.1 now (bound to 0, read, closed); 0 on failure.
std::uint16_t FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  std::uint16_t port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  close(fd);
  return port;
}

// A port below the kernel's ephemeral range (which port-0 binds and outgoing connections draw
// from), free now: the servers of the suite take turns on it, so no other socket may take it
// between two tests. 0 if none is found.
std::uint16_t FreeFixedPort() {
  int low = 32768, high = 60999;
  if (FILE* f = std::fopen("/proc/sys/net/ipv4/ip_local_port_range", "r")) {
    if (std::fscanf(f, "%d %d", &low, &high) != 2) low = 32768;
    std::fclose(f);
  }
  if (low <= 10000) return FreePort();
  std::srand(static_cast<unsigned>(getpid()));
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int port = 10000 + std::rand() % (low - 10000);
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return 0;
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    close(fd);
    if (ok) return static_cast<std::uint16_t>(port);
  }
  return 0;
}

// `prism proxy --errors` in front of 127.0.0.1:<server_port>, with its log captured line by line.
class PrismProxy {
 public:
  ~PrismProxy() { Stop(); }

  // Starts Prism and waits for "Prism is listening"; returns an error text or "".
  std::string Start(const std::string& prism, const std::string& spec) {
    server_port_ = FreeFixedPort();
    port_ = FreePort();
    while (port_ == server_port_ && port_ != 0) port_ = FreePort();
    if (server_port_ == 0 || port_ == 0) return "no free port";
    int fds[2];
    if (pipe(fds) != 0) return "pipe failed";
    const std::string upstream = "http://127.0.0.1:" + std::to_string(server_port_);
    const std::string port = std::to_string(port_);
    pid_ = fork();
    if (pid_ < 0) return "fork failed";
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      dup2(fds[1], STDERR_FILENO);
      close(fds[0]);
      close(fds[1]);
      execl(prism.c_str(), prism.c_str(), "proxy", "--errors", "-h", "127.0.0.1", "-p",
            port.c_str(), spec.c_str(), upstream.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] { Read(); });
    const auto deadline = Clock::now() + kStartupTimeout;
    while (Clock::now() < deadline) {
      {
        std::lock_guard lock(mutex_);
        for (const auto& l : lines_)
          if (l.find("Prism is listening") != std::string::npos) return "";
        if (eof_) return "prism exited before listening; output:\n" + Joined();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return "prism did not listen within the startup timeout; output:\n" + Joined();
  }

  void Stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

  // Log lines since the last call.
  std::vector<std::string> TakeLines() {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out(lines_.begin() + static_cast<long>(taken_), lines_.end());
    taken_ = lines_.size();
    return out;
  }

  std::uint16_t port() const { return port_; }
  std::uint16_t server_port() const { return server_port_; }

 private:
  void Read() {
    std::string line;
    char buf[4096];
    for (;;) {
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) break;
      std::lock_guard lock(mutex_);
      for (ssize_t i = 0; i < n; ++i) {
        if (buf[i] != '\n') {
          line.push_back(buf[i]);
          continue;
        }
        lines_.push_back(std::move(line));
        line.clear();
      }
    }
    std::lock_guard lock(mutex_);
    if (!line.empty()) lines_.push_back(line);
    eof_ = true;
  }
  std::string Joined() const {
    std::string out;
    for (const auto& l : lines_) out += l + "\n";
    return out;
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  std::uint16_t port_ = 0, server_port_ = 0;
  std::thread reader_;
  std::mutex mutex_;
  std::vector<std::string> lines_;
  size_t taken_ = 0;
  bool eof_ = false;
};

// The suite-wide Prism (contract mode) or nullptr.
PrismProxy* g_prism = nullptr;

class ContractEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    const char* prism = std::getenv("SEMNAV_PRISM");
    const char* spec = std::getenv("SEMNAV_OPENAPI");
    if (!prism || !*prism) return;
    ASSERT_TRUE(spec && *spec) << "SEMNAV_PRISM needs SEMNAV_OPENAPI";
    ASSERT_TRUE(std::filesystem::exists(prism))
        << prism << " is missing: run scripts/install_deps.sh --test (tests/contract)";
    const auto start = Clock::now();
    const std::string error = proxy_.Start(prism, spec);
    ASSERT_EQ(error, "");
    std::printf("contract: prism proxy on :%u -> server :%u, up in %.1f s\n", proxy_.port(),
                proxy_.server_port(), std::chrono::duration<double>(Clock::now() - start).count());
    g_prism = &proxy_;
  }
  void TearDown() override {
    g_prism = nullptr;
    proxy_.Stop();
  }

 private:
  PrismProxy proxy_;
};

[[maybe_unused]] const auto* const kContractEnvironment =
    ::testing::AddGlobalTestEnvironment(new ContractEnvironment);

// The suite's server (semnav::testing::ServerProcess): in contract mode on the fixed port
// Prism proxies to, else on a free one; `world_path` non-empty: --world FILE.
std::string StartServer(ServerProcess& server, const std::string& db_path = "",
                        const std::string& world_path = "") {
  std::vector<std::string> extra;
  if (!world_path.empty()) extra = {"--world", world_path};
  return server.Start(db_path, extra, g_prism ? g_prism->server_port() : 0);
}

// Simulated-time budgets (s) of the waits below: what the simulated motion needs plus slack
// (measured, in brackets). Mapping has none: it is CPU-bound (WaitFirstKeyframe).
constexpr double kUserWalkSpeed = 1.0;     // m/s, the simulated user's walking speed
constexpr double kGoToHallwaySimS = 30.0;  // the go_to to the corridor's centroid [4.7]
// A 4 s pointing gesture, then the session locates the target (an object: segmented in a
// camera frame, CPU-bound work the budget leaves room for) and commits [1-4].
constexpr double kLabelingSimS = 30.0;
constexpr double kDoorSwingSimS = 10.0;  // the spring door swings shut or open [0-0.8]
constexpr double kMastPanSimS = 10.0;    // the mast turns (<= 1.5 rad/s) to its aim [0.8]

// Waits until labeling session `id` leaves the in-progress states (bounded: kLabelingSimS of
// simulated time); the last answer.
json AwaitSession(ServerProcess& server, HttpClient& c, const std::string& id) {
  json s;
  const SimWait ended = semnav::testing::WaitSim(server, kLabelingSimS, [&] {
    HttpResult r = c.Request("GET", "/api/v1/labeling/" + id);
    s = json::parse(r.body, nullptr, false);
    const std::string st = s.is_object() ? s.value("state", "") : "";
    return st != "waiting" && st != "locating" && st != "committing";
  });
  EXPECT_TRUE(ended) << "labeling session " << id << " did not end: " << ended.failure;
  return s;
}

class ApiLiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (g_prism) g_prism->TakeLines();  // what earlier tests left
    const std::string error = StartServer(server_);
    ASSERT_EQ(error, "");
    client_ = std::make_unique<HttpClient>("127.0.0.1", ApiPort(server_));
    direct_ = std::make_unique<HttpClient>("127.0.0.1", server_.port());
  }
  void TearDown() override {
    if (!terminated_) {
      const auto code = server_.Terminate(kExitTimeout);
      EXPECT_EQ(code, std::optional<int>(0))
          << "semnav-server did not exit 0 within 10 s of SIGTERM";
    }
    if (g_prism) CheckPrismLog();
  }

  // Where the tests' HTTP requests go: Prism in contract mode, else the server itself.
  static std::uint16_t ApiPort(const ServerProcess& server) {
    return g_prism ? g_prism->port() : server.port();
  }

  // Every error Prism logged during the test fails it, except the refusals Outside() expected.
  void CheckPrismLog() {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // Prism logs asynchronously
    int refusals = 0;
    for (const auto& line : g_prism->TakeLines()) {
      const bool error = line.find("\u2716") != std::string::npos ||  // Prism's error mark
                         line.find(" error ") != std::string::npos;
      const bool warning = line.find("\u26a0") != std::string::npos;  // its warning mark
      if (!error && !warning) continue;
      if (error && (line.find("#UNPROCESSABLE_ENTITY") != std::string::npos ||
                    line.find("#NO_PATH_MATCHED_ERROR") != std::string::npos ||
                    line.find("#NO_METHOD_MATCHED_ERROR") != std::string::npos)) {
        ++refusals;
        continue;
      }
      ADD_FAILURE() << "prism: " << line;
    }
    EXPECT_EQ(refusals, expected_refusals_) << "Prism refused other requests than Outside() sent";
  }

  json GetJson(const std::string& target, int expected_status = 200) {
    HttpResult r = client_->Request("GET", target);
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.status, expected_status) << target << ": " << r.body;
    json j = json::parse(r.body, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << r.body;
    return j;
  }
  // semnav::testing::WaitSim and WaitFirstKeyframe on this test's server.
  SimWait WaitSim(double sim_budget, const std::function<bool()>& done) {
    return semnav::testing::WaitSim(server_, sim_budget, done);
  }
  SimWait WaitFirstKeyframe(HttpClient& http, json* landmarks, const std::string& query = "") {
    return semnav::testing::WaitFirstKeyframe(server_, http, landmarks, query);
  }
  // The state once the tracker has confirmed someone: the user standing 1.2 m in front of the
  // robot is confirmed within a second of simulated time (bounded: 10 s).
  json WaitForTrackedPerson() {
    json s;
    const SimWait w = WaitSim(10.0, [&] {
      s = GetJson("/api/v1/state");
      return !s["people"].empty();
    });
    EXPECT_TRUE(w) << "no tracked person: " << w.failure;
    return s;
  }
  // The simulated user in a state (null when the state has none).
  static json SimUser(const json& state) {
    if (!state.contains("sim") || !state["sim"].contains("people")) return nullptr;
    for (const auto& p : state["sim"]["people"])
      if (p["is_user"].get<bool>()) return p;
    return nullptr;
  }
  HttpResult Post(const std::string& target, const std::string& body) {
    return client_->Request("POST", target, body, {{"Content-Type", "application/json"}});
  }
  static std::string CodeOf(const HttpResult& r) {
    json j = json::parse(r.body, nullptr, false);
    if (j.is_discarded() || !j.contains("error")) return "<no error body: " + r.body + ">";
    return j["error"]["code"].get<std::string>();
  }

  // A request outside the contract (malformed body, a value the schema forbids, an unknown path
  // or method): the server answers it with `status` and error `code` (checked here); in contract
  // mode Prism gets it too and must refuse it itself. Returns the server's answer.
  HttpResult Outside(const std::string& method, const std::string& target, const std::string& body,
                     int status, const std::string& code) {
    const std::map<std::string, std::string> headers =
        body.empty() ? std::map<std::string, std::string>{}
                     : std::map<std::string, std::string>{{"Content-Type", "application/json"}};
    HttpResult r = direct_->Request(method, target, body, headers);
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.status, status) << method << " " << target << ": " << r.body;
    EXPECT_EQ(CodeOf(r), code) << method << " " << target;
    EXPECT_EQ(r.headers["content-type"], "application/json") << method << " " << target;
    if (g_prism) {
      HttpResult p = client_->Request(method, target, body, headers);
      // Prism's own body parser answers malformed JSON (it logs nothing); anything else it
      // refuses with a logged problem+json 404 (no path), 405 (no method) or 422 (invalid).
      const bool parser_refusal =
          p.status == 400 && p.headers["content-type"] != "application/json" &&
          p.body == R"({"error":{"code":"invalid_json","message":"Invalid JSON"}})";
      if (!parser_refusal) {
        EXPECT_TRUE(p.status == 404 || p.status == 405 || p.status == 422)
            << "Prism let " << method << " " << target << " through: " << p.status << " " << p.body;
        EXPECT_NE(p.body.find("stoplight.io/prism/errors#"), std::string::npos) << p.body;
        ++expected_refusals_;
      }
    }
    return r;
  }

  ServerProcess server_;
  std::unique_ptr<HttpClient> client_;  // through Prism in contract mode
  std::unique_ptr<HttpClient> direct_;  // always the server itself
  bool terminated_ = false;
  int expected_refusals_ = 0;
};

TEST_F(ApiLiveTest, HealthStateMap) {
  json h = GetJson("/api/v1/health");
  EXPECT_EQ(h["status"], "ok");
  EXPECT_TRUE(h["version"].is_string());
  EXPECT_TRUE(h["uptime_s"].is_number());

  json s = GetJson("/api/v1/state");
  EXPECT_TRUE(s["tick"].is_number_unsigned());
  EXPECT_TRUE(s["sim_time"].is_number());
  for (const char* k : {"x", "y", "theta"}) EXPECT_TRUE(s["robot"]["pose"][k].is_number()) << k;
  EXPECT_TRUE(s["estop"]["engaged"].is_boolean());
  EXPECT_TRUE(s["people"].is_array());
  EXPECT_TRUE(s["sim"].is_object());  // the built-in office is simulated
  EXPECT_FALSE(s.contains("scan"));
  // The first scan arrives with the robot loop's first laser tick (25 ms of simulated time).
  json with_scan;
  const SimWait scanned = WaitSim(5.0, [&] {
    with_scan = GetJson("/api/v1/state?scan=1");
    return with_scan["scan"].is_object();
  });
  ASSERT_TRUE(scanned) << "no scan in the state: " << scanned.failure;
  EXPECT_GT(with_scan["scan"]["ranges"].size(), 0u);
  // Motion safety: the gate's verdict; with fresh scans nothing stops the idle robot.
  const json& safety = with_scan["safety"];
  EXPECT_EQ(safety["stopped"], false) << safety.dump();
  EXPECT_EQ(safety["reason"], "");
  EXPECT_LT(safety["laser_age_s"].get<double>(), 0.3);
  EXPECT_TRUE(safety["clearance_m"].is_number());

  json m = GetJson("/api/v1/map");
  const int w = m["width"], hgt = m["height"];
  ASSERT_GT(w, 0);
  ASSERT_GT(hgt, 0);
  ASSERT_EQ(m["cells"].size(), static_cast<size_t>(w) * hgt);
  int occupied = 0;
  for (const auto& c : m["cells"]) occupied += c.get<int>() == 100;
  EXPECT_GT(occupied, 0);
  EXPECT_GT(m["resolution"].get<double>(), 0.0);
}

TEST_F(ApiLiveTest, ErrorsAndServerKeepsServing) {
  Outside("GET", "/api/v1/nope", "", 404, "not_found");
  HttpResult r = Outside("GET", "/api/v1/cmd_vel", "", 405, "method_not_allowed");
  EXPECT_EQ(r.headers["allow"], "POST");
  Outside("POST", "/api/v1/cmd_vel", "{not json", 400, "invalid_json");
  // Out of the spec's range: Prism refuses it before the server sees it; 1e999 overflows the
  // server's JSON parser (not valid JSON).
  Outside("POST", "/api/v1/cmd_vel", R"({"linear": 1e999, "angular": 0})", 400, "invalid_json");
  Outside("POST", "/api/v1/cmd_vel", R"({"linear": "x", "angular": 0})", 400, "invalid_argument");
  Outside("POST", "/api/v1/cmd_vel", R"({"linear": 0.1})", 400, "invalid_argument");
  Outside("POST", "/api/v1/cmd_vel", R"({"linear": 0, "angular": 0, "z": 1})", 400,
          "invalid_argument");
  r = direct_->Request("POST", "/api/v1/cmd_vel", std::string(200 * 1024, ' '),
                       {{"Content-Type", "application/json"}});
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(CodeOf(r), "payload_too_large");
  r = direct_->Request("GET", "/../../etc/passwd");
  EXPECT_TRUE(r.status == 400 || r.status == 404) << r.status;
  EXPECT_EQ(r.body.find("root:"), std::string::npos);
  // A plain GET of the WebSocket endpoint, documented errors of valid requests.
  r = client_->Request("GET", "/api/v1/stream");
  EXPECT_EQ(r.status, 426) << r.body;
  EXPECT_EQ(CodeOf(r), "upgrade_required");
  EXPECT_EQ(GetJson("/api/v1/tasks/424242", 404)["error"]["code"], "not_found");
  EXPECT_EQ(Post("/api/v1/tasks/424242/cancel", "").status, 404);
  EXPECT_EQ(Post("/api/v1/labeling/424242/cancel", "").status, 404);
  EXPECT_EQ(client_->Request("DELETE", "/api/v1/landmarks/424242/label").status, 404);
  EXPECT_EQ(GetJson("/api/v1/health")["status"], "ok");
  // HEAD: the GET headers without a body (straight to the server: Prism 5.14 fails on a JSON
  // HEAD answer, it tries to parse the empty body).
  r = direct_->Request("HEAD", "/api/v1/health");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["content-type"], "application/json");
  EXPECT_EQ(r.body, "");
}

// The errors every endpoint can answer, through Prism in contract mode (each must be declared
// on the operation): an unknown query parameter (400 invalid_argument) and a command from a
// browser page of another origin (403 forbidden_origin, nothing done).
TEST_F(ApiLiveTest, UnknownQueryParametersAndForeignOriginsGetTheirDeclaredErrors) {
  for (const char* path : {"/api/v1/health", "/api/v1/state", "/api/v1/map", "/api/v1/map/export",
                           "/api/v1/map/grid.pgm", "/api/v1/map/grid.yaml", "/api/v1/landmarks",
                           "/api/v1/landmarks/1", "/api/v1/nav/costs", "/api/v1/tasks",
                           "/api/v1/tasks/424242", "/api/v1/labeling", "/api/v1/labeling/424242"}) {
    HttpResult r = client_->Request("GET", std::string(path) + "?bogus=1");
    EXPECT_EQ(r.status, 400) << path << ": " << r.body;
    EXPECT_EQ(CodeOf(r), "invalid_argument") << path;
  }
  EXPECT_EQ(Post("/api/v1/estop?bogus=1", "").status, 400);
  const std::map<std::string, std::string> foreign = {{"Origin", "http://evil.example"},
                                                      {"Content-Type", "application/json"}};
  HttpResult r = client_->Request("POST", "/api/v1/estop", "", foreign);
  EXPECT_EQ(r.status, 403) << r.body;
  EXPECT_EQ(CodeOf(r), "forbidden_origin");
  EXPECT_EQ(GetJson("/api/v1/state")["estop"]["engaged"], false);
  r = client_->Request("POST", "/api/v1/tasks", R"({"type": "follow"})", foreign);
  EXPECT_EQ(r.status, 403) << r.body;
  EXPECT_TRUE(GetJson("/api/v1/tasks")["tasks"].empty());
  // A read from another origin is answered (the same-origin policy keeps it from the page).
  EXPECT_EQ(client_->Request("GET", "/api/v1/health", "", foreign).status, 200);
}

// The endpoints the other tests leave out, each through Prism in contract mode: the social cost
// layer, the task and labeling lists, a go_to pose task canceled, the simulated user walking, a
// labeling session canceled, the e-stop refusing a task.
TEST_F(ApiLiveTest, RemainingEndpoints) {
  const json costs = GetJson("/api/v1/nav/costs");
  EXPECT_EQ(costs["cells"].size(), costs["width"].get<size_t>() * costs["height"].get<size_t>());
  EXPECT_TRUE(GetJson("/api/v1/tasks")["tasks"].is_array());
  EXPECT_TRUE(GetJson("/api/v1/labeling")["sessions"].is_array());
  EXPECT_TRUE(GetJson("/api/v1/landmarks?kind=point")["landmarks"].is_array());

  HttpResult r = Post("/api/v1/tasks", R"({"type": "go_to", "pose": {"x": 1.0, "y": 0.0}})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string task = std::to_string(json::parse(r.body)["id"].get<int>());
  EXPECT_EQ(GetJson("/api/v1/tasks/" + task)["type"], "go_to");
  r = Post("/api/v1/tasks/" + task + "/cancel", "");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["state"], "canceled");
  r = Post("/api/v1/tasks", R"({"type": "go_to", "label": "x", "pose": {"x": 1, "y": 0}})");
  EXPECT_EQ(r.status, 400) << r.body;

  r = Post("/api/v1/sim/user/walk", R"({"to": [2.0, 0.0]})");
  EXPECT_EQ(r.status, 200) << r.body;

  r = Post("/api/v1/labeling", R"({"label": "Door"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string session = std::to_string(json::parse(r.body)["id"].get<int>());
  r = Post("/api/v1/labeling/" + session + "/cancel", "");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["state"], "canceled");
  EXPECT_EQ(Post("/api/v1/labeling/" + session + "/cancel", "").status, 409);

  ASSERT_EQ(Post("/api/v1/estop", "").status, 200);
  r = Post("/api/v1/tasks", R"({"type": "follow"})");
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_EQ(CodeOf(r), "failed_precondition");
  ASSERT_EQ(client_->Request("DELETE", "/api/v1/estop").status, 200);
}

// The web viewer's files come from the same port (index.html at /).
TEST_F(ApiLiveTest, ServesTheViewer) {
  HttpResult r = client_->Request("GET", "/");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.headers["content-type"], "text/html; charset=utf-8");
  EXPECT_NE(r.body.find("<html"), std::string::npos);
  r = client_->Request("GET", "/no-such-file.js");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(CodeOf(r), "not_found");
}

TEST_F(ApiLiveTest, CmdVelMovesTheRobot) {
  // Driven for 1.2 s of sim time, a command every 100 ms of wall time (as the app's joystick
  // sends them; the deadman lapses after 0.5 s of robot time without one): a loaded machine runs
  // the simulation slower than real time (1.2 s of wall time can move the robot only millimetres).
  const json s0 = GetJson("/api/v1/state");
  const json before = s0["robot"]["pose"];
  const double t0 = s0["sim_time"].get<double>();
  const SimWait driven = semnav::testing::WaitSim(
      server_, 5.0,
      [&] {
        if (GetJson("/api/v1/state")["sim_time"].get<double>() >= t0 + 1.2) return true;
        HttpResult r = Post("/api/v1/cmd_vel", R"({"linear": 0.3, "angular": 0.3})");
        EXPECT_EQ(r.status, 200) << r.body;
        return r.status != 200;
      },
      std::chrono::milliseconds(100));
  ASSERT_TRUE(driven) << driven.failure;
  const json after = GetJson("/api/v1/state")["robot"]["pose"];
  const double moved = std::hypot(after["x"].get<double>() - before["x"].get<double>(),
                                  after["y"].get<double>() - before["y"].get<double>());
  const double turned = std::abs(after["theta"].get<double>() - before["theta"].get<double>());
  EXPECT_TRUE(moved > 0.05 || turned > 0.05) << "moved " << moved << " m, turned " << turned;
}

TEST_F(ApiLiveTest, EstopBlocksCmdVelUntilReleased) {
  HttpResult r = Post("/api/v1/estop", "");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["engaged"], true);
  r = Post("/api/v1/cmd_vel", R"({"linear": 0.3, "angular": 0})");
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_EQ(CodeOf(r), "failed_precondition");
  // The snapshot follows on the next tick.
  const SimWait engaged_seen =
      WaitSim(5.0, [&] { return GetJson("/api/v1/state")["estop"]["engaged"] == true; });
  EXPECT_TRUE(engaged_seen) << "the state does not show the e-stop: " << engaged_seen.failure;
  r = client_->Request("DELETE", "/api/v1/estop");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["engaged"], false);
  r = Post("/api/v1/cmd_vel", R"({"linear": 0.0, "angular": 0})");
  EXPECT_EQ(r.status, 200) << r.body;
}

TEST_F(ApiLiveTest, StreamPushesStateAndEvents) {
  WsClient ws("127.0.0.1", server_.port());
  std::string error;
  ASSERT_TRUE(ws.Connect("/api/v1/stream", &error)) << error;
  // States are pushed at stream_rate_hz (10 Hz) of wall time whatever the simulation's pace (the
  // newest one again if the loop has not ticked): this checks the wall-clock push rate, a sixth
  // of it, so a loaded machine's scheduling delays do not fail it.
  int states = 0;
  const auto window_end = Clock::now() + std::chrono::milliseconds(3000);
  while (Clock::now() < window_end) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(window_end - Clock::now());
    WsMessage m = ws.Read(std::max(left, std::chrono::milliseconds(1)));
    if (m.kind == WsMessage::kTimeout) break;
    ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
    json j = json::parse(m.text);
    if (j["type"] == "state") {
      ++states;
      EXPECT_TRUE(j["robot"]["pose"].is_object());
      EXPECT_TRUE(j.contains("scan"));
    }
  }
  EXPECT_GE(states, 5);

  // Engaging the e-stop emits an event on the stream.
  ASSERT_EQ(Post("/api/v1/estop", "").status, 200);
  bool got_event = false;
  for (int i = 0; i < 100 && !got_event; ++i) {
    WsMessage m = ws.Read(std::chrono::milliseconds(3000));
    ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
    json j = json::parse(m.text);
    if (j["type"] == "event") {
      EXPECT_TRUE(j["seq"].is_number_unsigned());
      EXPECT_TRUE(j["event"].is_string());
      got_event = true;
    }
  }
  EXPECT_TRUE(got_event);
  ASSERT_EQ(client_->Request("DELETE", "/api/v1/estop").status, 200);
}

// The follow task end to end on the live server: the robot tracks the user standing in front of it
// with its own laser perception, follows, reports feedback and events, and can be canceled.
TEST_F(ApiLiveTest, FollowTaskTracksTheUserAndCancels) {
  WsClient ws("127.0.0.1", server_.port());
  std::string error;
  ASSERT_TRUE(ws.Connect("/api/v1/stream", &error)) << error;
  json s = WaitForTrackedPerson();
  ASSERT_FALSE(s["people"].empty()) << "no tracked person";

  HttpResult r = Post("/api/v1/tasks", R"({"type": "follow"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const json created = json::parse(r.body);
  EXPECT_EQ(created["state"], "accepted");
  const std::string path = "/api/v1/tasks/" + std::to_string(created["id"].get<std::uint64_t>());

  json t;
  const SimWait executing = WaitSim(5.0, [&] {  // the loop's next tick starts it
    t = GetJson(path);
    return t["state"] != "accepted";
  });
  ASSERT_TRUE(executing) << executing.failure;
  ASSERT_EQ(t["state"], "executing") << t.dump();
  EXPECT_EQ(t["heartbeat"], true);  // the app must keep renewing a follow task
  HttpResult hb = Post(path + "/heartbeat", "");
  ASSERT_EQ(hb.status, 200) << hb.body;
  EXPECT_GE(json::parse(hb.body)["last_heartbeat"].get<double>(), t["created"].get<double>());
  EXPECT_TRUE(t["feedback"]["target_person"].is_number_integer());
  // The user (Alice) stands 1.2 m in front of the robot start.
  const double d = t["feedback"]["values"]["distance_m"].get<double>();
  EXPECT_GT(d, 0.6);
  EXPECT_LT(d, 1.8);

  r = Post(path + "/cancel", "");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["state"], "canceled");
  EXPECT_EQ(Post(path + "/cancel", "").status, 409);
  EXPECT_EQ(Post(path + "/heartbeat", "").status, 409);
  EXPECT_EQ(Post("/api/v1/tasks/987654/heartbeat", "").status, 404);
  Outside("GET", path + "/heartbeat", "", 405, "method_not_allowed");  // the spec has POST only

  // The stream carried the task's state changes.
  std::vector<std::string> states;
  for (int i = 0; i < 200 && (states.empty() || states.back() != "canceled"); ++i) {
    WsMessage m = ws.Read(std::chrono::milliseconds(3000));
    ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
    json j = json::parse(m.text);
    if (j["type"] == "event" && j["event"] == "task_update")
      states.push_back(j["task"]["state"].get<std::string>());
  }
  ASSERT_GE(states.size(), 3u);
  EXPECT_EQ(states[0], "accepted");
  EXPECT_EQ(states[1], "executing");
  EXPECT_EQ(states.back(), "canceled");
  EXPECT_EQ(Post("/api/v1/tasks", R"({"type": "teleport"})").status, 400);
}

// A follow task whose app stops pinging aborts "heartbeat lapsed" after 2 s (robot clock); one
// started with "heartbeat": false does not.
TEST_F(ApiLiveTest, FollowWithoutHeartbeatLapses) {
  json s = WaitForTrackedPerson();
  ASSERT_FALSE(s["people"].empty()) << "no tracked person";
  HttpResult r = Post("/api/v1/tasks", R"({"type": "follow"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string path =
      "/api/v1/tasks/" + std::to_string(json::parse(r.body)["id"].get<std::uint64_t>());
  // 2 s of robot time without a heartbeat (bounded: 10 s).
  json t;
  const SimWait lapsed = WaitSim(10.0, [&] {
    t = GetJson(path);
    return t["state"] == "aborted";
  });
  ASSERT_TRUE(lapsed) << lapsed.failure << ": " << t.dump();
  EXPECT_EQ(t["reason"], "heartbeat lapsed");
  EXPECT_GE(t["updated"].get<double>() - t["created"].get<double>(), 2.0);
  r = Post(path + "/heartbeat", "");
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_NE(r.body.find("heartbeat lapsed"), std::string::npos) << r.body;

  r = Post("/api/v1/tasks", R"({"type": "follow", "heartbeat": false})");
  ASSERT_EQ(r.status, 202) << r.body;
  EXPECT_EQ(json::parse(r.body)["heartbeat"], false);
  const std::string scripted =
      "/api/v1/tasks/" + std::to_string(json::parse(r.body)["id"].get<std::uint64_t>());
  const double since = GetJson(scripted)["created"].get<double>();
  const SimWait past_the_lapse = WaitSim(
      10.0, [&] { return GetJson("/api/v1/state")["sim_time"].get<double>() >= since + 2.5; });
  ASSERT_TRUE(past_the_lapse) << past_the_lapse.failure;
  t = GetJson(scripted);
  EXPECT_NE(t["reason"], "heartbeat lapsed") << t.dump();
  if (t["state"] == "executing" || t["state"] == "accepted")
    EXPECT_EQ(Post(scripted + "/cancel", "").status, 200);
  // The schema says boolean: Prism refuses the number itself (422), the server answers 400.
  Outside("POST", "/api/v1/tasks", R"({"type": "follow", "heartbeat": 1})", 400,
          "invalid_argument");
}

// Semantic mapping runs in the live server: plane and wall-line landmarks appear from the
// simulated camera and laser, each retrievable by id.
TEST_F(ApiLiveTest, LandmarksAppearFromTheMapper) {
  json m;
  const SimWait mapped = WaitFirstKeyframe(*client_, &m);
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  ASSERT_FALSE(m["landmarks"].empty()) << "the first keyframe mapped nothing: " << m.dump();
  EXPECT_FALSE(m["trajectory"].empty());
  bool plane = false;
  for (const auto& l : m["landmarks"]) {
    if (l["kind"] == "plane") {
      plane = true;
      const double n = std::hypot(l["plane"][0].get<double>(), l["plane"][1].get<double>(),
                                  l["plane"][2].get<double>());
      EXPECT_NEAR(n, 1.0, 1e-6);
      EXPECT_GE(l["hull"].size(), 3u);
    }
  }
  EXPECT_TRUE(plane);
  const int id = m["landmarks"][0]["id"].get<int>();
  EXPECT_EQ(GetJson("/api/v1/landmarks/" + std::to_string(id))["id"], id);
  GetJson("/api/v1/landmarks/999999", 404);
  Outside("GET", "/api/v1/landmarks?kind=sofa", "", 400, "invalid_argument");
  const json lines = GetJson("/api/v1/landmarks?kind=line");
  for (const auto& l : lines["landmarks"]) EXPECT_EQ(l["kind"], "line");
}

// The semantic map persists: a server restarted on the same database serves the same landmarks
// (ids and geometry) before it has seen anything new.
TEST_F(ApiLiveTest, RestartedServerHasTheSameMap) {
  json m;
  const SimWait mapped = WaitFirstKeyframe(*client_, &m);
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  ASSERT_GE(m["landmarks"].size(), 3u) << "too few landmarks in the first keyframe: " << m.dump();
  // Labels (paper §4.3): committed before the 2xx, visible at once, kept across the restart.
  const int first = m["landmarks"][0]["id"].get<int>(),
            second_id = m["landmarks"][1]["id"].get<int>();
  auto patch = [&](int id, const std::string& body) {
    return client_->Request("PATCH", "/api/v1/landmarks/" + std::to_string(id), body,
                            {{"Content-Type", "application/json"}});
  };
  HttpResult lr = patch(first, R"({"label": " Joe's Room "})");
  ASSERT_EQ(lr.status, 200) << lr.body;
  EXPECT_EQ(json::parse(lr.body)["label"], "Joe's Room");
  ASSERT_EQ(patch(second_id, R"({"label": "Hallway"})").status, 200);
  EXPECT_EQ(GetJson("/api/v1/landmarks/" + std::to_string(first))["label"], "Joe's Room");
  EXPECT_EQ(patch(first, R"({"label": ""})").status, 400);
  EXPECT_EQ(patch(987654, R"({"label": "Desk"})").status, 404);
  ASSERT_EQ(client_->Request("DELETE", "/api/v1/landmarks/" + std::to_string(second_id) + "/label")
                .status,
            200);
  EXPECT_EQ(GetJson("/api/v1/landmarks/" + std::to_string(second_id))["label"], "");
  m = GetJson("/api/v1/landmarks");
  client_.reset();
  ASSERT_EQ(server_.Terminate(kExitTimeout), std::optional<int>(0));
  // What the first run stored is what it last served (stored on every change, and closed cleanly).
  ServerProcess second;
  ASSERT_EQ(StartServer(second, server_.db_path()), "");
  HttpClient c2("127.0.0.1", ApiPort(second));
  HttpResult r = c2.Request("GET", "/api/v1/landmarks");
  ASSERT_EQ(r.status, 200) << r.body;
  const json restored = json::parse(r.body);
  std::map<int, json> by_id;
  for (const auto& l : restored["landmarks"]) by_id[l["id"].get<int>()] = l;
  for (const auto& l : m["landmarks"]) {
    const int id = l["id"].get<int>();
    ASSERT_TRUE(by_id.count(id)) << "landmark " << id << " missing after the restart";
    EXPECT_EQ(by_id[id]["kind"], l["kind"]);
    EXPECT_EQ(by_id[id]["label"], l["label"]) << id;
    if (id == first) EXPECT_EQ(by_id[id]["label"], "Joe's Room");
    if (l["kind"] == "plane") {
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(by_id[id]["plane"][k].get<double>(), l["plane"][k].get<double>(), 0.05) << id;
      }
    }
  }
  EXPECT_EQ(second.Terminate(kExitTimeout), std::optional<int>(0));
  terminated_ = true;
}

// "Go to <label>" (paper §6.1, Fig. 11b): label the two corridor walls the laser maps first
// "Hallway" (a region: several landmarks share the label), ask for it by name (ASCII
// case-insensitive); the goal is the centroid of the floor-projected convex hull of both walls and
// the robot drives there. Unknown names are a 404 that lists the known labels.
TEST_F(ApiLiveTest, GoToLabeledRegionArrives) {
  json all, north, south;  // wall lines on either side of the corridor (y ~ +1.15 and -1.15)
  const SimWait mapped = WaitFirstKeyframe(*client_, &all, "?kind=line");
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  for (const auto& l : all["landmarks"]) {
    const double y0 = l["line"]["from"][1].get<double>(), y1 = l["line"]["to"][1].get<double>();
    const double len =
        std::hypot(l["line"]["to"][0].get<double>() - l["line"]["from"][0].get<double>(), y1 - y0);
    if (std::abs(y1 - y0) > 0.1 || len < 1.0) continue;  // not along the corridor
    if (y0 > 0.9 && y0 < 1.4 && north.is_null()) north = l;
    if (y0 < -0.9 && y0 > -1.4 && south.is_null()) south = l;
  }
  ASSERT_FALSE(north.is_null() || south.is_null())
      << "corridor walls not in the first keyframe: " << all.dump();
  for (const json* l : {&north, &south}) {
    const std::string id = std::to_string((*l)["id"].get<int>());
    ASSERT_EQ(client_
                  ->Request("PATCH", "/api/v1/landmarks/" + id, R"({"label": "Hallway"})",
                            {{"Content-Type", "application/json"}})
                  .status,
              200);
  }

  HttpResult r = Post("/api/v1/tasks", R"({"type": "go_to", "label": "Kitchen"})");
  EXPECT_EQ(r.status, 404) << r.body;
  EXPECT_EQ(CodeOf(r), "not_found");
  EXPECT_NE(r.body.find("Hallway"), std::string::npos) << r.body;

  r = Post("/api/v1/tasks", R"({"type": "go_to", "label": "hallway"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string task = std::to_string(json::parse(r.body)["id"].get<int>());
  json t;
  const SimWait ended = WaitSim(kGoToHallwaySimS, [&] {
    t = GetJson("/api/v1/tasks/" + task);
    return t["state"] == "succeeded" || t["state"] == "aborted" || t["state"] == "canceled";
  });
  ASSERT_TRUE(ended) << "go_to did not end: " << ended.failure << ": " << t.dump();
  ASSERT_EQ(t["state"], "succeeded") << t["reason"] << " " << t["feedback"]["text"];
  EXPECT_EQ(t["reason"], "arrived");
  EXPECT_NE(t["feedback"]["text"].get<std::string>().find("region"), std::string::npos)
      << t["feedback"]["text"];
  // The region's centroid: area centroid of the convex hull of the four end points.
  std::vector<std::pair<double, double>> pts;
  for (const json* l : {&north, &south})
    for (const char* end : {"from", "to"})
      pts.push_back({(*l)["line"][end][0].get<double>(), (*l)["line"][end][1].get<double>()});
  double mx = 0, my = 0;
  for (auto [x, y] : pts) mx += x / 4, my += y / 4;
  std::sort(pts.begin(), pts.end(), [&](auto a, auto b) {
    return std::atan2(a.second - my, a.first - mx) < std::atan2(b.second - my, b.first - mx);
  });
  double area = 0, cx = 0, cy = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto [x0, y0] = pts[i];
    const auto [x1, y1] = pts[(i + 1) % pts.size()];
    const double c = x0 * y1 - x1 * y0;
    area += c / 2, cx += (x0 + x1) * c, cy += (y0 + y1) * c;
  }
  cx /= 6 * area, cy /= 6 * area;
  const json s = GetJson("/api/v1/state");
  EXPECT_EQ(s["sim"]["contacts"], 0);
  const double x = s["sim"]["robot_pose"]["x"].get<double>(),
               y = s["sim"]["robot_pose"]["y"].get<double>();
  EXPECT_LT(std::hypot(x - cx, y - cy), 0.35)
      << "robot at " << x << ", " << y << "; centroid " << cx << ", " << cy;
}

// Interactive labeling (paper §4.3, Fig. 3) through the API: request a label, make the simulated
// user point at a mapped wall, and the label lands on that wall (committed before the session
// ends `labeled`); bad requests are 4xx.
TEST_F(ApiLiveTest, LabelingByPointingLabelsThePlane) {
  json all, wall;
  const SimWait mapped = WaitFirstKeyframe(*client_, &all, "?kind=plane");
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  for (const auto& l : all["landmarks"]) {
    // The corridor's north wall (y ~ 1.2), seen from the start.
    if (std::abs(l["plane"][1].get<double>()) > 0.95 && l["hull"].size() >= 3) {
      double y = 0;
      for (const auto& v : l["hull"]) y += v[1].get<double>() / l["hull"].size();
      if (y > 0.9) wall = l;
    }
  }
  ASSERT_FALSE(wall.is_null()) << "north wall not in the first keyframe: " << all.dump();
  double cx = 0, cy = 0;
  for (const auto& v : wall["hull"]) {
    cx += v[0].get<double>() / wall["hull"].size();
    cy += v[1].get<double>() / wall["hull"].size();
  }

  Outside("POST", "/api/v1/labeling", R"({"kind": "plane"})", 400, "invalid_argument");
  EXPECT_EQ(Post("/api/v1/labeling", R"({"label": "  ", "kind": "plane"})").status, 400);
  Outside("POST", "/api/v1/labeling", R"({"label": "x", "kind": "sofa"})", 400, "invalid_argument");
  Outside("POST", "/api/v1/sim/user/point", R"({"target": [1, 2]})", 400, "invalid_argument");
  Outside("POST", "/api/v1/sim/user/point", R"({"target": [1, 2, "z"]})", 400, "invalid_argument");
  EXPECT_EQ(GetJson("/api/v1/labeling/999", 404)["error"]["code"], "not_found");

  HttpResult r = Post("/api/v1/labeling", R"({"label": "North Wall", "kind": "plane"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const json started = json::parse(r.body);
  EXPECT_EQ(started["state"], "waiting");
  const std::string id = std::to_string(started["id"].get<int>());
  EXPECT_EQ(Post("/api/v1/labeling/" + id + "/confirm", R"({"landmark_id": 1})").status, 409);
  char point[160];
  std::snprintf(point, sizeof point, R"({"target": [%.3f, %.3f, 1.0], "duration": 4})", cx, cy);
  ASSERT_EQ(Post("/api/v1/sim/user/point", point).status, 200);
  json session = AwaitSession(server_, *client_, id);
  ASSERT_EQ(session["state"], "labeled") << session.dump();
  EXPECT_EQ(session["landmark_id"], wall["id"]) << session.dump();
  EXPECT_FALSE(session["ray"].is_null());
  const json labeled = GetJson("/api/v1/landmarks?label=North%20Wall");
  ASSERT_EQ(labeled["landmarks"].size(), 1u);
  EXPECT_EQ(labeled["landmarks"][0]["id"], wall["id"]);
  EXPECT_EQ(GetJson("/api/v1/labeling")["sessions"][0]["id"], started["id"]);
}

// Fig. 16's user in the simulator: holds the spring door 211 open from beside it (state
// `sim.doors`, `sim.people[].holding_door`); refused from afar (409) and for an unknown door (404).
TEST_F(ApiLiveTest, SimUserHoldsTheSpringDoorOpen) {
  const auto door211 = [&](const json& s) {
    for (const auto& d : s["sim"]["doors"])
      if (d["name"] == "door_211") return d;
    return json();
  };
  json s = GetJson("/api/v1/state");
  ASSERT_TRUE(door211(s).is_object()) << s["sim"].dump();
  const SimWait closed = WaitSim(kDoorSwingSimS, [&] {  // it starts open
    s = GetJson("/api/v1/state");
    return door211(s)["closed"].get<bool>();
  });
  EXPECT_TRUE(closed) << "the spring door closes while nobody holds it: " << closed.failure;
  HttpResult r = Post("/api/v1/sim/user/hold_door", R"({"door": "door_211", "duration": 5})");
  EXPECT_EQ(r.status, 409) << r.body;  // the user starts far from it
  EXPECT_NE(r.body.find("failed_precondition"), std::string::npos) << r.body;
  r = Post("/api/v1/sim/user/hold_door", R"({"door": "door_999"})");
  EXPECT_EQ(r.status, 404) << r.body;
  ASSERT_EQ(Post("/api/v1/sim/user/walk", R"({"to": [10.3, -0.3]})").status, 200);
  json user;
  const SimWait walked = WaitSim(9.0 / kUserWalkSpeed + 5.0, [&] {  // 9 m
    s = GetJson("/api/v1/state");
    user = SimUser(s);
    return std::hypot(user["x"].get<double>() - 10.3, user["y"].get<double>() + 0.3) < 0.05;
  });
  ASSERT_TRUE(walked) << "the user did not walk to the door: " << walked.failure << ": "
                      << user.dump();
  r = Post(
      "/api/v1/sim/user/hold_door",
      R"({"door": "door_211", "duration": 30, "point": [8.3, -2.6, 0.0], "point_duration": 2})");
  ASSERT_EQ(r.status, 200) << r.body;
  json d;
  const SimWait opened = WaitSim(kDoorSwingSimS, [&] {  // the leaf swings open
    s = GetJson("/api/v1/state");
    d = door211(s);
    return d["held"].get<bool>() && !d["closed"].get<bool>();
  });
  EXPECT_TRUE(opened) << opened.failure;
  EXPECT_TRUE(d["held"].get<bool>()) << d.dump();
  EXPECT_FALSE(d["closed"].get<bool>()) << d.dump();
  EXPECT_EQ(SimUser(s)["holding_door"], "door_211") << s["sim"].dump();
  // Walking ends the hold; the spring closes the door.
  ASSERT_EQ(Post("/api/v1/sim/user/walk", R"({"to": [11.5, -0.3]})").status, 200);
  const SimWait closed_again = WaitSim(kDoorSwingSimS, [&] {
    d = door211(GetJson("/api/v1/state"));
    return d["closed"].get<bool>();
  });
  EXPECT_TRUE(closed_again) << closed_again.failure;
  EXPECT_FALSE(d["held"].get<bool>()) << d.dump();
  EXPECT_TRUE(d["closed"].get<bool>()) << d.dump();
}

// The camera mast (state `camera.pan`, stream too) turns toward the user while a labeling session
// waits for the pointing gesture, and back to straight ahead when the session ends (paper §4.2:
// the user is kept centred in the image). The user steps beside the robot, which does not turn
// (no task runs): only the mast can keep them in view.
TEST_F(ApiLiveTest, CameraPansTowardTheUserWhileLabelingWaits) {
  json s = GetJson("/api/v1/state");
  ASSERT_TRUE(s["camera"].is_object()) << s.dump();
  EXPECT_NEAR(s["camera"]["pan"].get<double>(), 0.0, 1e-6);
  EXPECT_TRUE(s["camera"]["aim_track"].is_null());
  // The user (1.2 m in front) walks to the robot's right.
  ASSERT_EQ(Post("/api/v1/sim/user/walk", R"({"to": [2.5, -0.75]})").status, 200);
  json user;
  const SimWait walked = WaitSim(1.5 / kUserWalkSpeed + 5.0, [&] {  // 1.5 m, then standing
    s = GetJson("/api/v1/state");
    user = SimUser(s);
    return std::hypot(user["x"].get<double>() - 2.5, user["y"].get<double>() + 0.75) < 0.1 &&
           std::hypot(user["vx"].get<double>(), user["vy"].get<double>()) < 0.05;
  });
  ASSERT_TRUE(walked) << "the user did not step beside the robot: " << walked.failure << ": "
                      << user.dump();
  EXPECT_NEAR(s["camera"]["pan"].get<double>(), 0.0, 1e-6) << "the mast turned without a session";
  // The bearing of the user from the mast, in the robot's frame (the robot stands still).
  const auto bearing = [](const json& st, const json& u) {
    const json& p = st["robot"]["pose"];
    const double th = p["theta"].get<double>();
    const double mx = p["x"].get<double>() + std::cos(th) * st["camera"]["x"].get<double>() -
                      std::sin(th) * st["camera"]["y"].get<double>();
    const double my = p["y"].get<double>() + std::sin(th) * st["camera"]["x"].get<double>() +
                      std::cos(th) * st["camera"]["y"].get<double>();
    return std::remainder(std::atan2(u["y"].get<double>() - my, u["x"].get<double>() - mx) - th,
                          2 * M_PI);
  };
  const double want = bearing(s, user);
  ASSERT_LT(want, -0.8) << "the user is not to the robot's right";

  HttpResult r = Post("/api/v1/labeling", R"({"label": "Somewhere", "kind": "plane"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string id = std::to_string(json::parse(r.body)["id"].get<int>());
  double pan = 0.0, yaw = 0.0, worst_step = 0.0, last_time = 0.0;
  json aim;
  const SimWait panned = WaitSim(kMastPanSimS, [&] {
    s = GetJson("/api/v1/state");
    const double p = s["camera"]["pan"].get<double>();
    const double t = s["sim_time"].get<double>();
    if (last_time > 0 && t > last_time)
      worst_step = std::max(worst_step, std::abs(p - pan) / (t - last_time));
    pan = p;
    last_time = t;
    yaw = s["camera"]["yaw"].get<double>();
    aim = s["camera"]["aim_track"];
    return std::abs(pan - want) < 0.1;
  });
  EXPECT_TRUE(panned) << "the mast did not turn to the user: " << panned.failure;
  EXPECT_NEAR(pan, want, 0.1) << s["camera"].dump();
  EXPECT_NEAR(yaw, pan, 1e-3) << "the field of view does not follow the pan";
  EXPECT_LE(worst_step, 1.5 + 0.1) << "rad/s: faster than the aim's rate limit";
  // The camera aims at the track of the user.
  ASSERT_TRUE(aim.is_number_integer()) << s["camera"].dump();
  bool aimed_at_user = false;
  for (const auto& p : s["people"]) {
    if (p["track_id"] == aim)
      aimed_at_user = std::hypot(p["x"].get<double>() - user["x"].get<double>(),
                                 p["y"].get<double>() - user["y"].get<double>()) < 0.4;
  }
  EXPECT_TRUE(aimed_at_user) << "track " << aim << " is not the user: " << s["people"].dump();
  // The stream carries it too.
  {
    WsClient ws("127.0.0.1", server_.port());
    std::string error;
    ASSERT_TRUE(ws.Connect("/api/v1/stream", &error)) << error;
    bool seen = false;
    for (int i = 0; i < 50 && !seen; ++i) {
      WsMessage m = ws.Read(std::chrono::milliseconds(3000));
      ASSERT_EQ(m.kind, WsMessage::kText) << m.text;
      const json j = json::parse(m.text);
      if (j["type"] != "state") continue;
      EXPECT_NEAR(j["camera"]["pan"].get<double>(), want, 0.15);
      EXPECT_EQ(j["camera"]["aim_track"], aim);
      seen = true;
    }
    EXPECT_TRUE(seen);
  }
  // The session ends: the mast turns back to straight ahead.
  ASSERT_EQ(Post("/api/v1/labeling/" + id + "/cancel", "").status, 200);
  const SimWait back = WaitSim(kMastPanSimS, [&] {
    s = GetJson("/api/v1/state");
    return std::abs(s["camera"]["pan"].get<double>()) < 1e-6;
  });
  EXPECT_TRUE(back) << "the mast did not turn back: " << back.failure;
  EXPECT_NEAR(s["camera"]["pan"].get<double>(), 0.0, 1e-6) << s["camera"].dump();
  EXPECT_TRUE(s["camera"]["aim_track"].is_null());
}

// The office (sim/worlds/office.json) with the robot in front of lab_table_1 facing it and the
// user standing behind the table facing the robot (the paper's Fig. 9 set-up: the table between
// robot and user); the other people are left out. Written next to the database.
std::string TableSceneWorld(const std::filesystem::path& dir) {
  std::ifstream in(SEMNAV_OFFICE_WORLD);
  json w = json::parse(in);
  w["robot"]["start"] = {14.35, 3.55, M_PI / 2};
  json user;
  for (const auto& p : w["people"])
    if (p.value("user", false)) user = p;
  user["start"] = {14.35, 5.6, -M_PI / 2};
  w["people"] = json::array({user});
  w.erase("groups");  // of the people left out
  const std::string path = (dir / "table_scene.json").string();
  std::ofstream(path) << w.dump();
  return path;
}

// The labeling scenario through the API (paper §4.3, Fig. 3, Fig. 5): at the lab table the
// user labels the table top "Table" by pointing (a horizontal plane, not a wall) and then the can
// can_1 "Can" with "Label Object": the table plane is removed, the cans clustered, the pointed one
// chosen by D_mah (an ambiguous gesture is answered like the app's dialog, with the candidate
// nearest the intended can), its ORB model extracted, and an object landmark created near the
// can's true position. "go to Can" finds it; after a restart on the same database the object
// landmark, its label and its model are still there.
TEST_F(ApiLiveTest, LabelsTheTableAndACanByPointingAndKeepsThemAcrossARestart) {
  // This test runs its own server in the table scene.
  client_.reset();
  ASSERT_EQ(server_.Terminate(kExitTimeout), std::optional<int>(0));
  terminated_ = true;
  ServerProcess first;
  char tmpl[] = "/tmp/semnav_api_scene_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::filesystem::path dir = tmpl;
  const std::string db = (dir / "scene.db").string();
  const std::string world = TableSceneWorld(dir);
  ASSERT_EQ(StartServer(first, db, world), "");
  HttpClient c("127.0.0.1", ApiPort(first));
  auto post = [&](const std::string& target, const std::string& body) {
    return c.Request("POST", target, body, {{"Content-Type", "application/json"}});
  };
  auto get = [&](const std::string& target) {
    HttpResult r = c.Request("GET", target);
    EXPECT_EQ(r.status, 200) << target << ": " << r.body;
    return json::parse(r.body, nullptr, false);
  };

  // 1. "Table": the lab table's top (z = 0.75) mapped from the first keyframe.
  json table, planes;
  const SimWait mapped = semnav::testing::WaitFirstKeyframe(first, c, &planes, "?kind=plane");
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  for (const auto& l : planes["landmarks"]) {
    if (std::abs(l["plane"][2].get<double>()) > 0.95 &&
        std::abs(std::abs(l["plane"][3].get<double>()) - 0.75) < 0.05)
      table = l;
  }
  ASSERT_FALSE(table.is_null()) << "lab table top not in the first keyframe: " << planes.dump();
  HttpResult r = post("/api/v1/labeling", R"({"label": "Table", "kind": "plane"})");
  ASSERT_EQ(r.status, 202) << r.body;
  std::string id = std::to_string(json::parse(r.body)["id"].get<int>());
  ASSERT_EQ(
      post("/api/v1/sim/user/point", R"({"target": [14.6, 4.6, 0.75], "duration": 4})").status,
      200);
  json session = AwaitSession(first, c, id);
  ASSERT_EQ(session["state"], "labeled") << session.dump();
  EXPECT_EQ(session["landmark_id"], table["id"]) << session.dump();
  const json tables = get("/api/v1/landmarks?label=Table");
  ASSERT_EQ(tables["landmarks"].size(), 1u);
  EXPECT_EQ(tables["landmarks"][0]["id"], table["id"]);
  EXPECT_EQ(tables["landmarks"][0]["kind"], "plane");

  // 2. "Can": can_1 of office.json, centre (14.30, 4.85), standing on the table (r 3.3 cm,
  // h 12.2 cm).
  const double can_x = 14.30, can_y = 4.85, can_z = 0.75 + 0.061;
  r = post("/api/v1/labeling", R"({"label": "Can", "kind": "object"})");
  ASSERT_EQ(r.status, 202) << r.body;
  const json started = json::parse(r.body);
  EXPECT_EQ(started["kind"], "object");
  id = std::to_string(started["id"].get<int>());
  char point[160];
  std::snprintf(point, sizeof point, R"({"target": [%.3f, %.3f, %.3f], "duration": 4})", can_x,
                can_y, can_z);
  ASSERT_EQ(post("/api/v1/sim/user/point", point).status, 200);
  session = AwaitSession(first, c, id);
  if (session["state"] == "ambiguous") {
    // The user answers the dialog with the can they meant.
    ASSERT_GE(session["candidates"].size(), 2u) << session.dump();
    EXPECT_TRUE(session["candidates"][0]["landmark_id"].is_null());
    EXPECT_EQ(post("/api/v1/labeling/" + id + "/confirm", R"({"landmark_id": 3})").status, 400);
    int best = -1;
    double best_d = 1e9;
    for (const auto& cand : session["candidates"]) {
      const double d = std::hypot(cand["position"][0].get<double>() - can_x,
                                  cand["position"][1].get<double>() - can_y);
      if (d < best_d) best_d = d, best = cand["candidate_id"].get<int>();
    }
    r = post("/api/v1/labeling/" + id + "/confirm",
             "{\"candidate_id\": " + std::to_string(best) + "}");
    ASSERT_EQ(r.status, 200) << r.body;
    session = AwaitSession(first, c, id);
  }
  ASSERT_EQ(session["state"], "labeled") << session.dump();
  ASSERT_TRUE(session["landmark_id"].is_number()) << session.dump();
  const int object_id = session["landmark_id"].get<int>();
  const json obj = get("/api/v1/landmarks/" + std::to_string(object_id));
  EXPECT_EQ(obj["kind"], "object");
  EXPECT_EQ(obj["label"], "Can");
  // The centroid of the visible surface: within the can's radius of its axis, at its height.
  const double horizontal =
      std::hypot(obj["point"][0].get<double>() - can_x, obj["point"][1].get<double>() - can_y);
  EXPECT_LT(horizontal, 0.033) << obj.dump();
  EXPECT_NEAR(obj["point"][2].get<double>(), can_z, 0.04) << obj.dump();
  EXPECT_GE(obj["object"]["keypoints"].get<int>(), 10);
  EXPECT_EQ(obj["object"]["descriptor_type"], "orb");
  const json objects = get("/api/v1/landmarks?kind=object");
  ASSERT_EQ(objects["landmarks"].size(), 1u);
  EXPECT_EQ(objects["landmarks"][0]["id"], object_id);
  // A goal label like any other.
  r = post("/api/v1/tasks", R"({"type": "go_to", "label": "can"})");
  EXPECT_EQ(r.status, 202) << r.body;
  const json task = json::parse(r.body, nullptr, false);
  if (task.contains("id")) {
    post("/api/v1/tasks/" + std::to_string(task["id"].get<int>()) + "/cancel", "");
  }
  ASSERT_EQ(first.Terminate(kExitTimeout), std::optional<int>(0));

  // 3. Restart on the same database: the object landmark and its model come back.
  ServerProcess second;
  ASSERT_EQ(StartServer(second, db, world), "");
  HttpClient c2("127.0.0.1", ApiPort(second));
  HttpResult again = c2.Request("GET", "/api/v1/landmarks/" + std::to_string(object_id));
  ASSERT_EQ(again.status, 200) << again.body;
  const json back = json::parse(again.body);
  EXPECT_EQ(back["kind"], "object");
  EXPECT_EQ(back["label"], "Can");
  EXPECT_EQ(back["point"], obj["point"]);
  EXPECT_EQ(back["object"]["keypoints"], obj["object"]["keypoints"]);
  EXPECT_EQ(back["object"]["box"], obj["object"]["box"]);
  HttpResult t = c2.Request("GET", "/api/v1/landmarks?label=Table");
  EXPECT_EQ(json::parse(t.body)["landmarks"].size(), 1u) << t.body;
  EXPECT_EQ(second.Terminate(kExitTimeout), std::optional<int>(0));
  std::filesystem::remove_all(dir);
}

TEST_F(ApiLiveTest, SigtermWithClientsConnectedExitsZero) {
  WsClient ws("127.0.0.1", server_.port());
  ASSERT_TRUE(ws.Connect("/api/v1/stream"));
  ASSERT_EQ(ws.Read(std::chrono::milliseconds(3000)).kind, WsMessage::kText);
  ASSERT_EQ(GetJson("/api/v1/health")["status"], "ok");  // idle keep-alive connection
  std::thread reader([&ws] {                             // answers the close frame, like a browser
    for (int i = 0; i < 100; ++i) {
      if (ws.Read(std::chrono::milliseconds(3000)).kind != WsMessage::kText) break;
    }
  });
  const auto code = server_.Terminate(kExitTimeout);
  reader.join();
  terminated_ = true;
  EXPECT_EQ(code, std::optional<int>(0));
}

}  // namespace
