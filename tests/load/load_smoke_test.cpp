// semnav_load_smoke: the load test, short (10 s), against a live server while the robot
// follows the simulated user. Checks what must hold on any machine: no error on a well-behaved
// client, the follow task still executing, memory bounded, slow subscribers throttled (states
// dropped) rather than buffered, and the robot loop alive. Speeds are printed, not asserted;
// the 60 s measurement is the semnav_load program (docs/operations.md "Load test").
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "scenario.h"
#include "server_process.h"

namespace semnav::load {
namespace {

double Number(const nlohmann::json& h, const char* key) {
  return h.contains(key) && h[key].is_number() ? h[key].get<double>() : -1.0;
}

// Starts a server, runs the 10 s scenario, prints the figures and keeps them as JSON.
// `client_nice` > 0 runs the load client's threads that much nicer than the server, as a robot's
// clients run on other machines; the server keeps its own priority.
ScenarioReport RunSmoke(const std::string& name, const std::vector<std::string>& server_args = {},
                        int client_nice = 0) {
  testing::ServerProcess server;
  const std::string started = server.Start("", server_args);
  EXPECT_EQ(started, "");
  if (!started.empty()) return {};

  ScenarioOptions o;
  o.load.duration = 10.0;
  o.load.subscribers = 50;
  o.load.slow_readers = 3;
  o.load.stalled_readers = 2;
  // Sustained but paced REST traffic (3 x 40 req/s): CTest runs this beside other tests on two
  // cores; the closed-loop maximum is measured by semnav_load.
  o.load.rest_connections = 3;
  o.load.rest_rate = 40.0;
  o.user_route = {{10.0, 0.0}};  // along the corridor, away from the robot
  std::optional<Result<ScenarioReport>> run;
  // The client's threads inherit the niceness of the thread that starts them (Linux: per thread).
  std::thread client([&] {
    if (client_nice > 0) setpriority(PRIO_PROCESS, 0, client_nice);
    run.emplace(RunScenario("127.0.0.1", server.port(), server.pid(), o));
  });
  client.join();
  auto& r = *run;
  EXPECT_TRUE(r.has_value()) << r.error().message;
  if (!r) return {};
  std::cout << FormatReport(*r);
  std::filesystem::create_directories(SEMNAV_LOAD_ARTIFACTS);
  std::ofstream(std::string(SEMNAV_LOAD_ARTIFACTS) + "/" + name + ".json")
      << ToJson(*r).dump(2) << "\n";
  return std::move(*r);
}

double EnvSeconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atof(v) : fallback;
}

// A soak: the load while following for SEMNAV_SOAK_S seconds (default 90); the
// server's RSS after the first SEMNAV_SOAK_WARMUP_S (default 30) grows by less than 10 %. The
// mapper's start (its first keyframes) takes the first ~30 s (~50 MiB), then memory is flat.
// The 10-minute soak of docs/operations.md is this test with SEMNAV_SOAK_S=600
// SEMNAV_SOAK_WARMUP_S=60.
TEST(LoadSmoke, SoakMemoryFlatAfterTheWarmUp) {
  const double duration = EnvSeconds("SEMNAV_SOAK_S", 90.0);
  const double warm_up = EnvSeconds("SEMNAV_SOAK_WARMUP_S", 30.0);
  ASSERT_GT(duration, warm_up + 10.0);
  testing::ServerProcess server;
  ASSERT_EQ(server.Start(), "");

  std::vector<std::pair<double, long>> rss;  // (s since the server started listening, KiB)
  std::atomic<bool> done{false};
  const auto t0 = std::chrono::steady_clock::now();
  std::thread sampler([&] {
    while (!done.load()) {
      rss.emplace_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                       ReadRssKb(server.pid()));
      for (int i = 0; i < 10 && !done.load(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  ScenarioOptions o;
  o.load.duration = duration;
  o.load.subscribers = 50;
  o.load.slow_readers = 3;
  o.load.stalled_readers = 2;
  o.load.rest_connections = 3;
  o.load.rest_rate = 40.0;
  // The default route (the corridor east, then north), as semnav_load walks it.
  auto r = RunScenario("127.0.0.1", server.port(), server.pid(), o);
  done.store(true);
  sampler.join();
  ASSERT_TRUE(r.has_value()) << r.error().message;
  std::cout << FormatReport(*r);
  long at_warm_up = -1, peak_after = 0;
  std::cout << "soak RSS (s: MiB):";
  for (std::size_t i = 0; i < rss.size(); ++i) {
    const auto& [t, kb] = rss[i];
    if (i % 10 == 0) std::cout << " " << static_cast<int>(t) << ": " << kb / 1024;
    if (t >= warm_up && at_warm_up < 0) at_warm_up = kb;
    if (t >= warm_up) peak_after = std::max(peak_after, kb);
  }
  std::cout << "\n";
  ASSERT_GT(at_warm_up, 0);
  const double growth = static_cast<double>(peak_after - at_warm_up) / at_warm_up;
  std::cout << "soak: RSS " << at_warm_up / 1024 << " MiB at " << warm_up << " s, peak "
            << peak_after / 1024 << " MiB after it: " << 100.0 * growth << " %\n";
  EXPECT_LT(growth, 0.10);
  EXPECT_EQ(r->task_state_end, "executing") << r->task_reason_end;
}

TEST(LoadSmoke, FiftySubscribersAndRestWhileFollowing) {
  const ScenarioReport r = RunSmoke("smoke");
  ASSERT_FALSE(r.health_end.is_null());

  // No error on a well-behaved client, every subscriber connected and fed.
  const LoadReport& l = r.load;
  EXPECT_EQ(l.errors, 0u);
  EXPECT_EQ(r.sample_errors, 0);
  EXPECT_EQ(l.well_behaved.connected, 45);
  EXPECT_EQ(l.slow.connected + l.stalled.connected, 5);
  EXPECT_EQ(l.well_behaved.closed_by_server, 0);
  // Liveness, not speed: at 10 Hz for 10 s a subscriber gets ~100 states; 10 means it is fed.
  EXPECT_GE(l.well_behaved.min_states, 10u);
  for (const auto& e : l.endpoints) {
    EXPECT_EQ(e.errors, 0u) << e.target;
    EXPECT_GT(e.requests, 0u) << e.target;
  }
  // The robot kept following the walking user (how far it drove depends on how fast the machine
  // runs the simulation: reported, not asserted).
  EXPECT_EQ(r.task_state_end, "executing") << r.task_reason_end;
  // The app's heartbeat got through the load: every renewal answered 200, none more than 2 s
  // apart (the server's lapse, on the robot clock, which never runs ahead of the wall clock).
  EXPECT_GT(r.heartbeats, 0);
  EXPECT_EQ(r.heartbeat_errors, 0);
  EXPECT_LT(r.heartbeat_max_gap_s, 2.0);

  // Slow subscribers are throttled: the server replaced their unsent states (counted in health)
  // instead of queueing them; the stalled readers (never reading) cause drops as soon as their
  // receive window and the server's 16 KiB of unsent bytes are full.
  const double dropped = Number(r.health_end, "stream_state_frames_dropped") -
                         Number(r.health_start, "stream_state_frames_dropped");
  EXPECT_GT(dropped, 0.0);
  // What the slow readers (4 Hz of the 10 Hz stream) got was fresh, not a backlog: a queue would
  // age the state read at time t by ~0.6 t, i.e. ~6 s at the end of the run (without the server's
  // unsent limit and with default socket buffers: 8.3 s after 10 s, 0 dropped).
  EXPECT_GT(l.slow.states, 0u);
  EXPECT_LT(l.slow.age.max, 3.0);

  // Memory bounded: RSS growth over the run below 128 MiB. The mapper alone grows the process by
  // ~50 MiB in the first 10 s of following without any client; buffering the states of the
  // stalled readers would add ~1.6 MiB per reader and 10 s, so the drop counter above is the sharp
  // check and this one catches gross leaks.
  ASSERT_GT(r.rss_start_kb, 0);
  EXPECT_LT(r.rss_end_kb - r.rss_start_kb, 128 * 1024) << "KiB";

  // The robot loop did not stall under the load: every tick started within the server's command
  // timeout (2 s) of the previous one, so no REST command timed out waiting for the loop. This is
  // liveness; the rate itself is the disabled semnav_load_loop_rate check below.
  EXPECT_GT(Number(r.health_end, "loop_stats_ticks"), 0.0);
  EXPECT_LT(Number(r.health_end, "loop_period_max_ms"), 2000.0);
}

// "The robot loop keeps its rate" under the load: the longest period below 10x the
// nominal 25 ms and the p99 below 2x, with the loop as a robot runs it: camera frames rendered
// on the camera-driver thread (the default) and real-time scheduling of the control loop
// (--loop-priority 20). Where SCHED_FIFO is refused (no CAP_SYS_NICE) the check is skipped, not
// passed: normal scheduling measured p99 64-77 ms at load average 5-9 (docs/operations.md "Load
// test").
TEST(LoadSmoke, RobotLoopKeepsItsRate) {
  const ScenarioReport r = RunSmoke("loop_rate", {"--loop-priority", "20"});
  ASSERT_FALSE(r.health_end.is_null());
  const std::string scheduling = r.health_end.value("loop_scheduling", std::string("?"));
  if (scheduling.rfind("fifo", 0) != 0)
    GTEST_SKIP() << "the robot loop has no real-time scheduling here: " << scheduling;
  const double nominal = Number(r.health_end, "loop_period_nominal_ms");
  ASSERT_GT(nominal, 0.0);
  EXPECT_LT(Number(r.health_end, "loop_period_max_ms"), 10.0 * nominal);
  EXPECT_LT(Number(r.health_end, "loop_period_p99_ms"), 2.0 * nominal);
  EXPECT_EQ(r.health_end.value("camera_delivery", std::string("?")), "when_ready");
}

// The robot loop's rate under the load without real-time scheduling, as on a robot computer
// that refuses SCHED_FIFO (no CAP_SYS_NICE), with the measures semnav has there: the API's io
// threads niced (--io-nice 10) so the loop wins over serving clients, and the load client niced
// as clients on other machines would be. Under normal scheduling the loop gets a fair share of
// the machine, no more: with load average L on C cores a runnable thread gets about C / L of a
// core, so a tick of c s of CPU can run at most (C / L) / c times a second. The check is that
// the loop is not starved below half of that (or of its nominal rate, if lower), and that no
// period exceeds 2 s. Measured on the shared 2-core machine: load 4-7.5, 25.3-28.9 ticks/s of 40
// (fair share >= 40); load 20, 18.9 ticks/s against a fair share of 16.7 (docs/operations.md
// "Load test"). Holding the period itself takes SCHED_FIFO (RobotLoopKeepsItsRate).
double LoadAverage() {
  double one_minute = 0.0;
  std::ifstream("/proc/loadavg") >> one_minute;
  return one_minute;
}

TEST(LoadSmoke, RobotLoopKeepsItsRateWithoutRealTime) {
  const ScenarioReport r =
      RunSmoke("loop_rate_normal", {"--loop-priority", "0", "--io-nice", "10"}, 10);
  ASSERT_FALSE(r.health_end.is_null());
  EXPECT_EQ(r.health_end.value("loop_scheduling", std::string("?")).rfind("normal", 0), 0u);
  const double nominal = Number(r.health_end, "loop_period_nominal_ms");
  const double cpu = Number(r.health_end, "loop_cpu_p50_ms");
  ASSERT_GT(nominal, 0.0);
  ASSERT_GT(cpu, 0.0);
  const double cores = std::max(1u, std::thread::hardware_concurrency());
  const double load = LoadAverage();
  const double share = cores / std::max(load, cores);  // of one core
  const double fair_rate = std::min(1e3 / nominal, share * 1e3 / cpu);
  std::cout << "load average " << load << " on " << cores << " cores: fair-share rate " << fair_rate
            << " Hz\n";
  EXPECT_GT(Number(r.health_end, "loop_rate_hz"), 0.5 * fair_rate);
  EXPECT_LT(Number(r.health_end, "loop_period_max_ms"), 2000.0);
  EXPECT_EQ(r.health_end.value("camera_delivery", std::string("?")), "when_ready");
}

}  // namespace
}  // namespace semnav::load
