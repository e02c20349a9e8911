// Hostile input against the live server: every endpoint of
// openapi.yaml that takes a body or parameters gets NaN / Infinity literals, +-1e308, wrong
// types, missing and unknown fields, 10,000-deep nesting, a 10 MB body, invalid UTF-8 and huge
// ids. Every answer must be a 4xx {"error": {"code", "message"}} JSON error, the server must keep
// serving, and a label stored before the sweep must be intact after it.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "server_process.h"
#include "test_client.h"

namespace {

using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::api::testing::HttpResult;
using semnav::testing::kExitTimeout;
using semnav::testing::ServerProcess;
using semnav::testing::SimWait;

struct Endpoint {
  std::string method, target;
  json valid;  // a well-formed body (the hostile variants are derived from it)
};

std::string Deep(int depth, const std::string& open, const std::string& close) {
  std::string s;
  s.reserve(depth * (open.size() + close.size()));
  for (int i = 0; i < depth; ++i) s += open;
  for (int i = 0; i < depth; ++i) s += close;
  return s;
}

// Every numeric leaf of `j` replaced by `literal` (raw JSON text, e.g. "NaN" or "1e308"), one
// leaf at a time; strings and booleans replaced by a number, numbers by a string (wrong types).
void Mutations(const json& j, const std::string& path, std::vector<std::string>& out,
               const json& root) {
  auto with = [&](const std::string& raw) {
    // Put a unique marker into the copy, then splice the raw literal into the text.
    json copy = root;
    copy[json::json_pointer(path)] = "@@MARK@@";
    std::string text = copy.dump();
    text.replace(text.find("\"@@MARK@@\""), 10, raw);
    out.push_back(text);
  };
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) Mutations(v, path + "/" + k, out, root);
    return;
  }
  if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      Mutations(j[i], path + "/" + std::to_string(i), out, root);
    return;
  }
  if (path.empty()) return;
  if (j.is_number()) {
    for (const char* raw : {"NaN", "Infinity", "-Infinity", "1e308", "-1e308", "1e309", "\"1\"",
                            "true", "[]", "{}", "99999999999999999999999"})
      with(raw);
  } else if (j.is_string()) {
    for (const char* raw : {"1", "1e308", "NaN", "true", "[\"a\"]", "{}"}) with(raw);
    with("\"\xff\xfe\xc3\x28\"");  // invalid UTF-8 inside the string
  } else if (j.is_boolean()) {
    for (const char* raw : {"1", "\"true\"", "NaN"}) with(raw);
  }
}

// POSTs a `size`-byte body on a raw socket, reading while writing: the server answers 413 as
// soon as it has the headers and closes after a bounded drain, so a client that only reads
// after writing everything would lose the answer to the reset. Returns the bytes read.
std::string PostHuge(std::uint16_t port, const std::string& method, const std::string& target,
                     std::size_t size) {
  const int fd = semnav::testing::ConnectLoopback(port);
  if (fd < 0) return "";
  std::string out = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: " +
                    "application/json\r\nContent-Length: " + std::to_string(size) + "\r\n\r\n";
  out.append(size, ' ');
  std::size_t sent = 0;
  std::string in;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, static_cast<short>(POLLIN | (sent < out.size() ? POLLOUT : 0)), 0};
    if (poll(&p, 1, 200) <= 0) continue;
    if (p.revents & POLLIN) {
      char buf[4096];
      const ssize_t n = recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      in.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (p.revents & POLLOUT) {
      const ssize_t n = send(fd, out.data() + sent, std::min<std::size_t>(out.size() - sent, 65536),
                             MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += static_cast<std::size_t>(n);
    } else if (p.revents & (POLLERR | POLLHUP)) {
      break;
    }
  }
  close(fd);
  return in;
}

class ApiHostileInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(server_.Start(), "");
    client_ = std::make_unique<HttpClient>("127.0.0.1", server_.port());
  }
  void TearDown() override {
    client_.reset();
    EXPECT_EQ(server_.Terminate(kExitTimeout), std::optional<int>(0));
  }

  HttpResult Send(const std::string& method, const std::string& target, const std::string& body) {
    std::map<std::string, std::string> headers;
    if (!body.empty()) headers["Content-Type"] = "application/json";
    return client_->Request(method, target, body, headers, std::chrono::seconds(10));
  }
  // The answer must be a 4xx JSON error.
  void Expect4xx(const std::string& method, const std::string& target, const std::string& body) {
    const HttpResult r = Send(method, target, body);
    const std::string what = method + " " + target + " " + body.substr(0, 120);
    ASSERT_TRUE(r.ok) << what << ": " << r.error;
    EXPECT_GE(r.status, 400) << what << ": " << r.body;
    EXPECT_LT(r.status, 500) << what << ": " << r.body;
    EXPECT_EQ(r.headers.count("content-type") ? r.headers.at("content-type") : "",
              "application/json")
        << what;
    const json j = json::parse(r.body, nullptr, false);
    EXPECT_TRUE(!j.is_discarded() && j.contains("error") && j["error"]["code"].is_string() &&
                j["error"]["message"].is_string())
        << what << ": " << r.body;
    ++checked_;
  }

  ServerProcess server_;
  std::unique_ptr<HttpClient> client_;
  int checked_ = 0;
};

TEST_F(ApiHostileInputTest, EveryEndpointAnswers4xxAndTheLabelSurvives) {
  // A label first (it must be intact after the sweep).
  json m;
  const SimWait mapped = semnav::testing::WaitFirstKeyframe(server_, *client_, &m);
  ASSERT_TRUE(mapped) << "no keyframe: " << mapped.failure;
  ASSERT_FALSE(m["landmarks"].empty()) << "the first keyframe mapped nothing: " << m.dump();
  const int id = m["landmarks"][0]["id"].get<int>();
  const std::string lm = "/api/v1/landmarks/" + std::to_string(id);
  const HttpResult labeled = Send("PATCH", lm, R"({"label": "Kitchen"})");
  ASSERT_EQ(labeled.status, 200) << labeled.body;

  const std::vector<Endpoint> endpoints = {
      {"POST", "/api/v1/cmd_vel", {{"linear", 0.1}, {"angular", 0.0}}},
      {"PATCH", lm, {{"label", "Kitchen"}}},
      {"POST", "/api/v1/labeling", {{"label", "North Wall"}, {"kind", "plane"}}},
      {"POST", "/api/v1/labeling/1/confirm", {{"candidate_id", 0}}},
      {"POST", "/api/v1/sim/user/point", {{"target", {4.9, 1.2, 1.0}}, {"duration", 2.0}}},
      {"POST", "/api/v1/sim/user/walk", {{"to", {6.0, 0.0}}}},
      {"POST",
       "/api/v1/sim/user/hold_door",
       {{"door", "door_211"},
        {"duration", 5.0},
        {"point", {8.3, -2.6, 0.0}},
        {"point_duration", 2.0}}},
      {"POST", "/api/v1/tasks", {{"type", "follow"}, {"person_id", 1}, {"context_aware", true}}},
      {"POST",
       "/api/v1/tasks",
       {{"type", "go_to"}, {"pose", {{"x", 1.0}, {"y", 2.0}, {"theta", 0.5}}}}},
      {"POST", "/api/v1/tasks", {{"type", "go_to"}, {"landmark_id", id}}},
  };
  const std::string deep_array = Deep(10000, "[", "]");
  const std::string deep_object = Deep(10000, "{\"a\":", "}");
  for (const auto& e : endpoints) {
    SCOPED_TRACE(e.method + " " + e.target);
    std::vector<std::string> bodies;
    Mutations(e.valid, "", bodies, e.valid);
    // Unknown fields (policy: refused, see openapi.yaml).
    json unknown = e.valid;
    unknown["bogus"] = 1;
    bodies.push_back(unknown.dump());
    json unknown_nested = e.valid;
    unknown_nested["extra"] = {{"deep", true}};
    bodies.push_back(unknown_nested.dump());
    for (const char* raw : {"", "{}", "[]", "null", "1e308", "\"x\"", "NaN", "Infinity",
                            "{\"linear\": NaN}", "{", "{\"a\":1,}", "\xff\xfe"})
      bodies.push_back(raw);
    bodies.push_back(deep_array);
    bodies.push_back(deep_object);
    bodies.push_back("{\"label\": " + deep_array + "}");
    for (const auto& body : bodies) Expect4xx(e.method, e.target, body);
    // Required fields: the body with each top-level field removed must be refused unless the
    // field is optional.
    for (const auto& [k, v] : e.valid.items()) {
      static const std::vector<std::string> optional = {"duration", "person_id", "context_aware",
                                                        "kind",     "point",     "point_duration"};
      if (std::find(optional.begin(), optional.end(), k) != optional.end()) continue;
      json missing = e.valid;
      missing.erase(k);
      Expect4xx(e.method, e.target, missing.dump());
    }
    // 10 MB: 413 with the error body.
    const std::string huge = PostHuge(server_.port(), e.method, e.target, 10 * 1024 * 1024);
    EXPECT_EQ(huge.rfind("HTTP/1.1 413", 0), 0u) << huge.substr(0, 200);
    EXPECT_NE(huge.find("\"payload_too_large\""), std::string::npos) << huge.substr(0, 400);
    ++checked_;
  }
  // Parameters: ids in paths, query values.
  for (const std::string& bad_id :
       {"99999999999999999999999", "-1", "1e308", "NaN", "Infinity", "0x10", "%FF", "1.5", "abc"}) {
    Expect4xx("GET", "/api/v1/landmarks/" + bad_id, "");
    Expect4xx("PATCH", "/api/v1/landmarks/" + bad_id, R"({"label": "x"})");
    Expect4xx("DELETE", "/api/v1/landmarks/" + bad_id + "/label", "");
    Expect4xx("GET", "/api/v1/labeling/" + bad_id, "");
    Expect4xx("POST", "/api/v1/labeling/" + bad_id + "/confirm", R"({"candidate_id": 0})");
    Expect4xx("POST", "/api/v1/labeling/" + bad_id + "/cancel", "");
    Expect4xx("GET", "/api/v1/tasks/" + bad_id, "");
    Expect4xx("POST", "/api/v1/tasks/" + bad_id + "/cancel", "");
  }
  Expect4xx("GET", "/api/v1/tasks/18446744073709551615", "");  // no such task
  Expect4xx("GET", "/api/v1/landmarks/2147483647", "");        // no such landmark
  for (const std::string& q :
       {"scan=NaN", "scan=2", "scan=1e308", "scan=%FF", "bogus=1", "scan=1&bogus=1"})
    Expect4xx("GET", "/api/v1/state?" + q, "");
  for (const std::string& q :
       {"kind=NaN", "kind=1e308", "kind=%FF", "label=%FF", "label=%E2%82", "label=%zz", "bogus=1"})
    Expect4xx("GET", "/api/v1/landmarks?" + q, "");
  Expect4xx("GET", "/api/v1/health?bogus=1", "");

  // Still serving, and the label is intact.
  const HttpResult health = Send("GET", "/api/v1/health", "");
  EXPECT_EQ(health.status, 200) << health.body;
  const HttpResult after = Send("GET", lm, "");
  ASSERT_EQ(after.status, 200) << after.body;
  EXPECT_EQ(json::parse(after.body)["label"], "Kitchen");
  std::printf("hostile input: %d requests, all answered 4xx JSON\n", checked_);
}

}  // namespace
