// How many robots one PostgreSQL database holds: N simulated robots (threads, each with its own
// connection, as each semnav-server has) write what a mapping robot writes, and a label written
// by one robot is timed until another robot's change feed (LISTEN/NOTIFY) announces it.
//
// A robot's write load, measured on the simulated office (semnav-server driving a go_to across
// the corridor, 35 s of sim time): 27 keyframes, 438 landmark upserts, i.e. about one keyframe
// transaction per 1.25 s carrying ~16 changed landmarks (planes with ~22 hull vertices and wall
// lines). Robots of one building re-observe the same landmarks: each keyframe here upserts 16
// landmarks drawn from a pool of kPoolSize shared ids, so writers meet on rows (row locks,
// deadlocks re-run by the store).
//
// The program starts a throw-away PostgreSQL server (storage/testing/pg_test_server.h; fsync on,
// the defaults of initdb) and, after the benchmarks, checks that no write was lost: every
// landmark's row version equals the number of committed upserts of it (exit code 1 otherwise).
// Run: ./build/bench/semnav_fleet_bench [--benchmark_filter=...] (exit 77: no PostgreSQL).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pg_test_server.h"
#include "semnav/storage/map_store.h"

namespace {

using semnav::slam::Landmark;
using semnav::slam::LandmarkKind;
using semnav::storage::MapStore;

constexpr int kPoolSize = 200;            // landmarks of the building the robots re-observe
constexpr int kPerKeyframe = 16;          // landmarks one keyframe transaction upserts
constexpr int kHullVertices = 22;         // per plane
constexpr double kKeyframePeriod = 1.25;  // s, one robot's keyframe rate while it maps

std::string g_url;
// Committed upserts per (world, id): what the row versions must add up to.
std::mutex g_count_mutex;
std::map<std::string, std::array<long, kPoolSize>> g_committed;
std::atomic<long> g_failed{0};
// Per thread count of BM_KeyframeWrites: the wall-clock span of its threads and their keyframes.
struct Span {
  std::chrono::steady_clock::time_point start{}, last_end{};
  long keyframes = 0;
  int runs = 0;  // threads that reported in this span
};
std::map<int, Span> g_spans;

void Count(const std::string& world, const std::vector<Landmark>& written) {
  std::lock_guard lock(g_count_mutex);
  auto [it, fresh] = g_committed.try_emplace(world);
  if (fresh) it->second.fill(0);
  for (const auto& l : written) ++it->second[l.id];
}

std::unique_ptr<MapStore> Open() {
  semnav::storage::DatabaseOptions o;
  o.busy_timeout = 30.0;
  o.max_retries = 100;
  auto s = semnav::storage::OpenMapStore(g_url, o);
  if (!s) {
    std::cerr << "cannot open " << g_url << ": " << s.error().message << "\n";
    std::exit(1);
  }
  return std::move(*s);
}

// Landmark `id` as robot `robot` sees it at its `n`-th observation: a plane (even ids) whose
// hull grows, or a wall line (odd ids).
Landmark Observed(int id, int robot, long n) {
  Landmark l;
  l.id = id;
  l.observations = static_cast<int>(n + 1);
  l.first_seen = 0.0;
  l.last_seen = 0.1 * static_cast<double>(n);
  const double cx = 0.5 * (id % 20), cy = 0.5 * (id / 20);
  if (id % 2 == 0) {
    l.kind = LandmarkKind::kPlane;
    l.plane = Eigen::Vector4d(0.0, 0.0, 1.0, -0.72);
    const double r = 0.4 + 0.001 * static_cast<double>(n % 100) + 0.01 * robot;
    for (int k = 0; k < kHullVertices; ++k) {
      const double a = 2.0 * M_PI * k / kHullVertices;
      l.hull.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a), 0.72);
    }
    l.covariance_diag = Eigen::Vector4d(1e-5, 1e-5, 1e-6, 1e-4);
  } else {
    l.kind = LandmarkKind::kLine;
    l.line_from = Eigen::Vector2d(cx, cy);
    l.line_to = Eigen::Vector2d(cx + 2.0 + 0.001 * static_cast<double>(n % 100), cy);
    l.line_alpha = M_PI / 2;
    l.line_range = cy;
    l.covariance_diag = Eigen::Vector2d(1e-4, 1e-4);
  }
  return l;
}

// One keyframe of robot `robot`: kPerKeyframe distinct pool ids, upserted in one transaction.
bool Keyframe(MapStore& store, const std::string& world, int robot, long n, std::mt19937& rng) {
  std::vector<int> ids(kPoolSize);
  for (int i = 0; i < kPoolSize; ++i) ids[i] = i;
  std::shuffle(ids.begin(), ids.end(), rng);
  std::vector<Landmark> batch;
  for (int i = 0; i < kPerKeyframe; ++i) batch.push_back(Observed(ids[i], robot, n));
  if (auto s = store.SaveLandmarks(world, batch); !s) {
    ++g_failed;
    std::cerr << "robot " << robot << ": keyframe not stored: " << s.error().message << "\n";
    return false;
  }
  Count(world, batch);
  return true;
}

// N robots (threads) writing keyframes as fast as the database takes them: the database's
// capacity in keyframe transactions per second (printed after the benchmarks, with the robots it
// holds at one keyframe per kKeyframePeriod each). Google Benchmark's time column is its own
// per-iteration average over the threads, not a commit latency; the capacity lines are the figures.
void BM_KeyframeWrites(benchmark::State& state) {
  const std::string world = "capacity_" + std::to_string(state.threads());
  auto store = Open();
  std::mt19937 rng(1234 + state.thread_index());
  long n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) Keyframe(*store, world, state.thread_index(), n++, rng);
  const auto t1 = std::chrono::steady_clock::now();
  {
    // The database's rate: all robots' keyframes over the span from the first robot's start
    // to the last one's end (Google Benchmark may run a thread count several times: the last
    // run's span counts).
    std::lock_guard lock(g_count_mutex);
    auto& span = g_spans[state.threads()];
    if (span.runs == 0 || t0 > span.last_end) span = Span{};
    span.start = span.runs == 0 ? t0 : std::min(span.start, t0);
    span.last_end = std::max(span.last_end, t1);
    span.keyframes += n;
    ++span.runs;
  }
  store->Close();
}
BENCHMARK(BM_KeyframeWrites)->Threads(1)->Threads(4)->Threads(16)->Threads(64)->UseRealTime();

// A label written by one robot while `range(0)` other robots map at their real rate (one
// keyframe per kKeyframePeriod each): time from SetLandmarkLabel's call until another robot's
// change feed announces it (the write's commit included). Percentiles are printed per run.
void BM_LabelToOtherRobot(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0));
  const std::string world = "latency_" + std::to_string(robots);
  auto writer = Open();
  auto watcher = Open();
  auto feed = watcher->WatchLandmarks();
  if (!feed || *feed == nullptr) {
    state.SkipWithError("no change feed");
    return;
  }
  std::mt19937 rng(99);
  if (!Keyframe(*writer, world, 999, 0, rng)) return;  // some landmarks to label
  std::vector<Landmark> pool;
  for (int i = 0; i < kPoolSize; ++i) pool.push_back(Observed(i, 999, 0));
  if (auto s = writer->SaveLandmarks(world, pool); !s) {
    state.SkipWithError(s.error().message.c_str());
    return;
  }
  Count(world, pool);
  std::atomic<bool> stop{false};
  std::vector<std::thread> mapping;
  for (int r = 0; r < robots; ++r)
    mapping.emplace_back([&, r] {
      auto store = Open();
      std::mt19937 g(7 + r);
      // Spread the robots' keyframes over the period.
      auto next = std::chrono::steady_clock::now() +
                  std::chrono::duration<double>(kKeyframePeriod * r / std::max(1, robots));
      long n = 1;
      while (!stop) {
        std::this_thread::sleep_until(next);
        if (stop) break;
        Keyframe(*store, world, r, n++, g);
        next += std::chrono::duration<double>(kKeyframePeriod);
      }
      store->Close();
    });
  (void)(*feed)->Wait(0.5);  // drain the setup's notifications
  std::vector<double> ms;
  int label = 0;
  for (auto _ : state) {
    const int id = static_cast<int>(rng() % kPoolSize);
    const auto t0 = std::chrono::steady_clock::now();
    if (auto s = writer->SetLandmarkLabel(world, id, "Room " + std::to_string(label++)); !s) {
      ++g_failed;
      state.SkipWithError(s.error().message.c_str());
      break;
    }
    {
      std::lock_guard lock(g_count_mutex);
      ++g_committed[world][id];
    }
    bool seen = false;
    while (!seen) {
      auto changes = (*feed)->Wait(10.0);
      if (!changes || changes->empty()) {
        state.SkipWithError("the label's change was not announced within 10 s");
        break;
      }
      for (const auto& c : *changes) seen = seen || (c.world == world && c.id == id);
    }
    if (!seen) break;
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  stop = true;
  for (auto& t : mapping) t.join();
  if (!ms.empty()) {
    std::sort(ms.begin(), ms.end());
    const auto pct = [&](double p) {
      return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * (ms.size() - 1) + 0.5))];
    };
    state.counters["p50_ms"] = pct(0.5);
    state.counters["p99_ms"] = pct(0.99);
    state.counters["max_ms"] = ms.back();
  }
  writer->Close();
  watcher->Close();
}
BENCHMARK(BM_LabelToOtherRobot)->Arg(0)->Arg(16)->Arg(64)->Iterations(200)->UseRealTime();

// Every committed upsert is in the row versions (1 at the insert, +1 per update).
void PrintCapacity() {
  for (const auto& [threads, span] : g_spans) {
    const double s = std::chrono::duration<double>(span.last_end - span.start).count();
    if (s <= 0.0) continue;
    const double rate = static_cast<double>(span.keyframes) / s;
    std::printf(
        "capacity, %d robots writing at once: %ld keyframes in %.2f s = %.0f keyframes/s "
        "(%.0f landmark upserts/s), enough for %.0f robots mapping at one keyframe per %.2f s\n",
        threads, span.keyframes, s, rate, rate * kPerKeyframe, rate * kKeyframePeriod,
        kKeyframePeriod);
  }
}

int CheckNothingLost() {
  auto store = Open();
  long lost = 0, checked = 0;
  for (const auto& [world, counts] : g_committed)
    for (int id = 0; id < kPoolSize; ++id) {
      if (counts[id] == 0) continue;
      auto v = store->LandmarkRowVersion(world, id);
      const long have = v && *v ? static_cast<long>(**v) : 0;
      ++checked;
      if (have != counts[id]) {
        ++lost;
        std::cerr << world << " landmark " << id << ": " << counts[id]
                  << " committed upserts, row version " << have << "\n";
      }
    }
  std::cout << "fleet: " << checked << " landmarks checked, " << lost
            << " with lost or extra writes, " << g_failed << " writes failed\n";
  return lost == 0 && g_failed == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  auto pg = semnav::testing::PgTestServer::Start();
  if (!pg) {
    std::cerr << "semnav_fleet_bench: " << pg.error().message << "\n";
    return pg.error().code == semnav::ErrorCode::kNotFound ? 77 : 1;
  }
  auto url = (*pg)->CreateDatabase("fleet");
  if (!url) {
    std::cerr << "semnav_fleet_bench: " << url.error().message << "\n";
    return 1;
  }
  g_url = *url;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  PrintCapacity();
  const int code = CheckNothingLost();
  (void)(*pg)->Stop();
  return code;
}
