// One semnav-server child process for the live tests: started on a free port with its stdout
// captured until the "listening" line, then drained so the server never blocks on it.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "test_client.h"

namespace semnav::testing {

// How long a test waits for the server to exit after SIGTERM. A clean exit takes well under a
// second when idle; this bound only detects a hang (a loaded CI machine running other suites
// beside the live tests took over 2 s).
inline constexpr std::chrono::milliseconds kExitTimeout{10000};

// The wall-clock safety net of WaitSim: at 0.06x real time (the slowest a loaded 2-core CI
// machine was seen to run the simulation) the live tests' largest budget, 30 s of simulated
// time, takes 500 s; the mapper's first keyframe took 10 s on a machine loaded 14-fold. It only
// catches a server that answers but whose clock stands still or crawls, or whose mapper never
// maps (a hang); the bound of the behaviour under test is the wait's simulated-time budget.
inline constexpr std::chrono::minutes kHangTimeout{10};

class ServerProcess {
 public:
  ServerProcess() = default;
  ~ServerProcess();  // SIGKILL if still running; removes the temporary directory it made
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Starts the server and waits for its "listening" line; returns an error text or "".
  // `db_path` empty: a fresh database in a temporary directory owned (and removed) by this
  // object. `extra_args` are appended to --port PORT --db DB --realtime-factor 1; `port` 0 lets
  // the server pick a free one.
  std::string Start(const std::string& db_path = "",
                    const std::vector<std::string>& extra_args = {}, std::uint16_t port = 0);

  // SIGTERM, then waits up to `timeout` for the exit; the exit code or nullopt on timeout/signal.
  std::optional<int> Terminate(std::chrono::milliseconds timeout);
  // SIGKILL and reap (no cleanup runs in the server: a crash).
  void Kill();
  bool running() const { return pid_ > 0; }
  // False once the child has exited (reaped here; exit_status() says how), true while it runs.
  bool Alive();
  const std::string& exit_status() const { return exit_status_; }  // "exit code N", "signal N"
  pid_t pid() const { return pid_; }  // the child's pid (-1 when not running)

  std::uint16_t port() const { return port_; }
  std::string db_path() const { return db_; }
  // The temporary directory (empty when Start was given a db path).
  const std::filesystem::path& dir() const { return dir_; }
  // Everything the server printed up to its listening line.
  const std::string& output() const { return output_; }

 private:
  void Drain();
  void Reset();  // closes the pipe and joins the drain thread after the child is gone

  std::filesystem::path dir_;
  std::string db_;
  pid_t pid_ = -1;
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::string output_;
  std::string exit_status_;
  std::thread drain_;
};

// What a wait on the simulated clock ended with.
struct SimWait {
  bool ok = false;      // the condition held
  double sim_s = 0.0;   // simulated seconds from the first clock reading to the last
  double wall_s = 0.0;  // wall seconds the wait took
  std::string failure;  // when !ok: what ended the wait (for the test's failure message)
  explicit operator bool() const { return ok; }
};

// Polls `done` every `poll` of wall time until it returns true, bounded in simulated time: it
// fails once the server's sim_time (GET /api/v1/health on a connection of its own; no token
// needed) has advanced `sim_budget` seconds since the wait began with `done` still false. It also
// fails at once when the server process has exited, and after kHangTimeout of wall time whatever
// the clock did; the failure text says which. The clock is read before each `done` call, so a
// condition that holds at the deadline's reading still counts. `sim_budget` kNoSimBound: a wait
// on work that no clock bounds (CPU-bound, like mapping), ended by the safety net only.
inline constexpr double kNoSimBound = std::numeric_limits<double>::infinity();
SimWait WaitSim(ServerProcess& server, double sim_budget, const std::function<bool()>& done,
                std::chrono::milliseconds poll = std::chrono::milliseconds(50));
// The same for a server at host:port that this process may not have started: `exited` returns
// why it is gone ("" while it runs).
SimWait WaitSim(const std::string& host, std::uint16_t port,
                const std::function<std::string()>& exited, double sim_budget,
                const std::function<bool()>& done,
                std::chrono::milliseconds poll = std::chrono::milliseconds(50));

// Waits until the mapper has published its first keyframe (while the robot stands still, that
// keyframe is all it maps), reading GET /api/v1/landmarks`query` (e.g. "?kind=line") through
// `http`; `*landmarks` is the last answer. Mapping is CPU-bound, so no clock bounds the wait:
// WaitSim with kNoSimBound.
SimWait WaitFirstKeyframe(ServerProcess& server, api::testing::HttpClient& http,
                          nlohmann::json* landmarks, const std::string& query = "");

// A fresh temporary directory /tmp/semnav_<prefix>_XXXXXX, removed with the object.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Runs the server to its exit (for start-up failures); stdout and stderr together.
struct ServerExit {
  std::optional<int> code;  // nullopt: killed by a signal or still running at the timeout
  std::string output;
};
ServerExit RunServerToExit(const std::vector<std::string>& args, std::chrono::milliseconds timeout);

// A TCP socket connected to 127.0.0.1:port, from `source` if given (another loopback address,
// e.g. "127.0.0.2", to be another client); -1 on failure.
int ConnectLoopback(std::uint16_t port, const char* source = nullptr);

}  // namespace semnav::testing
