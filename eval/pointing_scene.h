// The scene shared by `semnav-eval train-pointing` (the statistics of §5.2, Table 2) and
// `semnav-eval pointing` (the object separation test, Fig. 10): a table between the robot and a
// simulated user who points with the per-user model of sim/pointing_user.h.
//
// Map = robot base frame: the robot at the origin facing +x, its camera looking at the user; a
// 1.2 x 0.8 m table whose 0.8 m depth runs from x = 1.2 to 2.0; the user stands 0.35 m behind
// its far edge facing the robot (x = 2.35), so the table centre is 0.75 m in front of the user.
//
// Users are pointing seeds of the simulator's per-user model. Training users and evaluation
// users come from disjoint seed ranges, so a statistics table is never fitted on the user it is
// evaluated with: training seeds are >= kTrainingSeedBase, evaluation seeds below it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "semnav/core/gesture/pointing.h"
#include "semnav/core/status.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav::eval::pointing_scene {

constexpr double kTableX = 1.6;         // m, table centre (map x)
constexpr double kTableHeight = 0.75;   // m
constexpr double kUserX = 2.35;         // m, user torso (map x), facing -x
constexpr double kUserHeight = 1.72;    // m
constexpr double kPointDuration = 3.0;  // s, one gesture (Simulator::UserPoint)
constexpr double kRest = 1.5;           // s, arm down between gestures

constexpr std::uint64_t kTrainingSeedBase = 1'000'000'000;
// Training user u (0-based) of a `train-pointing --seed S` run.
inline std::uint64_t TrainingUserSeed(std::uint64_t seed, int u) {
  return kTrainingSeedBase + 1000 * seed + static_cast<std::uint64_t>(u);
}
inline bool IsTrainingUserSeed(std::uint64_t s) { return s >= kTrainingSeedBase; }
// Population user u of a `pointing-population --seed S` run (a measurement of the simulated
// population, never training): [kPopulationSeedBase, kTrainingSeedBase), above every
// evaluation user of `semnav-eval pointing` (its seeds are below 5e8).
constexpr std::uint64_t kPopulationSeedBase = 500'000'000;
inline std::uint64_t PopulationUserSeed(std::uint64_t seed, int u) {
  return kPopulationSeedBase + 100'000 * seed + static_cast<std::uint64_t>(u);
}

// A map point from user-frame coordinates (x forward of the user, y to the user's left, z up).
inline Eigen::Vector3d FromUserFrame(const Eigen::Vector3d& u) {
  return {kUserX - u.x(), -u.y(), u.z()};
}

// The seven training targets of §5.2 (the paper: 4 on the table, 3 on the wall; Fig. 8 gives no
// coordinates, so these are ASSUMED, user frame, m): target_1..4 on the table top (z 0.75) at
// (0.75, +0.45), (0.75, 0) = target_2 where the separation test's cans stand, (0.75, -0.45),
// (1.05, 0); target_5..7 on a wall 1.5 m to the user's right at z 1.2 and x 0.5, 1.0, 1.5.
struct TrainingTarget {
  const char* name;
  Eigen::Vector3d user;  // user frame, m
};
const std::vector<TrainingTarget>& TrainingTargets();

// The world: the table, the user (person id 1), and objects (name, map x, map y) on the table.
Result<sim::World> MakeWorld(const std::vector<std::pair<std::string, Eigen::Vector2d>>& objects);

// The simulator for one block of gestures: per-user pointing with `pointing_seed` (the same user
// in every block with that seed), gesture and joint noise from `noise_seed`; no camera.
// `population`: the simulator's default population unless an experiment overrides it.
Result<std::unique_ptr<sim::Simulator>> MakeSimulator(
    const sim::World& world, std::uint64_t noise_seed, std::uint64_t pointing_seed,
    const sim::PointingPopulation& population = {});

// One gesture as the robot perceives it: the detector is armed (a labeling request waits), the
// user points at `target` (map) for kPointDuration and rests kRest; the first gesture the core
// detector reports, in the map frame (the robot standing still at its true pose), or nullopt when
// none fired. `aim` receives the simulated user's true aim errors of that gesture. `settle`:
// step on to the end of the gesture and the rest after it, so the simulator can point again;
// false: return as soon as the detector fires (a simulator used for one gesture only).
Result<std::optional<gesture::PointingGesture>> PointOnce(sim::Simulator* sim,
                                                          gesture::PointingDetector* detector,
                                                          const Eigen::Vector3d& target,
                                                          sim::GestureAim* aim, bool settle = true);

// Gestures pointed and gestures the detector missed, of a PointAtEach block.
struct GestureCounts {
  int total = 0;
  int missed = 0;
};
// `repetitions` rounds of one PointOnce at each of `targets` in turn; `on_gesture(k, target,
// gesture, aim)` receives each detected gesture at targets[k] (target in the map frame).
using GestureCallback = std::function<void(
    size_t, const Eigen::Vector3d&, const gesture::PointingGesture&, const sim::GestureAim&)>;
Result<GestureCounts> PointAtEach(sim::Simulator* sim, gesture::PointingDetector* detector,
                                  const std::vector<TrainingTarget>& targets, int repetitions,
                                  const GestureCallback& on_gesture);

}  // namespace semnav::eval::pointing_scene
