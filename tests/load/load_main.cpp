// semnav_load: the load test as a program. Starts semnav-server (office simulation,
// realtime), has the robot follow the simulated user, and runs 50 stream subscribers (3 slow,
// 2 stalled) plus keep-alive REST traffic for 60 s; prints the figures (and --json FILE).
//
//   ./build/tests/load/semnav_load [--duration 60] [--subscribers 50] [--slow 3] [--stalled 2]
//       [--rest-connections 4] [--rest-rate 0] [--io-threads 1] [--json FILE]
//       [--port P --pid PID]   (an already running server instead of a fresh one)
//       [--loop-priority 20] [--server-arg ARG ...]  (flags for the server it starts)
#include <charconv>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "scenario.h"
#include "server_process.h"

namespace {

constexpr const char* kHelp = R"(semnav_load: load test of a live semnav-server
  --duration S          seconds under load (60)
  --subscribers N       WebSocket stream subscribers in total (50)
  --slow N              of them: read one message per --slow-pause seconds (3)
  --slow-pause S        pause of a slow reader (0.25)
  --slow-rcvbuf B       SO_RCVBUF of a slow reader's socket, bytes; 0 = OS default (16384)
  --stalled N           of them: never read after the handshake (2)
  --rest-connections N  keep-alive REST connections (4), each cycling GET /api/v1/state,
                        /api/v1/landmarks and /api/v1/tasks/{follow task}
  --rest-rate R         requests/s per connection; 0 = closed loop, as fast as answered (0)
  --io-threads N        client io threads (1)
  --json FILE           also write the figures as JSON
  --port P --pid PID    use a running server (its pid for VmRSS) instead of starting one
  --loop-priority N     the started server's --loop-priority (20: SCHED_FIFO for the robot
                        loop, as a robot runs it; 0 = normal scheduling)
  --server-arg ARG      pass ARG to the server this starts (repeatable), e.g.
                        --server-arg --camera-frames --server-arg inline
The scenario is the phone app: it renews the follow task's heartbeat every 0.5 s.
Exit status: 0 when the well-behaved clients and the heartbeat saw no error and the follow task
still executes,
1 otherwise, 2 for a usage or set-up error.
)";

bool ParseInt(std::string_view s, int* out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}
bool ParseDouble(std::string_view s, double* out) {
  try {
    std::size_t n = 0;
    *out = std::stod(std::string(s), &n);
    return n == s.size();
  } catch (...) {
    return false;
  }
}

// The command line.
struct Args {
  semnav::load::ScenarioOptions options;
  std::string json_path;
  int port = 0, pid = 0;
  std::vector<std::string> server_args;
  int loop_priority = 20;
};

// Sets one flag's value; false when the value is bad, nullopt for an unknown flag.
std::optional<bool> ParseFlag(std::string_view a, std::string_view v, Args& args) {
  auto& options = args.options;
  if (a == "--duration") return ParseDouble(v, &options.load.duration);
  if (a == "--subscribers") return ParseInt(v, &options.load.subscribers);
  if (a == "--slow") return ParseInt(v, &options.load.slow_readers);
  if (a == "--slow-pause") return ParseDouble(v, &options.load.slow_read_pause);
  if (a == "--slow-rcvbuf") return ParseInt(v, &options.load.slow_receive_buffer);
  if (a == "--stalled") return ParseInt(v, &options.load.stalled_readers);
  if (a == "--rest-connections") return ParseInt(v, &options.load.rest_connections);
  if (a == "--rest-rate") return ParseDouble(v, &options.load.rest_rate);
  if (a == "--io-threads") return ParseInt(v, &options.load.io_threads);
  if (a == "--json") {
    args.json_path = std::string(v);
    return true;
  }
  if (a == "--port") return ParseInt(v, &args.port) && args.port > 0 && args.port < 65536;
  if (a == "--pid") return ParseInt(v, &args.pid) && args.pid > 0;
  if (a == "--loop-priority")
    return ParseInt(v, &args.loop_priority) && args.loop_priority >= 0 && args.loop_priority <= 99;
  if (a == "--server-arg") {
    args.server_args.emplace_back(v);
    return true;
  }
  return std::nullopt;
}

// Parses and validates the command line; returns an exit code to stop with, -1 to go on.
int ParseArgs(int argc, char** argv, Args& args) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kHelp;
      return 0;
    }
    if (i + 1 >= argc) {
      std::cerr << "semnav_load: " << a << " needs a value (or unknown flag; see --help)\n";
      return 2;
    }
    const std::string_view v = argv[++i];
    const std::optional<bool> ok = ParseFlag(a, v, args);
    if (!ok) {
      std::cerr << "semnav_load: unknown flag " << a << " (see --help)\n";
      return 2;
    }
    if (!*ok) {
      std::cerr << "semnav_load: bad value for " << a << ": " << v << "\n";
      return 2;
    }
  }
  if (auto s = args.options.Validate(); !s) {
    std::cerr << "semnav_load: " << s.error().message << "\n";
    return 2;
  }
  if ((args.port == 0) != (args.pid == 0)) {
    std::cerr << "semnav_load: --port and --pid go together\n";
    return 2;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  args.options.load.duration = 60.0;
  if (const int rc = ParseArgs(argc, argv, args); rc >= 0) return rc;
  const auto& options = args.options;
  const std::string& json_path = args.json_path;
  int port = args.port, pid = args.pid;

  semnav::testing::ServerProcess server;
  if (port == 0) {
    args.server_args.insert(args.server_args.begin(), {"--loop-priority", std::to_string(args.loop_priority)});
    if (const std::string e = server.Start("", args.server_args); !e.empty()) {
      std::cerr << "semnav_load: cannot start semnav-server: " << e << "\n";
      return 2;
    }
    port = server.port();
    pid = server.pid();
  }
  auto report =
      semnav::load::RunScenario("127.0.0.1", static_cast<std::uint16_t>(port), pid, options);
  if (!report) {
    std::cerr << "semnav_load: " << report.error().message << "\n";
    return 2;
  }
  std::cout << semnav::load::FormatReport(*report);
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << semnav::load::ToJson(*report).dump(2) << "\n";
    if (!f) {
      std::cerr << "semnav_load: cannot write " << json_path << "\n";
      return 2;
    }
  }
  const bool pass = report->load.errors == 0 && report->sample_errors == 0 &&
                    report->heartbeat_errors == 0 && report->task_state_end == "executing";
  return pass ? 0 : 1;
}
