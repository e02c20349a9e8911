// The application-level defences, against the real binary: an empty or blank token file refuses
// to start; the token goes to a terminal only; health without the token names no file; a flood
// of label writes on a locked database stalls no other request.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "semnav/storage/database.h"
#include "server_process.h"
#include "test_client.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::api::testing::HttpResult;
using semnav::testing::RunServerToExit;
using semnav::testing::ServerProcess;
using Clock = std::chrono::steady_clock;

struct TempDir : semnav::testing::TempDir {
  TempDir() : semnav::testing::TempDir("appsec") {}
};

void WriteFile(const fs::path& p, const std::string& text, mode_t mode) {
  std::ofstream(p, std::ios::binary) << text;
  ASSERT_EQ(chmod(p.c_str(), mode), 0);
}

std::string ReadFirstLine(const fs::path& p) {
  std::string line;
  std::getline(std::ifstream(p), line);
  return line;
}

// A server started on a pseudo-terminal (its stdout is a tty) or a pipe, read until the line
// after "Ctrl-C stops)" or its exit; SIGKILLed and reaped by the destructor whatever happened.
class Spawned {
 public:
  Spawned(const std::vector<std::string>& args, bool tty) {
    std::vector<char*> argv{const_cast<char*>(SEMNAV_SERVER_PATH)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (tty) {
      pid_ = forkpty(&fd_, nullptr, nullptr, nullptr);
      if (pid_ == 0) {
        execv(SEMNAV_SERVER_PATH, argv.data());
        _exit(127);
      }
    } else {
      int fds[2];
      if (pipe(fds) != 0) return;
      pid_ = fork();
      if (pid_ == 0) {
        dup2(fds[1], STDOUT_FILENO);
        dup2(fds[1], STDERR_FILENO);
        close(fds[0]);
        close(fds[1]);
        execv(SEMNAV_SERVER_PATH, argv.data());
        _exit(127);
      }
      close(fds[1]);
      fd_ = fds[0];
    }
    const auto deadline = Clock::now() + std::chrono::seconds(90);
    while (Clock::now() < deadline) {
      const size_t mark = output_.find("Ctrl-C stops)");
      if (mark != std::string::npos &&
          output_.find('\n', output_.find('\n', mark) + 1) != std::string::npos)
        break;  // the token line follows the viewer line
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) {
        if (mark != std::string::npos && Clock::now() > deadline - std::chrono::seconds(85))
          break;  // no token line
        continue;
      }
      char buf[1024];
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) break;
      output_.append(buf, static_cast<size_t>(n));
    }
  }
  ~Spawned() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  const std::string& output() const { return output_; }
  bool listening() const { return output_.find("listening on http://") != std::string::npos; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string output_;
};

std::vector<std::string> TokenArgs(const TempDir& dir) {
  return {"--host", "0.0.0.0", "--port", "0", "--no-camera", "--db", (dir / "t.db").string()};
}

// Reported: "an empty or whitespace-only token file with --host 0.0.0.0: GET /api/v1/state 200
// with no token". It must refuse to start (exit code 2) and say why.
TEST(AppSecurityLive, EmptyOrBlankTokenFileRefusesToStart) {
  for (const std::string content : {std::string(""), std::string(" \t \r\n\n  \n"),
                                    std::string("\n4f3c0a2b9d8e7f6a5b4c3d2e1f0a9b8c\n")}) {
    TempDir dir;
    WriteFile(dir / "t.db.token", content, 0600);
    const auto run = RunServerToExit(TokenArgs(dir), std::chrono::seconds(90));
    EXPECT_EQ(run.code, std::optional<int>(2)) << "token file '" << content << "'\n" << run.output;
    EXPECT_NE(run.output.find("is empty or blank: refusing to start without an API token"),
              std::string::npos)
        << run.output;
    EXPECT_EQ(run.output.find("listening on"), std::string::npos) << run.output;
  }
  TempDir dir;  // a token too short to be one
  WriteFile(dir / "t.db.token", "abc\n", 0600);
  const auto run = RunServerToExit(TokenArgs(dir), std::chrono::seconds(90));
  EXPECT_EQ(run.code, std::optional<int>(2)) << run.output;
  EXPECT_NE(run.output.find("holds no usable token"), std::string::npos) << run.output;
}

// The generated token is printed to a terminal only; to a pipe (journald, container logs) only
// where it is stored.
TEST(AppSecurityLive, TokenPrintedToATerminalOnly) {
  {
    TempDir dir;
    Spawned piped(TokenArgs(dir), /*tty=*/false);
    ASSERT_TRUE(piped.listening()) << piped.output();
    const std::string token = ReadFirstLine(dir / "t.db.token");
    ASSERT_EQ(token.size(), 64u);
    EXPECT_EQ(piped.output().find(token), std::string::npos) << piped.output();
    EXPECT_NE(
        piped.output().find("API token generated and stored in " + (dir / "t.db.token").string() +
                            " (mode 0600); not printed because stdout is not a terminal"),
        std::string::npos)
        << piped.output();
  }
  TempDir dir;
  Spawned tty(TokenArgs(dir), /*tty=*/true);
  ASSERT_TRUE(tty.listening()) << tty.output();
  const std::string token = ReadFirstLine(dir / "t.db.token");
  ASSERT_EQ(token.size(), 64u);
  EXPECT_NE(tty.output().find("API token (shown once; stored in " + (dir / "t.db.token").string() +
                              ", mode 0600): " + token),
            std::string::npos)
      << tty.output();
}

// GET /api/v1/health is open to anyone: without the token it names no file.
TEST(AppSecurityLive, HealthWithoutTheTokenShowsNoPaths) {
  TempDir dir;
  Spawned server(TokenArgs(dir), /*tty=*/false);
  ASSERT_TRUE(server.listening()) << server.output();
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(server.output(), m, std::regex(R"(listening on http://[^:]+:(\d+)/)")));
  const auto port = static_cast<std::uint16_t>(std::stoi(m[1]));
  const std::string db = (dir / "t.db").string();
  const std::string token = ReadFirstLine(dir / "t.db.token");
  ASSERT_EQ(token.size(), 64u);
  HttpClient client("127.0.0.1", port);
  const HttpResult open = client.Request("GET", "/api/v1/health");
  ASSERT_EQ(open.status, 200) << open.body;
  EXPECT_EQ(open.body.find(db), std::string::npos) << open.body;
  EXPECT_EQ(open.body.find("/tmp/"), std::string::npos) << open.body;
  EXPECT_EQ(json::parse(open.body)["database"], "") << open.body;
  const HttpResult authed =
      client.Request("GET", "/api/v1/health", "", {{"Authorization", "Bearer " + token}});
  ASSERT_EQ(authed.status, 200) << authed.body;
  EXPECT_EQ(json::parse(authed.body)["database"], db) << authed.body;
}

// Three unlabeled point landmarks (ids 0..2) in the built-in world "office".
void SeedLandmarks(const std::string& path) {
  auto db = semnav::storage::Database::Open(path);
  ASSERT_TRUE(db) << db.error().message;
  std::vector<semnav::slam::Landmark> lms;
  for (int i = 0; i < 3; ++i) {
    semnav::slam::Landmark l;
    l.id = i;
    l.kind = semnav::slam::LandmarkKind::kPoint;
    l.point = Eigen::Vector3d(1.0 + 0.5 * i, -2.0, 0.8);
    l.covariance_diag = Eigen::Vector3d(1e-4, 1e-4, 1e-4);
    l.first_seen = 1.0;
    l.last_seen = 2.0;
    l.observations = 5;
    lms.push_back(l);
  }
  ASSERT_TRUE((*db)->SaveLandmarks("office", lms));
  ASSERT_TRUE((*db)->Close());
}

// A label write held the publish lock across an fsync on a thread of its own, and a timed
// out request's future then blocked the io thread. With the database locked by another process
// (each write waits --db-busy-timeout), a flood of label writes must not stall other requests:
// writes beyond the bounded queue are answered 503 at once, the others 503 on time, never run.
TEST(AppSecurityLive, LabelWriteFloodOnALockedDatabaseStallsNoOtherRequest) {
  TempDir dir;
  const std::string db = (dir / "flood.db").string();
  SeedLandmarks(db);
  ServerProcess server;
  ASSERT_EQ(server.Start(db, {"--db-busy-timeout", "1.5"}), "");
  HttpClient client("127.0.0.1", server.port());
  const auto patch = [&](HttpClient& c, const std::string& label) {
    return c.Request("PATCH", "/api/v1/landmarks/0", json{{"label", label}}.dump(),
                     {{"Content-Type", "application/json"}}, std::chrono::milliseconds(60000));
  };
  ASSERT_EQ(patch(client, "Kitchen").status, 200);

  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &other), SQLITE_OK);
  struct Unlock {
    sqlite3* db;
    ~Unlock() {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      sqlite3_close(db);
    }
  } unlock{other};
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);

  constexpr int kWriters = 40;
  std::vector<HttpResult> results(kWriters);
  std::vector<double> seconds(kWriters);
  std::vector<std::thread> writers;
  for (int i = 0; i < kWriters; ++i) {
    writers.emplace_back([&, i] {
      HttpClient c("127.0.0.1", server.port());
      const auto t0 = Clock::now();
      results[i] = patch(c, "Flood");
      seconds[i] = std::chrono::duration<double>(Clock::now() - t0).count();
    });
  }
  // Meanwhile other requests are answered promptly (a generous bound: 3 s each; a stalled io
  // thread keeps them waiting for the writes, 1.5 s each).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  double slowest_read = 0.0;
  int reads_ok = 0;
  for (int i = 0; i < 15; ++i) {
    HttpClient reader("127.0.0.1", server.port());
    const auto t0 = Clock::now();
    const HttpResult r =
        reader.Request("GET", "/api/v1/state", "", {}, std::chrono::milliseconds(3000));
    slowest_read = std::max(slowest_read, std::chrono::duration<double>(Clock::now() - t0).count());
    if (r.status == 200) ++reads_ok;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (auto& t : writers) t.join();
  EXPECT_EQ(reads_ok, 15) << "GET /api/v1/state stalled behind the label writes; slowest "
                          << slowest_read << " s";
  EXPECT_LT(slowest_read, 3.0);
  int refused_at_once = 0;
  // A write the label writer had started when its client's time ran out is answered "may have
  // taken effect": its outcome is unknown to the client (it fails here while the lock is held).
  int outcome_unknown = 0;
  for (int i = 0; i < kWriters; ++i) {
    EXPECT_EQ(results[i].status, 503) << results[i].body;
    EXPECT_LT(seconds[i], 10.0) << results[i].body;
    if (results[i].body.find("too many label writes") != std::string::npos) ++refused_at_once;
    if (results[i].body.find("may have taken effect") != std::string::npos) ++outcome_unknown;
  }
  EXPECT_GT(refused_at_once, 0) << "the label-write queue is not bounded";
  std::cout << "label flood: " << refused_at_once << " of " << kWriters
            << " refused at once (queue full), " << outcome_unknown
            << " with an unknown outcome; slowest GET /state " << slowest_read << " s\n";

  // A started write still waiting for the lock fails within its busy timeout (1.5 s): hold the
  // lock beyond it, so that only a write whose client was told "may have taken effect" and that
  // a loaded machine kept from failing for 3 s more can still land after the unlock.
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  // The writes answered "not executed" or "too many" never ran: the label is still the
  // acknowledged one.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const json served =
      json::parse(client.Request("GET", "/api/v1/landmarks/0").body, nullptr, false);
  const std::string label = served.value("label", "?");
  if (outcome_unknown == 0)
    EXPECT_EQ(label, "Kitchen");
  else
    EXPECT_TRUE(label == "Kitchen" || label == "Flood")
        << label << " (" << outcome_unknown << " writes answered 'may have taken effect')";
  EXPECT_EQ(patch(client, "Pantry").status, 200);  // and writing works again
  EXPECT_EQ(server.Terminate(std::chrono::milliseconds(10000)), std::optional<int>(0));
}

}  // namespace
