#include "semnav/sim/simulator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>

#include "sign_render.h"

namespace semnav::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Person body model (fractions of the person's height H where noted).
constexpr double kHipHalfWidth = 0.1;      // m, leg centre lateral offset
constexpr double kLegRadius = 0.06;        // m
constexpr double kHipFrac = 0.47;          // legs z in [0, 0.47 H]
constexpr double kShoulderFrac = 0.81;     // torso z in [0.47 H, 0.82 H]
constexpr double kTorsoFront = 0.13;       // m, torso ellipse semi-axis along the facing
constexpr double kTorsoSide = 0.22;        // m, torso ellipse semi-axis across
constexpr double kShoulderHalf = 0.2;      // m
constexpr double kHangOffset = 0.245;      // m, lateral offset of a hanging arm
constexpr double kUpperArm = 0.29;         // m
constexpr double kForearm = 0.27;          // m
constexpr double kArmRadius = 0.045;       // m
constexpr double kHeadRadius = 0.1;        // m
constexpr double kNeckRadius = 0.055;      // m
constexpr double kPersonFootprint = 0.25;  // m, collision radius of a person for the base
constexpr double kContactRelease = 0.02;   // m, clearance that ends a contact event

Status Bad(const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); }
bool Finite(double x) { return std::isfinite(x); }

std::mt19937_64 Stream(std::uint64_t seed, std::uint64_t stream) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(stream), 0x5e3a7u};
  return std::mt19937_64(seq);
}

double Gauss(std::mt19937_64* rng, double sigma) {
  if (!(sigma > 0)) return 0.0;
  return std::normal_distribution<double>(0.0, sigma)(*rng);
}

// Moves angle `from` toward `to` by at most `max_step`.
double ApproachAngle(double from, double to, double max_step) {
  const double diff = WrapAngle(to - from);
  if (std::abs(diff) <= max_step) return WrapAngle(to);
  return WrapAngle(from + std::copysign(max_step, diff));
}

Eigen::Isometry3d BaseInMap(const Pose2& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.x, p.y, 0.0);
  return t;
}

}  // namespace

struct RgbdExposure::Fixed {
  World world;  // door signs (PaintSigns)
  CameraOptions camera;
  CameraIntrinsics intrinsics;
  std::vector<float> normal_table;  // standard normal samples for per-pixel camera noise
  int normal_table_bits = 16;
};

Status LaserOptions::Validate() const {
  if (!(Finite(mount.x) && Finite(mount.y) && Finite(mount.theta)))
    return Bad("laser.mount must be finite");
  if (!(Finite(height) && height > 0)) return Bad("laser.height must be > 0");
  if (!(beams >= 1 && beams <= 100000)) return Bad("laser.beams must be in [1, 100000]");
  if (!(Finite(angle_min) && Finite(angle_increment) && angle_increment > 0))
    return Bad("laser.angle_increment must be > 0");
  if (!(range_min >= 0 && range_max > range_min && Finite(range_max)))
    return Bad("laser.range_max must exceed range_min >= 0");
  if (!(rate > 0 && Finite(rate))) return Bad("laser.rate must be > 0");
  if (!(range_sigma >= 0 && Finite(range_sigma))) return Bad("laser.range_sigma must be >= 0");
  for (const SensorOutage& o : outages)
    if (!(Finite(o.start) && Finite(o.end) && o.end >= o.start))
      return Bad("laser.outages must be finite intervals with end >= start");
  return OkStatus();
}

Status CameraOptions::Validate() const {
  if (!(Finite(height) && height > 0)) return Bad("camera.height must be > 0");
  if (!(Finite(tilt) && std::abs(tilt) < 1.5)) return Bad("camera.tilt must be in (-1.5, 1.5)");
  if (!(pan_min <= pan_max && Finite(pan_min) && Finite(pan_max)))
    return Bad("camera.pan_min > pan_max");
  if (!(pan_rate > 0)) return Bad("camera.pan_rate must be > 0");
  if (!(width >= 8 && height_px >= 8 && width <= 4096 && height_px <= 4096))
    return Bad("camera.width/height_px must be in [8, 4096]");
  if (!(hfov > 0 && hfov < 3.0 && vfov > 0 && vfov < 3.0))
    return Bad("camera.hfov/vfov must be in (0, 3)");
  if (!(min_depth >= 0 && max_depth > min_depth && render_range >= max_depth &&
        Finite(render_range)))
    return Bad("camera: need 0 <= min_depth < max_depth <= render_range");
  if (!(depth_sigma0 >= 0 && depth_sigma2 >= 0 && gray_sigma >= 0 && joint_sigma >= 0 &&
        pointing_error >= 0))
    return Bad("camera noise sigmas must be >= 0");
  if (!(rate > 0 && Finite(rate))) return Bad("camera.rate must be > 0");
  if (!(shading >= 0 && shading <= 1)) return Bad("camera.shading must be in [0, 1]");
  if (!(blur_sigma >= 0 && blur_sigma <= 10)) return Bad("camera.blur_sigma must be in [0, 10] px");
  if (!(skeleton_min_range >= 0 && skeleton_max_range > skeleton_min_range))
    return Bad("camera.skeleton_max_range must exceed skeleton_min_range");
  return cast.Validate();
}

Status OdometryNoise::Validate() const {
  for (double k : {k_dd, k_dt, k_tt, k_td})
    if (!(k >= 0 && Finite(k))) return Bad("odometry noise coefficients must be >= 0");
  return OkStatus();
}

Status PeopleOptions::Validate() const {
  if (!(turn_rate > 0 && user_walk_speed > 0 && user_walk_speed <= 3.0 && robot_clearance >= 0 &&
        door_speed > 0 && stride_cycle > 0 && std::isfinite(walk_decel) && walk_decel >= 0))
    return Bad("people options must be positive (user_walk_speed <= 3 m/s, walk_decel >= 0)");
  if (!(std::isfinite(robot_anticipation) && robot_anticipation >= 0 && robot_anticipation <= 3.0))
    return Bad("robot_anticipation must be in [0, 3] s");
  return OkStatus();
}

LaserOptions DefaultBackLaser() {
  LaserOptions o;
  o.mount = {-0.1, 0.0, M_PI};
  o.height = 1.1;
  o.beams = 667;
  o.angle_increment = 0.36 * M_PI / 180.0;
  o.angle_min = -0.5 * (o.beams - 1) * o.angle_increment;
  o.range_min = 0.06;
  o.range_max = 20.0;
  o.rate = 10.0;
  o.range_sigma = 0.01;
  return o;
}

LaserOptions LegTrackerScanner() {
  LaserOptions o;
  o.beams = 768;
  o.angle_increment = 2.0 * M_PI / 1024.0;
  o.angle_min = -0.75 * M_PI;
  o.range_min = 0.03;
  o.range_max = 11.0;
  o.rate = 7.5;
  o.range_sigma = 0.01;
  return o;
}

SimulatorOptions SimulatorOptions::Noiseless() {
  SimulatorOptions o;
  o.front_laser.range_sigma = 0;
  o.back_laser.range_sigma = 0;
  o.camera.depth_sigma0 = o.camera.depth_sigma2 = 0;
  o.camera.gray_sigma = 0;
  o.camera.joint_sigma = 0;
  o.camera.pointing_error = 0;
  o.odometry = {0, 0, 0, 0};
  return o;
}

Status SimulatorOptions::Validate() const {
  if (!(dt > 0 && dt <= 0.2)) return Bad("dt must be in (0, 0.2] s");
  if (auto s = front_laser.Validate(); !s) return Bad("front_" + s.error().message);
  if (auto s = back_laser.Validate(); !s) return Bad("back_" + s.error().message);
  if (auto s = camera.Validate(); !s) return s;
  if (auto s = odometry.Validate(); !s) return s;
  if (auto s = base_limits.Validate(); !s) return Bad("base_limits: " + s.error().message);
  if (auto s = people.Validate(); !s) return s;
  for (const SensorOutage& o : odometry_outages)
    if (!(Finite(o.start) && Finite(o.end) && o.end >= o.start))
      return Bad("odometry_outages must be finite intervals with end >= start");
  if (per_user_pointing)
    if (auto s = pointing_population.Validate(); !s) return s;
  return OkStatus();
}

Simulator::Simulator(World world, const SimulatorOptions& options)
    : world_(std::move(world)),
      options_(options),
      rng_front_(Stream(options.seed, 1)),
      rng_back_(Stream(options.seed, 2)),
      rng_camera_(Stream(options.seed, 3)),
      rng_skeleton_(Stream(options.seed, 4)),
      rng_odom_(Stream(options.seed, 5)),
      rng_people_(Stream(options.seed, 6)) {}

Result<std::unique_ptr<Simulator>> Simulator::Create(World world, const SimulatorOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  std::unique_ptr<Simulator> sim(new Simulator(std::move(world), options));
  sim->BuildStatic();
  {
    auto fixed = std::make_shared<RgbdExposure::Fixed>();
    fixed->world = sim->world_;
    fixed->camera = options.camera;
    fixed->intrinsics = sim->Intrinsics();
    std::mt19937_64 table_rng = Stream(options.seed, 7);
    std::normal_distribution<float> n(0.0f, 1.0f);
    fixed->normal_table.resize(std::size_t{1} << fixed->normal_table_bits);
    for (float& v : fixed->normal_table) v = n(table_rng);
    sim->exposure_fixed_ = std::move(fixed);
  }
  sim->pose_ = sim->world_.robot.start;
  sim->odom_.pose = sim->pose_;
  for (const Person& p : sim->world_.people) {
    PersonState st;
    st.pose = p.start;
    if (options.per_user_pointing) {
      std::mt19937_64 style_rng =
          Stream(options.pointing_seed ? options.pointing_seed : options.seed,
                 1000 + static_cast<std::uint64_t>(static_cast<std::uint32_t>(p.id)));
      st.style = DrawPointingStyle(options.pointing_population, &style_rng);
    }
    sim->people_.push_back(st);
  }
  for (const Door& d : sim->world_.doors) {
    sim->door_angle_.push_back(d.initial_angle);
    sim->door_held_.push_back(false);
  }
  if (sim->BaseCollides(sim->pose_))
    return MakeError(ErrorCode::kInvalidArgument, "robot.start: the base collides with the world");
  sim->RebuildDynamic();
  return sim;
}

void Simulator::BuildStatic() {
  std::vector<Prim> prims;
  for (const Wall& w : world_.walls)
    prims.push_back(
        Prim::Segment(w.from, w.to, w.thickness, 0.0, w.height).With(SurfaceKind::kWall, w.albedo));
  for (size_t k = 0; k < world_.tables.size(); ++k) {
    const Table& t = world_.tables[k];
    const int owner = static_cast<int>(k);
    prims.push_back(Prim::Box(t.center, 0.5 * t.size.x(), 0.5 * t.size.y(), t.yaw,
                              t.height - t.top_thickness, t.height)
                        .With(SurfaceKind::kTableTop, t.albedo, kSeenByAll, owner));
    const Pose2 frame{t.center.x(), t.center.y(), t.yaw};
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1}) {
        const Eigen::Vector2d local(sx * (0.5 * t.size.x() - t.leg_inset),
                                    sy * (0.5 * t.size.y() - t.leg_inset));
        prims.push_back(Prim::Cylinder(TransformPoint(frame, local), t.leg_radius, 0.0,
                                       t.height - t.top_thickness)
                            .With(SurfaceKind::kTableLeg, Albedo::kTableLeg, kSeenByAll, owner));
      }
    }
  }
  for (size_t k = 0; k < world_.doors.size(); ++k) {
    const Door& d = world_.doors[k];
    const int owner = static_cast<int>(k);
    const Eigen::Vector2d g(std::cos(d.closed_angle), std::sin(d.closed_angle));
    const double fw = d.frame_width;
    // Posts just outside the gap [hinge, hinge + width], lintel above the opening.
    prims.push_back(Prim::Box(d.hinge - 0.5 * fw * g, 0.5 * fw, 0.5 * d.frame_depth, d.closed_angle,
                              0.0, d.frame_top)
                        .With(SurfaceKind::kDoorFrame, Albedo::kDoorFrame, kSeenByAll, owner));
    prims.push_back(Prim::Box(d.hinge + (d.width + 0.5 * fw) * g, 0.5 * fw, 0.5 * d.frame_depth,
                              d.closed_angle, 0.0, d.frame_top)
                        .With(SurfaceKind::kDoorFrame, Albedo::kDoorFrame, kSeenByAll, owner));
    if (d.frame_top > d.height + 1e-6)
      prims.push_back(Prim::Box(d.hinge + 0.5 * d.width * g, 0.5 * d.width, 0.5 * d.frame_depth,
                                d.closed_angle, d.height, d.frame_top)
                          .With(SurfaceKind::kDoorFrame, Albedo::kDoorFrame, kSeenByAll, owner));
    if (d.sign) {
      const DoorSign& s = *d.sign;
      const Eigen::Vector2d n(std::cos(s.facing), std::sin(s.facing));
      prims.push_back(Prim::Box(s.position + 0.5 * s.thickness * n, 0.5 * s.thickness,
                                0.5 * s.size.x(), s.facing, s.height - 0.5 * s.size.y(),
                                s.height + 0.5 * s.size.y())
                          .With(SurfaceKind::kDoorSign, Albedo::kSign, kSeenByAll, owner));
    }
  }
  for (size_t k = 0; k < world_.objects.size(); ++k) {
    const Object& o = world_.objects[k];
    prims.push_back(Prim::Cylinder(o.center, o.radius, o.base, o.base + o.height)
                        .With(SurfaceKind::kObject, o.albedo, kSeenByAll, static_cast<int>(k)));
  }
  scene_.floor_albedo = Albedo::kFloor;
  scene_.SetStatic(std::move(prims), 0.5);
}

std::uint64_t Simulator::Period(double rate) const {
  return std::max<std::uint64_t>(
      1, static_cast<std::uint64_t>(std::llround(1.0 / (rate * options_.dt))));
}

void Simulator::SetCommand(const Twist2& command) {
  command_ = {Finite(command.linear) ? command.linear : 0.0,
              Finite(command.angular) ? command.angular : 0.0};
}

void Simulator::SetCameraPan(double pan) {
  if (!Finite(pan)) return;
  pan_target_ = std::clamp(pan, options_.camera.pan_min, options_.camera.pan_max);
}

void Simulator::SetUserGoal(const Eigen::Vector2d& goal) {
  if (!goal.allFinite()) return;
  for (size_t i = 0; i < people_.size(); ++i) {
    if (!world_.people[i].is_user) continue;
    people_[i].goal = goal;
    people_[i].override_point_time = 0.0;
    people_[i].override_hold_time = 0.0;
    people_[i].pointing = false;
  }
}

Status Simulator::UserHoldDoor(const std::string& door, double duration,
                               const std::optional<Eigen::Vector3d>& point, double point_duration) {
  if (!Finite(duration) || !(duration > 0) || !Finite(point_duration) || point_duration < 0 ||
      (point && !point->allFinite()))
    return MakeError(ErrorCode::kInvalidArgument,
                     "duration must be > 0, point_duration >= 0 and the point finite");
  int k = -1;
  for (size_t d = 0; d < world_.doors.size(); ++d)
    if (world_.doors[d].name == door) k = static_cast<int>(d);
  if (k < 0) return MakeError(ErrorCode::kNotFound, "no door named '" + door + "'");
  const Door& d = world_.doors[k];
  const Eigen::Vector2d opening =
      d.hinge + 0.5 * d.width * Eigen::Vector2d(std::cos(d.closed_angle), std::sin(d.closed_angle));
  for (size_t i = 0; i < people_.size(); ++i) {
    if (!world_.people[i].is_user) continue;
    PersonState& p = people_[i];
    const double reach = (Eigen::Vector2d(p.pose.x, p.pose.y) - opening).norm();
    if (reach > kHoldReach) {
      char text[160];
      std::snprintf(text, sizeof text, "the user is %.2f m from %s's opening (reach %.1f m)", reach,
                    door.c_str(), kHoldReach);
      return MakeError(ErrorCode::kFailedPrecondition, text);
    }
    p.goal.reset();
    p.override_point_time = 0.0;
    p.pointing = false;
    p.override_hold_door = k;
    p.override_hold_time = duration;
    p.override_hold_point_time = point ? std::min(point_duration, duration) : 0.0;
    if (point && point_duration > 0) StartPointing(i, *point);
    return {};
  }
  return MakeError(ErrorCode::kFailedPrecondition, "the world has no user");
}

void Simulator::UserPoint(const Eigen::Vector3d& target, double duration) {
  if (!target.allFinite() || !(duration > 0) || !Finite(duration)) return;
  for (size_t i = 0; i < people_.size(); ++i) {
    if (!world_.people[i].is_user) continue;
    people_[i].goal.reset();
    people_[i].override_point_time = duration;
    people_[i].override_hold_time = 0.0;
    StartPointing(i, target);
  }
}

std::optional<PointingStyle> Simulator::PointingStyleOf(int person_id) const {
  if (!options_.per_user_pointing) return std::nullopt;
  for (size_t i = 0; i < people_.size(); ++i)
    if (world_.people[i].id == person_id) return people_[i].style;
  return std::nullopt;
}

bool Simulator::SetPointingStyle(int person_id, const PointingStyle& style) {
  if (!options_.per_user_pointing) return false;
  for (size_t i = 0; i < people_.size(); ++i) {
    if (world_.people[i].id != person_id) continue;
    people_[i].style = style;
    return true;
  }
  return false;
}

bool Simulator::InOutage(const std::vector<SensorOutage>& outages, double t) const {
  for (const SensorOutage& o : outages)
    if (t >= o.start && t < o.end) return true;
  return false;
}

bool Simulator::InOutage(const std::vector<SensorOutage>& outages) const {
  return InOutage(outages, time());
}

void Simulator::Step() {
  // Camera pan slews toward its target.
  pan_ = std::clamp(pan_ + std::clamp(pan_target_ - pan_, -options_.camera.pan_rate * options_.dt,
                                      options_.camera.pan_rate * options_.dt),
                    options_.camera.pan_min, options_.camera.pan_max);
  UpdatePeople();
  UpdateDoors();
  UpdateBase();
  ++steps_;
  RebuildDynamic();
  if (steps_ % Period(options_.front_laser.rate) == 0 && !InOutage(options_.front_laser.outages))
    front_scan_ = RenderLaser(options_.front_laser, &rng_front_);
  if (steps_ % Period(options_.back_laser.rate) == 0 && !InOutage(options_.back_laser.outages))
    back_scan_ = RenderLaser(options_.back_laser, &rng_back_);
  if (steps_ % Period(options_.camera.rate) == 0) {
    if (options_.enable_camera) {
      if (options_.camera_exposures)
        rgbd_exposure_ = ExposeRgbd(&rng_camera_);  // rendered by the caller's camera driver
      else
        rgbd_ = RenderRgbd(&rng_camera_);
    }
    if (options_.enable_skeletons) skeletons_ = RenderSkeletons(&rng_skeleton_);
  }
}

std::optional<LaserScan> Simulator::TakeFrontScan() {
  return std::exchange(front_scan_, std::nullopt);
}
std::optional<LaserScan> Simulator::TakeBackScan() {
  return std::exchange(back_scan_, std::nullopt);
}
std::optional<RgbdFrame> Simulator::TakeRgbd() {
  if (auto e = TakeRgbdExposure()) return e->Render();
  return std::exchange(rgbd_, std::nullopt);
}
std::optional<RgbdExposure> Simulator::TakeRgbdExposure() {
  return std::exchange(rgbd_exposure_, std::nullopt);
}
std::optional<SkeletonFrame> Simulator::TakeSkeletons() {
  return std::exchange(skeletons_, std::nullopt);
}

// ---------------------------------------------------------------------------------------------
// People and doors.

void Simulator::TurnToward(size_t i, double yaw) {
  PersonState& p = people_[i];
  p.pose.theta = ApproachAngle(p.pose.theta, yaw, options_.people.turn_rate * options_.dt);
}

bool Simulator::WalkToward(size_t i, const Eigen::Vector2d& target, double speed,
                           bool stop_at_end) {
  PersonState& p = people_[i];
  const Eigen::Vector2d pos(p.pose.x, p.pose.y);
  const Eigen::Vector2d to = target - pos;
  const double dist = to.norm();
  if (dist < 1e-6) return true;
  // Slowing down to stand at the target: v = sqrt(2 a d), down to a last shuffle of 0.1 m/s.
  if (stop_at_end && options_.people.walk_decel > 0)
    speed = std::min(speed, std::max(0.1, std::sqrt(2.0 * options_.people.walk_decel * dist)));
  const double step = std::min(dist, speed * options_.dt);
  const Eigen::Vector2d next = pos + to / dist * step;
  // Stop rather than walk into the robot, or into where its motion takes it.
  const Eigen::Vector2d robot(pose_.x, pose_.y);
  const double ahead = std::max(0.0, velocity_.linear) * options_.people.robot_anticipation;
  const Eigen::Vector2d robot_ahead =
      robot + ahead * Eigen::Vector2d(std::cos(pose_.theta), std::sin(pose_.theta));
  const double keep = world_.robot.radius + kPersonFootprint + options_.people.robot_clearance;
  Eigen::Vector2d next_ok = next;
  auto closer = [&](const Eigen::Vector2d& q, const Eigen::Vector2d& r, double eps) {
    return (q - r).norm() < keep && (q - r).norm() < (pos - r).norm() - eps;
  };
  auto blocked = [&](const Eigen::Vector2d& q) {
    return closer(q, robot, 0.0) || (ahead > 0 && closer(q, robot_ahead, 0.0));
  };
  if (blocked(next)) {
    // Sidestep around the robot: the first rotated step that is clear of it and of the static
    // world (deterministic order: left, right, wider).
    bool found = false;
    const Eigen::Vector2d dir = to / dist;
    for (double rot : {0.6, -0.6, 1.2, -1.2, 1.58, -1.58}) {
      const Eigen::Vector2d dr(std::cos(rot) * dir.x() - std::sin(rot) * dir.y(),
                               std::sin(rot) * dir.x() + std::cos(rot) * dir.y());
      const Eigen::Vector2d q = pos + dr * step;
      if (closer(q, robot, 1e-9) || (ahead > 0 && closer(q, robot_ahead, 1e-9))) continue;
      bool hits_world = false;
      for (const Prim& prim : scene_.static_prims())
        if ((prim.visibility & kBlocksBase) && prim.ZMin() < 1.0 &&
            prim.FootprintWithin(q, kPersonFootprint - 0.05)) {
          hits_world = true;
          break;
        }
      if (hits_world) continue;
      next_ok = q;
      found = true;
      break;
    }
    if (!found) {
      TurnToward(i, std::atan2(to.y(), to.x()));
      return false;
    }
  }
  const bool sidestep = next_ok != next;
  const Eigen::Vector2d moved_dir = next_ok - pos;
  p.pose.x = next_ok.x();
  p.pose.y = next_ok.y();
  TurnToward(i, std::atan2(moved_dir.y(), moved_dir.x()));
  p.walking = true;
  return !sidestep && step >= dist - 1e-9;
}

void Simulator::StartPointing(size_t i, const Eigen::Vector3d& target) {
  PersonState& p = people_[i];
  p.pointing = true;
  p.point_target = target;
  if (options_.per_user_pointing) {
    p.aim = DrawGestureAim(p.style, &rng_people_);
    UpdatePointingArm(i);
    return;
  }
  p.point_err_yaw = Gauss(&rng_people_, options_.camera.pointing_error);
  p.point_err_pitch = Gauss(&rng_people_, options_.camera.pointing_error);
}

void Simulator::UpdatePointingArm(size_t i) {
  PersonState& p = people_[i];
  if (!p.pointing || !options_.per_user_pointing) return;
  const auto j = Joints(i);  // the body; the arm is replaced below
  p.arm = SolvePointingArm(j[static_cast<int>(Joint::kHead)],
                           j[static_cast<int>(Joint::kRightShoulder)], p.point_target, kForearm,
                           p.style.extension * (kUpperArm + kForearm), p.aim);
}

void Simulator::StepPersonScript(size_t i) {
  PersonState& p = people_[i];
  const Person& spec = world_.people[i];
  p.holding_door = -1;
  if (StepUserOverride(i)) return;
  if (p.action >= spec.script.size()) {
    if (spec.loop && !spec.script.empty()) {
      p.action = 0;
      p.action_time = 0;
    } else {
      FaceGroup(i);
      return;
    }
  }
  const ScriptAction& a = spec.script[p.action];
  const bool first_tick = p.action_time == 0.0;
  p.action_time += options_.dt;
  if (StepScriptAction(i, a, first_tick)) {
    ++p.action;
    p.action_time = 0.0;
  }
}

bool Simulator::StepUserOverride(size_t i) {
  PersonState& p = people_[i];
  const double dt = options_.dt;
  if (p.goal) {
    if (WalkToward(i, *p.goal, options_.people.user_walk_speed, /*stop_at_end=*/true))
      p.goal.reset();
    return true;
  }
  if (p.override_point_time > 0) {
    p.override_point_time -= dt;
    TurnToward(i, std::atan2(p.point_target.y() - p.pose.y, p.point_target.x() - p.pose.x));
    if (p.override_point_time <= 0) p.pointing = false;
    return true;
  }
  if (p.override_hold_time > 0) {
    p.override_hold_time -= dt;
    p.holding_door = p.override_hold_door;
    if (p.override_hold_point_time > 0) {
      p.override_hold_point_time -= dt;
      TurnToward(i, std::atan2(p.point_target.y() - p.pose.y, p.point_target.x() - p.pose.x));
      if (p.override_hold_point_time <= 0) p.pointing = false;
    }
    if (p.override_hold_time <= 0) p.pointing = false;
    return true;
  }
  return false;
}

void Simulator::FaceGroup(size_t i) {
  PersonState& p = people_[i];
  const Person& spec = world_.people[i];
  for (const Group& g : world_.groups) {
    if (std::find(g.members.begin(), g.members.end(), spec.id) == g.members.end()) continue;
    Eigen::Vector2d c(0, 0);
    int n = 0;
    for (size_t k = 0; k < world_.people.size(); ++k) {
      if (k == i) continue;
      if (std::find(g.members.begin(), g.members.end(), world_.people[k].id) == g.members.end())
        continue;
      c += Eigen::Vector2d(people_[k].pose.x, people_[k].pose.y);
      ++n;
    }
    if (n > 0) {
      c /= n;
      TurnToward(i, std::atan2(c.y() - p.pose.y, c.x() - p.pose.x));
    }
    return;
  }
}

bool Simulator::StepScriptAction(size_t i, const ScriptAction& a, bool first_tick) {
  PersonState& p = people_[i];
  const Person& spec = world_.people[i];
  bool done = false;
  switch (a.type) {
    case ScriptAction::Type::kWalk: {
      // Walking on into the next walk (a corner, a speed change) or stopping at the end.
      const size_t next = p.action + 1 < spec.script.size() ? p.action + 1
                          : spec.loop                       ? 0
                                                            : spec.script.size();
      const bool walk_on =
          next < spec.script.size() && spec.script[next].type == ScriptAction::Type::kWalk;
      done = WalkToward(i, a.to, a.speed, !walk_on);
      break;
    }
    case ScriptAction::Type::kWait:
      FaceGroup(i);
      done = p.action_time >= a.duration - 1e-9;
      break;
    case ScriptAction::Type::kFace: {
      const double yaw =
          a.yaw ? *a.yaw : std::atan2(a.toward->y() - p.pose.y, a.toward->x() - p.pose.x);
      TurnToward(i, yaw);
      done = std::abs(WrapAngle(yaw - p.pose.theta)) < 1e-6;
      break;
    }
    case ScriptAction::Type::kPoint:
      if (first_tick) StartPointing(i, a.target);
      TurnToward(i, std::atan2(a.target.y() - p.pose.y, a.target.x() - p.pose.x));
      done = p.action_time >= a.duration - 1e-9;
      if (done) p.pointing = false;
      break;
    case ScriptAction::Type::kHoldDoor:
      for (size_t d = 0; d < world_.doors.size(); ++d)
        if (world_.doors[d].name == a.door) p.holding_door = static_cast<int>(d);
      done = p.action_time >= a.duration - 1e-9;
      if (a.point) {
        const bool pointing_now =
            !done && (a.point_duration <= 0 || p.action_time < a.point_duration - 1e-9);
        if (first_tick) StartPointing(i, *a.point);
        if (pointing_now)
          TurnToward(i, std::atan2(a.point->y() - p.pose.y, a.point->x() - p.pose.x));
        else
          p.pointing = false;
      }
      break;
  }
  return done;
}

void Simulator::UpdatePeople() {
  const double dt = options_.dt;
  for (size_t i = 0; i < people_.size(); ++i) {
    PersonState& p = people_[i];
    const Eigen::Vector2d before(p.pose.x, p.pose.y);
    p.walking = false;
    StepPersonScript(i);
    UpdatePointingArm(i);
    const Eigen::Vector2d after(p.pose.x, p.pose.y);
    const double moved = (after - before).norm();
    p.velocity = (after - before) / dt;
    p.speed_smooth += (moved / dt - p.speed_smooth) * std::min(1.0, dt / 0.3);
    p.gait_phase =
        std::fmod(p.gait_phase + moved / options_.people.stride_cycle * 2.0 * M_PI, 2.0 * M_PI);
    if (moved == 0.0 && p.speed_smooth < 0.05) {
      // Standing: the legs settle side by side.
      p.speed_smooth = 0.0;
    }
  }
}

Prim Simulator::DoorLeafPrim(size_t k) const {
  const Door& d = world_.doors[k];
  const double a = door_angle_[k];
  const Eigen::Vector2d dir(std::cos(a), std::sin(a));
  // A 1 cm clearance at both ends keeps the leaf off the frame posts.
  return Prim::Box(d.hinge + 0.5 * d.width * dir, 0.5 * d.width - 0.01, 0.5 * d.thickness, a, 0.01,
                   d.height)
      .With(SurfaceKind::kDoorLeaf, Albedo::kDoorLeaf, kSeenByAll, static_cast<int>(k));
}

void Simulator::UpdateDoors() {
  for (size_t k = 0; k < world_.doors.size(); ++k) {
    const Door& d = world_.doors[k];
    bool held = false;
    for (const PersonState& p : people_) held |= p.holding_door == static_cast<int>(k);
    door_held_[k] = held;
    double target = door_angle_[k];
    if (held)
      target = d.open_angle;
    else if (d.spring)
      target = d.closed_angle;
    const double before = door_angle_[k];
    // Swing along the arc between closed and open (never the other way round).
    const double span = WrapAngle(d.open_angle - d.closed_angle);
    const double cur = WrapAngle(before - d.closed_angle) / span;  // 0 closed .. 1 open
    const double want = WrapAngle(target - d.closed_angle) / span;
    const double step = options_.people.door_speed * options_.dt / std::abs(span);
    const double next = cur + std::clamp(want - cur, -step, step);
    door_angle_[k] = WrapAngle(d.closed_angle + next * span);
    // A leaf does not swing into the robot.
    const Prim leaf = DoorLeafPrim(k);
    if (leaf.FootprintWithin({pose_.x, pose_.y}, world_.robot.radius)) door_angle_[k] = before;
  }
}

// ---------------------------------------------------------------------------------------------
// Base.

bool Simulator::BaseCollides(const Pose2& pose, double margin) const {
  const Eigen::Vector2d c(pose.x, pose.y);
  const double r = world_.robot.radius + margin;
  for (const Prim& p : scene_.static_prims()) {
    if (!(p.visibility & kBlocksBase) || p.ZMin() >= world_.robot.height) continue;
    if (p.FootprintWithin(c, r)) return true;
  }
  for (size_t k = 0; k < world_.doors.size(); ++k)
    if (DoorLeafPrim(k).FootprintWithin(c, r)) return true;
  for (const PersonState& p : people_)
    if ((Eigen::Vector2d(p.pose.x, p.pose.y) - c).norm() < r + kPersonFootprint) return true;
  return false;
}

void Simulator::UpdateBase() {
  const double dt = options_.dt;
  const Twist2 v = StepVelocity(velocity_, command_, dt, options_.base_limits);
  const Pose2 next = IntegrateUnicycle(pose_, v, dt);
  const bool moving = v.linear != 0.0 || v.angular != 0.0;
  if (moving && BaseCollides(next)) {
    if (!in_contact_) ++contact_count_;
    in_contact_ = true;
    velocity_ = {};
  } else {
    pose_ = next;
    velocity_ = v;
    // Contact ends once the base is clear of the obstacle by a small margin (hysteresis, so a
    // base pushing against a wall counts one contact, not one per creep step). The margin
    // exceeds one step at top speed: a base stopped by contact stands up to that short of it.
    const double release = std::max(kContactRelease, options_.base_limits.max_linear * dt + 0.005);
    if (in_contact_ && !BaseCollides(pose_, release)) in_contact_ = false;
  }
  // Wheel odometry from the travelled increment (none during an odometry outage).
  if (InOutage(options_.odometry_outages, (steps_ + 1) * dt)) return;
  const double ds = velocity_.linear * dt, dth = velocity_.angular * dt;
  const OdometryNoise& n = options_.odometry;
  const double ds_n = ds + Gauss(&rng_odom_, n.k_dd * std::abs(ds) + n.k_dt * std::abs(dth));
  const double dth_n = dth + Gauss(&rng_odom_, n.k_tt * std::abs(dth) + n.k_td * std::abs(ds));
  const Twist2 measured{ds_n / dt, dth_n / dt};
  odom_.pose = IntegrateUnicycle(odom_.pose, measured, dt);
  odom_.twist = measured;
  odom_.stamp = static_cast<double>(steps_ + 1) * dt;
}

// ---------------------------------------------------------------------------------------------
// Person geometry.

void Simulator::LegPositions(size_t i, Eigen::Vector2d* left, Eigen::Vector2d* right) const {
  const PersonState& p = people_[i];
  const Eigen::Vector2d c(p.pose.x, p.pose.y);
  const Eigen::Vector2d f(std::cos(p.pose.theta), std::sin(p.pose.theta));
  const Eigen::Vector2d l(-f.y(), f.x());
  const double amp = std::min(0.25, 0.18 * p.speed_smooth);  // m, fore-aft swing amplitude
  const double swing = amp * std::sin(p.gait_phase);
  *left = c + kHipHalfWidth * l + swing * f;
  *right = c - kHipHalfWidth * l - swing * f;
}

std::array<Eigen::Vector3d, kJointCount> Simulator::Joints(size_t i, bool* arm_exact) const {
  const PersonState& p = people_[i];
  const double h = world_.people[i].height;
  const Eigen::Vector3d c(p.pose.x, p.pose.y, 0.0);
  const Eigen::Vector3d f(std::cos(p.pose.theta), std::sin(p.pose.theta), 0.0);
  const Eigen::Vector3d l(-f.y(), f.x(), 0.0);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  std::array<Eigen::Vector3d, kJointCount> j;
  auto at = [&](Joint k) -> Eigen::Vector3d& { return j[static_cast<int>(k)]; };
  at(Joint::kHead) = c + (h - kHeadRadius) * up;
  at(Joint::kNeck) = c + (kShoulderFrac + 0.05) * h * up;
  at(Joint::kTorso) = c + 0.64 * h * up;
  at(Joint::kLeftShoulder) = c + kShoulderFrac * h * up + kShoulderHalf * l;
  at(Joint::kRightShoulder) = c + kShoulderFrac * h * up - kShoulderHalf * l;
  const Eigen::Vector3d hang = (kHangOffset - kShoulderHalf) * l;
  at(Joint::kLeftElbow) = at(Joint::kLeftShoulder) + hang - kUpperArm * up;
  at(Joint::kLeftHand) = at(Joint::kLeftElbow) - kForearm * up;
  at(Joint::kRightElbow) = at(Joint::kRightShoulder) - hang - kUpperArm * up;
  at(Joint::kRightHand) = at(Joint::kRightElbow) - kForearm * up;
  if (arm_exact) *arm_exact = true;
  if (p.pointing && options_.per_user_pointing) {
    // Solved by UpdatePointingArm whenever the body or the gesture changes.
    at(Joint::kRightElbow) = p.arm.elbow;
    at(Joint::kRightHand) = p.arm.hand;
    if (arm_exact) *arm_exact = p.arm.exact;
  } else if (p.pointing) {
    const Eigen::Vector3d s = at(Joint::kRightShoulder);
    const Eigen::Vector3d to = p.point_target - s;
    const double yaw = std::atan2(to.y(), to.x()) + p.point_err_yaw;
    const double pitch = std::atan2(to.z(), to.head<2>().norm()) + p.point_err_pitch;
    const Eigen::Vector3d dir(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                              std::sin(pitch));
    at(Joint::kRightElbow) = s + kUpperArm * dir;
    at(Joint::kRightHand) = s + (kUpperArm + kForearm) * dir;
  }
  return j;
}

std::vector<Prim> Simulator::PersonPrims(size_t i) const {
  const PersonState& p = people_[i];
  const Person& spec = world_.people[i];
  const double h = spec.height;
  const int owner = static_cast<int>(i);
  std::vector<Prim> prims;
  Eigen::Vector2d lf, rf;
  LegPositions(i, &lf, &rf);
  const std::uint8_t vis = kSeenByLaser | kSeenByCamera;
  const Eigen::Vector2d c(p.pose.x, p.pose.y);
  prims.push_back(Prim::Cylinder(lf, kLegRadius, 0.0, kHipFrac * h)
                      .With(SurfaceKind::kPersonLeg, Albedo::kPersonLegs, vis, owner));
  prims.push_back(Prim::Cylinder(rf, kLegRadius, 0.0, kHipFrac * h)
                      .With(SurfaceKind::kPersonLeg, Albedo::kPersonLegs, vis, owner));
  prims.push_back(Prim::Ellipse(c, kTorsoFront, kTorsoSide, p.pose.theta, kHipFrac * h,
                                (kShoulderFrac + 0.01) * h)
                      .With(SurfaceKind::kPersonTorso, spec.torso_albedo, vis, owner));
  prims.push_back(Prim::Cylinder(c, kNeckRadius, (kShoulderFrac + 0.01) * h, h - kHeadRadius)
                      .With(SurfaceKind::kPersonHead, Albedo::kPersonSkin, vis, owner));
  prims.push_back(Prim::Sphere({c.x(), c.y(), h - kHeadRadius}, kHeadRadius)
                      .With(SurfaceKind::kPersonHead, Albedo::kPersonSkin, vis, owner));
  // Arms: capsules along shoulder-elbow-hand (camera only; the torso ellipse stands in
  // for the arms in the planar lasers).
  const auto j = Joints(i);
  auto chain = [&](Joint a, Joint b) {
    prims.push_back(Prim::Capsule(j[static_cast<int>(a)], j[static_cast<int>(b)], kArmRadius)
                        .With(SurfaceKind::kPersonArm, Albedo::kPersonTorso, kSeenByCamera, owner));
  };
  chain(Joint::kLeftShoulder, Joint::kLeftElbow);
  chain(Joint::kLeftElbow, Joint::kLeftHand);
  chain(Joint::kRightShoulder, Joint::kRightElbow);
  chain(Joint::kRightElbow, Joint::kRightHand);
  return prims;
}

void Simulator::RebuildDynamic() {
  scene_.ClearDynamic();
  for (size_t i = 0; i < people_.size(); ++i) scene_.AddDynamicGroup(PersonPrims(i));
  for (size_t k = 0; k < world_.doors.size(); ++k) scene_.AddDynamicGroup({DoorLeafPrim(k)});
}

// ---------------------------------------------------------------------------------------------
// Sensors.

LaserScan Simulator::RenderLaser(const LaserOptions& laser, std::mt19937_64* rng) const {
  LaserScan scan;
  scan.stamp = time();
  scan.mount = laser.mount;
  scan.height = laser.height;
  scan.angle_min = laser.angle_min;
  scan.angle_increment = laser.angle_increment;
  scan.range_min = laser.range_min;
  scan.range_max = laser.range_max;
  scan.ranges.resize(laser.beams);
  const Pose2 s = Compose(pose_, laser.mount);
  const Eigen::Vector3d o(s.x, s.y, laser.height);
  for (int b = 0; b < laser.beams; ++b) {
    const double a = s.theta + laser.angle_min + b * laser.angle_increment;
    const Eigen::Vector3d d(std::cos(a), std::sin(a), 0.0);
    const Hit hit = scene_.Cast(o, d, 0.0, laser.range_max, kSeenByLaser, /*floor=*/false);
    double r = hit.hit() ? hit.t : kInf;
    if (r < laser.range_min) r = kInf;
    if (std::isfinite(r)) {
      r += Gauss(rng, laser.range_sigma);
      if (r > laser.range_max || r < laser.range_min) r = kInf;
    }
    scan.ranges[b] = static_cast<float>(r);
  }
  return scan;
}

Eigen::Isometry3d Simulator::CameraInBase() const {
  const CameraOptions& c = options_.camera;
  Eigen::Matrix3d optical_to_link;
  optical_to_link << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(pan_, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(c.tilt, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix() *
               optical_to_link;
  t.translation() = Eigen::Vector3d(c.mast_x, c.mast_y, c.height);
  return t;
}

CameraIntrinsics Simulator::Intrinsics() const {
  const CameraOptions& c = options_.camera;
  CameraIntrinsics k;
  k.width = c.width;
  k.height = c.height_px;
  k.fx = 0.5 * c.width / std::tan(0.5 * c.hfov);
  k.fy = 0.5 * c.height_px / std::tan(0.5 * c.vfov);
  k.cx = 0.5 * (c.width - 1);
  k.cy = 0.5 * (c.height_px - 1);
  return k;
}

namespace {

// The image-space bounds of a dynamic group (its bounding box's corners projected), clamped to
// one pixel outside the image; the whole image when a corner is behind the camera.
struct ImageRect {
  int u0, u1, v0, v1;
};

std::vector<ImageRect> GroupImageRects(const std::vector<Scene::GroupBound>& groups,
                                       const Eigen::Isometry3d& map_to_cam,
                                       const CameraIntrinsics& k) {
  std::vector<ImageRect> rects(groups.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    double u0 = kInf, u1 = -kInf, v0 = kInf, v1 = -kInf;
    bool behind = false;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d pm(groups[g].center.x() + ((corner & 1) ? 1 : -1) * groups[g].radius,
                               groups[g].center.y() + ((corner & 2) ? 1 : -1) * groups[g].radius,
                               (corner & 4) ? groups[g].z1 : groups[g].z0);
      const Eigen::Vector3d pc = map_to_cam * pm;
      if (pc.z() < 1e-3) {
        behind = true;
        break;
      }
      const double pu = k.fx * pc.x() / pc.z() + k.cx, pv = k.fy * pc.y() / pc.z() + k.cy;
      u0 = std::min(u0, pu), u1 = std::max(u1, pu), v0 = std::min(v0, pv), v1 = std::max(v1, pv);
    }
    if (behind) {
      rects[g] = {0, k.width - 1, 0, k.height - 1};
    } else {
      auto clampi = [](double x, int hi) {
        return static_cast<int>(std::clamp(x, -1.0, hi + 1.0));
      };
      rects[g] = {clampi(std::floor(u0) - 1, k.width), clampi(std::ceil(u1) + 1, k.width),
                  clampi(std::floor(v0) - 1, k.height), clampi(std::ceil(v1) + 1, k.height)};
    }
  }
  return rects;
}

// Per-pixel standard normal samples: a seeded table indexed by a xorshift stream seeded from
// the camera RNG each frame (a 300k-sample Gaussian draw per frame would cost ~10 ms).
class NormalStream {
 public:
  NormalStream(std::uint64_t seed, const std::vector<float>& table, int table_bits)
      : xs_(seed), table_(table), shift_(64 - table_bits) {}
  float operator()() {
    xs_ ^= xs_ << 13;
    xs_ ^= xs_ >> 7;
    xs_ ^= xs_ << 17;
    return table_[xs_ >> shift_];
  }

 private:
  std::uint64_t xs_;
  const std::vector<float>& table_;
  int shift_;
};

// What the ray loop leaves per pixel for the gray image besides the depth points.
struct GrayInputs {
  std::vector<float>& albedo;
  std::vector<float>& hit_z;       // optical depth of the hit, NaN for none
  std::vector<float>& gray_noise;  // drawn in the ray loop (same stream order as depth noise)
  std::vector<int>& sign_owner;    // the door sign hit, -1 for none
};

// Casts every pixel's ray from the camera pose `cam` (map frame) with cast(u, v, d): depth points
// in the optical frame with depth noise into `points`, and the gray image's inputs. Noise draws
// in pixel order.
template <class CastFn>
void CastPixels(const CameraOptions& c, const CameraIntrinsics& k, const Eigen::Isometry3d& cam,
                NormalStream& unit, GrayInputs& gray, std::vector<Eigen::Vector3f>* points,
                CastFn&& cast) {
  const Eigen::Matrix3d r = cam.linear();
  const bool depth_noise = c.depth_sigma0 > 0 || c.depth_sigma2 > 0;
  for (int v = 0; v < k.height; ++v) {
    const double y = (v - k.cy) / k.fy;
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d ray_opt((u - k.cx) / k.fx, y, 1.0);
      // With d = R * ray_opt (ray_opt.z = 1) the ray parameter is the optical depth z.
      const Eigen::Vector3d d = r * ray_opt;
      const Hit hit = cast(u, v, d);
      const size_t idx = static_cast<size_t>(v) * k.width + u;
      gray.sign_owner[idx] = hit.kind == SurfaceKind::kDoorSign ? hit.owner : -1;
      (*points)[idx] = Eigen::Vector3f(kNaN, kNaN, kNaN);  // no depth unless set below
      if (!hit.hit()) {
        gray.albedo[idx] = 0.0f;
        gray.hit_z[idx] = kNaN;
        gray.gray_noise[idx] = 0.0f;
        continue;
      }
      gray.albedo[idx] = hit.albedo;
      gray.hit_z[idx] = static_cast<float>(hit.t);
      gray.gray_noise[idx] = c.gray_sigma > 0 ? static_cast<float>(c.gray_sigma * unit()) : 0.0f;
      double z = hit.t;
      if (z < c.min_depth || z > c.max_depth) continue;
      if (depth_noise) {
        const double dz = z - 0.4;
        z += (c.depth_sigma0 + c.depth_sigma2 * dz * dz) * unit();
      }
      (*points)[idx] = (ray_opt * z).cast<float>();
    }
  }
}

}  // namespace

RgbdFrame RgbdExposure::Render() const {
  assert(fixed_);
  const CameraOptions& c = fixed_->camera;
  RgbdFrame f;
  f.stamp = stamp_;
  f.camera_in_base = camera_in_base_;
  f.intrinsics = fixed_->intrinsics;
  const CameraIntrinsics& k = f.intrinsics;
  const Eigen::Isometry3d cam = base_in_map_ * f.camera_in_base;
  const size_t n = static_cast<size_t>(k.width) * k.height;
  f.points.resize(n);  // every point written by CastPixels
  f.gray.assign(n, 0);
  // Gray image formation: albedo (sign plates painted in), shading, blur, then the noise drawn
  // in the ray loop (same stream order as the depth noise). Per-thread scratch buffers, every
  // pixel written in the loop (fresh 5 MB per frame cost ~20% in page faults).
  thread_local std::vector<float> tls_albedo, tls_hit_z, tls_gray_noise;
  thread_local std::vector<int> tls_sign_owner;
  // Looked up once: in the shared library each thread_local access is a __tls_get_addr call.
  std::vector<float>&albedo = tls_albedo, &hit_z = tls_hit_z, &gray_noise = tls_gray_noise;
  std::vector<int>& sign_owner = tls_sign_owner;
  albedo.resize(n);
  hit_z.resize(n);
  gray_noise.resize(n);
  sign_owner.resize(n);
  NormalStream unit(noise_seed_, fixed_->normal_table, fixed_->normal_table_bits);
  const Eigen::Isometry3d map_to_cam = cam.inverse();
  GrayInputs gray{albedo, hit_z, gray_noise, sign_owner};
  if (c.cast.tile_px > 0) {
    const FrameCaster caster(scene_, cam, k, kSeenByCamera, c.render_range, c.cast);
    CastPixels(c, k, cam, unit, gray, &f.points,
               [&](int u, int v, const Eigen::Vector3d& d) { return caster.Cast(u, v, d); });
  } else {
    // The reference: each ray traverses the scene's grid and tests the people/doors whose image
    // bounds cover its pixel.
    const std::vector<ImageRect> rects = GroupImageRects(scene_.groups(), map_to_cam, k);
    std::vector<int> pixel_groups(rects.size());
    const Eigen::Vector3d o = cam.translation();
    CastPixels(c, k, cam, unit, gray, &f.points, [&](int u, int v, const Eigen::Vector3d& d) {
      int n_groups = 0;
      for (size_t g = 0; g < rects.size(); ++g)
        if (v >= rects[g].v0 && v <= rects[g].v1 && u >= rects[g].u0 && u <= rects[g].u1)
          pixel_groups[n_groups++] = static_cast<int>(g);
      return scene_.Cast(o, d, 0.0, c.render_range, kSeenByCamera, true, pixel_groups.data(),
                         n_groups);
    });
  }
  internal::PaintSigns(fixed_->world, map_to_cam, k, sign_owner, &albedo);
  internal::ShadeByIncidence(k, hit_z, c.shading, &albedo);
  internal::BlurImage(k.width, k.height, c.blur_sigma, &albedo);
  const float* a = albedo.data();
  const float* noise = gray_noise.data();
  std::uint8_t* out = f.gray.data();
  for (size_t idx = 0; idx < n; ++idx)
    out[idx] = static_cast<std::uint8_t>(
        std::clamp(a[idx] + noise[idx] + 0.5f, 0.0f, 255.0f));  // round half up
  return f;
}

RgbdExposure Simulator::ExposeRgbd(std::mt19937_64* rng) const {
  RgbdExposure e;
  e.fixed_ = exposure_fixed_;
  e.scene_ = scene_;
  e.base_in_map_ = BaseInMap(pose_);
  e.camera_in_base_ = CameraInBase();
  e.stamp_ = time();
  e.noise_seed_ = (*rng)() | 1u;  // the frame's noise stream (RenderRgbd draws the same)
  return e;
}

RgbdFrame Simulator::RenderRgbd(std::mt19937_64* rng) const { return ExposeRgbd(rng).Render(); }

std::vector<SignInView> Simulator::SignsInView() const {
  std::vector<SignInView> out;
  const CameraIntrinsics k = Intrinsics();
  const Eigen::Isometry3d cam = BaseInMap(pose_) * CameraInBase();
  const Eigen::Isometry3d map_to_cam = cam.inverse();
  const Eigen::Vector3d o = cam.translation();
  for (size_t d = 0; d < world_.doors.size(); ++d) {
    if (!world_.doors[d].sign) continue;
    const DoorSign& s = *world_.doors[d].sign;
    const Eigen::Vector2d nrm(std::cos(s.facing), std::sin(s.facing));
    const auto corners = internal::SignCorners(s);
    SignInView view;
    view.door = static_cast<int>(d);
    view.room = s.room;
    view.name = s.name;
    view.center = 0.5 * (corners[0] + corners[2]);
    const Eigen::Vector3d to_cam = o - view.center;
    view.distance = to_cam.norm();
    if (nrm.dot(to_cam.head<2>()) <= 0 || view.distance > options_.camera.render_range) continue;
    view.view_angle = std::acos(std::clamp(nrm.dot(to_cam.head<2>()) / view.distance, -1.0, 1.0));
    bool front = true;
    double u0 = kInf, u1 = -kInf, v0 = kInf, v1 = -kInf;
    for (int i = 0; i < 4 && front; ++i) {
      front = internal::Project(k, map_to_cam * corners[i], &view.corners[i], 0.05);
      u0 = std::min(u0, view.corners[i].x()), u1 = std::max(u1, view.corners[i].x());
      v0 = std::min(v0, view.corners[i].y()), v1 = std::max(v1, view.corners[i].y());
    }
    if (!front) continue;
    view.u0 = std::max(0, static_cast<int>(std::floor(u0)));
    view.v0 = std::max(0, static_cast<int>(std::floor(v0)));
    view.u1 = std::min(k.width - 1, static_cast<int>(std::ceil(u1)));
    view.v1 = std::min(k.height - 1, static_cast<int>(std::ceil(v1)));
    if (view.u0 > view.u1 || view.v0 > view.v1) continue;
    // Plate points whose line of sight meets this plate first and that lie inside the image.
    int seen = 0, total = 0;
    for (int a = 0; a < 9; ++a)
      for (int b = 0; b < 5; ++b, ++total) {
        const double fa = (a + 0.5) / 9.0, fb = (b + 0.5) / 5.0;
        const Eigen::Vector3d p =
            corners[0] + fa * (corners[1] - corners[0]) + fb * (corners[3] - corners[0]);
        Eigen::Vector2d uv;
        if (!internal::Project(k, map_to_cam * p, &uv, 0.05) || uv.x() < -0.5 || uv.y() < -0.5 ||
            uv.x() > k.width - 0.5 || uv.y() > k.height - 0.5)
          continue;
        // Aim inside the plate so the ray enters its front face before t = 1.
        const Eigen::Vector3d inside = p - 0.5 * s.thickness * Eigen::Vector3d(nrm.x(), nrm.y(), 0);
        const Hit hit = scene_.Cast(o, inside - o, 0.0, 1.0, kSeenByCamera, true);
        seen += hit.kind == SurfaceKind::kDoorSign && hit.owner == static_cast<int>(d);
      }
    view.visible_fraction = static_cast<double>(seen) / total;
    if (seen > 0) out.push_back(view);
  }
  return out;
}

SkeletonFrame Simulator::RenderSkeletons(std::mt19937_64* rng) const {
  const CameraOptions& c = options_.camera;
  SkeletonFrame frame;
  frame.stamp = time();
  frame.camera_in_base = CameraInBase();
  const CameraIntrinsics k = Intrinsics();
  const Eigen::Isometry3d cam = BaseInMap(pose_) * frame.camera_in_base;
  const Eigen::Isometry3d map_to_cam = cam.inverse();
  for (size_t i = 0; i < people_.size(); ++i) {
    const auto joints = Joints(i);
    const Eigen::Vector3d torso_map = joints[static_cast<int>(Joint::kTorso)];
    const Eigen::Vector3d torso = map_to_cam * torso_map;
    if (torso.z() < c.skeleton_min_range || torso.z() > c.skeleton_max_range) continue;
    const double u = k.fx * torso.x() / torso.z() + k.cx, v = k.fy * torso.y() / torso.z() + k.cy;
    if (u < 0 || v < 0 || u > k.width - 1 || v > k.height - 1) continue;
    // Occlusion: the line of sight to the torso centre must first meet this person.
    const Eigen::Vector3d o = cam.translation();
    const Hit hit = scene_.Cast(o, torso_map - o, 0.0, 1.0, kSeenByCamera, true);
    const bool own =
        hit.owner == static_cast<int>(i) &&
        (hit.kind == SurfaceKind::kPersonTorso || hit.kind == SurfaceKind::kPersonArm ||
         hit.kind == SurfaceKind::kPersonHead || hit.kind == SurfaceKind::kPersonLeg);
    if (hit.hit() && !own) continue;
    Skeleton s;
    s.user_id = world_.people[i].id;
    for (int j = 0; j < kJointCount; ++j) {
      Eigen::Vector3d p = map_to_cam * joints[j];
      for (int a = 0; a < 3; ++a) p[a] += Gauss(rng, c.joint_sigma);
      s.joints[j] = p;
    }
    frame.skeletons.push_back(s);
  }
  return frame;
}

// ---------------------------------------------------------------------------------------------
// Ground truth.

std::vector<PersonTruth> Simulator::people() const {
  std::vector<PersonTruth> out;
  for (size_t i = 0; i < people_.size(); ++i) {
    const PersonState& p = people_[i];
    const Person& spec = world_.people[i];
    PersonTruth t;
    t.id = spec.id;
    t.name = spec.name;
    t.is_user = spec.is_user;
    t.pose = p.pose;
    t.velocity = p.velocity;
    t.pointing = p.pointing;
    t.pointing_target = p.point_target;
    t.walking = p.walking;
    t.action_index = static_cast<int>(p.action);
    if (p.holding_door >= 0) t.holding_door = world_.doors[p.holding_door].name;
    LegPositions(i, &t.left_foot, &t.right_foot);
    t.joints = Joints(i, &t.pointing_arm_exact);
    t.pointing_aim = p.aim;
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<DoorTruth> Simulator::doors() const {
  std::vector<DoorTruth> out;
  for (size_t k = 0; k < world_.doors.size(); ++k) {
    DoorTruth t;
    t.name = world_.doors[k].name;
    t.angle = door_angle_[k];
    t.held = door_held_[k];
    t.closed = std::abs(WrapAngle(door_angle_[k] - world_.doors[k].closed_angle)) < 0.02;
    out.push_back(t);
  }
  return out;
}

OccupancyGrid Simulator::StaticOccupancy(double resolution) const {
  OccupancyGrid g;
  if (!(resolution >= 0.01 && resolution <= 5.0)) resolution = 0.05;
  g.resolution = resolution;
  g.origin = scene_.bounds_min();
  const Eigen::Vector2d ext = scene_.bounds_max() - scene_.bounds_min();
  g.width = static_cast<int>(std::ceil(ext.x() / resolution));
  g.height = static_cast<int>(std::ceil(ext.y() / resolution));
  g.cells.assign(static_cast<size_t>(g.width) * g.height, OccupancyGrid::kFree);
  const double margin = 0.5 * resolution;
  for (const Prim& p : scene_.static_prims()) {
    if (!(p.visibility & kBlocksBase) || p.ZMin() >= world_.robot.height) continue;
    const Eigen::Vector2i a = g.CellOf(p.BoxMin() - Eigen::Vector2d(margin, margin));
    const Eigen::Vector2i b = g.CellOf(p.BoxMax() + Eigen::Vector2d(margin, margin));
    for (int row = std::max(0, a.y()); row <= std::min(g.height - 1, b.y()); ++row)
      for (int col = std::max(0, a.x()); col <= std::min(g.width - 1, b.x()); ++col)
        if (p.FootprintContains(g.CellCenter(col, row), margin))
          g.cells[static_cast<size_t>(row) * g.width + col] = OccupancyGrid::kOccupied;
  }
  return g;
}

}  // namespace semnav::sim
