// The tasks' inputs in offline simulator runs (semnav-eval follow and context, the follow door
// scenario test): every step's front (ankle) and back (torso) scans through the server's people
// pipeline (PeoplePipeline: leg + torso detectors -> one Kalman tracker, robot pose = wheel
// odometry), and the tasks::TickContext built from them. The robot loop does the same on its
// threads (robot_loop.cpp); this is its single-threaded form for experiments and scenario tests.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "people_pipeline.h"
#include "semnav/core/tasks/task.h"
#include "semnav/sim/simulator.h"

namespace semnav::server {

class SimTaskInputs {
 public:
  // The trained detectors the server ships (config/people_detectors.txt).
  static constexpr const char* kDetectorParams = SEMNAV_CONFIG_DIR "/people_detectors.txt";

  // Errors as PeoplePipeline::Load (missing or incomplete parameter file).
  static Result<SimTaskInputs> Load(const std::string& detector_params = kDetectorParams);

  // Call once after each sim.Step(): feeds the new scans to the pipeline, predicts the tracks to
  // sim.time() and returns the context at that time. It points into this object (scan, tracks)
  // and at `map` / `semantic` (may be null), so it is valid until the next Update.
  const tasks::TickContext& Update(sim::Simulator& sim, const OccupancyGrid* map,
                                   const tasks::SemanticContext* semantic = nullptr);

  // The command gate's sensors at the last Update, as the robot loop passes them: the newest
  // front and back scans with the odometry poses they were taken at, the tracked people (odometry
  // frame) and the odometry. Points into this object; valid until the next Update.
  const GateSensors& gate_sensors() const { return sensors_; }

  const tasks::TickContext& context() const { return ctx_; }
  const std::vector<people::Track>& tracks() const { return tracks_; }
  const Odometry& odometry() const { return odom_; }  // at the last Update

 private:
  explicit SimTaskInputs(PeoplePipeline people) : people_(std::move(people)) {}

  PeoplePipeline people_;
  std::optional<LaserScan> front_;  // newest front scan
  Pose2 front_pose_;                // odometry pose it was taken at
  std::optional<LaserScan> back_;   // newest back scan
  Pose2 back_pose_;
  std::vector<GatePerson> gate_people_;
  GateSensors sensors_;
  std::vector<people::Track> tracks_;
  Odometry odom_;
  tasks::TickContext ctx_;
};

}  // namespace semnav::server
