// The scene of the pointing experiments (pointing_scene.h).
#include "eval/pointing_scene.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace semnav::eval::pointing_scene {

const std::vector<TrainingTarget>& TrainingTargets() {
  static const std::vector<TrainingTarget> kTargets = {
      {"target_1", {0.75, 0.45, 0.75}},  {"target_2", {0.75, 0.0, 0.75}},
      {"target_3", {0.75, -0.45, 0.75}}, {"target_4", {1.05, 0.0, 0.75}},
      {"target_5", {0.5, -1.5, 1.2}},    {"target_6", {1.0, -1.5, 1.2}},
      {"target_7", {1.5, -1.5, 1.2}}};
  return kTargets;
}

Result<sim::World> MakeWorld(const std::vector<std::pair<std::string, Eigen::Vector2d>>& objects) {
  nlohmann::json objs = nlohmann::json::array();
  for (const auto& [name, c] : objects)
    objs.push_back({{"name", name}, {"center", {c.x(), c.y()}}, {"on_table", "table"}});
  nlohmann::json w = {{"name", "pointing_scene"},
                      {"robot", {{"start", {0.0, 0.0, 0.0}}}},
                      {"tables",
                       {{{"name", "table"},
                         {"center", {kTableX, 0.0}},
                         {"size", {1.2, 0.8}},
                         {"yaw", M_PI / 2},
                         {"height", kTableHeight}}}},
                      {"objects", objs},
                      {"people",
                       {{{"id", 1},
                         {"name", "user"},
                         {"user", true},
                         {"start", {kUserX, 0.0, M_PI}},
                         {"height", kUserHeight}}}}};
  return sim::ParseWorld(w.dump());
}

Result<std::unique_ptr<sim::Simulator>> MakeSimulator(const sim::World& world,
                                                      std::uint64_t noise_seed,
                                                      std::uint64_t pointing_seed,
                                                      const sim::PointingPopulation& population) {
  sim::SimulatorOptions o;
  o.seed = noise_seed;
  o.enable_camera = false;
  o.front_laser.rate = o.back_laser.rate = 0.1;  // unused here
  o.per_user_pointing = true;
  o.pointing_seed = pointing_seed;
  o.pointing_population = population;
  return sim::Simulator::Create(world, o);
}

Result<std::optional<gesture::PointingGesture>> PointOnce(sim::Simulator* sim,
                                                          gesture::PointingDetector* detector,
                                                          const Eigen::Vector3d& target,
                                                          sim::GestureAim* aim, bool settle) {
  detector->Arm();
  sim->UserPoint(target, kPointDuration);
  const double t0 = sim->time();
  std::optional<gesture::PointingGesture> got;
  while (sim->time() - t0 < kPointDuration + kRest && (settle || !got)) {
    sim->Step();
    auto f = sim->TakeSkeletons();
    if (!f || got) continue;
    auto r = detector->Feed(*f);
    if (!r) return std::unexpected(r.error());
    if (*r) {
      got = **r;
      *aim = sim->people()[0].pointing_aim;
      detector->Disarm();
    }
  }
  detector->Disarm();
  if (!got) return got;
  // Base -> map with the robot's pose (standing still at its true pose).
  const Pose2 rp = sim->true_pose();
  Eigen::Isometry3d base_in_map = Eigen::Isometry3d::Identity();
  base_in_map.linear() = Eigen::AngleAxisd(rp.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  base_in_map.translation() = Eigen::Vector3d(rp.x, rp.y, 0.0);
  return std::optional<gesture::PointingGesture>(got->Transformed(base_in_map));
}

Result<GestureCounts> PointAtEach(sim::Simulator* sim, gesture::PointingDetector* detector,
                                  const std::vector<TrainingTarget>& targets, int repetitions,
                                  const GestureCallback& on_gesture) {
  GestureCounts n;
  for (int rep = 0; rep < repetitions; ++rep)
    for (size_t k = 0; k < targets.size(); ++k) {
      const Eigen::Vector3d target = FromUserFrame(targets[k].user);
      sim::GestureAim aim;
      auto g = PointOnce(sim, detector, target, &aim);
      if (!g) return std::unexpected(g.error());
      ++n.total;
      if (!*g) {
        ++n.missed;
        continue;
      }
      on_gesture(k, target, **g, aim);
    }
  return n;
}

}  // namespace semnav::eval::pointing_scene
