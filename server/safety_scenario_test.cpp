// Motion safety, randomized: many seeds of people walking across the corridor and of
// goals, go_to and follow tasks, the whole robot loop on the simulator faster than real time.
// Counts the base's contacts with the simulator's own contact truth (walls, tables, door leaves,
// people): zero allowed. Reports per seed the distance driven, the smallest sampled gap between
// the base and a person (centre distance - 0.3 m base - 0.25 m person collision radius) and the
// smallest clearance the command gate saw (footprint rim to a laser return or a tracked body).
// CTest runs seeds 1-12 (~1 min of CPU).
// Horizons: go_to until it ends or 12 s, follow 8 s (the user walks off down the corridor).
// SEMNAV_SAFETY_SEEDS=N runs N seeds (default 12), from SEMNAV_SAFETY_FIRST_SEED (1);
// SEMNAV_SAFETY_TRACE=1 prints every sample with a person closer than 0.12 m to the base (and the
// tracks within 1.2 m).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <thread>

#include "robot_loop.h"
#include "semnav/sim/world.h"

namespace semnav::server {
namespace {

constexpr double kBaseRadius = 0.3;     // m, the office world's robot
constexpr double kPersonRadius = 0.25;  // m, the simulator's person collision radius

struct SeedResult {
  int contacts = 0;
  double driven = 0.0;  // m, truth
  double min_person_gap = std::numeric_limits<double>::infinity();
  double min_laser_clearance = std::numeric_limits<double>::infinity();
  double sim_time = 0.0;
  std::string outcome;
};

// The office with `walkers` extra people crossing the main corridor (y in [-1.2, 1.2]) back and
// forth at random places ahead of the robot, at random speeds, with random pauses.
sim::World RandomWorld(std::mt19937_64& rng, int walkers) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  EXPECT_TRUE(world.has_value());
  std::uniform_real_distribution<double> x(4.5, 12.0), dx(-1.5, 1.5), speed(0.6, 1.4),
      pause(0.0, 2.0);
  for (int k = 0; k < walkers; ++k) {
    sim::Person p;
    p.id = 10 + k;
    p.name = "walker_" + std::to_string(k);
    const double x0 = x(rng);
    const double side = (rng() & 1) ? 0.9 : -0.9;
    p.start = Pose2{x0, side, side > 0 ? -M_PI / 2 : M_PI / 2};
    p.loop = true;
    double at = x0;
    for (int leg = 0; leg < 4; ++leg) {
      sim::ScriptAction walk;
      walk.type = sim::ScriptAction::Type::kWalk;
      at = std::clamp(at + dx(rng), 4.0, 14.0);
      walk.to = {at, (leg % 2 == 0) ? -side : side};
      walk.speed = speed(rng);
      p.script.push_back(walk);
      sim::ScriptAction wait;
      wait.type = sim::ScriptAction::Type::kWait;
      wait.duration = pause(rng);
      p.script.push_back(wait);
    }
    world->people.push_back(std::move(p));
  }
  return std::move(*world);
}

SeedResult RunSeed(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  sim::SimulatorOptions so;
  so.seed = seed;
  so.enable_camera = false;
  auto sim = sim::Simulator::Create(RandomWorld(rng, 2 + static_cast<int>(seed % 2)), so);
  EXPECT_TRUE(sim.has_value());
  auto people = PeoplePipeline::Load(SEMNAV_CONFIG_DIR "/people_detectors.txt");
  EXPECT_TRUE(people.has_value());
  RobotLoopOptions opt;
  opt.realtime_factor = 0.0;  // as fast as the machine allows
  RobotLoop loop(std::move(*sim), std::move(*people), nullptr, opt);
  loop.Start();
  auto wait_sim = [&](double t) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (loop.Snapshot()->sim_time < t && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  SeedResult r;
  wait_sim(1.5);  // the tracker confirms the user standing in front of the robot
  std::uniform_real_distribution<double> gx(9.0, 18.0), gy(-0.6, 0.6);
  const bool follow = seed % 3 == 0;  // a third follow (the follower is the costly planner)
  api::TaskRequest req;
  double horizon = 0.0;
  if (follow) {
    req.type = "follow";
    req.heartbeat = false;  // a scripted client
    loop.Submit(api::SimUserWalk{{gx(rng), gy(rng)}}).get();
    horizon = 8.0;
  } else {
    req.type = "go_to";
    req.pose = Pose2{gx(rng), gy(rng), 0.0};
    horizon = 12.0;
  }
  auto reply = loop.Submit(api::StartTask{req}).get();
  EXPECT_TRUE(reply.has_value()) << (reply ? "" : reply.error().message);
  if (!reply) return r;
  const std::uint64_t id = reply->task->id;
  const double t0 = loop.Snapshot()->sim_time;
  Pose2 last = loop.Snapshot()->sim->robot_pose;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  for (;;) {
    const auto s = loop.Snapshot();
    const Pose2 p = s->sim->robot_pose;
    r.driven += std::hypot(p.x - last.x, p.y - last.y);
    last = p;
    for (const auto& person : s->sim->people)
      r.min_person_gap = std::min(r.min_person_gap, std::hypot(person.x - p.x, person.y - p.y) -
                                                        kBaseRadius - kPersonRadius);
    r.min_laser_clearance = std::min(r.min_laser_clearance, s->safety.clearance);
    if (std::getenv("SEMNAV_SAFETY_TRACE"))
      for (const auto& person : s->sim->people)
        if (std::hypot(person.x - p.x, person.y - p.y) - kBaseRadius - kPersonRadius < 0.12)
          std::printf(
              "  t=%.3f base (%.3f, %.3f, %.3f) v=%.2f w=%.2f cmd=(%.2f, %.2f) gate '%s' %.2f "
              "cl %.3f | %s (%.3f, %.3f) gap %.3f\n",
              s->sim_time, p.x, p.y, p.theta, s->robot_velocity.linear, s->robot_velocity.angular,
              s->command.linear, s->command.angular, s->safety.reason.c_str(), s->safety.scale,
              s->safety.clearance, person.name.c_str(), person.x, person.y,
              std::hypot(person.x - p.x, person.y - p.y) - kBaseRadius - kPersonRadius);
    if (std::getenv("SEMNAV_SAFETY_TRACE"))
      for (const auto& t : s->people)
        if (std::hypot(t.x - p.x, t.y - p.y) < 1.2)
          std::printf("      track %d (%.3f, %.3f) v (%.2f, %.2f)\n", t.track_id, t.x, t.y, t.vx,
                      t.vy);
    if (s->sim->contacts > r.contacts) {  // what the robot did when it touched something
      std::printf(
          "  contact at t=%.2f: base (%.2f, %.2f, %.2f) v=(%.2f, %.2f) cmd=(%.2f, %.2f) "
          "gate '%s' scale %.2f clearance %.2f\n",
          s->sim_time, p.x, p.y, p.theta, s->robot_velocity.linear, s->robot_velocity.angular,
          s->command.linear, s->command.angular, s->safety.reason.c_str(), s->safety.scale,
          s->safety.clearance);
      for (const auto& person : s->sim->people)
        if (std::hypot(person.x - p.x, person.y - p.y) < 1.5)
          std::printf("    person %s at (%.2f, %.2f) v=(%.2f, %.2f)\n", person.name.c_str(),
                      person.x, person.y, person.vx, person.vy);
      for (const auto& t : s->people)
        if (std::hypot(t.x - p.x, t.y - p.y) < 1.5)
          std::printf("    track %d at (%.2f, %.2f)\n", t.track_id, t.x, t.y);
    }
    r.contacts = s->sim->contacts;
    r.sim_time = s->sim_time;
    bool done = false;
    for (const auto& t : s->tasks)
      if (t.id == id) {
        r.outcome = std::string(tasks::TaskStateName(t.state)) +
                    (t.reason.empty() ? "" : " (" + t.reason + ")");
        done = tasks::IsTerminal(t.state);
      }
    if (done || s->sim_time > t0 + horizon || std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  loop.Stop();
  return r;
}

TEST(SafetyScenario, NoContactOverRandomSeeds) {
  int seeds = 12;
  if (const char* env = std::getenv("SEMNAV_SAFETY_SEEDS")) seeds = std::max(1, std::atoi(env));
  double min_gap = std::numeric_limits<double>::infinity();
  double min_clearance = std::numeric_limits<double>::infinity();
  double driven = 0.0, sim_time = 0.0;
  int total_contacts = 0;
  int first = 1;
  if (const char* env = std::getenv("SEMNAV_SAFETY_FIRST_SEED"))
    first = std::max(1, std::atoi(env));
  for (int seed = first; seed < first + seeds; ++seed) {
    const SeedResult r = RunSeed(static_cast<std::uint64_t>(seed));
    std::printf(
        "seed %2d %-6s contacts %d  driven %5.1f m  min person gap %5.2f m  min gate clearance "
        "%5.2f m  sim %5.1f s  %s\n",
        seed, seed % 3 == 0 ? "follow" : "go_to", r.contacts, r.driven, r.min_person_gap,
        r.min_laser_clearance, r.sim_time, r.outcome.c_str());
    std::fflush(stdout);
    EXPECT_EQ(r.contacts, 0) << "seed " << seed;
    // The robot must have driven: standing still would pass the contact check trivially.
    EXPECT_GT(r.driven, 1.0) << "seed " << seed << ": " << r.outcome;
    total_contacts += r.contacts;
    min_gap = std::min(min_gap, r.min_person_gap);
    min_clearance = std::min(min_clearance, r.min_laser_clearance);
    driven += r.driven;
    sim_time += r.sim_time;
  }
  std::printf(
      "%d seeds: %d contacts, %.0f m driven, %.0f s simulated, min person gap %.2f m, min laser "
      "clearance %.2f m\n",
      seeds, total_contacts, driven, sim_time, min_gap, min_clearance);
}

}  // namespace
}  // namespace semnav::server
