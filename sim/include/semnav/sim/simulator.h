// The built-in simulator: a unicycle base with two planar lasers, an RGB-D camera on a pan mast,
// a skeleton tracker and wheel odometry, in a world of walls, tables, doors and scripted people.
// Deterministic: a fixed-step sim clock (no wall clock, no threads) and seeded noise with one RNG
// stream per sensor, so the same world + options give identical outputs. Sensor models:
// sim/README.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "semnav/core/motion/unicycle.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"
#include "semnav/sim/pointing_user.h"
#include "semnav/sim/raycast.h"
#include "semnav/sim/world.h"

namespace semnav::sim {

// A sensor fault: no data in the sim-time interval [start, end) (s), e.g. a laser driver crash
// or a pulled cable. For the motion-safety tests (a stale sensor must stop the robot).
struct SensorOutage {
  double start = 0.0;  // s
  double end = 0.0;    // s
};

struct LaserOptions {
  Pose2 mount{0.0, 0.0, 0.0};      // sensor pose in the base frame (m, rad)
  double height = 0.15;            // m, scan plane above the floor
  double angle_min = -2.35619449;  // rad (-135 deg)
  int beams = 1081;
  double angle_increment = 0.00436332313;  // rad (0.25 deg)
  double range_min = 0.1;                  // m
  double range_max = 30.0;                 // m; beyond: +inf
  double rate = 40.0;                      // Hz
  double range_sigma = 0.01;               // m, Gaussian range noise (0 = exact)
  std::vector<SensorOutage> outages;       // intervals without scans (faults; none by default)

  Status Validate() const;
};

struct CameraOptions {
  double mast_x = 0.0;           // m, mast position in the base frame
  double mast_y = 0.0;           // m
  double height = 1.3;           // m, optical centre above the floor
  double tilt = 0.15;            // rad, downward tilt
  double pan_min = -2.6;         // rad
  double pan_max = 2.6;          // rad
  double pan_rate = 3.0;         // rad/s, slew rate of the pan motor
  int width = 640;               // px
  int height_px = 480;           // px
  double hfov = 1.01229097;      // rad (58 deg)
  double vfov = 0.78539816;      // rad (45 deg)
  double min_depth = 0.5;        // m; closer: NaN
  double max_depth = 6.0;        // m; farther: NaN (gray still rendered up to render_range)
  double render_range = 10.0;    // m, rays stop here (gray = 0 beyond)
  double depth_sigma0 = 0.0012;  // m: sigma_z = sigma0 + sigma2 * (z - 0.4)^2
  double depth_sigma2 = 0.0019;  // 1/m
  double gray_sigma = 2.0;       // gray-level noise
  double rate = 10.0;            // Hz
  // Gray image formation (sim/README.md): door-sign plates with their text, headlight shading
  // albedo * ((1 - shading) + shading * |cos(incidence)|), then a Gaussian optical blur.
  double shading = 0.35;    // fraction of the gray level that follows the incidence angle
  double blur_sigma = 0.7;  // px, Gaussian blur of the gray image (0 = sharp)
  // Skeleton tracker.
  double skeleton_min_range = 0.5;  // m, torso depth
  double skeleton_max_range = 4.5;  // m
  double joint_sigma = 0.02;        // m, per-axis joint noise
  double pointing_error = 0.035;    // rad, sigma of the natural aiming error of a pointing arm
  // How the frame's rays are cast (raycast.h FrameCaster): prims binned into image tiles;
  // cast.tile_px = 0 casts each ray through the scene's grid (the reference).
  FrameCastOptions cast;

  Status Validate() const;
};

// Odometry noise on each step's travelled increment (ds, dtheta) (Thrun et al. style):
// ds' = ds + N(0, (k_dd*|ds| + k_dt*|dtheta|)), dtheta' = dtheta + N(0, (k_tt*|dtheta| +
// k_td*|ds|)); odometry integrates the noisy increments. All zero = exact odometry.
struct OdometryNoise {
  double k_dd = 0.02;  // m/m
  double k_dt = 0.0;   // m/rad
  double k_tt = 0.02;  // rad/rad
  double k_td = 0.01;  // rad/m

  Status Validate() const;
};

struct PeopleOptions {
  double turn_rate = 4.0;         // rad/s, body turning speed
  double user_walk_speed = 1.0;   // m/s, for SetUserGoal
  double robot_clearance = 0.25;  // m, people stop rather than come closer to the base's rim
  // s: ... and rather than come closer to where the moving base will be this much later
  // (people read a robot's motion and do not step into its path). Measured: without it the
  // randomized safety test's walkers crossed 0.5 m in front of a robot driving at 0.7-1 m/s,
  // which no base braking at 1 m/s^2 can avoid (1-3 contacts in 40 seeds); 0 disables.
  double robot_anticipation = 0.5;
  double door_speed = 2.0;    // rad/s, door leaf swing speed (spring closing and opening)
  double stride_cycle = 1.4;  // m walked per full gait cycle (two steps)
  // m/s^2, how hard a walker slows down to stop at the end of a walk that no other walk follows
  // (a wait, a point, the script's end, a user goal): gait termination takes people two to three
  // steps at the fastest (~1 s from 1.3 m/s). 0: they stop dead (infinite deceleration).
  double walk_decel = 1.0;

  Status Validate() const;
};

// Back laser defaults: torso height (1.1 m), mounted facing backwards (yaw = pi), 240 deg,
// 0.36 deg steps, 20 m range, 10 Hz.
LaserOptions DefaultBackLaser();

// The scanner of the real leg bags (../shared/data/laser, angusleigh/leg_tracker) as a front
// laser: 768 beams of 2*pi/1024 rad (0.352 deg) from angle_min -3*pi/4 (as in the bags'
// LaserScan headers), 0.03-11 m, 7.5 Hz, 1 cm range noise; ankle height as the default front laser.
LaserOptions LegTrackerScanner();

struct SimulatorOptions {
  double dt = 0.025;  // s, fixed step
  std::uint64_t seed = 1;
  LaserOptions front_laser;                      // ankle height, forward (UTM-30LX-like)
  LaserOptions back_laser = DefaultBackLaser();  // torso height, facing backwards
  CameraOptions camera;
  OdometryNoise odometry;
  UnicycleLimits base_limits = BaseLimits();  // the platform (motion/unicycle.h)
  PeopleOptions people;
  // Intervals in which odometry is not updated (its stamp goes stale; the base still moves).
  std::vector<SensorOutage> odometry_outages;
  bool enable_camera = true;  // RGB-D frames (the expensive part)
  // Camera exposures for a driver thread: each camera step captures an RgbdExposure (the scene,
  // camera pose and noise seed at the frame's stamp; TakeRgbdExposure) instead of rendering the
  // frame in Step, so whoever steps the simulator (the robot loop) does not wait for the render
  // (~60% of a follow tick's CPU). The exposure renders the same frame as inline rendering would;
  // TakeRgbd still works and renders a pending exposure on the caller's thread. Off: Step renders.
  bool camera_exposures = false;
  bool enable_skeletons = true;  // skeleton frames at the camera rate
  // Per-user pointing model (pointing_user.h, sim/README.md "Pointing"). Off: the straight arm
  // along shoulder->target with camera.pointing_error. On: every person gets a pointing style
  // drawn from pointing_population with its own stream (pointing_seed, or seed when 0, and the
  // person id), each gesture draws both rays' aim errors from it, and the right arm takes the
  // pose that sights along head->hand and holds the forearm along elbow->hand with those errors.
  bool per_user_pointing = false;
  std::uint64_t pointing_seed = 0;
  PointingPopulation pointing_population;

  // All noise off (lasers, depth, gray, joints, odometry, pointing error): for exact tests.
  static SimulatorOptions Noiseless();
  Status Validate() const;
};

struct PersonTruth {
  int id = 0;
  std::string name;
  bool is_user = false;
  Pose2 pose;                      // theta = body facing
  Eigen::Vector2d velocity{0, 0};  // m/s, map frame
  bool pointing = false;
  Eigen::Vector3d pointing_target{0, 0, 0};  // map frame, valid while pointing
  bool walking = false;
  int action_index = 0;      // current script action (== script size when done)
  std::string holding_door;  // door being held, empty if none
  Eigen::Vector2d left_foot{0, 0}, right_foot{0, 0};  // leg centres (m)
  std::array<Eigen::Vector3d, kJointCount> joints;    // map frame, noise-free
  GestureAim pointing_aim;         // per_user_pointing: this gesture's aim errors
  bool pointing_arm_exact = true;  // per_user_pointing: the hand reached the drawn head-hand aim
};

// A door sign as the camera sees it now (ground truth for evaluation and tests): its plate's
// front-face corners projected into the image (top-left, top-right, bottom-right, bottom-left
// as seen facing the plate) and the fraction of the plate the camera sees unoccluded.
struct SignInView {
  int door = -1;  // index into World::doors
  std::string room, name;
  Eigen::Vector3d center{0, 0, 0};         // m, map frame, plate front-face centre
  std::array<Eigen::Vector2d, 4> corners;  // px
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;      // px, bounding box clipped to the image
  double visible_fraction = 0.0;           // of a 9 x 5 grid of plate points
  double distance = 0.0;                   // m, camera centre to plate centre
  double view_angle = 0.0;                 // rad, between the plate normal and the
                                           // direction to the camera
};

struct DoorTruth {
  std::string name;
  double angle = 0.0;  // rad, current leaf yaw
  bool held = false;
  bool closed = false;  // within 0.02 rad of closed_angle
};

// One camera exposure: what the RGB-D render needs, captured at the frame's stamp (the scene with
// the people and door leaves as they stood, the camera pose, the frame's noise seed). Render() is
// const and thread-safe: a camera driver renders it on its own thread while the simulator steps
// on, and gets exactly the frame Step would have rendered at that stamp (same noise stream).
class RgbdExposure {
 public:
  double stamp() const { return stamp_; }  // s, sim time the frame is taken at
  RgbdFrame Render() const;

 private:
  friend class Simulator;
  struct Fixed;  // world, camera options, noise table (shared, immutable)
  std::shared_ptr<const Fixed> fixed_;
  Scene scene_;  // ~50 kB copy; the render costs ~10 ms
  Eigen::Isometry3d base_in_map_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d camera_in_base_ = Eigen::Isometry3d::Identity();
  double stamp_ = 0.0;
  std::uint64_t noise_seed_ = 1;
};

class Simulator {
 public:
  static Result<std::unique_ptr<Simulator>> Create(World world, const SimulatorOptions& options);

  // Body velocity command; the base tracks it under base_limits (StepVelocity), integrates with
  // IntegrateUnicycle and stops at contact with walls, tables, door leaves or people.
  void SetCommand(const Twist2& command);
  // Advances one dt: people and doors, then the base, then the sensors due this step.
  void Step();

  double time() const { return static_cast<double>(steps_) * options_.dt; }
  std::uint64_t step_count() const { return steps_; }
  Odometry odometry() const { return odom_; }
  // Ground truth: evaluation/tests/viewer only.
  Pose2 true_pose() const { return pose_; }
  Twist2 true_velocity() const { return velocity_; }
  int contact_count() const { return contact_count_; }  // number of contact events
  bool in_contact() const { return in_contact_; }

  std::optional<LaserScan> TakeFrontScan();
  std::optional<LaserScan> TakeBackScan();
  std::optional<RgbdFrame> TakeRgbd();
  // With camera_exposures: the exposure of the last camera step, not yet rendered (nullopt
  // otherwise, or once taken by this or TakeRgbd).
  std::optional<RgbdExposure> TakeRgbdExposure();
  std::optional<SkeletonFrame> TakeSkeletons();

  // Target pan (rad) of the camera mast relative to the base, clamped to its limits; the mast
  // slews there at pan_rate.
  void SetCameraPan(double pan);
  double camera_pan() const { return pan_; }
  // Optical frame in the base frame at the current pan.
  Eigen::Isometry3d CameraInBase() const;
  CameraIntrinsics Intrinsics() const;

  std::vector<PersonTruth> people() const;
  std::vector<DoorTruth> doors() const;
  // Door signs in front of the camera at the current state (the last rendered frame's, right
  // after the Step that rendered it) whose plate faces it and is at least partly in the image.
  std::vector<SignInView> SignsInView() const;
  // Walks the user to `goal` at user_walk_speed, overriding their script until reached.
  void SetUserGoal(const Eigen::Vector2d& goal);
  // The user points at `target` (map frame) for `duration` s (interrupts a user goal).
  void UserPoint(const Eigen::Vector3d& target, double duration);
  // The user holds door `door` (a world door's name) open for `duration` s, standing where they
  // are, pointing at `point` (map frame) for the first `point_duration` s (0: not at all) --
  // "opens the door, points through it and holds it" (paper Fig. 16). A user goal or UserPoint
  // ends the hold. kNotFound for an unknown door, kFailedPrecondition when the user is farther
  // than kHoldReach from the door's opening, kInvalidArgument for a non-finite or non-positive
  // duration or a non-finite point.
  static constexpr double kHoldReach =
      1.5;  // m, user centre to the opening's centre (an arm + a step)
  Status UserHoldDoor(const std::string& door, double duration,
                      const std::optional<Eigen::Vector3d>& point, double point_duration);
  // per_user_pointing: a person's drawn pointing style (truth, for evaluation), nullopt for an
  // unknown id or with the model off; SetPointingStyle replaces it (tests), false if unknown/off.
  std::optional<PointingStyle> PointingStyleOf(int person_id) const;
  bool SetPointingStyle(int person_id, const PointingStyle& style);

  // Static world rasterized: walls, door frames, table footprints, door signs; not people, not
  // door leaves. A cell is occupied when its centre lies within the footprint grown by half a
  // cell.
  OccupancyGrid StaticOccupancy(double resolution = 0.05) const;
  const World& world() const { return world_; }
  const SimulatorOptions& options() const { return options_; }

  // Renders sensors immediately at the current state (used by Step; exposed for tests/bench).
  LaserScan RenderLaser(const LaserOptions& laser, std::mt19937_64* rng) const;
  RgbdFrame RenderRgbd(std::mt19937_64* rng) const;
  // The exposure RenderRgbd would render now; draws the frame's noise seed from `rng` as
  // RenderRgbd does (so exposing and rendering inline give identical frames).
  RgbdExposure ExposeRgbd(std::mt19937_64* rng) const;
  SkeletonFrame RenderSkeletons(std::mt19937_64* rng) const;
  const Scene& scene() const { return scene_; }

 private:
  struct PersonState {
    Pose2 pose;
    Eigen::Vector2d velocity{0, 0};
    double speed_smooth = 0.0;
    double gait_phase = 0.0;
    size_t action = 0;
    double action_time = 0.0;
    bool walking = false;
    bool pointing = false;
    Eigen::Vector3d point_target{0, 0, 0};
    int holding_door = -1;
    std::optional<Eigen::Vector2d> goal;                // user override
    double override_point_time = 0.0;                   // user override pointing remaining
    int override_hold_door = -1;                        // user override: door held
    double override_hold_time = 0.0;                    // s of the hold remaining
    double override_hold_point_time = 0.0;              // s of pointing while holding remaining
    double point_err_yaw = 0.0, point_err_pitch = 0.0;  // rad, natural aiming error
    PointingStyle style;                                // per_user_pointing
    GestureAim aim;                                     // per_user_pointing, this gesture
    ArmPose arm;                                        // per_user_pointing, right arm
  };

  Simulator(World world, const SimulatorOptions& options);
  void BuildStatic();
  void UpdatePeople();
  void UpdateDoors();
  void UpdateBase();
  void RebuildDynamic();
  bool BaseCollides(const Pose2& p, double margin = 0.0) const;
  bool InOutage(const std::vector<SensorOutage>& outages, double t) const;
  bool InOutage(const std::vector<SensorOutage>& outages) const;  // at time()
  void StepPersonScript(size_t i);
  // StepPersonScript's parts: a user override (goal, UserPoint, UserHoldDoor) if one runs (true);
  // turning to the person's group; one step of script action `a` (true when it is done).
  bool StepUserOverride(size_t i);
  void FaceGroup(size_t i);
  bool StepScriptAction(size_t i, const ScriptAction& a, bool first_tick);
  // `stop_at_end`: the walker slows down at walk_decel to stand at `target`.
  bool WalkToward(size_t i, const Eigen::Vector2d& target, double speed, bool stop_at_end);
  void TurnToward(size_t i, double yaw);
  void StartPointing(size_t i, const Eigen::Vector3d& target);
  void UpdatePointingArm(size_t i);
  std::array<Eigen::Vector3d, kJointCount> Joints(size_t i, bool* arm_exact = nullptr) const;
  void LegPositions(size_t i, Eigen::Vector2d* left, Eigen::Vector2d* right) const;
  std::vector<Prim> PersonPrims(size_t i) const;
  Prim DoorLeafPrim(size_t d) const;
  std::uint64_t Period(double rate) const;

  World world_;
  SimulatorOptions options_;
  Scene scene_;
  std::uint64_t steps_ = 0;
  Pose2 pose_;
  Twist2 velocity_;
  Twist2 command_;
  Odometry odom_;
  int contact_count_ = 0;
  bool in_contact_ = false;
  double pan_ = 0.0, pan_target_ = 0.0;
  std::vector<PersonState> people_;
  std::vector<double> door_angle_;
  std::vector<bool> door_held_;
  std::mt19937_64 rng_front_, rng_back_, rng_camera_, rng_skeleton_, rng_odom_, rng_people_;
  std::optional<LaserScan> front_scan_, back_scan_;
  std::optional<RgbdFrame> rgbd_;
  std::optional<RgbdExposure> rgbd_exposure_;
  std::shared_ptr<const RgbdExposure::Fixed> exposure_fixed_;  // built on the first exposure
  std::optional<SkeletonFrame> skeletons_;
};

}  // namespace semnav::sim
