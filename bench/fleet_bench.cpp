// How many robots one PostgreSQL database holds: N simulated robots (threads, each with its own
// connection, as each semnav-server has) write what a mapping robot writes, and a label written
// by one robot is timed until another robot's change feed (LISTEN/NOTIFY) announces it.
//
// A robot's write load, measured on the simulated office (semnav-server driving a go_to across
// the corridor, 35 s of sim time): 27 keyframes, 438 landmark upserts, i.e. about one keyframe
// transaction per 1.25 s carrying ~16 changed landmarks (planes with ~22 hull vertices and wall
// lines), and about one new landmark per keyframe on a first drive, fewer once the building is
// mapped. Robots of one building re-observe the same landmarks: each keyframe here merges 16
// landmarks drawn from a pool of kPoolSize shared ids, so writers meet on rows (row locks, row
// version conflicts re-run by the store), and every kNewEvery-th keyframe adds a new one.
//
// The program starts a throw-away PostgreSQL server (storage/testing/pg_test_server.h; fsync on,
// the defaults of initdb) and, after the benchmarks, checks that no write was lost: every
// landmark's row version equals the number of committed merges of it, every added one has a row
// of its own (exit code 1 otherwise).
// Run: ./build/bench/semnav_fleet_bench [--benchmark_filter=...] (exit 77: no PostgreSQL).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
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
constexpr int kPerKeyframe = 16;          // re-observed landmarks one keyframe merges
constexpr int kNewEvery = 4;              // keyframes per landmark seen for the first time
constexpr int kHullVertices = 22;         // per plane
constexpr double kKeyframePeriod = 1.25;  // s, one robot's keyframe rate while it maps

std::string g_url;
// Committed merges per (world, id): what the row versions must add up to.
std::mutex g_count_mutex;
// Per world: committed writes per row (the row versions must add up to them), the ids AddLandmarks
// handed out for the pool (index: the pool landmark).
std::map<std::string, std::map<int, long>> g_committed;
std::map<std::string, std::vector<int>> g_pool;
std::map<std::string, std::vector<int>> g_added;  // the ids AddLandmarks handed out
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
  auto& counts = g_committed[world];
  for (const auto& l : written) ++counts[l.id];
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

// One keyframe of robot `robot`, as a robot's SharedLandmarks stores it: the kPerKeyframe
// landmarks it re-observed (distinct pool ids) merged into their rows in one transaction
// (MergeLandmarks: read, merge, write under the row version), and every kNewEvery-th keyframe
// a landmark it sees for the first time added in another (AddLandmarks: under the world's write
// lock, against every stored landmark of the world; here nothing matches, so a new row).
bool Keyframe(MapStore& store, const std::string& world, int robot, long n, std::mt19937& rng) {
  std::vector<int> pool;
  {
    std::lock_guard lock(g_count_mutex);
    pool = g_pool.at(world);
  }
  std::vector<int> index(pool.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  std::shuffle(index.begin(), index.end(), rng);
  std::vector<Landmark> batch;
  for (int i = 0; i < kPerKeyframe; ++i) {
    batch.push_back(Observed(index[i], robot, n));
    batch.back().id = pool[index[i]];
  }
  if (auto s = store.MergeLandmarks(world, batch); !s) {
    ++g_failed;
    std::cerr << "robot " << robot << ": keyframe not stored: " << s.error().message << "\n";
    return false;
  }
  Count(world, batch);
  if (n % kNewEvery != 0) return true;
  Landmark fresh = Observed(static_cast<int>(rng() % kPoolSize), robot, n);
  fresh.id = 0;  // the robot's own id: any, unique in the batch
  auto added = store.AddLandmarks(world, {fresh}, nullptr);
  if (!added) {
    ++g_failed;
    std::cerr << "robot " << robot << ": new landmark not stored: " << added.error().message
              << "\n";
    return false;
  }
  std::lock_guard lock(g_count_mutex);
  g_added[world].push_back(added->front());
  return true;
}

// The pool of `world`: kPoolSize landmarks added once (new rows, as robots add what they see
// first), their ids kept in g_pool. False (and an error on `state`) when they cannot be stored.
bool AddPool(MapStore& store, const std::string& world, benchmark::State& state) {
  std::vector<Landmark> pool;
  for (int i = 0; i < kPoolSize; ++i) {
    pool.push_back(Observed(i, 999, 0));
    pool.back().id = i;  // the adding robot's own ids
  }
  auto ids = store.AddLandmarks(world, pool, nullptr);
  if (!ids) {
    state.SkipWithError(ids.error().message.c_str());
    return false;
  }
  std::lock_guard lock(g_count_mutex);
  g_pool[world] = *ids;
  for (int id : *ids) ++g_committed[world][id];
  return true;
}

// N robots (threads) writing keyframes as fast as the database takes them: the database's
// capacity in keyframe transactions per second (printed after the benchmarks, with the robots it
// holds at one keyframe per kKeyframePeriod each). Google Benchmark's time column is its own
// per-iteration average over the threads, not a commit latency; the capacity lines are the figures.
void BM_KeyframeWrites(benchmark::State& state) {
  const std::string world = "capacity_" + std::to_string(state.threads());
  auto store = Open();
  // Before the loop's start, which every thread waits for.
  if (state.thread_index() == 0) {
    bool fresh;
    {
      std::lock_guard lock(g_count_mutex);
      fresh = !g_pool.count(world);
    }
    if (fresh && !AddPool(*store, world, state)) return;
  }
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
  if (!AddPool(*writer, world, state)) return;  // landmarks to label
  const std::vector<int> pool = g_pool.at(world);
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
    const int id = pool[rng() % pool.size()];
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

void PrintCapacity() {
  for (const auto& [threads, span] : g_spans) {
    const double s = std::chrono::duration<double>(span.last_end - span.start).count();
    if (s <= 0.0) continue;
    const double rate = static_cast<double>(span.keyframes) / s;
    std::printf(
        "capacity, %d robots writing at once: %ld keyframes in %.2f s = %.0f keyframes/s "
        "(%.0f landmark merges/s), enough for %.0f robots mapping at one keyframe per %.2f s\n",
        threads, span.keyframes, s, rate, rate * kPerKeyframe, rate * kKeyframePeriod,
        kKeyframePeriod);
  }
}

// Every committed write is in the row versions (1 at the insert, +1 per merge or label), every
// added landmark in a row of its own.
int CheckNothingLost() {
  auto store = Open();
  long lost = 0, checked = 0;
  for (const auto& [world, counts] : g_committed)
    for (const auto& [id, count] : counts) {
      auto v = store->LandmarkRowVersion(world, id);
      const long have = v && *v ? static_cast<long>(**v) : 0;
      ++checked;
      if (have != count) {
        ++lost;
        std::cerr << world << " landmark " << id << ": " << count
                  << " committed merges, row version " << have << "\n";
      }
    }
  // Every added landmark got a row of its own, written once.
  long added = 0, bad_added = 0;
  for (const auto& [world, ids] : g_added) {
    std::set<int> distinct(ids.begin(), ids.end());
    bad_added += static_cast<long>(ids.size() - distinct.size());
    for (int id : ids) {
      ++added;
      auto v = store->LandmarkRowVersion(world, id);
      if (!(v && *v && **v == 1)) {
        ++bad_added;
        std::cerr << world << " added landmark " << id << ": row version "
                  << (v && *v ? std::to_string(**v) : "none") << "\n";
      }
    }
  }
  lost += bad_added;
  std::cout << "fleet: " << checked << " merged landmarks and " << added << " added ones checked, "
            << lost << " with lost or extra writes, " << g_failed << " writes failed\n";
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
