#include "server_process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <regex>

namespace semnav::testing {
namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kStartupTimeout = std::chrono::seconds(60);  // a loaded 2-core build machine

// fork + exec of the server with `args`; the child's stdout (and stderr if asked) on a pipe.
pid_t Spawn(const std::vector<std::string>& args, bool with_stderr, int* read_fd) {
  int fds[2];
  if (pipe(fds) != 0) return -1;
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(SEMNAV_SERVER_PATH));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return -1;
  }
  if (pid == 0) {
    dup2(fds[1], STDOUT_FILENO);
    if (with_stderr) dup2(fds[1], STDERR_FILENO);
    close(fds[0]);
    close(fds[1]);
    execv(SEMNAV_SERVER_PATH, argv.data());
    _exit(127);
  }
  close(fds[1]);
  *read_fd = fds[0];
  return pid;
}

}  // namespace

TempDir::TempDir(const std::string& prefix) {
  std::string tmpl = "/tmp/semnav_" + prefix + "_XXXXXX";
  if (mkdtemp(tmpl.data()) != nullptr) path_ = tmpl;
}

TempDir::~TempDir() {
  if (!path_.empty()) std::filesystem::remove_all(path_);
}

ServerProcess::~ServerProcess() {
  Kill();
  if (!dir_.empty()) std::filesystem::remove_all(dir_);
}

std::string ServerProcess::Start(const std::string& db_path,
                                 const std::vector<std::string>& extra_args, std::uint16_t port) {
  if (pid_ > 0) return "already running";
  db_ = db_path;
  if (db_.empty()) {
    if (dir_.empty()) {
      char tmpl[] = "/tmp/semnav_api_live_XXXXXX";
      if (!mkdtemp(tmpl)) return "mkdtemp failed";
      dir_ = tmpl;
    }
    db_ = (dir_ / "t.db").string();
  }
  std::vector<std::string> args = {"--port", std::to_string(port), "--db",
                                   db_,      "--realtime-factor",  "1"};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  output_.clear();
  pid_ = Spawn(args, /*with_stderr=*/false, &fd_);
  if (pid_ < 0) return "fork failed";
  const std::regex listening(R"(semnav-server listening on http://127\.0\.0\.1:(\d+)/)");
  const auto deadline = Clock::now() + kStartupTimeout;
  std::string line;
  while (Clock::now() < deadline) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 200) <= 0) continue;
    char c;
    const ssize_t n = read(fd_, &c, 1);
    if (n <= 0) return "server exited before listening; output: " + output_;
    output_.push_back(c);
    if (c != '\n') {
      line.push_back(c);
      continue;
    }
    std::smatch m;
    if (std::regex_search(line, m, listening)) {
      port_ = static_cast<std::uint16_t>(std::stoi(m[1]));
      drain_ = std::thread([this] { Drain(); });
      return "";
    }
    line.clear();
  }
  return "no listening line within the startup timeout; output: " + output_;
}

std::optional<int> ServerProcess::Terminate(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return std::nullopt;
  kill(pid_, SIGTERM);
  const auto deadline = Clock::now() + timeout;
  int status = 0;
  while (Clock::now() < deadline) {
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      pid_ = -1;
      Reset();
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return std::nullopt;
}

bool ServerProcess::Alive() {
  if (pid_ <= 0) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) != pid_) return true;
  exit_status_ = WIFEXITED(status) ? "exit code " + std::to_string(WEXITSTATUS(status))
                                   : "signal " + std::to_string(WTERMSIG(status));
  pid_ = -1;
  Reset();
  return false;
}

void ServerProcess::Kill() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  Reset();
}

void ServerProcess::Reset() {
  if (drain_.joinable()) drain_.join();  // the pipe reaches EOF once the child is gone
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

void ServerProcess::Drain() {
  char buf[4096];
  while (read(fd_, buf, sizeof buf) > 0) {
  }
}

SimWait WaitSim(ServerProcess& server, double sim_budget, const std::function<bool()>& done,
                std::chrono::milliseconds poll) {
  const auto exited = [&server]() -> std::string {
    return server.Alive() ? "" : "the server exited (" + server.exit_status() + ")";
  };
  return WaitSim("127.0.0.1", server.port(), exited, sim_budget, done, poll);
}

SimWait WaitSim(const std::string& host, std::uint16_t port,
                const std::function<std::string()>& exited, double sim_budget,
                const std::function<bool()>& done, std::chrono::milliseconds poll) {
  SimWait w;
  api::testing::HttpClient clock(host, port);
  std::optional<double> start;  // sim_time at the first reading
  std::string clock_error;
  const auto wall_start = Clock::now();
  const auto wall_s = [&] {
    return std::chrono::duration<double>(Clock::now() - wall_start).count();
  };
  const auto fail = [&](const std::string& why) {
    char when[160];
    std::snprintf(when, sizeof when, " (after %.1f s of simulated time, %.1f s of wall time)",
                  w.sim_s, wall_s());
    w.failure = why + when;
    w.wall_s = wall_s();
    return w;
  };
  for (;;) {
    if (const std::string gone = exited(); !gone.empty()) return fail(gone);
    const api::testing::HttpResult r = clock.Request("GET", "/api/v1/health");
    const nlohmann::json h = nlohmann::json::parse(r.body, nullptr, false);
    if (r.ok && r.status == 200 && h.is_object() && h["sim_time"].is_number()) {
      const double now = h["sim_time"].get<double>();
      if (!start) start = now;
      w.sim_s = now - *start;
    } else {
      clock_error = r.ok ? "health answered " + std::to_string(r.status) : r.error;
    }
    if (done()) {
      w.ok = true;
      w.wall_s = wall_s();
      return w;
    }
    if (start && w.sim_s > sim_budget) {
      char budget[96];
      std::snprintf(budget, sizeof budget, "not within %.1f s of simulated time", sim_budget);
      return fail(budget);
    }
    if (Clock::now() - wall_start > kHangTimeout) {
      char why[160];
      std::snprintf(why, sizeof why, "the wall-clock safety net (%lld s) ran out",
                    static_cast<long long>(std::chrono::seconds(kHangTimeout).count()));
      std::string text = why;
      if (sim_budget != kNoSimBound) {
        std::snprintf(why, sizeof why, " before %.1f s of simulated time had passed", sim_budget);
        text += why;
      }
      text += ": the server hangs or crawls";
      return fail(text + (clock_error.empty() ? "" : "; last clock error: " + clock_error));
    }
    std::this_thread::sleep_for(poll);
  }
}

SimWait WaitFirstKeyframe(ServerProcess& server, api::testing::HttpClient& http,
                          nlohmann::json* landmarks, const std::string& query) {
  return WaitSim(server, kNoSimBound, [&] {
    const api::testing::HttpResult r = http.Request("GET", "/api/v1/landmarks" + query);
    *landmarks = nlohmann::json::parse(r.body, nullptr, false);
    const nlohmann::json& m = *landmarks;
    return r.status == 200 && m.is_object() && m.contains("keyframes") &&
           m["keyframes"].is_number() && m["keyframes"].get<int>() >= 1;
  });
}

int ConnectLoopback(std::uint16_t port, const char* source) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  if (source) {
    sockaddr_in local{};
    local.sin_family = AF_INET;
    if (inet_pton(AF_INET, source, &local.sin_addr) != 1 ||
        bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
      close(fd);
      return -1;
    }
  }
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

ServerExit RunServerToExit(const std::vector<std::string>& args,
                           std::chrono::milliseconds timeout) {
  ServerExit out;
  int fd = -1;
  const pid_t pid = Spawn(args, /*with_stderr=*/true, &fd);
  if (pid < 0) return out;
  const auto deadline = Clock::now() + timeout;
  char buf[4096];
  while (Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    out.output.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  int status = 0;
  pid_t r = 0;
  while (Clock::now() < deadline && (r = waitpid(pid, &status, WNOHANG)) == 0)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (r != pid) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    return out;
  }
  if (WIFEXITED(status)) out.code = WEXITSTATUS(status);
  return out;
}

}  // namespace semnav::testing
