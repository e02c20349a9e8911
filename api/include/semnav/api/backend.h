// The contract between the api layer and the process that owns the robot loop (server/).
// The api never touches core objects: it reads immutable snapshots and submits commands that
// the robot loop executes on its own thread, answering through a future.
#pragma once

#include <atomic>
#include <cstdint>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "semnav/core/control/command_gate.h"
#include "semnav/core/labeling/labeling_session.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"
#include "semnav/core/tasks/task.h"
#include "semnav/core/types.h"

namespace semnav::api {

// A person as the robot perceives it (tracker output; empty until tracking exists).
struct PersonView {
  int track_id = 0;
  double x = 0.0, y = 0.0;    // m, map frame
  double vx = 0.0, vy = 0.0;  // m/s, map frame
  double heading = 0.0;       // rad, map frame: direction of motion, held while standing
};

// The planner's social costs (personal space + group disturbance, paper §6.1.2) around the
// tracked people, for the viewer: grid.cells 0..100 scale linearly to max_cost (cost per metre).
struct CostLayerView {
  OccupancyGrid grid;
  double max_cost = 0.0;
};

// Simulator ground truth, published only when the robot is simulated. For the viewer and for
// evaluation; nothing in core reads it.
struct SimPersonTruth {
  int id = 0;                 // the person's id in the world file
  std::string name;
  bool is_user = false;       // the person the app drives
  double x = 0.0, y = 0.0;    // m, map frame
  double theta = 0.0;         // rad, body facing
  double vx = 0.0, vy = 0.0;  // m/s
  std::string holding_door;   // the door they hold open, empty if none
};
struct SimDoorTruth {
  std::string name;     // the world's door name, e.g. "door_211"
  double angle = 0.0;   // rad, leaf yaw (map frame)
  bool held = false;    // a person holds it open
  bool closed = false;  // the leaf is at its closed angle
};
struct SimTruth {
  Pose2 robot_pose;
  std::vector<SimPersonTruth> people;
  std::vector<SimDoorTruth> doors;
  int contacts = 0;  // contact events of the robot base with anything since the start
};

// Where the robot's RGB-D camera looks (for drawing its field of view), in the base frame.
struct CameraView {
  double x = 0.0;          // m, optical centre in the base frame (x forward)
  double y = 0.0;          // m (y left)
  double z = 0.0;          // m, optical centre above the floor
  double yaw = 0.0;        // rad, viewing direction relative to the base heading (mast pan)
  double hfov = 0.0;       // rad, horizontal field of view
  double range_min = 0.0;  // m, nearest depth measured
  double range_max = 0.0;  // m, farthest depth measured
  double pan = 0.0;        // rad, the mast's pan angle (+ = left), as measured
  std::optional<int> aim_track;  // the person track the camera turns toward (labeling), if any
};

// The robot behind the loop: which backend, whether its commands reach a base, where its pose
// comes from (robot/robot.h RobotHealth, without the streams).
struct RobotView {
  std::string backend = "sim";       // "sim", "ros", "replay"
  bool commands_executed = true;     // false: computed and shown, not executed (replay)
  std::string pose_source = "odometry";  // "odometry", or "fixed" (no odometry)
};
// One sensor stream of the robot (health).
struct RobotStreamHealth {
  std::string name;    // "front_scan", "back_scan", "odometry", "rgbd", "skeletons"
  std::string source;  // a topic, "simulator", ...
  std::uint64_t received = 0;
  double rate_hz = 0.0;  // messages per second of the robot clock, recent
  double age_s = -1.0;   // robot-clock age of the newest message; < 0: none yet
};
struct RobotHealthInfo {
  RobotView view;
  bool link_up = true;
  std::string link;
  std::vector<RobotStreamHealth> streams;
  std::vector<std::string> notes;
  std::optional<double> progress;  // replay: fraction of the recording played
  std::optional<double> clock_origin;  // replay: the recording's time (s, epoch) at robot clock 0
};

// One immutable picture of the robot, published by the robot loop every tick.
struct StateSnapshot {
  std::uint64_t tick = 0;          // robot-loop tick counter
  double sim_time = 0.0;           // s, robot clock (the simulator's clock in simulation)
  double wall_time = 0.0;          // s since the Unix epoch (server clock) at publication
  Pose2 robot_pose;                // map frame (the robot's own estimate)
  Twist2 robot_velocity;           // measured body velocity
  Twist2 command;                  // velocity command sent to the base this tick
  bool estop_engaged = false;
  bool teleop_active = false;
  SafetyStatus safety;  // what the command gate did to this tick's command
  std::vector<PersonView> people;
  std::shared_ptr<const LaserScan> front_scan;  // latest front scan; may be null
  std::shared_ptr<const SimTruth> sim;          // null unless simulated
  std::optional<CameraView> camera;             // unset without a camera (--no-camera)
  std::vector<tasks::TaskRecord> tasks;         // the running task first, then recent ones
  std::vector<labeling::LabelingRecord> labeling;  // labeling sessions, newest first
  bool simulated = true;                        // the robot is the built-in simulator
  RobotView robot;                              // the backend behind the loop
};

// Something that happened, pushed on the stream. `type` is a stable snake_case name.
struct Event {
  std::uint64_t seq = 0;   // strictly increasing, assigned by the backend
  double sim_time = 0.0;   // s
  std::string type;        // e.g. "estop_engaged", "estop_released"
  std::string message;     // human-readable
  std::optional<tasks::TaskEvent> task;  // set for task state changes ("task_update") and task
                                         // notices ("task_phase": task->notice is set)
  std::optional<labeling::LabelingEvent> labeling;  // set for "labeling_update"
};

// The link to the database (a shared PostgreSQL one can be away; an SQLite file is always
// "connected").
struct DatabaseHealthInfo {
  std::string state = "connected";               // "connected" or "unavailable"
  std::optional<std::string> unavailable_since;  // ISO-8601 UTC, while unavailable
  std::int64_t queued_writes = 0;   // acknowledged writes queued in the outbox, not yet stored
  std::int64_t dropped_writes = 0;  // queued writes the database refused at replay, since start
  std::string last_error;           // the last failure to reach the database ('' if none)
};

struct HealthInfo {
  std::string version;
  double uptime_s = 0.0;              // wall-clock seconds since the server started
  double sim_time = 0.0;              // s
  double loop_rate_hz = 0.0;          // measured robot-loop ticks per wall second
  double realtime_factor = 0.0;       // measured sim seconds per wall second
  // Robot-loop timing over a sliding window of wall time (the last loop_stats_window_s): the
  // period between tick starts and the work time of a tick, ms; 0 until the loop ticked twice.
  double loop_period_nominal_ms = 0.0;  // the paced period (sim dt / realtime factor); 0 unpaced
  double loop_period_p50_ms = 0.0, loop_period_p99_ms = 0.0, loop_period_max_ms = 0.0;
  double loop_work_p50_ms = 0.0, loop_work_p99_ms = 0.0, loop_work_max_ms = 0.0;
  double loop_stats_window_s = 0.0;    // s of wall time the loop statistics cover
  std::uint64_t loop_stats_ticks = 0;  // periods in the window
  // The loop thread's scheduling: "normal", "fifo N" (SCHED_FIFO priority N, --loop-priority) or
  // "normal (SCHED_FIFO refused: reason)".
  std::string loop_scheduling = "normal";
  // Thread CPU time of a tick, ms (work minus the time the loop thread waited for a core).
  double loop_cpu_p50_ms = 0.0, loop_cpu_p99_ms = 0.0, loop_cpu_max_ms = 0.0;
  // Wall time of each stage of a tick, ms, in tick order (same window).
  struct LoopStage {
    std::string name;
    double p50_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
  };
  std::vector<LoopStage> loop_stages;
  // The camera: "inline" (rendered in the loop's simulator step), "next_tick" (camera driver
  // thread, the loop waits for each frame at the tick after its exposure: deterministic runs) or
  // "when_ready" (driver thread, the loop takes finished frames and never waits); "off".
  std::string camera_delivery = "off";
  std::uint64_t camera_frames_rendered = 0, camera_frames_dropped = 0;  // driver, since start
  double camera_render_p50_ms = 0.0, camera_render_p99_ms = 0.0, camera_render_max_ms = 0.0;
  // Sim-time age of a frame when the loop received it, ms (driver modes; window as loop_*).
  double camera_frame_age_p50_ms = 0.0, camera_frame_age_p99_ms = 0.0;
  std::string world;                  // name of the loaded world
  std::string database;               // database path
  DatabaseHealthInfo database_state;  // the database link
  RobotHealthInfo robot;              // the robot backend, its link and sensor streams
  // Whether the robot's laser scans, at its believed pose, agree with the building's occupancy
  // map (--map): while they do not, nothing is written to the semantic map's store.
  struct MapAgreement {
    std::string state = "off";  // "off" (no --map), "unknown", "agreeing", "disagreeing"
    double fraction = 0.0;      // agreeing beam end points over the recent scans (0..1)
    std::string reason;
    bool writes_held = false;        // landmark and label writes are held
    std::size_t landmarks_held = 0;  // landmarks waiting to be written
  };
  MapAgreement map_agreement;
};

// An immutable picture of the semantic map (paper §3), published by the mapping pipeline.
struct SemanticMapSnapshot {
  std::uint64_t version = 0;            // increments with every keyframe that changed the map
  std::vector<slam::Landmark> landmarks;  // map frame
  std::vector<Pose2> trajectory;        // optimized keyframe poses, map frame
  Pose2 map_from_odom;                  // correction: map pose = map_from_odom * odometry pose
  double last_update_ms = 0.0;          // wall time of the last keyframe (front end + SLAM)
  std::size_t keyframes = 0;
  std::size_t dropped_frames = 0;       // camera frames offered while the mapper was busy
};

// Commands the api may send to the robot loop.
struct CmdVel {
  Twist2 twist;  // desired body velocity; the robot loop enforces limits
};
struct EngageEstop {};
struct ReleaseEstop {};
// A request for a motion task; the robot loop validates it (unknown type: kInvalidArgument).
struct TaskRequest {
  std::string type;                 // "follow", "go_to"
  std::optional<int> person_id;     // follow: the track to follow (default: nearest in front)
  bool context_aware = true;        // follow: context behaviours (labeling stop, door passing)
  // go_to: exactly one of label (a landmark label; several landmarks with it form a region),
  // landmark_id, or pose (map frame; pose_theta unset = orientation free).
  std::optional<std::string> label;
  std::optional<int> landmark_id;
  std::optional<Pose2> pose;
  bool pose_has_theta = false;
  // The client must renew the task (TaskHeartbeat) or it aborts "heartbeat lapsed"; unset: on
  // for follow (the app pings while the robot follows its user), off for go_to.
  std::optional<bool> heartbeat;
};
struct StartTask {
  TaskRequest request;
};
struct CancelTask {
  std::uint64_t id = 0;
};
// Renews the heartbeat of a running task (kNotFound, kFailedPrecondition once it has ended).
struct TaskHeartbeat {
  std::uint64_t id = 0;
};
// Interactive labeling (paper §4.3): wait for a pointing gesture, label what it points at.
struct StartLabeling {
  std::string label;           // as typed; the robot loop normalizes it (kInvalidArgument)
  std::string kind = "plane";  // "plane" (planar surfaces) or "object" (objects on a table)
};
// The candidate of an ambiguous session: {"landmark_id"} (plane sessions) or {"candidate_id"}
// (any session; object sessions list their clusters by candidate_id).
struct ConfirmLabeling {
  std::uint64_t id = 0;
  int candidate_id = -1;
  bool by_landmark_id = true;  // the request named a landmark_id
};
struct CancelLabeling {
  std::uint64_t id = 0;
};
// Simulation only (kFailedPrecondition on a real robot): the simulated user points at a map
// point (with the user's own pointing error) or walks to a map position.
struct SimUserPoint {
  Eigen::Vector3d target{0, 0, 0};  // m, map frame
  double duration = 4.0;            // s the arm is held
};
struct SimUserWalk {
  Eigen::Vector2d to{0, 0};  // m, map frame
};
// The simulated user holds a door open where they stand, pointing through it first (Fig. 16).
struct SimUserHoldDoor {
  std::string door;                      // a world door's name, e.g. "door_211"
  double duration = 10.0;                // s the door is held
  std::optional<Eigen::Vector3d> point;  // m, map frame: pointed at while holding
  double point_duration = 3.0;           // s of pointing (<= duration)
};
// Places the robot: its pose now in the map frame (as RViz's 2D Pose Estimate).
struct SetInitialPose {
  Pose2 pose;  // m, m, rad
};

using Command = std::variant<CmdVel, EngageEstop, ReleaseEstop, StartTask, CancelTask,
                             TaskHeartbeat, StartLabeling, ConfirmLabeling, CancelLabeling,
                             SimUserPoint, SimUserWalk, SimUserHoldDoor, SetInitialPose>;

// A submitted command's claim, shared by the backend and the API: the backend takes it just
// before it executes the command, the API cancels it when it answers its client without the
// backend's answer (a timeout, a shutdown). Whichever comes first wins, so a command whose
// client was told it failed never runs later.
class CommandClaim {
 public:
  // The backend: true if the command may run now (not canceled; it cannot be canceled anymore).
  bool Take() { return Move(kTaken); }
  // The API: true if the command will never run (it had not been taken).
  bool Cancel() { return Move(kCanceled); }
  bool canceled() const { return state_.load() == kCanceled; }

 private:
  static constexpr int kQueued = 0, kTaken = 1, kCanceled = 2;
  bool Move(int to) {
    int expected = kQueued;
    return state_.compare_exchange_strong(expected, to);
  }
  std::atomic<int> state_{kQueued};
};

// What the robot loop answers to a command: for task commands, the task's record.
struct CommandReply {
  std::optional<tasks::TaskRecord> task;
  std::optional<slam::Landmark> landmark;  // label changes: the landmark as now stored
  std::optional<labeling::LabelingRecord> labeling;  // labeling commands: the session
};

class Backend {
 public:
  virtual ~Backend() = default;

  // The latest snapshot; never null once the server is serving.
  virtual std::shared_ptr<const StateSnapshot> Snapshot() const = 0;
  // The metric map handed to planning (the world's static occupancy grid).
  virtual std::shared_ptr<const OccupancyGrid> Map() const = 0;
  // Queues a command for the robot loop; the future resolves when the loop has executed it.
  // `claim` (may be null: never canceled) is taken just before the command runs; a command
  // whose claim was canceled first is never executed (its future then holds kUnavailable).
  // Bounded: a full queue answers kUnavailable at once.
  virtual std::future<Result<CommandReply>> Submit(Command command,
                                                   std::shared_ptr<CommandClaim> claim) = 0;
  std::future<Result<CommandReply>> Submit(Command command) {
    return Submit(std::move(command), nullptr);
  }
  // Events with seq > after_seq, oldest first. The history is bounded: when events after
  // `after_seq` (> 0) were dropped from it, the first event returned is an "events_missed" one
  // (its message gives the count) standing for them.
  virtual std::vector<Event> EventsSince(std::uint64_t after_seq) const = 0;
  virtual HealthInfo Health() const = 0;
  // The semantic map; never null (empty before the first keyframe).
  virtual std::shared_ptr<const SemanticMapSnapshot> SemanticMap() const = 0;
  // Sets (nullopt: removes) the label of a landmark. The future resolves once the change is on
  // disk and visible in SemanticMap() (kNotFound: no such landmark; kInvalidArgument: bad label;
  // kUnavailable: no semantic mapping).
  // Bounded like Submit (kUnavailable at once when the writes queued are too many) and never
  // blocking the caller; `claim` as for Submit: a canceled write is never made.
  virtual std::future<Result<CommandReply>> SetLandmarkLabel(
      int id, std::optional<std::string> label, std::shared_ptr<CommandClaim> claim) = 0;
  std::future<Result<CommandReply>> SetLandmarkLabel(int id, std::optional<std::string> label) {
    return SetLandmarkLabel(id, std::move(label), nullptr);
  }
  // The social cost layer of the latest tracked people (kUnavailable without a map).
  virtual Result<CostLayerView> SocialCosts() const = 0;
};

}  // namespace semnav::api
