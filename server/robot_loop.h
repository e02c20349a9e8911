// The robot loop: the only writer of robot state. A fixed-rate thread that, each tick, executes
// queued API commands, reads the robot's sensors (robot::Robot: the built-in simulator, a live
// ROS robot or a replayed bag), runs perception and control, sends the gated command, and
// publishes an immutable StateSnapshot. It implements the api::Backend contract.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <iterator>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bounded_worker.h"
#include "camera_driver.h"
#include "loop_stats.h"
#include "map_write_gate.h"
#include "mapping_worker.h"
#include "people_pipeline.h"
#include "semnav/api/backend.h"
#include "semnav/core/control/command_gate.h"
#include "semnav/core/labeling/camera_aim.h"
#include "semnav/core/localization/scan_agreement.h"
#include "semnav/core/nav/go_to_task.h"
#include "semnav/core/nav/landmark_goal.h"
#include "semnav/core/tasks/task.h"
#include "semnav/robot/robot.h"
#include "semnav/sim/simulator.h"

namespace semnav::server {

// How camera frames rendered by the camera driver (sim with camera_exposures) reach the loop.
enum class FrameDelivery {
  kAuto,  // kNextTick when unpaced (realtime_factor <= 0) or in mapping lockstep, else kWhenReady
  kNextTick,   // deterministic: the tick after the exposure waits for its frame (as inline
               // rendering)
  kWhenReady,  // a robot's camera: each tick takes the frames finished by then, never waits
};

struct RobotLoopOptions {
  // Robot seconds per wall second for a stepped robot (simulator, replay); <= 0 runs as fast as
  // possible. A live robot runs on its own clock: the loop ticks every robot period.
  double realtime_factor = 1.0;
  // Simulation only, off (0) by default. Mapping lockstep (s, sim time): before a tick, the loop
  // waits while the mapping thread is still busy with a camera frame older than this, so a
  // machine too slow for the asked realtime factor slows the simulated world instead of starving
  // the semantic mapper (which would map less per simulated second than on the robot, where the
  // mapper has its own cores). Scenario timings written in sim seconds then hold on any machine.
  // A real robot's loop never waits for mapping; the measured realtime factor in /health shows
  // the slow-down.
  double sim_mapping_max_lag = 0.0;
  std::size_t event_history = 256;  // events kept for stream subscribers
  // API commands waiting for the next tick; more are answered kUnavailable at once (an e-stop
  // engage is always queued).
  std::size_t max_queued_commands = 64;
  // s of robot time a motion command (cmd_vel, a task start) may wait in the queue; an older
  // one is answered kUnavailable and never runs (a late motion command drives from a stale
  // intent). Robot time is the world's time: a live robot's clock runs with the wall clock, so a
  // loop that is late by 0.5 s refuses the command; a simulator slowed down by a loaded machine
  // also slows the world, so the same wall-clock wait is not stale there.
  double max_motion_command_age = 0.5;
  // Label writes (PATCH/DELETE of a landmark's label, a labeling session's commit) run on one
  // thread of their own with this many queued at most; more are answered kUnavailable at once.
  BoundedWorkerOptions label_writes{16};
  CommandGateOptions gate;  // deadman, limits, sensor age, collision check
  tasks::TaskManagerOptions tasks;
  nav::GoToTaskOptions go_to;  // the go_to task's planners (paper §6.1)
  // Metric goal from a landmark (§6.1.1). The footprint it must keep clear is 0.15 m wider than
  // the robot: measured, a goal pose hugging a door jamb left DWA no way to turn into it.
  nav::LandmarkGoalOptions go_to_goal = [] {
    nav::LandmarkGoalOptions o;
    o.robot_radius = 0.45;
    return o;
  }();
  // The camera mast turns toward the user while a labeling session waits for the pointing
  // gesture, and back to straight ahead otherwise (paper §4.2-4.3; camera_aim.h).
  labeling::CameraAimOptions camera_aim;
  std::size_t tasks_in_snapshot = 16;  // task records published per snapshot
  LoopStatsOptions loop_stats;         // loop period / work time statistics (health)
  // Real-time scheduling of the loop thread while paced (realtime_factor > 0): SCHED_FIFO with
  // this priority (1..99), as robot control loops run (e.g. ros2_control), so API traffic,
  // mapping and camera rendering cannot preempt a tick; 0 (default) = normal scheduling. Needs
  // CAP_SYS_NICE (or an RLIMIT_RTPRIO); without it the loop keeps normal scheduling and health
  // says so. Never applied unpaced (an unpaced loop never sleeps).
  int realtime_priority = 0;
  FrameDelivery camera_delivery = FrameDelivery::kAuto;
  CameraDriverOptions camera_driver;  // used when the simulator captures camera exposures
  std::string world_name;             // for health reports
  std::string database_path;          // for health reports
  // The database link for health reports (unset: always connected).
  std::function<api::DatabaseHealthInfo()> database_health;
  // The robot's pose in the map frame at start (m, m, rad; --initial-pose): its odometry frame
  // is placed there (map -> odom), so its pose, its landmarks and its goals are in the map's
  // frame. Unset: the odometry's own frame is the map frame.
  std::optional<Pose2> initial_pose;
  // Check the front laser's scans against the metric map (the building's, --map) and hold the
  // semantic map's store writes while they do not agree (set_write_gate).
  bool check_scan_agreement = false;
  localization::ScanAgreementOptions scan_agreement;

  Status Validate() const;
};

// Tracks estimated in the odometry frame, expressed in the map frame (state, covariance, heading).
std::vector<people::Track> ToMapFrame(const std::vector<people::Track>& tracks,
                                      const Pose2& map_from_odom);

// The follow task's semantic context from the semantic map: plane landmarks (floor hulls,
// horizontal when |normal z| > 0.9, labeled when they carry a label) and door signs (floor point,
// wall normal from the nearest wall line within 0.3 m; signs without one are left out).
tasks::SemanticContext SemanticContextFromMap(const std::vector<slam::Landmark>& landmarks);

// The landmarks a go_to label names: those whose label matches it (semantic_map::LabelMatches;
// several = a region) and door signs whose text it names (signs::SignTextNames: "214", "Robotics
// Lab", "214 Robotics Lab"), labeled or not. kNotFound listing the known names when none.
Result<std::vector<slam::Landmark>> LandmarksNamed(const std::vector<slam::Landmark>& landmarks,
                                                   const std::string& label);

// The state's robot block from a backend's health.
api::RobotView RobotViewOf(const robot::RobotHealth& health);

class RobotLoop final : public api::Backend {
 public:
  // `mapper` may be null (no semantic mapping, e.g. without a camera).
  RobotLoop(std::unique_ptr<robot::Robot> robot, PeoplePipeline people,
            std::unique_ptr<MappingWorker> mapper, const RobotLoopOptions& options);
  // The built-in simulator as the robot (robot::SimRobot).
  RobotLoop(std::unique_ptr<sim::Simulator> sim, PeoplePipeline people,
            std::unique_ptr<MappingWorker> mapper, const RobotLoopOptions& options);
  ~RobotLoop() override;

  // Interactive labeling (paper §4.3) with the pointing statistics behind `estimator`; call
  // before Start(). Without it, labeling requests are refused (kUnavailable).
  void EnableLabeling(std::shared_ptr<const gesture::PointingEstimator> estimator,
                      const labeling::LabelingOptions& options = {});
  // Replaces the metric map handed to planning (default: the robot's static map, the simulated
  // world's occupancy; a real robot may have none), e.g. a ROS map loaded with --map; call
  // before Start(). kInvalidArgument for an
  // inconsistent or empty grid.
  Status SetMetricMap(OccupancyGrid map);
  // The gate of the semantic map's store writes (map_write_gate.h), driven by the scan agreement
  // when check_scan_agreement; label requests are refused while it is closed. Before Start().
  void SetMapWriteGate(std::shared_ptr<MapWriteGate> gate) { write_gate_ = std::move(gate); }
  void Start();  // spawns the loop thread
  void Stop();   // joins it; pending commands are answered with kUnavailable

  // api::Backend
  std::shared_ptr<const api::StateSnapshot> Snapshot() const override;
  std::shared_ptr<const OccupancyGrid> Map() const override;
  using api::Backend::SetLandmarkLabel;
  using api::Backend::Submit;
  std::future<Result<api::CommandReply>> Submit(api::Command command,
                                                std::shared_ptr<api::CommandClaim> claim) override;
  std::vector<api::Event> EventsSince(std::uint64_t after_seq) const override;
  api::HealthInfo Health() const override;
  std::shared_ptr<const api::SemanticMapSnapshot> SemanticMap() const override;
  std::future<Result<api::CommandReply>> SetLandmarkLabel(
      int id, std::optional<std::string> label, std::shared_ptr<api::CommandClaim> claim) override;
  Result<api::CostLayerView> SocialCosts() const override;

 private:
  struct Pending {
    api::Command command;
    std::promise<Result<api::CommandReply>> done;
    std::shared_ptr<api::CommandClaim> claim;  // null: never canceled
    std::chrono::steady_clock::time_point queued;
    double queued_robot_time = 0.0;  // s, the loop's robot clock at the last tick before Submit
  };
  // The answer for a queued command: its result, or why it was not run (canceled, too late).
  Result<api::CommandReply> ExecuteQueued(Pending& pending);

  // Builds a task from an API request (kInvalidArgument for an unknown type).
  Result<std::unique_ptr<tasks::Task>> MakeTask(const api::TaskRequest& request) const;
  void Run();
  // Wall seconds between tick starts: a live robot's period, a stepped robot's period over the
  // realtime factor; 0 = unpaced (as fast as possible).
  double NominalPeriod() const;
  void Tick(std::array<double, 7>* stage_s);  // stage_s: wall s per kLoopStages entry
  // Tick's steps, in order; the robot's sensors and base are read and commanded in these.
  void SenseLasers(const Odometry& odom);      // the new scans to people tracking
  void MapCameraFrames(const Odometry& odom);  // camera frames to the mapper; map_changed
  bool UpdateTeleop(double now);               // whether teleop is active; teleop_timeout
  // Labeling, the semantic context and the active task; the task's velocity command.
  Twist2 TickTasks(double now, const Odometry& odom, const Pose2& robot_pose);
  // The camera's aim and the gated command to the base.
  void GateCommand(double now, const Odometry& odom, const std::vector<people::Track>& odom_tracks,
                   const Pose2& robot_pose, bool teleop, const Twist2& autonomous);
  // The robot steps (simulator, replay); a simulated camera exposure goes to the camera driver.
  void StepRobot();
  void PublishToRobot();  // what semnav knows, for the robot's own tools (ROS: RViz)

  Result<api::CommandReply> Execute(const api::Command& command);
  // Execute's commands that do more than one call.
  Result<api::CommandReply> EngageEstop(double now);
  Result<api::CommandReply> ReleaseEstop();
  Result<api::CommandReply> StartTask(const api::TaskRequest& request, double now);
  Result<api::CommandReply> TaskReply(std::uint64_t id, const Status& status) const;
  Result<api::CommandReply> StartLabeling(const api::StartLabeling& c, double now);
  Result<api::CommandReply> ConfirmLabeling(const api::ConfirmLabeling& c, double now);
  Result<api::CommandReply> CancelLabeling(const api::CancelLabeling& c, double now);
  // Places the robot at `pose` (map frame) now: the SLAM frame is placed anew in the map frame.
  Result<api::CommandReply> PlaceRobot(const Pose2& pose);
  // The map frame's transform of odometry poses: map pose = MapFromOdom() * odometry pose.
  Pose2 MapFromOdom() const;
  Pose2 MapFromSlam() const;  // the SLAM frame's pose in the map frame
  // Odometry as the mapper takes it (its frame placed at the initial pose).
  Odometry ToSlamFrame(Odometry odom) const;
  // The front scan against the map, the write gate and the health report's block.
  void UpdateScanAgreement(bool new_scan);
  // A landmark of the mapper (SLAM frame) in the map frame.
  slam::Landmark InMapFrame(const slam::Landmark& l) const;
  // The simulated user's commands; kNotFound on a real robot (there is no simulator).
  Result<api::CommandReply> SimUserCommand(const api::SimUserPoint& c);
  Result<api::CommandReply> SimUserCommand(const api::SimUserHoldDoor& c);
  Result<api::CommandReply> SimUserCommand(const api::SimUserWalk& c);
  // Thread-safe; stamped with the latest published sim time.
  void Emit(std::string type, std::string message,
            std::optional<tasks::TaskEvent> task = std::nullopt);
  void EmitTaskEvents();
  void EmitSafetyEvents(double now, const Twist2& requested);
  void TickLabeling(double now, const Pose2& robot, const SkeletonFrame* frame);
  // The follow task's semantic context (paper 6.2): landmarks and door signs of the semantic
  // map, and the pointing gestures the always-armed context detector saw (map frame).
  void UpdateSemanticContext(double now, const Pose2& robot, const SkeletonFrame* frame);
  // Points the camera mast at the user while a labeling session waits for the gesture.
  void AimCamera(double now, const Pose2& robot);
  void Publish();
  // Publish's parts: the camera's pose and view; the simulator's ground truth (null on a real
  // robot).
  std::optional<api::CameraView> CameraSnapshot() const;
  std::shared_ptr<const api::SimTruth> TruthSnapshot() const;
  // Camera frames to the mapper and object labeling, with the odometry pose and front scan of
  // the tick that followed their exposure (the pose and scan inline rendering gave them).
  void DeliverCameraFrames(const Odometry& odom);
  void DeliverFrame(std::shared_ptr<const RgbdFrame> frame, const Pose2& odom_pose,
                    std::shared_ptr<const LaserScan> scan);

  RobotLoopOptions options_;
  std::unique_ptr<robot::Robot> robot_;
  sim::Simulator* sim_ = nullptr;  // robot_->simulator(): null on a real robot
  bool has_camera_ = false;        // the robot has a camera (read by Health on any thread)
  std::shared_ptr<const OccupancyGrid> map_;
  CommandGate gate_;
  PeoplePipeline people_;
  std::unique_ptr<MappingWorker> mapper_;
  std::uint64_t map_version_ = 0;  // last semantic-map version announced on the stream
  tasks::TaskManager tasks_;
  std::optional<labeling::LabelingManager> labeling_;
  std::future<Result<slam::Landmark>> label_commit_;  // a session's label being stored
  std::uint64_t label_commit_id_ = 0;
  std::optional<gesture::PointingDetector> context_pointing_;  // door-passing gesture cue
  tasks::SemanticContext semantic_context_;
  std::uint64_t semantic_context_version_ = ~0ull;  // semantic map version it was built from
  std::future<Result<labeling::ObjectLocateResult>> object_locate_;  // an object session's step
  std::uint64_t object_locate_id_ = 0;
  std::optional<labeling::CameraAim> camera_aim_;
  std::shared_ptr<const RgbdFrame> last_rgbd_;  // newest camera frame (object labeling)
  Pose2 last_rgbd_pose_;                        // its map pose
  // Camera driver (simulator with camera_exposures): frames rendered off the loop thread.
  std::unique_ptr<CameraDriver> camera_;
  bool camera_next_tick_ = true;         // FrameDelivery resolved
  std::optional<double> exposed_stamp_;  // exposure handed to the driver in the last tick
  struct FrameContext {
    double stamp = 0.0;  // the exposure's
    Pose2 odom_pose;     // odometry when it was taken
    std::shared_ptr<const LaserScan> front_scan;
  };
  std::deque<FrameContext> frame_contexts_;  // exposures in flight, oldest first (bounded)
  LoopStats camera_age_;                     // sim age of a frame when delivered (work = age, s)

  // Loop-thread state.
  bool was_teleop_active_ = false;
  std::shared_ptr<const LaserScan> last_front_scan_;
  Pose2 front_scan_pose_;  // odometry pose when it was taken
  std::shared_ptr<const LaserScan> last_back_scan_;
  Pose2 back_scan_pose_;
  SafetyStop last_safety_stop_ = SafetyStop::kNone;  // of the last safety_stop event
  double last_safety_event_ = -1e9;
  std::vector<people::Track> tracks_;  // confirmed people tracks, map frame
  Pose2 correction_;                   // map_from_odom used this tick
  // The map frame: the mapper's odometry is slam_from_odom_ * odometry (fixed at the first tick
  // from initial_pose), its SLAM frame is at building_from_slam_ in the map frame (the identity
  // until the robot is placed anew with SetInitialPose).
  bool placed_ = false;
  Pose2 slam_from_odom_;
  Pose2 building_from_slam_;  // guarded by frame_mutex_ (written by the loop thread only)
  mutable std::mutex frame_mutex_;
  // SemanticMap() in the map frame after a re-placement: the source snapshot and its copy.
  mutable std::shared_ptr<const api::SemanticMapSnapshot> moved_source_, moved_map_;
  mutable Pose2 moved_pose_;
  std::optional<localization::ScanAgreement> agreement_;
  std::shared_ptr<MapWriteGate> write_gate_;
  bool flush_pending_ = false;
  mutable std::mutex agreement_mutex_;
  api::HealthInfo::MapAgreement agreement_info_;  // guarded by agreement_mutex_
  Twist2 command_;                                // the command sent to the base this tick
  // The state's robot block: what the backend is, fixed for its lifetime (read once).
  api::RobotView robot_view_;
  std::uint64_t tick_ = 0;

  std::thread thread_;
  std::atomic<bool> running_{false};

  mutable std::mutex queue_mutex_;
  std::deque<Pending> queue_;

  std::atomic<std::shared_ptr<const api::StateSnapshot>> snapshot_;

  mutable std::mutex events_mutex_;
  std::deque<api::Event> events_;
  std::uint64_t next_event_seq_ = 1;

  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<double> loop_rate_hz_{0.0};
  LoopStats loop_stats_;
  LoopStats loop_cpu_;  // thread CPU time of a tick (work = CPU s)
  // Wall time per stage of a tick (work = s), in kLoopStages order.
  static constexpr const char* kLoopStages[] = {"commands", "perception", "camera_mapping", "tasks",
                                                "gate",     "robot_step", "publish"};
  static constexpr std::size_t kStageCount = std::size(kLoopStages);
  std::vector<std::unique_ptr<LoopStats>> stage_stats_;
  std::atomic<double> measured_rtf_{0.0};
  std::string loop_scheduling_ = "normal";  // set by the loop thread before its first tick
  mutable std::mutex scheduling_mutex_;
  std::atomic<double> sim_time_{0.0};
  // Last: label writes (it runs jobs that use the members above; stopped first).
  std::unique_ptr<BoundedWorker> label_writer_;
};

}  // namespace semnav::server
