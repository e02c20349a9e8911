// semnav-eval context (paper §6.2, Tables 3 and 4, Figs. 15 and 16): context-aware following in
// the simulated office, each scenario run with the behaviours on and off (same seed):
//  * labeling: the user walks into the Robotics Lab, stops at the unlabeled lab_table_1, asks to
//    label it (app) and points at a can on it. Measured (ground truth): the first time after the
//    stop the robot's camera has the user's pointing arm (elbow and hand, while pointing) and the
//    table top in its field of view, unoccluded; whether and when the label lands (LabelingManager
//    with the robot's skeleton frames); the robot's pose then.
//  * door: the user walks to the spring door of the Conference Room, holds it open and points
//    through it, waits, then walks in; the door closes behind them. Measured: when the robot
//    passes the door (centre 0.4 m beyond the wall), whether it ever stands in the doorway after
//    the user passed, the follow task's end (the deadlock without the behaviour: the door closes
//    between robot and user, the track is lost).
// The robot perceives with its own pipeline: laser leg/torso detectors -> tracker, skeleton
// frames -> pointing detector (map frame via the robot pose) -> the follow task's semantic
// context; the semantic map (table hulls, door signs) is the world's, as if mapped beforehand.
// Localization is exact (odometry noise off): mapping and localization are evaluated by `slam`.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "robot_loop.h"
#include "semnav/core/control/command_gate.h"
#include "semnav/core/follow/follow_task.h"
#include "semnav/core/gesture/pointing.h"
#include "semnav/core/labeling/labeling_session.h"
#include "semnav/core/tasks/task.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"
#include "sim_task_inputs.h"

namespace semnav::eval {
namespace {

const std::string kDetectorParams = server::SimTaskInputs::kDetectorParams;
const std::string kPointingStats = SEMNAV_CONFIG_DIR "/pointing_stats.txt";

sim::ScriptAction Walk(double x, double y, double v = 0.9) {
  sim::ScriptAction a;
  a.type = sim::ScriptAction::Type::kWalk;
  a.to = {x, y};
  a.speed = v;
  return a;
}
sim::ScriptAction Wait(double d) {
  sim::ScriptAction a;
  a.type = sim::ScriptAction::Type::kWait;
  a.duration = d;
  return a;
}
sim::ScriptAction Point(const Eigen::Vector3d& t, double d) {
  sim::ScriptAction a;
  a.type = sim::ScriptAction::Type::kPoint;
  a.target = t;
  a.duration = d;
  return a;
}
sim::ScriptAction Hold(const std::string& door, double d, const Eigen::Vector3d& point,
                       double point_d) {
  sim::ScriptAction a;
  a.type = sim::ScriptAction::Type::kHoldDoor;
  a.door = door;
  a.duration = d;
  a.point = point;
  a.point_duration = point_d;
  return a;
}

enum class Kind { kLabeling, kDoor };

// Scenario constants (office.json).
const Eigen::Vector3d kCan(14.30, 4.85, 0.81);     // can_1 on lab_table_1
const Eigen::Vector2d kStop(14.30, 3.75);          // where the user stops at the table
const Eigen::Vector2d kUserAtDoor(10.30, -0.30);   // where the user holds door_211
const Eigen::Vector3d kDoorPoint(8.3, -2.6, 0.0);  // pointed at through the door
constexpr double kHoldTime = 16.0;                 // s the user holds the door
constexpr double kWallY = -1.2;                    // door_211's wall (centre line)

sim::World MakeWorld(const sim::World& office, Kind kind) {
  sim::World w = office;
  // Only the user and the two people in the conference room (no corridor walker).
  std::vector<sim::Person> people;
  for (const auto& p : w.people)
    if (p.is_user || p.name == "Bob" || p.name == "Carol") people.push_back(p);
  w.people = people;
  for (auto& p : w.people) {
    if (!p.is_user) continue;
    p.loop = false;
    if (kind == Kind::kLabeling) {
      w.robot.start = {11.6, 0.0, 0.0};
      p.start = {12.8, 0.0, 0.0};
      p.script = {
          Wait(2.0),        Walk(13.45, 0.0), Walk(13.45, 2.6), Walk(kStop.x(), kStop.y(), 0.7),
          Wait(6.0),        Point(kCan, 4.0), Wait(3.0),        Walk(13.45, 2.6),
          Walk(13.45, 0.0), Walk(12.0, 0.0),  Wait(4.0)};
    } else {
      w.robot.start = {4.3, -0.3, 0.0};
      p.start = {5.5, -0.3, 0.0};
      // The user walks past the door, turns back, holds it and points in, then walks in and
      // joins the conversation in the room.
      p.script = {Wait(2.0),
                  Walk(kUserAtDoor.x(), kUserAtDoor.y(), 0.9),
                  Hold("door_211", kHoldTime, kDoorPoint, 3.0),
                  Walk(9.45, -0.5),
                  Walk(9.45, -2.0),
                  Walk(10.0, -3.3),
                  Wait(8.0)};
    }
  }
  for (auto& d : w.doors) {
    if (d.name != "door_211") continue;
    if (kind == Kind::kDoor) {
      // Hinged on the east jamb (the sign's side), opening into the room: the held leaf stands
      // along x = 9.9, clear of the line of sight from the user through the opening.
      d.hinge = {9.9, -1.2};
      d.closed_angle = M_PI;
      d.open_angle = -M_PI / 2;
    }
    d.initial_angle = d.closed_angle;  // starts closed
  }
  return w;
}

// Floor hull of a table.
std::vector<Eigen::Vector2d> TableHull(const sim::Table& t) {
  const Eigen::Vector2d ax(std::cos(t.yaw), std::sin(t.yaw)), ay(-ax.y(), ax.x());
  const double a = 0.5 * t.size.x(), b = 0.5 * t.size.y();
  return {t.center - a * ax - b * ay, t.center + a * ax - b * ay, t.center + a * ax + b * ay,
          t.center - a * ax + b * ay};
}

// The semantic map as if mapped beforehand -- table-top planes (unlabeled), door signs and the
// wall line each sign hangs on -- as the mapper's landmarks; the follow task's semantic context
// is made from them as the server makes it (server::SemanticContextFromMap).
void BuildSemanticMap(const sim::World& w, std::vector<slam::Landmark>* landmarks,
                      tasks::SemanticContext* semantic) {
  int id = 1;
  for (const auto& t : w.tables) {
    slam::Landmark l;
    l.id = id++;
    l.kind = slam::LandmarkKind::kPlane;
    l.plane = {0, 0, 1, -t.height};
    for (const auto& c : TableHull(t)) l.hull.push_back({c.x(), c.y(), t.height});
    landmarks->push_back(l);
  }
  id = 100;
  for (const auto& d : w.doors) {
    if (!d.sign) continue;
    const Eigen::Vector2d n(std::cos(d.sign->facing), std::sin(d.sign->facing));
    const Eigen::Vector2d along(n.y(), -n.x());  // the facing side lies to the left of from -> to
    slam::Landmark wall;
    wall.id = id++;
    wall.kind = slam::LandmarkKind::kLine;
    wall.line_from = d.sign->position - 1.0 * along;
    wall.line_to = d.sign->position + 1.0 * along;
    landmarks->push_back(wall);
    slam::Landmark sign;
    sign.id = id++;
    sign.kind = slam::LandmarkKind::kDoorSign;
    sign.point = {d.sign->position.x(), d.sign->position.y(), d.sign->height};
    sign.text = d.sign->room + " " + d.sign->name;
    landmarks->push_back(sign);
  }
  *semantic = server::SemanticContextFromMap(*landmarks);
}

// Is map point `p` in the camera's image and unoccluded? `own_kind`: the surface expected there
// (the user's arm, the table top); `owner` the person index for body parts (-1: any owner).
bool Visible(const sim::Simulator& sim, const Eigen::Vector3d& p, sim::SurfaceKind own_kind,
             int owner) {
  const Eigen::Isometry3d cam = [&] {
    const Pose2 r = sim.true_pose();
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::AngleAxisd(r.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t.translation() = Eigen::Vector3d(r.x, r.y, 0.0);
    return t * sim.CameraInBase();
  }();
  const Eigen::Vector3d q = cam.inverse() * p;
  const CameraIntrinsics k = sim.Intrinsics();
  if (q.z() <= 0.1) return false;
  const double u = k.fx * q.x() / q.z() + k.cx, v = k.fy * q.y() / q.z() + k.cy;
  if (u < 0 || v < 0 || u > k.width - 1 || v > k.height - 1) return false;
  const Eigen::Vector3d o = cam.translation();
  const double dist = (p - o).norm();
  const sim::Hit hit =
      sim.scene().Cast(o, p - o, 0.0, 1.0 + 0.02 / dist, sim::kSeenByCamera, false);
  if (!hit.hit()) return true;
  if (hit.kind == own_kind && (owner < 0 || hit.owner == owner)) return true;
  return hit.t * dist >= dist - 0.03;  // the point's own surface
}

struct Sample {
  double t;
  Pose2 robot, user;
  std::string phase;
};

struct Run {
  Kind kind = Kind::kLabeling;
  bool aware = false;
  double t_stop = -1;                // labeling: user stopped at the table; door: started holding
  double t_both = -1;                // labeling: first time arm + table in view (after the stop)
  double t_label = -1;               // labeling: label landed
  std::string label_state = "none";  // final labeling session state
  int label_landmark = -1;
  Pose2 pose_at_label, pose_final;
  double t_pass = -1;          // door: robot passed the door
  double t_user_passed = -1;   // door: the user passed
  double doorway_stand_s = 0;  // door: s standing in the doorway after the user passed
  double door_closed_at = -1;  // door: first time closed after the user passed
  std::string task_state, task_reason;
  double task_end = -1;
  int collisions = 0;
  double min_person_distance = 1e9;
  nlohmann::json phases = nlohmann::json::array();
  nlohmann::json approach_samples = nlohmann::json::array();
  std::optional<Pose2> approach_goal;
  std::vector<Sample> trace;
  double sim_time = 0;
};

// The skeleton frame of this step, if any: the armed detector's gestures go to the follow
// task's context (odometry frame = map frame here), and `labeling` (labeling scenario) ticks.
void ObserveSkeletons(sim::Simulator& sim, double now, const Odometry& odom,
                      labeling::LabelingManager* labeling,
                      const std::vector<slam::Landmark>& planes,
                      gesture::PointingDetector& detector, tasks::SemanticContext* semantic) {
  if (auto frame = sim.TakeSkeletons()) {
    auto g = detector.Feed(*frame);
    if (g && *g) {
      Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
      base.linear() =
          Eigen::AngleAxisd(odom.pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      base.translation() = Eigen::Vector3d(odom.pose.x, odom.pose.y, 0.0);
      const gesture::PointingGesture m = (*g)->Transformed(base);
      semantic->pointing.push_back({m.stamp, m.head_hand.origin, m.head_hand.direction});
    }
    if (labeling) labeling->Tick(now, &*frame, odom.pose, planes);
  } else if (labeling) {
    labeling->Tick(now, nullptr, odom.pose, planes);
  }
  while (!semantic->pointing.empty() && semantic->pointing.front().stamp < now - 10.0)
    semantic->pointing.erase(semantic->pointing.begin());
}

// The labeling session's state; when it is first labeled, the time, landmark and robot pose.
void RecordLabeling(const labeling::LabelingManager& labeling, std::uint64_t session, double now,
                    const Pose2& robot, Run* r) {
  const auto rec = labeling.Get(session);
  if (!rec) return;
  r->label_state = labeling::LabelingStateName(rec->state);
  if (rec->state == labeling::LabelingState::kLabeled && r->t_label < 0) {
    r->t_label = now;
    r->label_landmark = rec->landmark_id.value_or(-1);
    r->pose_at_label = robot;
  }
}

// The follow task's phase changes and end, and its first scored approach poses.
void RecordTask(tasks::TaskManager& manager, double now, Run* r) {
  for (const auto& e : manager.TakeEvents()) {
    if (e.notice && e.notice->kind == "phase") {
      r->phases.push_back({{"t", now},
                           {"behavior", e.notice->fields.at("behavior")},
                           {"from", e.notice->fields.at("from")},
                           {"to", e.notice->fields.at("to")},
                           {"reason", e.notice->fields.at("reason")}});
    } else if (tasks::IsTerminal(e.state)) {
      r->task_state = tasks::TaskStateName(e.state);
      r->task_reason = e.reason;
      r->task_end = now;
    }
  }
  if (const auto a = manager.Active()) {
    if (!a->feedback.scored_poses.empty() && r->approach_samples.empty()) {
      for (const auto& s : a->feedback.scored_poses)
        r->approach_samples.push_back({{"x", s.pose.x},
                                       {"y", s.pose.y},
                                       {"theta", s.pose.theta},
                                       {"score", s.score},
                                       {"valid", s.valid}});
      if (auto it = a->feedback.paths.find("approach_goal");
          it != a->feedback.paths.end() && !it->second.empty())
        r->approach_goal = it->second.front();
    }
  }
}

// The user's pointing arm (elbow and hand) and the table top both in the camera's view.
bool ArmAndTableVisible(const sim::Simulator& sim, const sim::PersonTruth& user, int user_index,
                        const sim::Table& table) {
  const bool arm = Visible(sim, user.joints[static_cast<int>(Joint::kRightElbow)],
                           sim::SurfaceKind::kPersonArm, user_index) &&
                   Visible(sim, user.joints[static_cast<int>(Joint::kRightHand)],
                           sim::SurfaceKind::kPersonArm, user_index);
  bool top = false;
  for (const auto& c : TableHull(table)) {
    const Eigen::Vector2d in = c + 0.6 * (table.center - c);  // inset towards the centre
    top = top || Visible(sim, {in.x(), in.y(), table.height}, sim::SurfaceKind::kTableTop, -1);
  }
  top = top || Visible(sim, {table.center.x(), table.center.y(), table.height},
                       sim::SurfaceKind::kTableTop, -1);
  return arm && top;
}

// Door scenario, robot at true pose `p`: when the robot and the user passed the door, the time
// standing in the doorway after the user passed, and when the door closed.
void ScoreDoor(const sim::Simulator& sim, const Pose2& p, const sim::PersonTruth& user, double now,
               double dt, Run* r) {
  const double behind = kWallY - p.y;  // > 0: robot in the room
  if (r->t_pass < 0 && behind >= 0.4) r->t_pass = now;
  if (r->t_user_passed < 0 && kWallY - user.pose.y >= 0.3) r->t_user_passed = now;
  if (r->t_user_passed < 0) return;
  // The doorway: the 0.9 m opening from 0.6 m before to 0.6 m beyond the wall.
  const bool in_doorway =
      p.x > 9.0 - 0.3 && p.x < 9.9 + 0.3 && p.y > kWallY - 0.6 - 0.3 && p.y < kWallY + 0.6 + 0.3;
  if (in_doorway && std::abs(sim.true_velocity().linear) < 0.05) r->doorway_stand_s += dt;
  if (r->door_closed_at < 0)
    for (const auto& d : sim.doors())
      if (d.name == "door_211" && d.closed) r->door_closed_at = now;
}

// Option overrides from the command line: NAME=VALUE (for parameter studies).
Status ApplyOverrides(const std::vector<std::string>& args, follow::ContextOptions* o) {
  auto parsed = ParseNumericOverrides(args);
  if (!parsed) return std::unexpected(parsed.error());
  for (const auto& [k, v] : *parsed) {
    if (k == "labeling.p_space_margin")
      o->labeling.p_space_margin = v;
    else if (k == "labeling.max_group_angle")
      o->labeling.max_group_angle = v;
    else if (k == "labeling.threshold")
      o->labeling.threshold = v;
    else if (k == "door.threshold")
      o->door.threshold = v;
    else if (k == "door.passage_clearance")
      o->door.passage_clearance = v;
    else if (k == "door.max_along")
      o->door.max_along = v;
    else
      return MakeError(ErrorCode::kInvalidArgument, "unknown option " + k);
  }
  return o->Validate();
}

// The user's app: a labeling request one second after stopping at the table; a label the
// session commits is marked on the semantic context (the eval's "storage" always succeeds).
Status TickUserApp(Kind kind, double now, const Pose2& robot, labeling::LabelingManager& labeling,
                   std::optional<std::uint64_t>* session, tasks::SemanticContext* semantic,
                   Run* r) {
  if (kind == Kind::kLabeling && r->t_stop >= 0 && !*session && now >= r->t_stop + 1.0) {
    auto s = labeling.Start("lab table", "plane", now);
    if (!s) return std::unexpected(s.error());
    *session = s->id;
  }
  if (auto pending = labeling.PendingCommit()) {
    labeling.Committed(pending->id, now);
    if (pending->landmark_id)
      for (auto& l : semantic->landmarks)
        if (l.id == *pending->landmark_id) l.labeled = true;
  }
  if (*session) RecordLabeling(labeling, **session, now, robot, r);
  return {};
}

// What a scenario's scoring needs to know of it.
struct ScoringScene {
  Kind kind;
  int user_index;
  int stop_action;          // the user's script index of the stop (labeling: wait, door: hold)
  const sim::Table* table;  // the labeled table (labeling)
  double dt;                // s, simulator step
};

// Scoring from ground truth, each tick: the closest person, the user's stop, the trace every
// 4th step, when arm and table were both in view, and the door passage.
void ScoreFromTruth(const sim::Simulator& sim, const tasks::TaskManager& manager,
                    const std::vector<sim::PersonTruth>& truth, const ScoringScene& scene,
                    double now, Run* r) {
  const sim::PersonTruth& user = truth[scene.user_index];
  const Pose2 p = sim.true_pose();
  if (std::getenv("SEMNAV_DEBUG_CONTEXT") && sim.step_count() % 20 == 0) {
    const auto a = manager.Active();
    std::printf("t=%.2f robot %.2f,%.2f,%.2f user %.2f,%.2f cmd %.2f,%.2f %s\n", now, p.x, p.y,
                p.theta, user.pose.x, user.pose.y, sim.true_velocity().linear,
                sim.true_velocity().angular, a ? a->feedback.text.c_str() : "-");
  }
  for (const auto& q : truth)
    r->min_person_distance =
        std::min(r->min_person_distance, std::hypot(q.pose.x - p.x, q.pose.y - p.y));
  if (r->t_stop < 0 && user.action_index == scene.stop_action) r->t_stop = now;
  if (sim.step_count() % 4 == 0) {
    std::string phase = "-";
    if (const auto a = manager.Active())
      if (auto it = a->feedback.strings.find("phase"); it != a->feedback.strings.end())
        phase = it->second;
    r->trace.push_back({now, p, user.pose, phase});
    if (scene.kind == Kind::kLabeling && r->t_stop >= 0 && r->t_both < 0 && user.pointing &&
        ArmAndTableVisible(sim, user, scene.user_index, *scene.table))
      r->t_both = now;
  }
  if (scene.kind == Kind::kDoor) ScoreDoor(sim, p, user, now, scene.dt, r);
}

// The task's state at the end of the run, and the robot's final pose, contacts and sim time.
void RecordEnd(const tasks::TaskManager& manager, const sim::Simulator& sim, Run* r) {
  if (const auto a = manager.Active()) {
    r->task_state = tasks::TaskStateName(a->state);
    if (auto it = a->feedback.strings.find("phase"); it != a->feedback.strings.end())
      r->task_reason = "still running, phase " + it->second;
  }
  r->pose_final = sim.true_pose();
  r->collisions = sim.contact_count();
  r->sim_time = sim.time();
}

Result<Run> RunScenario(const sim::World& office, Kind kind, bool aware, std::uint64_t seed,
                        std::shared_ptr<const gesture::PointingEstimator> estimator,
                        const follow::ContextOptions& context) {
  const sim::World world = MakeWorld(office, kind);
  sim::SimulatorOptions so;
  so.seed = seed * 10 + (kind == Kind::kDoor ? 1 : 0);
  so.enable_camera = false;  // the skeleton tracker runs without rendering RGB-D
  so.enable_skeletons = true;
  so.odometry = {0, 0, 0, 0};
  auto simr = sim::Simulator::Create(world, so);
  if (!simr) return std::unexpected(simr.error());
  sim::Simulator& sim = **simr;
  const OccupancyGrid grid = sim.StaticOccupancy();
  int user_index = 0;
  for (size_t i = 0; i < world.people.size(); ++i)
    if (world.people[i].is_user) user_index = static_cast<int>(i);
  const sim::Person& user_spec = world.people[user_index];

  std::vector<slam::Landmark> landmarks;
  tasks::SemanticContext semantic;
  BuildSemanticMap(world, &landmarks, &semantic);
  std::vector<slam::Landmark> planes;  // what the labeling session labels
  for (const auto& l : landmarks)
    if (l.kind == slam::LandmarkKind::kPlane) planes.push_back(l);
  const sim::Table* table = nullptr;
  for (const auto& t : world.tables)
    if (t.name == "lab_table_1") table = &t;

  auto inputs = server::SimTaskInputs::Load(kDetectorParams);
  if (!inputs) return std::unexpected(inputs.error());
  auto detector = gesture::PointingDetector::Create();
  if (!detector) return std::unexpected(detector.error());
  detector->Arm();  // the follow task's gesture cue (door passing)
  auto labeling = labeling::LabelingManager::Create(estimator);
  if (!labeling) return std::unexpected(labeling.error());

  tasks::TaskManager manager;
  CommandGate gate;
  follow::FollowTaskOptions fo;
  fo.context_aware = aware;
  fo.context = context;
  std::optional<std::uint64_t> task_id;
  std::optional<std::uint64_t> session;

  Run r;
  r.kind = kind;
  r.aware = aware;
  // Script indices: labeling: 4 = wait at the table (stopped), 5 = point; door: 2 = hold.
  const int stop_action = kind == Kind::kLabeling ? 4 : 2;
  const double max_time = kind == Kind::kLabeling ? 45.0 : 50.0;
  const int n_actions = static_cast<int>(user_spec.script.size());
  double done_at = -1;
  while (sim.time() < max_time) {
    sim.Step();
    const double now = sim.time();
    const tasks::TickContext& ctx = inputs->Update(sim, &grid, &semantic);
    const Odometry& odom = inputs->odometry();
    const std::vector<people::Track>& tracks = inputs->tracks();
    const std::vector<sim::PersonTruth> truth = sim.people();
    const sim::PersonTruth& user = truth[user_index];

    ObserveSkeletons(sim, now, odom, kind == Kind::kLabeling ? &*labeling : nullptr, planes,
                     *detector, &semantic);

    if (auto s = TickUserApp(kind, now, sim.true_pose(), *labeling, &session, &semantic, &r); !s)
      return std::unexpected(s.error());

    if (!task_id && now >= 1.0 && !tracks.empty())
      task_id = manager.Submit(std::make_unique<follow::FollowTask>(fo), now);
    sim.SetCommand(gate.Filter(manager.Tick(ctx), now));
    RecordTask(manager, now, &r);

    const ScoringScene scene{kind, user_index, stop_action, table, so.dt};
    ScoreFromTruth(sim, manager, truth, scene, now, &r);
    if (user.action_index >= n_actions && done_at < 0) done_at = now;
    if (done_at >= 0 && now > done_at + 3.0) break;
  }
  RecordEnd(manager, sim, &r);
  return r;
}

Status PlotRun(const Run& r, const OccupancyGrid& full, const std::string& path) {
  // Crop the office grid to the scenario's area.
  const Eigen::Vector2d lo =
      r.kind == Kind::kLabeling ? Eigen::Vector2d(10.5, -1.5) : Eigen::Vector2d(3.5, -7.4);
  const Eigen::Vector2d hi =
      r.kind == Kind::kLabeling ? Eigen::Vector2d(19.8, 7.4) : Eigen::Vector2d(14.2, 1.5);
  OccupancyGrid g;
  g.resolution = full.resolution;
  g.origin = lo;
  g.width = static_cast<int>((hi.x() - lo.x()) / g.resolution);
  g.height = static_cast<int>((hi.y() - lo.y()) / g.resolution);
  g.cells.assign(static_cast<size_t>(g.width) * g.height, OccupancyGrid::kFree);
  for (int row = 0; row < g.height; ++row)
    for (int col = 0; col < g.width; ++col) {
      const Eigen::Vector2i c = full.CellOf(g.CellCenter(col, row));
      if (full.InBounds(c.x(), c.y()))
        g.cells[static_cast<size_t>(row) * g.width + col] = full.At(c.x(), c.y());
    }
  std::vector<PlotSeries> series;
  PlotSeries robot{"robot", {}, 200, 60, 20}, user{"user", {}, 30, 140, 30};
  PlotSeries approach{"robot (context phase)", {}, 20, 20, 220};
  for (const auto& s : r.trace) {
    robot.poses.push_back(s.robot);
    user.poses.push_back(s.user);
  }
  series.push_back(user);
  series.push_back(robot);
  std::vector<PlotPolygon> polys;
  // The sampled approach poses: green valid (brighter = higher score), grey invalid.
  for (const auto& s : r.approach_samples) {
    const double x = s["x"], y = s["y"];
    PlotPolygon m;
    for (int k = 0; k < 8; ++k)
      m.points.push_back({x + 0.06 * std::cos(k * M_PI / 4), y + 0.06 * std::sin(k * M_PI / 4)});
    if (s["valid"].get<bool>()) {
      const double sc = std::clamp(s["score"].get<double>() / 2.0, 0.0, 1.0);
      m.g = static_cast<unsigned char>(100 + 155 * sc);
    } else {
      m.b = m.g = m.r = 170;
    }
    polys.push_back(m);
  }
  if (r.approach_goal) {
    PlotPolygon goal;
    const Pose2& q = *r.approach_goal;
    goal.points = {{q.x + 0.25 * std::cos(q.theta), q.y + 0.25 * std::sin(q.theta)},
                   {q.x + 0.12 * std::cos(q.theta + 2.4), q.y + 0.12 * std::sin(q.theta + 2.4)},
                   {q.x + 0.12 * std::cos(q.theta - 2.4), q.y + 0.12 * std::sin(q.theta - 2.4)}};
    goal.r = 220;
    polys.push_back(goal);
  }
  char title[200];
  std::snprintf(title, sizeof title, "context %s, behaviour %s",
                r.kind == Kind::kLabeling ? "labeling stop (Fig. 15)" : "door passing (Fig. 16)",
                r.aware ? "on" : "off");
  return PlotPathsOnGrid(g, series, title, path, polys);
}

nlohmann::json PoseJson(const Pose2& p) { return {{"x", p.x}, {"y", p.y}, {"theta", p.theta}}; }

// One run's JSON record.
nlohmann::json RunJson(const Run& run, Kind kind, bool aware, const std::string& png) {
  const Run* r = &run;
  nlohmann::json j = {{"scenario", kind == Kind::kLabeling ? "labeling" : "door"},
                      {"context_aware", aware},
                      {"task_state", r->task_state},
                      {"task_reason", r->task_reason},
                      {"task_end_s", r->task_end},
                      {"collisions", r->collisions},
                      {"min_person_distance_m", r->min_person_distance},
                      {"final_pose", PoseJson(r->pose_final)},
                      {"phases", r->phases},
                      {"approach_samples", r->approach_samples},
                      {"sim_time_s", r->sim_time},
                      {"plot", png}};
  if (r->approach_goal) j["approach_goal"] = PoseJson(*r->approach_goal);
  if (kind == Kind::kLabeling) {
    j["user_stop_s"] = r->t_stop;
    j["camera_saw_arm_and_table"] = r->t_both >= 0;
    j["arm_and_table_in_view_after_stop_s"] = r->t_both >= 0 ? r->t_both - r->t_stop : -1.0;
    j["label_state"] = r->label_state;
    j["label_landed"] = r->t_label >= 0;
    j["label_after_stop_s"] = r->t_label >= 0 ? r->t_label - r->t_stop : -1.0;
    j["label_landmark"] = r->label_landmark;
    if (r->t_label >= 0) j["pose_at_label"] = PoseJson(r->pose_at_label);
  } else {
    j["user_holds_door_s"] = r->t_stop;
    j["robot_passed"] = r->t_pass >= 0;
    j["robot_passed_after_hold_s"] = r->t_pass >= 0 ? r->t_pass - r->t_stop : -1.0;
    j["user_passed_after_hold_s"] = r->t_user_passed >= 0 ? r->t_user_passed - r->t_stop : -1.0;
    j["doorway_standing_after_user_passed_s"] = r->doorway_stand_s;
    j["door_closed_after_user_passed_s"] =
        r->door_closed_at >= 0 ? r->door_closed_at - r->t_user_passed : -1.0;
    j["deadlock"] = r->t_pass < 0;
  }
  return j;
}

std::string FmtFixed(double v, int prec = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return std::string(buf);
}

// The four runs in order: labeling on/off, door on/off.
struct ContextRuns {
  const Run& lab_on;
  const Run& lab_off;
  const Run& door_on;
  const Run& door_off;
  double both_on, pass_on;  // arm+table in view / robot passed, after the user's stop (-1: never)
};

ContextRuns Summarize(const std::vector<Run>& all) {
  const Run& lab_on = all[0];
  const Run& door_on = all[2];
  return {lab_on, all[1], door_on, all[3], lab_on.t_both >= 0 ? lab_on.t_both - lab_on.t_stop : -1,
          door_on.t_pass >= 0 ? door_on.t_pass - door_on.t_stop : -1};
}

void AddContextChecks(const ContextRuns& c, ExperimentResult& res) {
  const auto fmt = [](double v) { return FmtFixed(v); };
  const Run& lab_on = c.lab_on;
  const Run& door_on = c.door_on;
  res.checks.push_back({"labeling_on_sees_arm_and_table_within_10s",
                        c.both_on >= 0 && c.both_on <= 10.0, "after " + fmt(c.both_on) + " s"});
  res.checks.push_back({"labeling_on_label_lands",
                        lab_on.t_label >= 0 && lab_on.label_landmark == 1,
                        "state " + lab_on.label_state + ", landmark " +
                            std::to_string(lab_on.label_landmark) + " (lab_table_1 = 1)"});
  res.checks.push_back({"door_on_passes_within_20s", c.pass_on >= 0 && c.pass_on <= 20.0,
                        "after " + fmt(c.pass_on) + " s of holding"});
  res.checks.push_back({"door_on_never_stands_in_doorway_after_user_passed",
                        door_on.t_user_passed >= 0 && door_on.doorway_stand_s == 0.0,
                        fmt(door_on.doorway_stand_s) + " s"});
  res.checks.push_back(
      {"zero_collisions_with_behaviour", lab_on.collisions == 0 && door_on.collisions == 0,
       std::to_string(lab_on.collisions) + " / " + std::to_string(door_on.collisions)});
}

std::vector<std::pair<std::string, std::string>> ContextTable(const ContextRuns& c, double wall) {
  const auto& fmt = FmtFixed;
  const Run& lab_on = c.lab_on;
  const Run& lab_off = c.lab_off;
  const Run& door_on = c.door_on;
  const Run& door_off = c.door_off;
  return {{"labeling on: arm+table in view after stop (s)", fmt(c.both_on, 2)},
          {"labeling on: label landed after stop (s)",
           lab_on.t_label >= 0 ? fmt(lab_on.t_label - lab_on.t_stop, 2)
                               : "no (" + lab_on.label_state + ")"},
          {"labeling on: pose at label", fmt(lab_on.pose_at_label.x, 2) + ", " +
                                             fmt(lab_on.pose_at_label.y, 2) + ", " +
                                             fmt(lab_on.pose_at_label.theta, 2)},
          {"labeling off: camera saw arm+table", lab_off.t_both >= 0 ? "yes" : "no"},
          {"labeling off: label", lab_off.label_state},
          {"door on: robot passed after hold start (s)", fmt(c.pass_on, 2)},
          {"door on: doorway standing after user passed (s)", fmt(door_on.doorway_stand_s, 2)},
          {"door off: robot passed", door_off.t_pass >= 0 ? "yes" : "no (deadlock)"},
          {"door off: task", door_off.task_state + " " + door_off.task_reason},
          {"wall time (s)", fmt(wall, 1)}};
}

}  // namespace

Result<ExperimentResult> RunContext(const EvalContext& ctx) {
  auto office = sim::ParseWorld(sim::DefaultWorldJson());
  if (!office) return std::unexpected(office.error());
  auto table = gesture::LoadPointingStats(kPointingStats);
  if (!table) return std::unexpected(table.error());
  auto est = gesture::PointingEstimator::Create(std::move(*table));
  if (!est) return std::unexpected(est.error());
  auto estimator = std::make_shared<const gesture::PointingEstimator>(std::move(*est));
  follow::ContextOptions context;
  if (auto st = ApplyOverrides(ctx.args, &context); !st) return std::unexpected(st.error());

  const auto wall0 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(ctx.out_dir);
  const OccupancyGrid office_grid = [&] {
    auto s = sim::Simulator::Create(*office, sim::SimulatorOptions::Noiseless());
    return (*s)->StaticOccupancy();
  }();
  ExperimentResult res;
  nlohmann::json runs = nlohmann::json::array();
  std::vector<Run> all;
  for (Kind kind : {Kind::kLabeling, Kind::kDoor})
    for (bool aware : {true, false}) {
      auto r = RunScenario(*office, kind, aware, ctx.seed, estimator, context);
      if (!r) return std::unexpected(r.error());
      const std::string name =
          std::string(kind == Kind::kLabeling ? "labeling" : "door") + "_" + (aware ? "on" : "off");
      const std::string png =
          (std::filesystem::path(ctx.out_dir) / ("context_" + name + ".png")).string();
      if (auto s = PlotRun(*r, office_grid, png); !s) return std::unexpected(s.error());
      res.plots.push_back(png);
      nlohmann::json j = RunJson(*r, kind, aware, png);
      std::printf("  %s: %s\n", name.c_str(), j.dump().substr(0, 400).c_str());
      std::fflush(stdout);
      runs.push_back(j);
      all.push_back(std::move(*r));
    }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const ContextRuns c = Summarize(all);
  AddContextChecks(c, res);

  res.json = {{"experiment", "context"},
              {"seed", ctx.seed},
              {"quick", ctx.quick},
              {"world", "office (embedded), Dana removed"},
              {"localization", "exact (odometry noise off)"},
              {"overrides", ctx.args},
              {"runs", runs},
              {"wall_time_s", wall}};
  res.table = ContextTable(c, wall);
  return res;
}

}  // namespace semnav::eval
