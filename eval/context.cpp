// semnav-eval context (paper §6.2, Tables 3 and 4, Figs. 15 and 16): context-aware following in
// the simulated office, each scenario run with the behaviours on and off on the same seeds (same
// user, same noise), and the two compared on named measures:
//  * labeling: the user walks into the Robotics Lab, straight at the unlabeled lab_table_1 (the
//    follower ends up right behind them, the paper's Fig. 14a; `diagonal=1`: from the side),
//    stops, asks to label it (app) and, once the robot has completed its move, points at a can
//    on it. Measured (ground truth): when the user could point; how long during the gesture the
//    robot's camera has the user's pointing arm (elbow and hand) and the table top in its field
//    of view, unoccluded, and when that first happens; whether and when the label lands on
//    lab_table_1 (LabelingManager with the robot's skeleton frames).
//  * door: the user walks to the spring door of the Conference Room, holds it open and points
//    through it, waits, then walks in; the door closes behind them. Measured: when the robot
//    passes the door (centre 0.4 m beyond the wall), how long it stands in the doorway after the
//    user passed, and whether the pass succeeds (the robot through the door and the follow task
//    still running: without the behaviour the door closes between robot and user, the track is
//    lost).
// The robot is the server's: laser leg/torso detectors -> tracker, skeleton frames -> pointing
// detector -> the follow task's semantic context, the camera mast aimed at the user while a
// labeling session waits (labeling::CameraAim, as the robot loop does; `camera_aim=0`: fixed). The
// simulated users point with the server's Table 2 population (per_user_pointing); the robot's pose
// is wheel odometry with the simulator's default noise, from the known start pose. The semantic map
// (table hulls, door signs) is the world's, as if mapped beforehand (mapping is evaluated by
// `slam`).
// --quick: kQuickSeeds seeds, else kFullSeeds; the checks compare per-seed counts and means.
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
#include "semnav/core/labeling/camera_aim.h"
#include "semnav/core/labeling/labeling_session.h"
#include "semnav/core/tasks/task.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"
#include "sim_task_inputs.h"

namespace semnav::eval {
namespace {

const std::string kDetectorParams = server::SimTaskInputs::kDetectorParams;
const std::string kPointingStats = SEMNAV_CONFIG_DIR "/pointing_stats.txt";
// Seeds per scenario and behaviour: ctx.seed, ctx.seed + 1, ... One seed is one user (the
// pointing style drawn from the population) and one noise stream, the same for on and off.
constexpr int kQuickSeeds = 2;
constexpr int kFullSeeds = 10;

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
// Labeling: the user asks to label 1 s after stopping at the table (the app), and points for
// kPointTime once the robot has completed its move, as the paper's user does ("when the robot
// completes its move to the goal position, the user labels the landmark"): when it has stood
// still for kStillFor, at least kLookTime after the stop, or at kPatience after the stop.
constexpr double kAskDelay = 1.0;    // s
constexpr double kLookTime = 1.5;    // s
constexpr double kStillFor = 1.0;    // s, |v| < 0.02 m/s and |w| < 0.05 rad/s (ground truth)
constexpr double kPatience = 10.0;   // s
constexpr double kPointTime = 4.0;   // s
constexpr double kLeaveDelay = 2.0;  // s after the gesture the user leaves the way they came
// The user's way from the lab's door (13.45, 0) to the table. Head-on (the default): the last
// stretch runs straight at the table, so the follower stops right behind the user, as in the
// paper's Fig. 14a. Diagonal (`diagonal=1`): the last stretch comes in at 50 degrees and the
// follower stops behind the user's left shoulder.
const std::vector<Eigen::Vector2d> kHeadOnWay = {{13.45, 0.0}, {13.45, 2.3}, {14.30, 2.3}};
const std::vector<Eigen::Vector2d> kDiagonalWay = {{13.45, 0.0}, {13.45, 2.6}};
constexpr double kWallY = -1.2;  // door_211's wall (centre line)

sim::World MakeWorld(const sim::World& office, Kind kind, bool diagonal) {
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
      // The user walks to the table and waits there (the script's last action), points when
      // the robot is ready and leaves (UserActs).
      p.script = {Wait(2.0)};
      for (const Eigen::Vector2d& q : diagonal ? kDiagonalWay : kHeadOnWay)
        p.script.push_back(Walk(q.x(), q.y()));
      p.script.push_back(Walk(kStop.x(), kStop.y(), 0.7));
      p.script.push_back(Wait(kPatience + kPointTime + 60.0));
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
                  Wait(5.0)};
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
  std::uint64_t seed = 0;
  double t_stop = -1;                  // labeling: user stopped at the table; door: started holding
  double t_both = -1;                  // labeling: first time arm + table in view while pointing
  double pointing_s = 0;               // labeling: s the user pointed (after the stop)
  double both_in_view_s = 0;           // labeling: s of those with arm + table in view
  double t_point = -1;                 // labeling: the user started pointing
  double still_s = 0;                  // labeling: s the robot has stood still
  std::vector<Eigen::Vector2d> leave;  // labeling: the user's way back from the table
  int leave_leg = 0;                   // labeling: legs of `leave` begun
  double t_left = -1;                  // labeling: the user has left the table (end of `leave`)
  double t_label = -1;                 // labeling: label landed
  std::string label_state = "none";    // final labeling session state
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
// task's context (the odometry frame is the robot's map frame here), and `labeling` (labeling
// scenario) ticks.
void ObserveSkeletons(sim::Simulator& sim, double now, const Odometry& odom,
                      labeling::LabelingManager* labeling,
                      const std::vector<slam::Landmark>& planes,
                      gesture::PointingDetector& detector, tasks::SemanticContext* semantic) {
  if (auto frame = sim.TakeSkeletons()) {
    Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
    base.linear() = Eigen::AngleAxisd(odom.pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    base.translation() = Eigen::Vector3d(odom.pose.x, odom.pose.y, 0.0);
    // In the map frame, as the robot loop feeds its context detector: a gesture held still in
    // the room while the robot moves is one gesture.
    auto g = detector.Feed(gesture::InWorldFrame(*frame, base));
    if (g && *g)
      semantic->pointing.push_back(
          {(*g)->stamp, (*g)->head_hand.origin, (*g)->head_hand.direction});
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

// The experiment's own settings (NAME=VALUE overrides beside the behaviours' options).
struct ContextEvalOptions {
  int seeds = 0;           // runs per scenario and behaviour; 0: kQuickSeeds / kFullSeeds
  bool camera_aim = true;  // the mast aims at the user while a labeling session waits
  bool diagonal = false;   // labeling: the user's diagonal way to the table (kDiagonalWay)
};

// Option overrides from the command line: NAME=VALUE (for parameter studies).
Status ApplyOverrides(const std::vector<std::string>& args, follow::ContextOptions* o,
                      ContextEvalOptions* e) {
  auto parsed = ParseNumericOverrides(args);
  if (!parsed) return std::unexpected(parsed.error());
  for (const auto& [k, v] : *parsed) {
    if (k == "seeds") {
      if (!(v >= 1 && v <= 100 && v == std::floor(v)))
        return MakeError(ErrorCode::kInvalidArgument, "seeds must be an integer in 1..100");
      e->seeds = static_cast<int>(v);
    } else if (k == "camera_aim") {
      if (v != 0 && v != 1) return MakeError(ErrorCode::kInvalidArgument, "camera_aim is 0 or 1");
      e->camera_aim = v != 0;
    } else if (k == "diagonal") {
      if (v != 0 && v != 1) return MakeError(ErrorCode::kInvalidArgument, "diagonal is 0 or 1");
      e->diagonal = v != 0;
    } else if (k == "labeling.p_space_margin")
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

// Labeling: the user points at the can once the robot has completed its move (see kStillFor),
// and kLeaveDelay after the gesture walks back the way they came (r->leave).
void UserActs(sim::Simulator& sim, const sim::PersonTruth& user, double now, double dt, Run* r) {
  if (r->t_stop < 0 || r->t_left >= 0) return;
  if (r->t_point < 0) {
    const Twist2 v = sim.true_velocity();
    r->still_s = std::abs(v.linear) < 0.02 && std::abs(v.angular) < 0.05 ? r->still_s + dt : 0.0;
    const bool ready = now >= r->t_stop + kLookTime && r->still_s >= kStillFor;
    if (!ready && now < r->t_stop + kPatience) return;
    sim.UserPoint(kCan, kPointTime);
    r->t_point = now;
    return;
  }
  if (now < r->t_point + kPointTime + kLeaveDelay) return;
  const int n = static_cast<int>(r->leave.size());
  if (r->leave_leg > 0 &&
      (Eigen::Vector2d(user.pose.x, user.pose.y) - r->leave[r->leave_leg - 1]).norm() > 0.05)
    return;  // still walking this leg
  if (r->leave_leg == n) {
    r->t_left = now;
    return;
  }
  sim.SetUserGoal(r->leave[r->leave_leg++]);
}

// The user's app: a labeling request kAskDelay after stopping at the table; a label the session
// commits is marked on the semantic context (the eval's "storage" always succeeds).
Status TickUserApp(Kind kind, double now, const Pose2& robot, labeling::LabelingManager& labeling,
                   std::optional<std::uint64_t>* session, tasks::SemanticContext* semantic,
                   Run* r) {
  if (kind == Kind::kLabeling && r->t_stop >= 0 && !*session && now >= r->t_stop + kAskDelay) {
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

// The camera mast as the robot loop aims it: at the followed user while a labeling session waits
// for the gesture, else straight ahead.
void AimCamera(const tasks::TaskManager& manager, const labeling::LabelingManager& labeling,
               std::optional<std::uint64_t> session, const Pose2& robot,
               const std::vector<people::Track>& tracks, double now, sim::Simulator& sim,
               labeling::CameraAim& aim) {
  labeling::CameraAimInput in;
  in.stamp = now;
  in.robot = robot;
  in.mast = {sim.options().camera.mast_x, sim.options().camera.mast_y};
  in.people = &tracks;
  if (session)
    if (const auto rec = labeling.Get(*session))
      in.aim = rec->state == labeling::LabelingState::kWaiting;
  if (const auto task = manager.Active(); task && task->type == "follow")
    in.preferred_track = task->feedback.target_person;
  sim.SetCameraPan(aim.Update(in));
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
// 4th step, how long and from when arm and table were both in view while the user pointed, and
// the door passage.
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
    if (scene.kind == Kind::kLabeling && r->t_stop >= 0 && user.pointing) {
      r->pointing_s += 4 * scene.dt;
      if (ArmAndTableVisible(sim, user, scene.user_index, *scene.table)) {
        r->both_in_view_s += 4 * scene.dt;
        if (r->t_both < 0) r->t_both = now;
      }
    }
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
                        const follow::ContextOptions& context,
                        const ContextEvalOptions& eval_options) {
  const sim::World world = MakeWorld(office, kind, eval_options.diagonal);
  sim::SimulatorOptions so;
  so.seed = seed * 10 + (kind == Kind::kDoor ? 1 : 0);
  so.enable_camera = false;  // the skeleton tracker runs without rendering RGB-D
  so.enable_skeletons = true;
  // The users the server simulates: each with a pointing style drawn from the Table 2 population
  // (the user of a seed is the same with the behaviour on and off). Odometry keeps its default
  // noise.
  so.per_user_pointing = true;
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
  labeling::CameraAimOptions aim_options;  // within the mast's range, as the robot loop does
  aim_options.pan_min = std::max(aim_options.pan_min, so.camera.pan_min);
  aim_options.pan_max = std::min(aim_options.pan_max, so.camera.pan_max);
  auto aim = labeling::CameraAim::Create(aim_options);
  if (!aim) return std::unexpected(aim.error());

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
  r.seed = seed;
  // Script indices: labeling: the last action = the wait at the table; door: 2 = the hold.
  const int n_actions = static_cast<int>(user_spec.script.size());
  const int stop_action = kind == Kind::kLabeling ? n_actions - 1 : 2;
  const std::vector<Eigen::Vector2d>& way = eval_options.diagonal ? kDiagonalWay : kHeadOnWay;
  r.leave.assign(way.rbegin(), way.rend() - 1);  // back to the lab's door, then out
  r.leave.push_back({13.45, 0.5});
  const double max_time = kind == Kind::kLabeling ? 45.0 : 50.0;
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
    if (eval_options.camera_aim)
      AimCamera(manager, *labeling, session, odom.pose, tracks, now, sim, *aim);

    const ScoringScene scene{kind, user_index, stop_action, table, so.dt};
    ScoreFromTruth(sim, manager, truth, scene, now, &r);
    if (kind == Kind::kLabeling) UserActs(sim, user, now, so.dt, &r);
    // Done: the door scenario's script has ended; the labeling user has left the table.
    const bool done = kind == Kind::kLabeling ? r.t_left >= 0 : user.action_index >= n_actions;
    if (done && done_at < 0) done_at = now;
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
                      {"seed", r->seed},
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
    j["user_pointed_after_stop_s"] = r->t_point >= 0 ? r->t_point - r->t_stop : -1.0;
    j["pointing_s"] = r->pointing_s;
    j["arm_and_table_in_view_while_pointing_s"] = r->both_in_view_s;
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

// One scenario's measures with one behaviour setting, over the seeds. A run that never reaches a
// time measure's event counts the whole run after the user's stop (labeling) or hold (door), so
// failing is never faster than succeeding.
struct Measures {
  int runs = 0, collisions = 0;
  // labeling
  int saw = 0;            // runs with arm + table in view during the gesture
  int labeled = 0;        // runs whose label landed on lab_table_1
  double view_s = 0;      // mean s arm + table in view while the user pointed
  double pointing_s = 0;  // mean s the user pointed
  double point_s = 0;     // mean s from the stop to the gesture (waiting for the robot)
  double label_s = 0;     // mean s from the stop to the label on lab_table_1
  // door
  int passed = 0;        // runs in which the robot passed the door
  int succeeded = 0;     // passed, and the follow task did not end (the user still followed)
  double pass_s = 0;     // mean s from the start of the hold to the robot's pass
  double doorway_s = 0;  // mean s standing in the doorway after the user passed
  double max_doorway_s = 0;
  double max_pass_s = 0;  // the slowest run's pass
};

bool LabeledTable(const Run& r) { return r.t_label >= 0 && r.label_landmark == 1; }

Measures Measure(const std::vector<Run>& runs) {
  Measures m;
  for (const Run& r : runs) {
    ++m.runs;
    m.collisions += r.collisions;
    const double after = r.sim_time - r.t_stop;  // the run after the stop / hold
    if (r.kind == Kind::kLabeling) {
      m.saw += r.t_both >= 0;
      m.labeled += LabeledTable(r);
      m.view_s += r.both_in_view_s;
      m.pointing_s += r.pointing_s;
      m.point_s += r.t_point >= 0 ? r.t_point - r.t_stop : after;
      m.label_s += LabeledTable(r) ? r.t_label - r.t_stop : after;
    } else {
      const double pass = r.t_pass >= 0 ? r.t_pass - r.t_stop : after;
      m.passed += r.t_pass >= 0;
      m.succeeded += r.t_pass >= 0 && r.task_end < 0;
      m.pass_s += pass;
      m.max_pass_s = std::max(m.max_pass_s, pass);
      m.doorway_s += r.doorway_stand_s;
      m.max_doorway_s = std::max(m.max_doorway_s, r.doorway_stand_s);
    }
  }
  const double n = std::max(m.runs, 1);
  for (double* v : {&m.view_s, &m.pointing_s, &m.point_s, &m.label_s, &m.pass_s, &m.doorway_s})
    *v /= n;
  return m;
}

nlohmann::json MeasuresJson(const Measures& m, Kind kind) {
  nlohmann::json j = {{"runs", m.runs}, {"collisions", m.collisions}};
  if (kind == Kind::kLabeling) {
    j["runs_arm_and_table_in_view"] = m.saw;
    j["runs_labeled_lab_table_1"] = m.labeled;
    j["mean_arm_and_table_in_view_while_pointing_s"] = m.view_s;
    j["mean_pointing_s"] = m.pointing_s;
    j["mean_gesture_after_stop_s"] = m.point_s;
    j["mean_time_to_label_s"] = m.label_s;
  } else {
    j["runs_passed"] = m.passed;
    j["runs_succeeded"] = m.succeeded;
    j["mean_time_to_pass_s"] = m.pass_s;
    j["max_time_to_pass_s"] = m.max_pass_s;
    j["mean_doorway_standing_after_user_passed_s"] = m.doorway_s;
    j["max_doorway_standing_after_user_passed_s"] = m.max_doorway_s;
  }
  return j;
}

// Behaviour on against off, per scenario.
struct ContextMeasures {
  Measures lab_on, lab_off, door_on, door_off;
};

std::string Count(int k, int n) { return std::to_string(k) + " / " + std::to_string(n); }

void AddContextChecks(const ContextMeasures& c, ExperimentResult& res) {
  const auto fmt = [](double v) { return FmtFixed(v); };
  const auto vs = [&](double on, double off) {
    return "on " + fmt(on) + " s, off " + fmt(off) + " s";
  };
  const Measures &lon = c.lab_on, &loff = c.lab_off, &don = c.door_on, &doff = c.door_off;
  // The paper: the approach gives the robot "a better chance to perceive both the pointing
  // gesture and the object/landmark of interest" -- in more runs, and longer, than plain following.
  res.checks.push_back(
      {"labeling_arm_and_table_seen_in_more_runs_on", lon.saw > loff.saw,
       "on " + Count(lon.saw, lon.runs) + ", off " + Count(loff.saw, loff.runs) + " runs"});
  res.checks.push_back({"labeling_arm_and_table_in_view_longer_on", lon.view_s > loff.view_s,
                        "mean while pointing: " + vs(lon.view_s, loff.view_s) + " of " +
                            fmt(lon.pointing_s) + " s"});
  res.checks.push_back(
      {"labeling_on_labels_lab_table_1_in_every_run", lon.labeled == lon.runs,
       Count(lon.labeled, lon.runs) + " runs (off " + Count(loff.labeled, loff.runs) + ")"});
  // Reported, not checked: in this simulator plain following labels sooner, because the
  // simulated skeleton tracker reports arm joints the user's body hides and the approach takes
  // 5-8 s (docs/experiments.md, "context"); the paper gives no time to compare with.
  res.targets.push_back({"labeling_time_to_label_not_longer_on", lon.label_s <= loff.label_s,
                         "mean after the stop: " + vs(lon.label_s, loff.label_s)});
  res.checks.push_back({"door_on_passes_in_every_run_within_20s",
                        don.passed == don.runs && don.max_pass_s <= 20.0,
                        Count(don.passed, don.runs) + " runs, slowest " + fmt(don.max_pass_s) +
                            " s after the hold (off " + Count(doff.passed, doff.runs) + ")"});
  res.checks.push_back({"door_time_to_pass_shorter_on", don.pass_s < doff.pass_s,
                        "mean after the hold: " + vs(don.pass_s, doff.pass_s)});
  res.checks.push_back(
      {"door_on_never_stands_in_doorway_after_user_passed",
       don.max_doorway_s == 0.0 && don.doorway_s < doff.doorway_s,
       "mean " + vs(don.doorway_s, doff.doorway_s) + ", max on " + fmt(don.max_doorway_s) + " s"});
  res.checks.push_back({"door_on_succeeds_in_every_run_and_more_than_off",
                        don.succeeded == don.runs && don.succeeded > doff.succeeded,
                        "on " + Count(don.succeeded, don.runs) + ", off " +
                            Count(doff.succeeded, doff.runs) + " runs"});
  res.checks.push_back({"zero_collisions_with_behaviour",
                        lon.collisions == 0 && don.collisions == 0,
                        std::to_string(lon.collisions) + " / " + std::to_string(don.collisions)});
}

std::vector<std::pair<std::string, std::string>> ContextTable(const ContextMeasures& c,
                                                              double wall) {
  const auto fmt = [](double v) { return FmtFixed(v); };
  const auto pair = [&](double on, double off) { return fmt(on) + " / " + fmt(off); };
  const Measures &lon = c.lab_on, &loff = c.lab_off, &don = c.door_on, &doff = c.door_off;
  return {{"runs per scenario and behaviour (seeds)", std::to_string(lon.runs)},
          {"behaviour on / off:", ""},
          {"labeling: runs with arm+table in view",
           Count(lon.saw, lon.runs) + "  /  " + Count(loff.saw, loff.runs)},
          {"labeling: mean s arm+table in view while pointing", pair(lon.view_s, loff.view_s)},
          {"labeling: runs labeling lab_table_1",
           Count(lon.labeled, lon.runs) + "  /  " + Count(loff.labeled, loff.runs)},
          {"labeling: mean gesture start after stop (s)", pair(lon.point_s, loff.point_s)},
          {"labeling: mean time to label after stop (s)", pair(lon.label_s, loff.label_s)},
          {"door: runs the robot passed",
           Count(don.passed, don.runs) + "  /  " + Count(doff.passed, doff.runs)},
          {"door: mean time to pass after hold (s)", pair(don.pass_s, doff.pass_s)},
          {"door: mean s in doorway after user passed", pair(don.doorway_s, doff.doorway_s)},
          {"door: runs succeeded (passed, still following)",
           Count(don.succeeded, don.runs) + "  /  " + Count(doff.succeeded, doff.runs)},
          {"collisions", std::to_string(lon.collisions + don.collisions) + " / " +
                             std::to_string(loff.collisions + doff.collisions)},
          {"wall time (s)", FmtFixed(wall, 1)}};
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
  ContextEvalOptions eval_options;
  if (auto st = ApplyOverrides(ctx.args, &context, &eval_options); !st)
    return std::unexpected(st.error());
  const int seeds = eval_options.seeds > 0 ? eval_options.seeds
                    : ctx.quick            ? kQuickSeeds
                                           : kFullSeeds;

  const auto wall0 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(ctx.out_dir);
  const OccupancyGrid office_grid = [&] {
    auto s = sim::Simulator::Create(*office, sim::SimulatorOptions::Noiseless());
    return (*s)->StaticOccupancy();
  }();
  ExperimentResult res;
  nlohmann::json runs = nlohmann::json::array();
  std::vector<Run> by_arm[2][2];  // [kind][aware]
  for (int k = 0; k < seeds; ++k) {
    const std::uint64_t seed = ctx.seed + k;
    for (Kind kind : {Kind::kLabeling, Kind::kDoor})
      for (bool aware : {true, false}) {
        auto r = RunScenario(*office, kind, aware, seed, estimator, context, eval_options);
        if (!r) return std::unexpected(r.error());
        const std::string name = std::string(kind == Kind::kLabeling ? "labeling" : "door") + "_" +
                                 (aware ? "on" : "off");
        std::string png;  // the first seed's runs are plotted
        if (k == 0) {
          png = (std::filesystem::path(ctx.out_dir) / ("context_" + name + ".png")).string();
          if (auto s = PlotRun(*r, office_grid, png); !s) return std::unexpected(s.error());
          res.plots.push_back(png);
        }
        nlohmann::json j = RunJson(*r, kind, aware, png);
        std::printf("  seed %llu %s: %s\n", static_cast<unsigned long long>(seed), name.c_str(),
                    j.dump().substr(0, 300).c_str());
        std::fflush(stdout);
        runs.push_back(j);
        by_arm[kind == Kind::kDoor][aware].push_back(std::move(*r));
      }
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const ContextMeasures c{Measure(by_arm[0][1]), Measure(by_arm[0][0]), Measure(by_arm[1][1]),
                          Measure(by_arm[1][0])};
  AddContextChecks(c, res);

  res.json = {{"experiment", "context"},
              {"seed", ctx.seed},
              {"seeds", seeds},
              {"quick", ctx.quick},
              {"world", "office (embedded), Dana removed"},
              {"pointing_users", "per-user styles drawn from the Table 2 population"},
              {"localization", "wheel odometry with the simulator's default noise"},
              {"camera_aim", eval_options.camera_aim},
              {"labeling_way", eval_options.diagonal ? "diagonal" : "head-on"},
              {"overrides", ctx.args},
              {"measures",
               {{"labeling",
                 {{"on", MeasuresJson(c.lab_on, Kind::kLabeling)},
                  {"off", MeasuresJson(c.lab_off, Kind::kLabeling)}}},
                {"door",
                 {{"on", MeasuresJson(c.door_on, Kind::kDoor)},
                  {"off", MeasuresJson(c.door_off, Kind::kDoor)}}}}},
              {"runs", runs},
              {"wall_time_s", wall}};
  res.table = ContextTable(c, wall);
  return res;
}

}  // namespace semnav::eval
