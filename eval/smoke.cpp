// semnav-eval smoke: the simulated robot drives a scripted closed path for 60 s of sim time
// (15 s with --quick) with every sensor running. Reports the simulation speed (x real time) and
// the final pose error of wheel odometry against ground truth.
#include <chrono>
#include <cmath>
#include <filesystem>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "eval/scripted_driver.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav::eval {

namespace {

// What the drive recorded: truth and odometry sampled every 8 steps (and at the end), sensor
// frames taken, distance driven (m) and wall time (s).
struct SmokeDrive {
  std::vector<Pose2> truth, odom;
  std::size_t front = 0, back = 0, rgbd = 0, skel = 0;
  double distance = 0.0;
  double wall = 0.0;
};

// Drives `sim` with `driver` for `duration` s of sim time, taking every sensor's output.
SmokeDrive Drive(sim::Simulator& sim, ScriptedDriver& driver, double duration, double dt) {
  SmokeDrive d;
  d.truth = {sim.true_pose()};
  d.odom = {sim.odometry().pose};
  Pose2 last = sim.true_pose();
  const auto wall_start = std::chrono::steady_clock::now();
  while (sim.time() < duration - 1e-9) {
    sim.SetCommand(driver.Command(sim.true_pose(), sim.true_velocity(), dt));
    sim.Step();
    d.front += sim.TakeFrontScan().has_value();
    d.back += sim.TakeBackScan().has_value();
    d.rgbd += sim.TakeRgbd().has_value();
    d.skel += sim.TakeSkeletons().has_value();
    const Pose2 p = sim.true_pose();
    d.distance += std::hypot(p.x - last.x, p.y - last.y);
    last = p;
    if (sim.step_count() % 8 == 0) {
      d.truth.push_back(p);
      d.odom.push_back(sim.odometry().pose);
    }
  }
  d.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  d.truth.push_back(sim.true_pose());
  d.odom.push_back(sim.odometry().pose);
  return d;
}

std::string fmt(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return std::string(buf);
}

// The truth and odometry paths on the world's grid (DIR/smoke_paths.png); the file written.
Result<std::string> PlotPaths(const EvalContext& ctx, const OccupancyGrid& grid,
                              const SmokeDrive& drive, double duration) {
  std::filesystem::create_directories(ctx.out_dir);
  const std::string plot = (std::filesystem::path(ctx.out_dir) / "smoke_paths.png").string();
  if (auto s = PlotPathsOnGrid(
          grid, {{"truth", drive.truth, 40, 160, 40}, {"odometry", drive.odom, 40, 40, 220}},
          "smoke: ground truth vs wheel odometry, " + fmt(duration, 0) + " s of sim time", plot);
      !s)
    return std::unexpected(s.error());
  return plot;
}

}  // namespace

Result<ExperimentResult> RunSmoke(const EvalContext& ctx) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  if (!world) return std::unexpected(world.error());
  sim::SimulatorOptions options;
  options.seed = ctx.seed;
  options.enable_camera = true;
  auto simulator = sim::Simulator::Create(*world, options);
  if (!simulator) return std::unexpected(simulator.error());
  sim::Simulator& sim = **simulator;
  const OccupancyGrid grid = sim.StaticOccupancy();

  auto driver = ScriptedDriver::Create(SmokeLoop(), grid, world->robot.radius);
  if (!driver) return std::unexpected(driver.error());

  const double duration = ctx.quick ? 15.0 : 60.0;
  const SmokeDrive drive = Drive(sim, *driver, duration, options.dt);
  const std::size_t front = drive.front, back = drive.back, rgbd = drive.rgbd, skel = drive.skel;
  const double distance = drive.distance, wall = drive.wall;
  const Pose2 t = sim.true_pose();
  const Pose2 o = sim.odometry().pose;
  const double pos_err = std::hypot(t.x - o.x, t.y - o.y);
  const double yaw_err = std::abs(WrapAngle(t.theta - o.theta));
  const double rtf = duration / std::max(wall, 1e-9);

  ExperimentResult r;
  const double expected_front = duration * options.front_laser.rate;
  const double expected_rgbd = duration * options.camera.rate;
  r.checks.push_back({"no_contacts", sim.contact_count() == 0,
                      std::to_string(sim.contact_count()) + " contacts with the world"});
  r.checks.push_back({"drove_the_path", distance >= 0.5 * duration * driver->cruise_speed(),
                      std::to_string(distance) + " m travelled"});
  r.checks.push_back({"front_laser_rate", std::abs(front - expected_front) <= 1.0,
                      std::to_string(front) + " scans, expected " + std::to_string(expected_front)});
  r.checks.push_back({"camera_rate", std::abs(rgbd - expected_rgbd) <= 1.0,
                      std::to_string(rgbd) + " frames, expected " + std::to_string(expected_rgbd)});
  // Odometry noise must be present (the robot is not given the truth) and modest.
  r.checks.push_back({"odometry_noisy_but_bounded", pos_err > 1e-4 && pos_err < 0.05 * distance,
                      std::to_string(pos_err) + " m after " + std::to_string(distance) + " m"});

  auto plot = PlotPaths(ctx, grid, drive, duration);
  if (!plot) return std::unexpected(plot.error());
  r.plots.push_back(*plot);

  r.json = {
      {"experiment", "smoke"},
      {"seed", ctx.seed},
      {"quick", ctx.quick},
      {"world", world->name},
      {"sim_duration_s", duration},
      {"sim_dt_s", options.dt},
      {"wall_time_s", wall},
      {"sim_speed_x_realtime", rtf},
      {"distance_travelled_m", distance},
      {"contacts", sim.contact_count()},
      {"frames", {{"front_scan", front}, {"back_scan", back}, {"rgbd", rgbd}, {"skeletons", skel}}},
      {"final_truth_pose", {{"x", t.x}, {"y", t.y}, {"theta", t.theta}}},
      {"final_odometry_pose", {{"x", o.x}, {"y", o.y}, {"theta", o.theta}}},
      {"final_error", {{"position_m", pos_err}, {"heading_rad", yaw_err}}},
      {"drift_percent_of_distance", distance > 0 ? 100.0 * pos_err / distance : 0.0},
  };
  r.table = {
      {"sim duration (s)", fmt(duration, 1)},
      {"wall time (s)", fmt(wall, 3)},
      {"sim speed (x real time)", fmt(rtf, 1)},
      {"distance travelled (m)", fmt(distance, 2)},
      {"final position error (m)", fmt(pos_err, 4)},
      {"final heading error (rad)", fmt(yaw_err, 4)},
      {"drift (% of distance)", fmt(distance > 0 ? 100.0 * pos_err / distance : 0.0, 2)},
      {"front scans / camera frames", std::to_string(front) + " / " + std::to_string(rgbd)},
      {"contacts", std::to_string(sim.contact_count())},
  };
  return r;
}

}  // namespace semnav::eval
