// semnav-eval follow (paper §5.1, Table 1, Fig. 7): seven simulated subjects, differing in speed
// and gait, each walk three laps (start -> far end of an L-shaped corridor -> back) while the robot
// follows them with ONLY its own perception: simulator scans -> leg (front laser) and torso (back
// laser) detectors -> PeopleTracker (robot pose = wheel odometry) -> FollowTask in a TaskManager ->
// CommandGate -> simulated base. Ground truth is read only to score. A track loss is either a
// re-acquisition (the target's track was dropped and the task adopted the person's new track) or
// a restart (the task aborted with "target lost" and the following was re-initialized, as in the
// paper). Checked: at most kMaxLossesPerThreeLaps per subject per three laps (none in one lap).
// --quick: two subjects, one lap.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/experiment.h"
#include "semnav/core/control/command_gate.h"
#include "semnav/core/follow/follow_task.h"
#include "semnav/core/tasks/task.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"
#include "sim_task_inputs.h"

#ifndef SEMNAV_FOLLOW_ROOT
#define SEMNAV_FOLLOW_ROOT "."
#endif

namespace semnav::eval {
namespace {

// The robot's people perception is the server's own pipeline (leg + torso detectors with the
// trained config/people_detectors.txt, one Kalman tracker), built fresh for every subject.
const std::string kDetectorParams = server::SimTaskInputs::kDetectorParams;

struct Subject {
  int id;
  double speed;   // m/s, cruising
  double burst;   // m/s, speed on burst stretches (= speed: none)
  double stride;  // m per gait cycle
  double height;  // m
};

const Subject kSubjects[] = {{1, 0.85, 0.85, 1.30, 1.75}, {2, 0.80, 1.10, 1.20, 1.62},
                             {3, 0.90, 1.20, 1.40, 1.80}, {4, 0.95, 0.95, 1.50, 1.85},
                             {5, 0.75, 1.05, 1.10, 1.58}, {6, 0.90, 1.30, 1.45, 1.78},
                             {7, 1.00, 1.00, 1.60, 1.90}};

// Course: start (2.5, 0) -> corner (20.5, 0) -> far end (20.5, 13.5) and back, `laps` times.
std::vector<sim::ScriptAction> LapScript(const Subject& s, int laps) {
  auto walk = [](double x, double y, double v) {
    sim::ScriptAction a;
    a.type = sim::ScriptAction::Type::kWalk;
    a.to = {x, y};
    a.speed = v;
    return a;
  };
  auto wait = [](double d) {
    sim::ScriptAction a;
    a.type = sim::ScriptAction::Type::kWait;
    a.duration = d;
    return a;
  };
  std::vector<sim::ScriptAction> out = {wait(3.0)};
  for (int l = 0; l < laps; ++l) {
    out.push_back(walk(8.0, 0.0, s.speed));
    out.push_back(walk(12.0, 0.0, s.burst));  // burst stretch
    out.push_back(walk(20.5, 0.0, s.speed));
    out.push_back(walk(20.5, 6.0, s.speed));
    out.push_back(walk(20.5, 9.0, s.burst));
    out.push_back(walk(20.5, 13.5, s.speed));
    out.push_back(wait(1.0));
    out.push_back(walk(20.5, 0.0, s.speed));
    out.push_back(walk(14.0, 0.0, s.speed));
    out.push_back(walk(10.0, 0.0, s.burst));
    out.push_back(walk(2.5, 0.0, s.speed));
    out.push_back(wait(1.0));
  }
  return out;
}

// The paper's subjects were all followed to the end; its robot "occasionally" lost track (no
// count). The bound checked: per subject, at most this many track losses in three laps, scaled
// down to whole losses for fewer laps (floor(laps / 3): none in --quick's one lap).
constexpr int kMaxLossesPerThreeLaps = 1;

int MaxTrackLosses(int laps) { return kMaxLossesPerThreeLaps * laps / 3; }

struct TrackLoss {
  double t = 0;          // s, sim time
  bool restart = false;  // true: the task aborted and following was re-initialized
};

struct RunResult {
  int id = 0;
  double distance_traversed = 0, avg_distance = 0, min_distance = 1e9;
  int collisions = 0, track_losses = 0, restarts = 0;
  double sim_time = 0;
  std::vector<double> t, d;                           // following distance over time
  std::vector<TrackLoss> losses;                      // in time order
  nlohmann::json contacts = nlohmann::json::array();  // where each contact event began
  bool finished = false;
};

// The world with the user walking subject s's lap script.
sim::World SubjectWorld(const sim::World& base_world, const Subject& s, int laps) {
  sim::World world = base_world;
  for (auto& p : world.people)
    if (p.is_user) {
      p.script = LapScript(s, laps);
      p.height = s.height;
    }
  return world;
}

// The follow task's bookkeeping across restarts.
struct FollowLoop {
  tasks::TaskManager manager;
  follow::FollowTaskOptions fo;
  std::optional<std::uint64_t> task_id;
  int task_reacquisitions = 0;  // re-acquisitions of the current task already recorded
};

// The re-acquisitions task record `rec` reports that are not recorded yet, as losses at `now`.
void RecordReacquisitions(const tasks::TaskRecord& rec, double now, FollowLoop& fl, RunResult& r) {
  const auto it = rec.feedback.values.find("reacquisitions");
  const int n = it == rec.feedback.values.end() ? 0 : static_cast<int>(it->second);
  for (; fl.task_reacquisitions < n; ++fl.task_reacquisitions) r.losses.push_back({now, false});
}

// Records the follow task's track losses and (re-)initializes following whenever no follow task
// runs.
void RestartFollowIfIdle(FollowLoop& fl, const std::vector<people::Track>& tracks, double now,
                         RunResult& r) {
  if (const auto a = fl.manager.Active()) {
    RecordReacquisitions(*a, now, fl, r);
    return;
  }
  if (fl.task_id) {
    if (const auto rec = fl.manager.Get(*fl.task_id)) {
      RecordReacquisitions(*rec, now, fl, r);
      if (rec->state == tasks::TaskState::kAborted) r.losses.push_back({now, true});
    }
    fl.task_id.reset();
    fl.task_reacquisitions = 0;
  }
  if (!tracks.empty())
    fl.task_id = fl.manager.Submit(std::make_unique<follow::FollowTask>(fl.fo), now);
}

// Ground-truth scoring accumulated over the run.
struct Scoring {
  Pose2 last;
  double sum = 0;
  long n = 0;
  double done_at = -1;
};

// Scores one step from ground truth; returns true when the course is finished (2 s after the
// user's last action).
bool ScoreStep(sim::Simulator& sim, double now, size_t script_len, Scoring& sc, RunResult& r) {
  const Pose2 p = sim.true_pose();
  if (sim.contact_count() > static_cast<int>(r.contacts.size())) {
    double pd = 1e9;
    for (const auto& pt : sim.people())
      pd = std::min(pd, std::hypot(pt.pose.x - p.x, pt.pose.y - p.y));
    r.contacts.push_back(
        {{"t", now}, {"x", p.x}, {"y", p.y}, {"theta", p.theta}, {"person_distance_m", pd}});
  }
  r.distance_traversed += std::hypot(p.x - sc.last.x, p.y - sc.last.y);
  sc.last = p;
  for (const auto& pt : sim.people())
    if (pt.is_user) {
      const double d = std::hypot(pt.pose.x - p.x, pt.pose.y - p.y);
      if (pt.action_index >= 1 || pt.walking) {  // from the start of the walk
        sc.sum += d;
        ++sc.n;
        r.min_distance = std::min(r.min_distance, d);
        if (sim.step_count() % 4 == 0) {
          r.t.push_back(now);
          r.d.push_back(d);
        }
      }
      if (pt.action_index >= static_cast<int>(script_len) && sc.done_at < 0) sc.done_at = now;
    }
  return sc.done_at >= 0 && now > sc.done_at + 2.0;
}

Result<RunResult> RunSubject(const sim::World& base_world, const Subject& s, int laps,
                             std::uint64_t seed) {
  sim::World world = SubjectWorld(base_world, s, laps);
  sim::SimulatorOptions so;
  so.seed = seed * 100 + s.id;
  so.enable_camera = false;
  so.enable_skeletons = false;
  so.people.stride_cycle = s.stride;
  auto simr = sim::Simulator::Create(world, so);
  if (!simr) return std::unexpected(simr.error());
  sim::Simulator& sim = **simr;
  const OccupancyGrid grid = sim.StaticOccupancy();
  const size_t script_len = world.user()->script.size();

  auto inputs = server::SimTaskInputs::Load(kDetectorParams);
  if (!inputs) return std::unexpected(inputs.error());
  FollowLoop fl;
  CommandGate gate;
  RunResult r;
  r.id = s.id;
  Scoring sc;
  sc.last = sim.true_pose();
  const double max_time = 60.0 + laps * 200.0 / s.speed;
  while (sim.time() < max_time) {
    sim.Step();
    const double now = sim.time();
    const tasks::TickContext& ctx = inputs->Update(sim, &grid);
    RestartFollowIfIdle(fl, inputs->tracks(), now, r);
    // The task's command leaves through the gate (e-stop, teleop override, limits).
    sim.SetCommand(gate.Filter(fl.manager.Tick(ctx), now));
    if (ScoreStep(sim, now, script_len, sc, r)) {
      r.finished = true;
      break;
    }
  }
  if (const auto a = fl.manager.Active()) RecordReacquisitions(*a, sim.time(), fl, r);
  r.track_losses = static_cast<int>(r.losses.size());
  for (const TrackLoss& l : r.losses) r.restarts += l.restart;
  r.avg_distance = sc.n ? sc.sum / sc.n : 0;
  r.collisions = sim.contact_count();
  r.sim_time = sim.time();
  return r;
}

Status PlotDistance(const RunResult& r, const std::string& path) {
  const int W = 1000, H = 420, L = 70, R = 20, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double tmax = r.t.empty() ? 1.0 : r.t.back();
  const double dmax = 2.5;
  auto X = [&](double t) { return L + static_cast<int>((W - L - R) * t / tmax); };
  auto Y = [&](double d) { return H - B - static_cast<int>((H - T - B) * d / dmax); };
  for (double d = 0; d <= dmax + 1e-9; d += 0.5) {
    cv::line(img, {L, Y(d)}, {W - R, Y(d)}, cv::Scalar(225, 225, 225), 1);
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.1f", d);
    cv::putText(img, buf, {L - 40, Y(d) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  }
  const double step = tmax > 150 ? 30 : 10;
  for (double t = 0; t <= tmax; t += step) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.0f", t);
    cv::putText(img, buf, {X(t) - 10, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0));
  }
  cv::line(img, {L, Y(1.0)}, {W - R, Y(1.0)}, cv::Scalar(120, 200, 120), 1);
  for (const TrackLoss& l : r.losses)
    cv::line(img, {X(l.t), T}, {X(l.t), H - B}, cv::Scalar(60, 60, 230), 1);
  std::vector<cv::Point> pts;
  for (size_t i = 0; i < r.t.size(); ++i) pts.push_back({X(r.t[i]), Y(std::min(r.d[i], dmax))});
  if (pts.size() > 1) cv::polylines(img, pts, false, cv::Scalar(180, 60, 20), 1, cv::LINE_AA);
  cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0), 1);
  char title[160];
  std::snprintf(title, sizeof title,
                "follow: distance to subject %d vs time (avg %.2f m, min %.2f m; red = track lost)",
                r.id, r.avg_distance, r.min_distance);
  cv::putText(img, title, {L, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0));
  cv::putText(img, "time (s)", {W / 2 - 30, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0));
  cv::putText(img, "m", {15, T + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
  if (!cv::imwrite(path, img)) return MakeError(ErrorCode::kIo, "cannot write " + path);
  return OkStatus();
}

}  // namespace

namespace {

// Positional arguments pick subjects by id (e.g. `follow --quick 6 7`); default: all seven,
// or the first two with --quick.
Result<std::vector<Subject>> ChooseSubjects(const EvalContext& ctx) {
  std::vector<Subject> chosen;
  for (const std::string& a : ctx.args) {
    const int id = std::atoi(a.c_str());
    if (id < 1 || id > 7)
      return MakeError(ErrorCode::kInvalidArgument, "subject ids are 1..7, not '" + a + "'");
    chosen.push_back(kSubjects[id - 1]);
  }
  if (chosen.empty())
    chosen.assign(std::begin(kSubjects), std::begin(kSubjects) + (ctx.quick ? 2 : 7));
  return chosen;
}

// Every subject's run, its JSON, and the sums over subjects.
struct FollowRuns {
  nlohmann::json js = nlohmann::json::array();
  std::vector<RunResult> runs;
  double total = 0, sum_avg = 0, sim_time = 0;
  int track_losses = 0, restarts = 0;
};

Status RunSubjects(const sim::World& world, const std::vector<Subject>& chosen, int laps,
                   std::uint64_t seed, FollowRuns& fr) {
  const int subjects = static_cast<int>(chosen.size());
  for (int i = 0; i < subjects; ++i) {
    auto r = RunSubject(world, chosen[i], laps, seed);
    if (!r) return std::unexpected(r.error());
    std::printf(
        "  subject %d: %.1f m, avg %.2f m, min %.2f m, %d collisions, %d track losses (%d "
        "restarts)%s\n",
        r->id, r->distance_traversed, r->avg_distance, r->min_distance, r->collisions,
        r->track_losses, r->restarts, r->finished ? "" : " (timed out)");
    std::fflush(stdout);
    nlohmann::json losses = nlohmann::json::array();
    for (const TrackLoss& l : r->losses)
      losses.push_back({{"t", l.t}, {"kind", l.restart ? "restart" : "reacquisition"}});
    fr.js.push_back({{"id", r->id},
                     {"distance_traversed_m", r->distance_traversed},
                     {"avg_distance_m", r->avg_distance},
                     {"min_distance_m", r->min_distance},
                     {"collisions", r->collisions},
                     {"track_losses", r->track_losses},
                     {"following_restarts", r->restarts},
                     {"losses", losses},
                     {"sim_time_s", r->sim_time},
                     {"finished", r->finished},
                     {"contacts", r->contacts},
                     {"speed_mps", chosen[i].speed},
                     {"burst_speed_mps", chosen[i].burst},
                     {"stride_m", chosen[i].stride}});
    fr.total += r->distance_traversed;
    fr.sum_avg += r->avg_distance;
    fr.sim_time += r->sim_time;
    fr.track_losses += r->track_losses;
    fr.restarts += r->restarts;
    fr.runs.push_back(std::move(*r));
  }
  return OkStatus();
}

std::string FmtFixed(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return std::string(buf);
}

void AddFollowChecks(const FollowRuns& fr, double min_total, int laps, ExperimentResult& res) {
  bool avg_ok = true, coll_ok = true, min_ok = true, fin_ok = true, loss_ok = true;
  std::string avg_detail, min_detail, loss_detail;
  const int max_losses = MaxTrackLosses(laps);
  for (const auto& r : fr.runs) {
    avg_ok = avg_ok && r.avg_distance >= 1.0 && r.avg_distance <= 1.3;
    coll_ok = coll_ok && r.collisions == 0;
    min_ok = min_ok && r.min_distance >= 0.5;
    fin_ok = fin_ok && r.finished;
    loss_ok = loss_ok && r.track_losses <= max_losses;
    avg_detail += FmtFixed(r.avg_distance, 2) + " ";
    min_detail += FmtFixed(r.min_distance, 2) + " ";
    loss_detail += std::to_string(r.track_losses) + " ";
  }
  res.checks.push_back({"avg_distance_1.0_to_1.3_m", avg_ok, "per subject: " + avg_detail});
  res.checks.push_back({"total_distance", fr.total >= min_total,
                        FmtFixed(fr.total, 1) + " m, need >= " + FmtFixed(min_total, 0) + " m"});
  res.checks.push_back({"zero_collisions", coll_ok, "sim contact events per subject"});
  res.checks.push_back({"min_distance_0.5_m", min_ok, "per subject: " + min_detail});
  res.checks.push_back({"every_course_finished", fin_ok, "subjects completed their laps"});
  res.checks.push_back({"track_losses_within_bound", loss_ok,
                        "per subject: " + loss_detail + "(at most " + std::to_string(max_losses) +
                            " in " + std::to_string(laps) +
                            " laps: " + std::to_string(kMaxLossesPerThreeLaps) + " per 3 laps)"});
}

void AddFollowTable(const FollowRuns& fr, double mean_avg, double wall, ExperimentResult& res) {
  res.table.push_back({"subject: dist traversed (m) / avg dist (m) / min (m) / losses", ""});
  for (const auto& r : fr.runs)
    res.table.push_back({"  subject " + std::to_string(r.id),
                         FmtFixed(r.distance_traversed, 1) + " / " + FmtFixed(r.avg_distance, 2) +
                             " / " + FmtFixed(r.min_distance, 2) + " / " +
                             std::to_string(r.track_losses)});
  res.table.push_back({"total distance (m)", FmtFixed(fr.total, 1)});
  res.table.push_back({"track losses (of them restarts)",
                       std::to_string(fr.track_losses) + " (" + std::to_string(fr.restarts) + ")"});
  res.table.push_back({"mean avg distance (m)", FmtFixed(mean_avg, 2)});
  res.table.push_back({"sim speed (x real time)", FmtFixed(fr.sim_time / std::max(wall, 1e-9), 1)});
  res.table.push_back({"detectors", kDetectorParams});
}

}  // namespace

Result<ExperimentResult> RunFollow(const EvalContext& ctx) {
  const std::string world_path = std::string(SEMNAV_FOLLOW_ROOT) + "/sim/worlds/corridor_l.json";
  auto world = sim::LoadWorldFile(world_path);
  if (!world) return std::unexpected(world.error());
  auto chosen = ChooseSubjects(ctx);
  if (!chosen) return std::unexpected(chosen.error());
  const int subjects = static_cast<int>(chosen->size());
  const int laps = ctx.quick ? 1 : 3;

  ExperimentResult res;
  FollowRuns fr;
  const auto wall0 = std::chrono::steady_clock::now();
  if (auto s = RunSubjects(*world, *chosen, laps, ctx.seed, fr); !s)
    return std::unexpected(s.error());
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double mean_avg = fr.sum_avg / subjects;

  const double min_total = ctx.quick || subjects < 7 ? 0.9 * subjects * laps * 60.0 : 1100.0;
  AddFollowChecks(fr, min_total, laps, res);

  std::filesystem::create_directories(ctx.out_dir);
  const std::string plot = (std::filesystem::path(ctx.out_dir) / "follow_distance.png").string();
  if (auto s = PlotDistance(fr.runs.front(), plot); !s) return std::unexpected(s.error());
  res.plots.push_back(plot);

  res.json = {{"experiment", "follow"},
              {"seed", ctx.seed},
              {"quick", ctx.quick},
              {"world", world->name},
              {"laps", laps},
              {"detector_params", kDetectorParams},
              {"subjects", fr.js},
              {"mean_avg_distance_m", mean_avg},
              {"total_distance_m", fr.total},
              {"track_losses", fr.track_losses},
              {"following_restarts", fr.restarts},
              {"max_track_losses_per_subject", MaxTrackLosses(laps)},
              {"sim_time_s", fr.sim_time},
              {"wall_time_s", wall},
              {"sim_speed_x_realtime", fr.sim_time / std::max(wall, 1e-9)}};
  AddFollowTable(fr, mean_avg, wall, res);
  return res;
}

}  // namespace semnav::eval
