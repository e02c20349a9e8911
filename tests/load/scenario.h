// The load scenario against a running semnav-server with the office simulation: the
// robot follows the simulated user (POST /api/v1/tasks {"type":"follow"}) who walks a route,
// while RunLoad drives the stream subscribers and REST connections. Samples the server's health
// (loop period, stream counters) and resident memory (/proc/<pid>/status VmRSS) around the run.
#pragma once

#include <sys/types.h>

#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "load_client.h"

namespace semnav::load {

struct ScenarioOptions {
  LoadOptions load;  // host/port are set by RunScenario; the task's path joins rest_targets
  // Where the simulated user walks while followed, leg by leg (m, map frame; the office's
  // corridor east, then north).
  std::vector<std::array<double, 2>> user_route = {{20.4, -0.2}, {20.8, 12.0}};
  double leg_reached = 0.5;    // m from a leg's end at which the user gets the next leg
  double sample_period = 0.5;  // s between health/state/RSS samples during the run
  // s of simulated time (the server's sim_time) to see a tracked person and the follow task
  // executing: the user standing in front is tracked within about a second, the task starts at
  // the next tick. A wall-clock safety net (semnav::testing::kHangTimeout) only catches a hang.
  double setup_sim_timeout = 20.0;
  // s between the follow task's heartbeats (POST /api/v1/tasks/{id}/heartbeat), sent from the
  // task's creation to the end of the run on a connection of their own: the scenario stands in
  // for the phone app that asked the robot to follow its user, and that app must keep renewing
  // the task (the server aborts it "heartbeat lapsed" after 2 s of robot time without one). The
  // web client's period (app.js HEARTBEAT_MS).
  double heartbeat_period = 0.5;

  Status Validate() const;
};

struct ScenarioReport {
  LoadReport load;
  std::uint64_t task_id = 0;
  std::string task_state_end;   // the follow task's state right after the run
  std::string task_reason_end;  // and its reason
  long rss_start_kb = 0, rss_peak_kb = 0, rss_end_kb = 0;  // server VmRSS
  nlohmann::json health_start, health_end;  // GET /api/v1/health before and right after the run
  double robot_travel_m = 0.0;              // ground-truth distance the robot drove during the run
  int legs_started = 0;                     // route legs the user was sent on
  double loadavg_start = 0.0, loadavg_end = 0.0;  // 1-minute load average of the machine
  int sample_errors = 0;     // failed samples (counted as errors of the run, too)
  int heartbeats = 0;        // heartbeats sent
  int heartbeat_errors = 0;  // of them not answered 200 (transport error, 409 once the task ended)
  double heartbeat_max_gap_s = 0.0;  // s, wall clock, longest time between two 200 answers
  // Server CPU seconds during the run per thread name (semnav-loop, semnav-io, semnav-mapper,
  // ...) and "total" for the whole process (threads that ended included).
  std::map<std::string, double> server_cpu_s;
};

// Resident set size of process `pid` in KiB (VmRSS), or -1 if unreadable.
long ReadRssKb(pid_t pid);
// CPU seconds (user + system) of process `pid` per thread name, and "total".
std::map<std::string, double> ReadThreadCpu(pid_t pid);
// The 1-minute load average, or -1.
double ReadLoadAverage();

// Sets up the follow task on the server at host:port (process `pid`, for RSS), runs the load and
// returns the figures. kUnavailable / kFailedPrecondition when the set-up fails (no person
// tracked, task not executing within setup_sim_timeout, the server gone).
Result<ScenarioReport> RunScenario(const std::string& host, std::uint16_t port, pid_t pid,
                                   const ScenarioOptions& options);

// A human-readable summary (several lines) and the machine-readable one.
std::string FormatReport(const ScenarioReport& r);
nlohmann::json ToJson(const ScenarioReport& r);

}  // namespace semnav::load
