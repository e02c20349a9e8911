#include "scenario.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stop_token>
#include <thread>

#include "server_process.h"
#include "test_client.h"

namespace semnav::load {
namespace {

using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::api::testing::HttpResult;
using Clock = std::chrono::steady_clock;

// GET `target` as JSON; nullopt on a transport error, non-2xx or a body that is not JSON.
std::optional<json> GetJson(HttpClient& c, const std::string& target) {
  const HttpResult r = c.Request("GET", target);
  if (!r.ok || r.status < 200 || r.status > 299) return std::nullopt;
  json j = json::parse(r.body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

HttpResult PostJson(HttpClient& c, const std::string& target, const json& body) {
  return c.Request("POST", target, body.dump(), {{"Content-Type", "application/json"}});
}

// The simulated user's ground-truth position from a state document.
std::optional<std::array<double, 2>> UserPosition(const json& state) {
  if (!state.contains("sim") || !state["sim"].is_object()) return std::nullopt;
  for (const auto& p : state["sim"]["people"]) {
    if (p.value("is_user", false) && p["x"].is_number() && p["y"].is_number())
      return std::array<double, 2>{p["x"].get<double>(), p["y"].get<double>()};
  }
  return std::nullopt;
}

std::optional<std::array<double, 2>> RobotPosition(const json& state) {
  if (!state.contains("sim") || !state["sim"].is_object()) return std::nullopt;
  const json& p = state["sim"]["robot_pose"];
  if (!p["x"].is_number() || !p["y"].is_number()) return std::nullopt;
  return std::array<double, 2>{p["x"].get<double>(), p["y"].get<double>()};
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

json LatencyJson(const LatencySummary& s) {
  return {{"count", s.count},
          {"p50_ms", 1e3 * s.p50},
          {"p99_ms", 1e3 * s.p99},
          {"max_ms", 1e3 * s.max}};
}

json StreamJson(const StreamReport& s) {
  return {{"subscribers", s.subscribers}, {"connected", s.connected},
          {"states", s.states},           {"events", s.events},
          {"min_states", s.min_states},   {"closed_by_server", s.closed_by_server},
          {"closes", s.closes},           {"age", LatencyJson(s.age)}};
}

double HealthNumber(const json& h, const char* key) {
  return h.is_object() && h.contains(key) && h[key].is_number() ? h[key].get<double>() : 0.0;
}
std::string HealthString(const json& h, const char* key) {
  return h.is_object() && h.contains(key) && h[key].is_string() ? h[key].get<std::string>() : "?";
}

}  // namespace

Status ScenarioOptions::Validate() const {
  LoadOptions l = load;
  if (l.port == 0) l.port = 1;  // filled in by RunScenario
  if (auto s = l.Validate(); !s) return s;
  for (const auto& p : user_route) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]))
      return MakeError(ErrorCode::kInvalidArgument, "user_route points must be finite");
  }
  if (!std::isfinite(leg_reached) || leg_reached <= 0.0)
    return MakeError(ErrorCode::kInvalidArgument, "leg_reached must be > 0 m");
  if (!std::isfinite(sample_period) || sample_period < 0.05 || sample_period > 60.0)
    return MakeError(ErrorCode::kInvalidArgument, "sample_period must be in [0.05, 60] s");
  if (!std::isfinite(setup_sim_timeout) || setup_sim_timeout <= 0.0 || setup_sim_timeout > 600.0)
    return MakeError(ErrorCode::kInvalidArgument, "setup_sim_timeout must be in (0, 600] s");
  if (!std::isfinite(heartbeat_period) || heartbeat_period < 0.05 || heartbeat_period > 1.5)
    return MakeError(ErrorCode::kInvalidArgument,
                     "heartbeat_period must be in [0.05, 1.5] s (the task lapses after 2 s)");
  return OkStatus();
}

long ReadRssKb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

namespace {
// utime + stime (fields 14 and 15) of a /proc stat line, in seconds; the name in (...).
bool ParseStat(const std::string& line, std::string* name, double* cpu) {
  const auto open = line.find('('), close = line.rfind(')');
  if (open == std::string::npos || close == std::string::npos || close < open) return false;
  *name = line.substr(open + 1, close - open - 1);
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {  // field 3 is the state
    if (i == 14) utime = std::atoll(field.c_str());
    if (i == 15) stime = std::atoll(field.c_str());
  }
  if (!rest) return false;
  *cpu = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  return true;
}
}  // namespace

std::map<std::string, double> ReadThreadCpu(pid_t pid) {
  std::map<std::string, double> out;
  const std::string dir = "/proc/" + std::to_string(pid);
  std::error_code ec;
  for (const auto& task : std::filesystem::directory_iterator(dir + "/task", ec)) {
    std::ifstream f(task.path() / "stat");
    std::string line, name;
    double cpu = 0.0;
    if (std::getline(f, line) && ParseStat(line, &name, &cpu)) out[name] += cpu;
  }
  std::ifstream f(dir + "/stat");
  std::string line, name;
  double cpu = 0.0;
  if (std::getline(f, line) && ParseStat(line, &name, &cpu)) out["total"] = cpu;
  return out;
}

double ReadLoadAverage() {
  std::ifstream f("/proc/loadavg");
  double v = -1.0;
  f >> v;
  return f ? v : -1.0;
}

namespace {

// Waits for `done`, bounded by options.setup_sim_timeout of the server's simulated time (and the
// wall-clock safety net that catches a hung server); `what` names the wait in the error.
Status WaitSetup(const std::string& host, std::uint16_t port, pid_t pid,
                 const ScenarioOptions& options, const std::string& what,
                 const std::function<bool()>& done) {
  const auto exited = [pid]() -> std::string {
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string line;
    if (!std::getline(stat, line)) return "the server process is gone";
    const auto close = line.rfind(')');  // the state follows the name
    if (close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'Z')
      return "the server process exited";
    return "";
  };
  const semnav::testing::SimWait w =
      semnav::testing::WaitSim(host, port, exited, options.setup_sim_timeout, done);
  if (!w) return MakeError(ErrorCode::kUnavailable, what + ": " + w.failure);
  return OkStatus();
}

// Follow: submits the task, returns its id.
Result<std::uint64_t> SubmitFollow(HttpClient& http) {
  const HttpResult created = PostJson(http, "/api/v1/tasks", {{"type", "follow"}});
  if (!created.ok || created.status != 202)
    return MakeError(ErrorCode::kFailedPrecondition, "POST /api/v1/tasks follow answered " +
                                                         std::to_string(created.status) + " " +
                                                         created.error + created.body);
  const json task = json::parse(created.body, nullptr, false);
  if (task.is_discarded() || !task["id"].is_number_unsigned())
    return MakeError(ErrorCode::kInternal, "task reply without an id: " + created.body);
  return task["id"].get<std::uint64_t>();
}

// The app's heartbeat loop (runs on its own thread and connection until stop is requested).
void HeartbeatLoop(std::stop_token stop, const std::string& host, std::uint16_t port,
                   const std::string& task_path, const ScenarioOptions& options,
                   ScenarioReport& report) {
  HttpClient app(host, port);
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options.heartbeat_period));
  auto last_ok = Clock::now();
  for (auto next = Clock::now(); !stop.stop_requested();) {
    const HttpResult r = app.Request("POST", task_path + "/heartbeat");
    const auto now = Clock::now();
    ++report.heartbeats;
    if (r.ok && r.status == 200) {
      report.heartbeat_max_gap_s = std::max(report.heartbeat_max_gap_s,
                                            std::chrono::duration<double>(now - last_ok).count());
      last_ok = now;
    } else {
      ++report.heartbeat_errors;
    }
    next += period;
    while (Clock::now() < next && !stop.stop_requested())
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// The sampler thread: RSS peak, robot travel, and the user's route leg by leg, until done.
void SampleLoop(HttpClient& http, pid_t pid, const ScenarioOptions& options,
                const std::atomic<bool>& done, ScenarioReport& report) {
  std::size_t leg = 0;
  std::optional<std::array<double, 2>> last_robot;
  auto send_leg = [&] {
    const auto& to = options.user_route[leg];
    const HttpResult r = PostJson(http, "/api/v1/sim/user/walk", {{"to", {to[0], to[1]}}});
    if (!r.ok || r.status != 200) ++report.sample_errors;
    ++report.legs_started;
  };
  if (!options.user_route.empty()) send_leg();
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options.sample_period));
  auto next = Clock::now();
  while (!done.load()) {
    next += period;
    std::this_thread::sleep_until(next);
    if (done.load()) break;
    report.rss_peak_kb = std::max(report.rss_peak_kb, ReadRssKb(pid));
    const auto state = GetJson(http, "/api/v1/state");
    if (!state) {
      ++report.sample_errors;
      continue;
    }
    if (const auto robot = RobotPosition(*state)) {
      if (last_robot)
        report.robot_travel_m +=
            std::hypot((*robot)[0] - (*last_robot)[0], (*robot)[1] - (*last_robot)[1]);
      last_robot = robot;
    }
    const auto user = UserPosition(*state);
    if (user && leg < options.user_route.size()) {
      const auto& to = options.user_route[leg];
      if (std::hypot((*user)[0] - to[0], (*user)[1] - to[1]) < options.leg_reached &&
          leg + 1 < options.user_route.size()) {
        ++leg;
        send_leg();
      }
    }
  }
}

// After the load: per-thread CPU since cpu_start, health, RSS and load average at the end.
void RecordEnd(HttpClient& http, pid_t pid, const std::map<std::string, double>& cpu_start,
               ScenarioReport& report) {
  for (const auto& [name, cpu] : ReadThreadCpu(pid)) {
    const auto it = cpu_start.find(name);
    report.server_cpu_s[name] = cpu - (it == cpu_start.end() ? 0.0 : it->second);
  }
  report.health_end = GetJson(http, "/api/v1/health").value_or(json());
  report.rss_end_kb = ReadRssKb(pid);
  report.rss_peak_kb = std::max(report.rss_peak_kb, report.rss_end_kb);
  report.loadavg_end = ReadLoadAverage();
}

}  // namespace

Result<ScenarioReport> RunScenario(const std::string& host, std::uint16_t port, pid_t pid,
                                   const ScenarioOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  ScenarioReport report;
  HttpClient http(host, port);
  const auto wait = [&](const std::string& what, const std::function<bool()>& done) {
    return WaitSetup(host, port, pid, options, what, done);
  };

  // 1. A tracked person in front of the robot (the user, 1.2 m ahead at the start).
  if (auto s = wait("no tracked person",
                    [&] {
                      const auto st = GetJson(http, "/api/v1/state");
                      return st && (*st)["people"].is_array() && !(*st)["people"].empty();
                    });
      !s)
    return std::unexpected(s.error());
  // 2. Follow.
  const auto task_id = SubmitFollow(http);
  if (!task_id) return std::unexpected(task_id.error());
  report.task_id = *task_id;
  const std::string task_path = "/api/v1/tasks/" + std::to_string(report.task_id);
  // The app's heartbeat, from now on (the task lapses 2 s after its creation without one), on
  // its own connection so the samples and the load cannot delay it. Stops with the run (the
  // jthread's destructor asks it to stop and joins it on every return path).
  std::jthread heartbeat(
      [&](std::stop_token stop) { HeartbeatLoop(stop, host, port, task_path, options, report); });
  json task;
  if (auto s = wait("follow task not executing",
                    [&] {
                      const auto t = GetJson(http, task_path);
                      if (t) task = *t;
                      return t && (*t)["state"] != "accepted";
                    });
      !s)
    return std::unexpected(s.error());
  if (task["state"] != "executing")
    return MakeError(ErrorCode::kFailedPrecondition,
                     "follow task ended before the run: " + task.dump());

  // 3. The baseline, then the load; the user walks the route leg by leg meanwhile.
  report.health_start = GetJson(http, "/api/v1/health").value_or(json());
  report.rss_start_kb = ReadRssKb(pid);
  report.rss_peak_kb = report.rss_start_kb;
  report.loadavg_start = ReadLoadAverage();
  const std::map<std::string, double> cpu_start = ReadThreadCpu(pid);

  LoadOptions load = options.load;
  load.host = host;
  load.port = port;
  load.rest_targets.push_back(task_path);

  std::atomic<bool> done{false};
  std::thread sampler([&] { SampleLoop(http, pid, options, done, report); });

  auto result = RunLoad(load);
  done.store(true);
  sampler.join();
  if (!result) return std::unexpected(result.error());
  report.load = std::move(*result);
  RecordEnd(http, pid, cpu_start, report);
  heartbeat.request_stop();
  heartbeat.join();  // the heartbeat figures are final from here on
  if (const auto t = GetJson(http, task_path)) {
    report.task_state_end = (*t)["state"].get<std::string>();
    report.task_reason_end = (*t).value("reason", "");
  } else {
    ++report.sample_errors;
  }
  if (report.health_start.is_null() || report.health_end.is_null()) ++report.sample_errors;
  return report;
}

namespace {

// The load client's side: the run, REST endpoints, stream subscribers.
void FormatClientSide(std::ostringstream& o, const ScenarioReport& r) {
  const LoadReport& l = r.load;
  o << "load run: " << Fixed(l.duration, 1) << " s, " << l.well_behaved.subscribers
    << " well-behaved + " << l.slow.subscribers << " slow + " << l.stalled.subscribers
    << " stalled stream subscribers; load average " << Fixed(r.loadavg_start, 2) << " -> "
    << Fixed(r.loadavg_end, 2) << "; client CPU " << Fixed(l.client_cpu_s, 1) << " s\n";
  for (const auto& e : l.endpoints) {
    o << "  GET " << e.target << ": " << Fixed(e.rate, 1) << " req/s, p50 "
      << Fixed(1e3 * e.latency.p50, 2) << " ms, p99 " << Fixed(1e3 * e.latency.p99, 2)
      << " ms, max " << Fixed(1e3 * e.latency.max, 2) << " ms, " << e.errors << " errors\n";
  }
  auto stream = [&](const char* name, const StreamReport& s) {
    o << "  stream " << name << ": " << s.connected << "/" << s.subscribers << " connected, "
      << s.states << " states (min " << s.min_states << " per subscriber), " << s.events
      << " events, age p50 " << Fixed(1e3 * s.age.p50, 1) << " ms p99 " << Fixed(1e3 * s.age.p99, 1)
      << " ms max " << Fixed(1e3 * s.age.max, 1) << " ms, closed by the server "
      << s.closed_by_server;
    for (const auto& c : s.closes) o << " [" << c << "]";
    o << "\n";
  };
  stream("well-behaved", l.well_behaved);
  stream("slow", l.slow);
  stream("stalled", l.stalled);
}

// The robot loop's period, work, CPU and stages from the health at the end.
void FormatRobotLoop(std::ostringstream& o, const json& h) {
  o << "  robot loop (last " << Fixed(HealthNumber(h, "loop_stats_window_s"), 1)
    << " s): period nominal " << Fixed(HealthNumber(h, "loop_period_nominal_ms"), 1) << " ms, p50 "
    << Fixed(HealthNumber(h, "loop_period_p50_ms"), 2) << " ms, p99 "
    << Fixed(HealthNumber(h, "loop_period_p99_ms"), 2) << " ms, max "
    << Fixed(HealthNumber(h, "loop_period_max_ms"), 2) << " ms; work p99 "
    << Fixed(HealthNumber(h, "loop_work_p99_ms"), 2) << " ms, max "
    << Fixed(HealthNumber(h, "loop_work_max_ms"), 2) << " ms; rate "
    << Fixed(HealthNumber(h, "loop_rate_hz"), 1) << " Hz (" << HealthString(h, "loop_scheduling")
    << "); CPU per tick p50 " << Fixed(HealthNumber(h, "loop_cpu_p50_ms"), 2) << " ms, p99 "
    << Fixed(HealthNumber(h, "loop_cpu_p99_ms"), 2) << " ms\n";
  if (h.is_null()) o << "  (GET /api/v1/health failed at the end of the run)\n";
  if (h.is_object() && h.contains("loop_stages") && h["loop_stages"].is_array()) {
    o << "  loop stages (wall ms p50/p99/max):";
    for (const json& st : h["loop_stages"])
      o << " " << HealthString(st, "name") << " " << Fixed(HealthNumber(st, "p50_ms"), 2) << "/"
        << Fixed(HealthNumber(st, "p99_ms"), 2) << "/" << Fixed(HealthNumber(st, "max_ms"), 1);
    o << "\n";
  }
}

// Camera, server stream counters, RSS, CPU, the follow task and the errors.
void FormatServerSide(std::ostringstream& o, const ScenarioReport& r) {
  const LoadReport& l = r.load;
  const json& h = r.health_end;
  const json& h0 = r.health_start;
  o << "  camera (" << HealthString(h, "camera_delivery") << "): rendered "
    << Fixed(HealthNumber(h, "camera_frames_rendered") - HealthNumber(h0, "camera_frames_rendered"),
             0)
    << ", dropped "
    << Fixed(HealthNumber(h, "camera_frames_dropped") - HealthNumber(h0, "camera_frames_dropped"),
             0)
    << " during the run; render p50 " << Fixed(HealthNumber(h, "camera_render_p50_ms"), 1)
    << " ms, p99 " << Fixed(HealthNumber(h, "camera_render_p99_ms"), 1) << " ms; frame age p50 "
    << Fixed(HealthNumber(h, "camera_frame_age_p50_ms"), 0) << " ms, p99 "
    << Fixed(HealthNumber(h, "camera_frame_age_p99_ms"), 0) << " ms (sim)\n";
  o << "  server stream counters during the run: states sent "
    << Fixed(HealthNumber(h, "stream_state_frames_sent") -
                 HealthNumber(h0, "stream_state_frames_sent"),
             0)
    << ", dropped (slow readers) "
    << Fixed(HealthNumber(h, "stream_state_frames_dropped") -
                 HealthNumber(h0, "stream_state_frames_dropped"),
             0)
    << ", slow disconnects "
    << Fixed(
           HealthNumber(h, "stream_slow_disconnects") - HealthNumber(h0, "stream_slow_disconnects"),
           0)
    << "\n";
  o << "  server RSS: start " << Fixed(r.rss_start_kb / 1024.0, 1) << " MiB, peak "
    << Fixed(r.rss_peak_kb / 1024.0, 1) << " MiB, end " << Fixed(r.rss_end_kb / 1024.0, 1)
    << " MiB\n";
  o << "  server CPU during the run:";
  for (const auto& [name, cpu] : r.server_cpu_s) o << " " << name << " " << Fixed(cpu, 1) << " s";
  o << "\n";
  o << "  follow task " << r.task_id << ": " << r.task_state_end
    << (r.task_reason_end.empty() ? "" : " (" + r.task_reason_end + ")") << "; robot drove "
    << Fixed(r.robot_travel_m, 1) << " m; user legs " << r.legs_started << "; heartbeats "
    << r.heartbeats << " (" << r.heartbeat_errors << " failed, longest gap "
    << Fixed(r.heartbeat_max_gap_s, 2) << " s)\n";
  o << "  errors on well-behaved clients: " << l.errors << "; failed samples " << r.sample_errors
    << "\n";
  for (const auto& e : l.error_samples) o << "    " << e << "\n";
}

}  // namespace

std::string FormatReport(const ScenarioReport& r) {
  std::ostringstream o;
  FormatClientSide(o, r);
  FormatRobotLoop(o, r.health_end);
  FormatServerSide(o, r);
  return o.str();
}

json ToJson(const ScenarioReport& r) {
  const LoadReport& l = r.load;
  json endpoints = json::array();
  for (const auto& e : l.endpoints) {
    endpoints.push_back({{"target", e.target},
                         {"requests", e.requests},
                         {"errors", e.errors},
                         {"rate_per_s", e.rate},
                         {"latency", LatencyJson(e.latency)}});
  }
  return {{"duration_s", l.duration},
          {"client_cpu_s", l.client_cpu_s},
          {"endpoints", std::move(endpoints)},
          {"stream",
           {{"well_behaved", StreamJson(l.well_behaved)},
            {"slow", StreamJson(l.slow)},
            {"stalled", StreamJson(l.stalled)}}},
          {"errors", l.errors},
          {"error_samples", l.error_samples},
          {"sample_errors", r.sample_errors},
          {"health_start", r.health_start},
          {"health_end", r.health_end},
          {"rss_kb", {{"start", r.rss_start_kb}, {"peak", r.rss_peak_kb}, {"end", r.rss_end_kb}}},
          {"task", {{"id", r.task_id}, {"state", r.task_state_end}, {"reason", r.task_reason_end}}},
          {"heartbeat",
           {{"sent", r.heartbeats},
            {"failed", r.heartbeat_errors},
            {"max_gap_s", r.heartbeat_max_gap_s}}},
          {"server_cpu_s", r.server_cpu_s},
          {"robot_travel_m", r.robot_travel_m},
          {"user_legs", r.legs_started},
          {"loadavg", {{"start", r.loadavg_start}, {"end", r.loadavg_end}}}};
}

}  // namespace semnav::load
