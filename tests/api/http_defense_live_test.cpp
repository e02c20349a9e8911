// The HTTP layer against a hostile client, on the real semnav-server: DNS rebinding
// (a foreign Host on the loopback), endless chunk extensions and trailers, silent and trickling
// connections, a connection flood the e-stop must get through, descriptor exhaustion, the
// security headers, and which files the static server hands out. Wall-clock bounds are generous
// hang detectors; what is measured is printed.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server_process.h"

namespace {

using nlohmann::json;
using semnav::testing::ServerProcess;
using Clock = std::chrono::steady_clock;

int Connect(std::uint16_t port, const char* source = nullptr) {
  return semnav::testing::ConnectLoopback(port, source);
}

struct Response {
  int status = 0;    // 0: no answer
  std::string head;  // status line and headers, lower-cased names not applied
  std::string body;
  bool closed = false;  // the server closed the connection
};

// The value of header `name` (case-insensitive) in a response head, or "".
std::string Header(const Response& r, std::string name) {
  std::transform(name.begin(), name.end(), name.begin(), ::tolower);
  std::istringstream in(r.head);
  std::string line;
  while (std::getline(in, line)) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon);
    std::transform(key.begin(), key.end(), key.begin(), ::tolower);
    if (key != name) continue;
    std::string value = line.substr(colon + 1);
    while (!value.empty() && (value.front() == ' ')) value.erase(0, 1);
    while (!value.empty() && (value.back() == '\r' || value.back() == ' ')) value.pop_back();
    return value;
  }
  return "";
}

// Parses what was read so far; true once a complete answer (head + Content-Length body) is in.
bool Parse(const std::string& in, Response* r) {
  const size_t end = in.find("\r\n\r\n");
  if (end == std::string::npos) return false;
  r->head = in.substr(0, end + 2);
  if (std::sscanf(r->head.c_str(), "HTTP/1.1 %d", &r->status) != 1) r->status = -1;
  const std::string length = Header(*r, "content-length");
  const size_t want = length.empty() ? 0 : std::stoul(length);
  if (in.size() < end + 4 + want) return false;
  r->body = in.substr(end + 4, want);
  return true;
}

// Sends `bytes` and reads one answer until it is complete and, with `until_close`, the server
// has closed the connection (bounded by `timeout`).
Response Exchange(int fd, const std::string& bytes, bool until_close = false,
                  std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
  Response r;
  if (send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(bytes.size()))
    return r;
  std::string in;
  bool complete = false;
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0) continue;
    char buf[4096];
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      r.closed = true;
      break;
    }
    in.append(buf, static_cast<size_t>(n));
    complete = Parse(in, &r);
    if (complete && !until_close) break;
  }
  if (!complete) Parse(in, &r);
  return r;
}

// One request on a fresh connection with "Connection: close".
Response Request(std::uint16_t port, const std::string& method, const std::string& target,
                 const std::string& host, const std::string& extra_headers = "",
                 const std::string& body = "",
                 std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
  const int fd = Connect(port);
  if (fd < 0) return {};
  std::string req = method + " " + target + " HTTP/1.1\r\n";
  if (!host.empty()) req += "Host: " + host + "\r\n";
  req += extra_headers + "Connection: close\r\n";
  if (!body.empty() || method == "POST")
    req +=
        "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  req += "\r\n" + body;
  Response r = Exchange(fd, req, /*until_close=*/false, timeout);
  close(fd);
  return r;
}

std::string ErrorCode(const Response& r) {
  const json j = json::parse(r.body, nullptr, false);
  if (j.is_discarded() || !j.contains("error") || !j["error"].contains("code") ||
      !j["error"].contains("message"))
    return "<not an error body: " + r.body + ">";
  return j["error"]["code"].get<std::string>();
}

// True once the server has closed `fd` (EOF or reset) within `timeout`.
bool ClosedWithin(int fd, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0) continue;
    char buf[4096];
    const ssize_t n = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) return true;
  }
  return false;
}

// The server's resident memory (VmRSS), KiB.
long RssKiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// CPU time (user + system, s) of the server's threads named `name`.
double ThreadCpuSeconds(pid_t pid, const std::string& name) {
  double total = 0;
  const std::filesystem::path tasks = "/proc/" + std::to_string(pid) + "/task";
  std::error_code ec;
  for (const auto& t : std::filesystem::directory_iterator(tasks, ec)) {
    std::string comm;
    std::getline(std::ifstream(t.path() / "comm"), comm);
    if (comm != name) continue;
    std::string stat;
    std::getline(std::ifstream(t.path() / "stat"), stat);
    std::istringstream rest(stat.substr(stat.rfind(')') + 2));
    std::string field;
    unsigned long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && rest >> field; ++i) {
      if (i == 14) utime = std::stoul(field);
      if (i == 15) stime = std::stoul(field);
    }
    total += static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  }
  return total;
}

class HttpDefenseLiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/semnav_http_defense_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    server_.Kill();  // whatever the outcome
    std::filesystem::remove_all(dir_);
  }
  void Start(std::vector<std::string> args = {}) {
    args.insert(args.begin(), "--no-camera");
    const std::string error = server_.Start((dir_ / "t.db").string(), args);
    ASSERT_EQ(error, "");
    port_ = server_.port();
    self_ = "127.0.0.1:" + std::to_string(port_);
  }
  std::string EstopRequest() const {
    return "POST /api/v1/estop HTTP/1.1\r\nHost: " + self_ +
           "\r\nContent-Length: 0\r\nConnection: close\r\n\r\n";
  }

  std::filesystem::path dir_;
  ServerProcess server_;
  std::uint16_t port_ = 0;
  std::string self_;  // this server's Host value
};

// DNS rebinding: a page of http://evil.example:PORT whose name now resolves to 127.0.0.1 sends
// its own name as Host (and a matching Origin). Without a token only the loopback's names and
// --allow-origin hosts are served: 421 for HTTP and the WebSocket upgrade alike.
TEST_F(HttpDefenseLiveTest, ForeignHostIsRefusedOnTheLoopbackWithoutAToken) {
  Start({"--allow-origin", "https://ops.example.org"});
  const std::string evil = "evil.example:" + std::to_string(port_);
  const std::string origin = "Origin: http://" + evil + "\r\n";
  for (const auto& [method, target] :
       std::vector<std::pair<std::string, std::string>>{{"GET", "/api/v1/state"},
                                                        {"POST", "/api/v1/auth/ticket"},
                                                        {"POST", "/api/v1/estop"},
                                                        {"GET", "/api/v1/health"},
                                                        {"GET", "/"}}) {
    const Response r = Request(port_, method, target, evil, origin);
    EXPECT_EQ(r.status, 421) << method << " " << target << ": " << r.head << r.body;
    EXPECT_EQ(ErrorCode(r), "misdirected_request") << method << " " << target;
    EXPECT_EQ(Header(r, "content-type"), "application/json");
  }
  const Response no_host = Request(port_, "GET", "/api/v1/state", "");
  EXPECT_EQ(no_host.status, 421) << no_host.head;
  const int ws = Connect(port_);
  ASSERT_GE(ws, 0);
  const Response upgrade =
      Exchange(ws, "GET /api/v1/stream HTTP/1.1\r\nHost: " + evil + "\r\n" + origin +
                       "Connection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\n"
                       "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n");
  close(ws);
  EXPECT_EQ(upgrade.status, 421) << upgrade.head;
  EXPECT_EQ(ErrorCode(upgrade), "misdirected_request");
  // Nothing was done: the e-stop is still off.
  const Response state = Request(port_, "GET", "/api/v1/state", self_);
  ASSERT_EQ(state.status, 200) << state.head;
  EXPECT_EQ(json::parse(state.body)["estop"]["engaged"], false);
  // The loopback's own names, with and without the port, and an allowed origin's host.
  for (const std::string& host :
       {self_, std::string("127.0.0.1"), "localhost:" + std::to_string(port_),
        std::string("LocalHost"), "[::1]:" + std::to_string(port_), std::string("[::1]"),
        std::string("ops.example.org"), std::string("ops.example.org:443")}) {
    EXPECT_EQ(Request(port_, "GET", "/api/v1/health", host).status, 200) << host;
  }
  for (const std::string& host : {std::string("127.0.0.1.evil.example"), std::string("localhost."),
                                  std::string("127.0.0.1:x"), std::string("::1")}) {
    EXPECT_EQ(Request(port_, "GET", "/api/v1/health", host).status, 421) << host;
  }
}

// With a token the Host does not matter (the token is the credential; a page cannot know it).
TEST_F(HttpDefenseLiveTest, TokenModeKeepsItsRulesWhateverTheHost) {
  Start({"--require-token"});
  std::string token;
  std::getline(std::ifstream(dir_ / "t.db.token"), token);
  ASSERT_EQ(token.size(), 64u);
  const std::string evil = "evil.example:" + std::to_string(port_);
  EXPECT_EQ(Request(port_, "GET", "/api/v1/state", evil).status, 401);
  EXPECT_EQ(Request(port_, "GET", "/api/v1/state", evil, "Authorization: Bearer " + token + "\r\n")
                .status,
            200);
}

// Chunked framing Beast 1.74 does not count against its header limit: an endless chunk
// extension, an endless trailer, and endless chunks each with a long extension. Each is answered
// with a 4xx JSON error and closed long before the 16 MiB the client would send; 8 at once do not
// grow the server's memory by more than a few MiB (before: 16 MiB swallowed each, no answer).
TEST_F(HttpDefenseLiveTest, EndlessChunkExtensionsAndTrailersAreCutOff) {
  Start();
  const std::string head =
      "POST /api/v1/cmd_vel HTTP/1.1\r\nHost: " + self_ +
      "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n";
  struct Attack {
    std::string name, prefix, repeat;
  };
  const std::string ext(1000, 'a');
  const std::vector<Attack> attacks = {
      {"chunk extension", head + "1;x=", std::string(4096, 'a')},
      {"trailer", head + "1\r\n{\r\n0\r\nX-Trailer: ", std::string(4096, 'a')},
      {"many trailers", head + "1\r\n{\r\n0\r\n", "X-T: " + std::string(60, 'a') + "\r\n"},
      {"chunks with extensions", head, "1;x=" + ext + "\r\n \r\n"},
      {"chunk-size zeros", head, std::string(4096, '0')},
      {"header line",
       "GET /api/v1/state HTTP/1.1\r\nHost: " + self_ + "\r\nX-Long: ", std::string(4096, 'a')},
  };
  constexpr std::size_t kMaxSend = 16u * 1024 * 1024;
  // Sends the attack until the server answers or kMaxSend; returns the bytes sent then.
  auto run = [&](const Attack& a, Response* answer) -> std::size_t {
    const int fd = Connect(port_);
    if (fd < 0) return 0;
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    std::string out = a.prefix;
    std::size_t sent = 0, offset = 0;
    std::string in;
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    while (Clock::now() < deadline && sent < kMaxSend) {
      pollfd p{fd, POLLIN | POLLOUT, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
        char buf[4096];
        const ssize_t n = recv(fd, buf, sizeof buf, 0);
        if (n > 0) {
          in.append(buf, static_cast<size_t>(n));
          if (Parse(in, answer)) break;
          continue;
        }
        if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) {
          answer->closed = true;
          break;
        }
      }
      if (p.revents & POLLOUT) {
        if (offset == out.size()) {
          out = a.repeat;
          offset = 0;
        }
        const ssize_t n = send(fd, out.data() + offset, out.size() - offset, MSG_NOSIGNAL);
        if (n > 0) {
          offset += static_cast<size_t>(n);
          sent += static_cast<size_t>(n);
        } else if (errno != EAGAIN && errno != EWOULDBLOCK) {
          answer->closed = true;
          break;
        }
      }
    }
    if (answer->status > 0) answer->closed = ClosedWithin(fd, std::chrono::seconds(10));
    close(fd);
    return sent;
  };
  for (const Attack& a : attacks) {
    Response r;
    const std::size_t sent = run(a, &r);
    std::printf("%s: answered %d after %zu bytes sent, closed %d\n", a.name.c_str(), r.status, sent,
                r.closed);
    EXPECT_TRUE(r.status == 400 || r.status == 413 || r.status == 431)
        << a.name << ": " << r.status << " " << r.head;
    EXPECT_NE(ErrorCode(r).front(), '<') << a.name;
    EXPECT_LT(sent, kMaxSend) << a.name;
    EXPECT_TRUE(r.closed) << a.name;
  }
  // Memory: 8 endless extensions at once.
  const long before = RssKiB(server_.pid());
  std::vector<std::thread> threads;
  std::atomic<int> answered{0};
  std::atomic<long> peak{before};
  std::atomic<bool> done{false};
  std::thread sampler([&] {
    while (!done.load()) {
      peak.store(std::max(peak.load(), RssKiB(server_.pid())));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&] {
      Response r;
      run(attacks[0], &r);
      if (r.status >= 400) answered.fetch_add(1);
    });
  }
  for (auto& t : threads) t.join();
  done.store(true);
  sampler.join();
  const long growth = peak.load() - before;
  std::printf(
      "8 endless chunk extensions at once: %d answered, server RSS %ld -> peak %ld KiB "
      "(+%ld KiB)\n",
      answered.load(), before, peak.load(), growth);
  EXPECT_EQ(answered.load(), 8);
  EXPECT_LT(growth, 16 * 1024) << "KiB";
  EXPECT_EQ(Request(port_, "GET", "/api/v1/health", self_).status, 200);
}

// 200 connections that send nothing fill every place; other requests over the limit get 503,
// the e-stop still gets through at once (the lane for connections over the limit), and the
// silent connections are closed on their fixed deadlines: the header timeout (5 s) in the pool,
// the 2 s window in the lane.
TEST_F(HttpDefenseLiveTest, EstopGetsThroughAFloodOfSilentConnections) {
  Start();
  std::vector<int> silent;
  for (int i = 0; i < 200; ++i) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0) << i;
    silent.push_back(fd);
  }
  // The server accepts and admits connections one at a time in the order they were made, so
  // this answer comes once it has taken in all 200 (a generous bound: it only detects a hang).
  const Response other =
      Request(port_, "GET", "/api/v1/health", self_, "", "", std::chrono::milliseconds(60000));
  EXPECT_EQ(other.status, 503) << other.head;
  EXPECT_EQ(ErrorCode(other), "too_many_connections");
  const auto t0 = Clock::now();
  const int fd = Connect(port_);
  ASSERT_GE(fd, 0);
  const Response estop = Exchange(fd, EstopRequest());
  close(fd);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("e-stop through 200 silent connections: %d in %.3f s\n", estop.status, seconds);
  EXPECT_EQ(estop.status, 200) << estop.head << estop.body;
  EXPECT_EQ(estop.body, R"({"engaged":true})");
  EXPECT_LT(seconds, 5.0);
  // The server closes them all, within 6x the header timeout (a loaded machine's scheduling
  // delays; a connection left open is never closed).
  int closed = 0;
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  for (int s : silent)
    closed += ClosedWithin(
        s,
        std::max(std::chrono::milliseconds(0),
                 std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now())));
  const double all_closed = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("silent connections closed by the server: %d of %zu within %.1f s\n", closed,
              silent.size(), all_closed);
  EXPECT_EQ(closed, static_cast<int>(silent.size()));
  for (int s : silent) close(s);
  const Response state = Request(port_, "GET", "/api/v1/state", self_);
  ASSERT_EQ(state.status, 200) << state.head;
  EXPECT_EQ(json::parse(state.body)["estop"]["engaged"], true);
}

// A connection that trickles a byte every 200 ms re-arms no timer: in the pool it is closed at
// the header timeout, over the limit at the end of the lane's window (before: the 30 s request
// timeout, and never in the drain after a 503).
TEST_F(HttpDefenseLiveTest, TricklingConnectionsAreClosedOnFixedDeadlines) {
  Start({"--max-connections", "1"});
  // The server admits connections in the order they were made: the first takes the one place.
  const int pooled = Connect(port_);
  ASSERT_GE(pooled, 0);
  const int over = Connect(port_);
  ASSERT_GE(over, 0);
  const std::string bytes = "GET /api/v1/health HTTP/1.1\r\nX-Slow: " + std::string(4000, 'a');
  const auto t0 = Clock::now();
  double pooled_closed = -1, over_closed = -1;
  for (size_t i = 0; i < bytes.size() && Clock::now() - t0 < std::chrono::seconds(40); ++i) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    for (auto [fd, when] : {std::pair{pooled, &pooled_closed}, std::pair{over, &over_closed}}) {
      if (*when >= 0) continue;
      if (send(fd, &bytes[i], 1, MSG_NOSIGNAL) != 1 ||
          ClosedWithin(fd, std::chrono::milliseconds(0)))
        *when = t;
    }
    if (pooled_closed >= 0 && over_closed >= 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  close(pooled);
  close(over);
  std::printf("trickling: closed after %.1f s in the pool, %.1f s over the limit\n", pooled_closed,
              over_closed);
  // 5x the deadlines (a loaded machine's scheduling delays), the pool's still short of the 30 s
  // request timeout a re-armed timer would end at.
  EXPECT_GE(pooled_closed, 0) << "never closed";
  EXPECT_LT(pooled_closed, 25.0);
  EXPECT_GE(over_closed, 0) << "never closed";
  EXPECT_LT(over_closed, 10.0);
}

// One client address cannot take every place: 64 silent connections from 127.0.0.2 leave
// 127.0.0.1 served, while 127.0.0.2's next request is over its limit (503).
TEST_F(HttpDefenseLiveTest, OneClientAddressCannotTakeEveryPlace) {
  Start();
  std::vector<int> held;
  for (int i = 0; i < 64; ++i) {
    const int fd = Connect(port_, "127.0.0.2");
    ASSERT_GE(fd, 0) << i;
    held.push_back(fd);
  }
  // Connections are admitted in the order they were made: once 127.0.0.1 is answered, the 64
  // before it hold their places.
  EXPECT_EQ(Request(port_, "GET", "/api/v1/health", self_).status, 200);
  const int fd = Connect(port_, "127.0.0.2");
  ASSERT_GE(fd, 0);
  const Response r = Exchange(
      fd, "GET /api/v1/health HTTP/1.1\r\nHost: " + self_ + "\r\nConnection: close\r\n\r\n");
  close(fd);
  EXPECT_EQ(r.status, 503) << r.head;
  EXPECT_EQ(ErrorCode(r), "too_many_connections");
  for (int h : held) close(h);
}

// Out of file descriptors (EMFILE) the accept loop pauses instead of spinning: the io threads
// use little CPU while connections wait in the backlog, and the server serves again once
// descriptors are free.
TEST_F(HttpDefenseLiveTest, OutOfDescriptorsTheAcceptLoopDoesNotSpin) {
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &old), 0);
  rlimit low = old;
  low.rlim_cur = 128;  // inherited by the server
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &low), 0);
  Start({"--max-connections", "1000"});
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &old), 0);
  if (HasFatalFailure()) return;
  std::vector<int> held;
  for (int i = 0; i < 200; ++i) {
    const int fd = Connect(port_, i % 2 ? "127.0.0.3" : "127.0.0.4");
    if (fd >= 0) held.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double cpu0 = ThreadCpuSeconds(server_.pid(), "semnav-io");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double cpu = ThreadCpuSeconds(server_.pid(), "semnav-io") - cpu0;
  std::printf("io threads' CPU over 2 s at EMFILE with %zu connections: %.2f s\n", held.size(),
              cpu);
  EXPECT_LT(cpu, 0.5);
  for (int h : held) close(h);
  bool served = false;
  for (int i = 0; i < 100 && !served; ++i) {
    served = Request(port_, "GET", "/api/v1/health", self_).status == 200;
    if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(served);
}

// Every answer, files and API alike, forbids framing and MIME sniffing and sends no Referer;
// API answers are not cached.
TEST_F(HttpDefenseLiveTest, SecurityHeadersOnEveryAnswer) {
  Start();
  for (const std::string target : {"/", "/index.html", "/app.js", "/style.css", "/nope.js",
                                   "/api/v1/health", "/api/v1/state", "/api/v1/nope"}) {
    const Response r = Request(port_, "GET", target, self_);
    ASSERT_GT(r.status, 0) << target;
    EXPECT_EQ(Header(r, "x-frame-options"), "DENY") << target;
    EXPECT_NE(Header(r, "content-security-policy").find("frame-ancestors 'none'"),
              std::string::npos)
        << target;
    EXPECT_EQ(Header(r, "x-content-type-options"), "nosniff") << target;
    EXPECT_EQ(Header(r, "referrer-policy"), "no-referrer") << target;
    if (target.starts_with("/api/")) {
      EXPECT_EQ(Header(r, "cache-control"), "no-store") << target;
    }
  }
  const Response refused = Request(port_, "POST", "/api/v1/estop", "evil.example");
  EXPECT_EQ(Header(refused, "x-frame-options"), "DENY");
}

// Only the viewer's own files: with the web root on the database's folder, neither the
// database, its journal, the token file, nor any hidden file can be downloaded.
TEST_F(HttpDefenseLiveTest, StaticFilesAreTheViewersOnly) {
  std::filesystem::create_directories(dir_ / ".git");
  std::ofstream(dir_ / "index.html") << "<html>viewer</html>";
  std::ofstream(dir_ / "app.js") << "console.log(1);";
  std::ofstream(dir_ / ".hidden.js") << "secret";
  std::ofstream(dir_ / ".git" / "config") << "secret";
  std::ofstream(dir_ / "notes.txt") << "secret";
  std::ofstream(dir_ / "world.json") << "{}";
  Start({"--require-token", "--web-root", dir_.string()});
  ASSERT_TRUE(std::filesystem::exists(dir_ / "t.db.token"));
  EXPECT_EQ(Request(port_, "GET", "/", self_).status, 200);
  EXPECT_EQ(Request(port_, "GET", "/app.js", self_).status, 200);
  for (const std::string target :
       {"/t.db", "/t.db-wal", "/t.db-shm", "/t.db.token", "/.hidden.js", "/%2ehidden.js",
        "/.git/config", "/notes.txt", "/world.json", "/sub/../t.db"}) {
    const Response r = Request(port_, "GET", target, self_);
    EXPECT_TRUE(r.status == 404 || r.status == 400) << target << ": " << r.status;
    EXPECT_EQ(r.body.find("secret"), std::string::npos) << target;
    EXPECT_EQ(r.body.find("SQLite"), std::string::npos) << target;
  }
}

}  // namespace
