#include "pg_test_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace semnav::testing {
namespace {

namespace fs = std::filesystem;

// A free TCP port on 127.0.0.1 (0 on failure).
int FreeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return 0;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

std::string Tail(const std::string& path, std::size_t bytes) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  return s.size() > bytes ? s.substr(s.size() - bytes) : s;
}

}  // namespace

std::optional<std::string> FindPostgresBinDir() {
  const auto usable = [](const fs::path& d) {
    return fs::exists(d / "initdb") && fs::exists(d / "pg_ctl");
  };
  if (const char* env = std::getenv("SEMNAV_PG_BINDIR"); env != nullptr && *env != '\0')
    return usable(env) ? std::optional<std::string>(env) : std::nullopt;
  std::error_code ec;
  std::vector<std::pair<int, fs::path>> found;
  for (const auto& e : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    const fs::path bin = e.path() / "bin";
    const std::string v = e.path().filename().string();
    if (usable(bin) && !v.empty() && std::all_of(v.begin(), v.end(), ::isdigit))
      found.emplace_back(std::stoi(v), bin);
  }
  if (found.empty()) return std::nullopt;
  std::sort(found.begin(), found.end());
  return found.back().second.string();
}

Result<std::unique_ptr<PgTestServer>> PgTestServer::Start() {
  auto bindir = FindPostgresBinDir();
  if (!bindir)
    return MakeError(ErrorCode::kNotFound,
                     "PostgreSQL server programs not found (no /usr/lib/postgresql/*/bin/initdb; "
                     "apt-get install postgresql, or set SEMNAV_PG_BINDIR)");
  std::unique_ptr<PgTestServer> s(new PgTestServer());
  s->bindir_ = *bindir;
  s->as_root_ = ::geteuid() == 0;
  const passwd* pg = s->as_root_ ? ::getpwnam("postgres") : nullptr;
  if (s->as_root_ && pg == nullptr)
    return MakeError(ErrorCode::kNotFound,
                     "running as root and there is no `postgres` user to run the server as");

  std::string tmpl = (fs::temp_directory_path() / "semnav_pg_XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr)
    return MakeError(ErrorCode::kIo, "cannot create a temporary folder for PostgreSQL");
  s->dir_ = tmpl;
  if (pg != nullptr && ::chown(s->dir_.c_str(), pg->pw_uid, pg->pw_gid) != 0)
    return MakeError(ErrorCode::kIo, "cannot hand " + s->dir_ + " to the postgres user");

  // The watchdog: its own session (a CTest timeout killing the test's process group leaves it),
  // blocked reading a pipe whose only write end is this process's; at EOF (Stop(), or this
  // process gone however it ended) it stops the server and removes the folder.
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return MakeError(ErrorCode::kIo, "cannot create a pipe");
  const std::string stop =
      "'" + s->bindir_ + "/pg_ctl' -D '" + s->dir_ + "/data' -m immediate stop >/dev/null 2>&1";
  const std::string script = "read _ ; " +
                             (s->as_root_ ? "su postgres -s /bin/sh -c \"" + stop + "\"" : stop) +
                             " ; rm -rf '" + s->dir_ + "'";
  const pid_t pid = ::fork();
  if (pid < 0) return MakeError(ErrorCode::kIo, "cannot fork the watchdog");
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::setsid();
    ::dup2(fds[0], 0);
    ::execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[0]);
  s->watchdog_fd_ = fds[1];
  s->watchdog_ = pid;

  const std::string initdb = "'" + s->bindir_ + "/initdb' -D '" + s->dir_ +
                             "/data' -A trust -U postgres --no-sync -E UTF8 --locale=C.UTF-8 > '" +
                             s->dir_ + "/initdb.log' 2>&1";
  if (auto st = s->RunAsServerUser(initdb); !st)
    return MakeError(ErrorCode::kUnavailable,
                     "initdb failed: " + Tail(s->dir_ + "/initdb.log", 800));
  // A port taken by someone else between the probe and the start: try another.
  Status started = OkStatus();
  for (int attempt = 0; attempt < 3; ++attempt) {
    s->port_ = FreeLoopbackPort();
    started = s->StartServer();
    if (started) break;
  }
  if (!started) return std::unexpected(started.error());
  return s;
}

Status PgTestServer::RunAsServerUser(const std::string& command) const {
  const std::string line = as_root_ ? "su postgres -s /bin/sh -c \"" + command + "\"" : command;
  const int rc = std::system(line.c_str());
  if (rc != 0) return MakeError(ErrorCode::kUnavailable, "command failed: " + command);
  return OkStatus();
}

Status PgTestServer::StartServer() {
  // deadlock_timeout 100 ms: conflicting test transactions are resolved quickly.
  const std::string start = "'" + bindir_ + "/pg_ctl' -D '" + dir_ + "/data' -o '-p " +
                            std::to_string(port_) + " -k " + dir_ +
                            " -h 127.0.0.1 -c deadlock_timeout=100ms' -l '" + dir_ +
                            "/pg.log' -w -t 60 start > /dev/null 2>&1";
  if (auto st = RunAsServerUser(start); !st)
    return MakeError(ErrorCode::kUnavailable, "pg_ctl start failed on port " +
                                                  std::to_string(port_) + ": " +
                                                  Tail(dir_ + "/pg.log", 800));
  running_ = true;
  return OkStatus();
}

Status PgTestServer::Restart() {
  if (auto st = Pause(); !st) return st;
  return Resume();
}

Status PgTestServer::Pause() {
  if (!running_) return MakeError(ErrorCode::kFailedPrecondition, "server is stopped");
  const std::string stop =
      "'" + bindir_ + "/pg_ctl' -D '" + dir_ + "/data' -m fast -w stop > /dev/null 2>&1";
  if (auto st = RunAsServerUser(stop); !st) return st;
  running_ = false;
  return OkStatus();
}

Status PgTestServer::Resume() {
  if (running_) return MakeError(ErrorCode::kFailedPrecondition, "server is running");
  if (watchdog_fd_ < 0) return MakeError(ErrorCode::kFailedPrecondition, "server was removed");
  return StartServer();
}

std::string PgTestServer::Url(const std::string& name) const {
  return "postgresql://postgres@127.0.0.1:" + std::to_string(port_) + "/" + name;
}

Result<std::string> PgTestServer::CreateDatabase(const std::string& name) {
  if (name.empty() ||
      !std::all_of(name.begin(), name.end(), [](char c) { return std::isalnum(c) || c == '_'; }))
    return MakeError(ErrorCode::kInvalidArgument, "bad database name '" + name + "'");
  PGconn* c = PQconnectdb(Url("postgres").c_str());
  std::unique_ptr<PGconn, decltype(&PQfinish)> conn(c, &PQfinish);
  if (PQstatus(c) != CONNECTION_OK)
    return MakeError(ErrorCode::kUnavailable, std::string("cannot connect: ") + PQerrorMessage(c));
  std::unique_ptr<PGresult, decltype(&PQclear)> r(PQexec(c, ("CREATE DATABASE " + name).c_str()),
                                                  &PQclear);
  if (PQresultStatus(r.get()) != PGRES_COMMAND_OK)
    return MakeError(ErrorCode::kUnavailable,
                     "CREATE DATABASE " + name + ": " + PQresultErrorMessage(r.get()));
  return Url(name);
}

Status PgTestServer::Stop() {
  Status result = OkStatus();
  if (running_) {
    const std::string stop =
        "'" + bindir_ + "/pg_ctl' -D '" + dir_ + "/data' -m fast -w stop > /dev/null 2>&1";
    result = RunAsServerUser(stop);
    running_ = false;
  }
  if (watchdog_fd_ >= 0) {  // the watchdog stops what is left and removes the folder
    ::close(watchdog_fd_);
    watchdog_fd_ = -1;
  }
  if (watchdog_ > 0) {
    int status = 0;
    ::waitpid(watchdog_, &status, 0);
    watchdog_ = -1;
  }
  return result;
}

PgTestServer::~PgTestServer() { (void)Stop(); }

}  // namespace semnav::testing
