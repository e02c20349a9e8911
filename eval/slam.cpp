// semnav-eval slam: the simulated robot drives a loop of the office (corridor -> lab 214 around
// its two coplanar tables -> back) with noisy odometry; the RGB-D camera and the front laser go
// through the mapping front end (ExtractPlanes, ExtractLines) into SemanticSlam. Scores, against
// the world geometry: trajectory error (odometry alone vs SLAM), landmark counts vs surfaces
// seen, data-association accuracy, table hull areas and per-keyframe update times.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "eval/scripted_driver.h"
#include "semnav/core/mapping/hull.h"
#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/slam/models.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav::eval {
namespace {

// A ground-truth planar surface of the world.
struct TruthSurface {
  std::string name;
  // Index of the surface this one is part of (itself unless merged): the world file splits a
  // wall at each doorway, but the faces on either side of a doorway are one physical wall plane
  // (the front end extracts one plane across the opening), so they are one surface here.
  int same_as = -1;
  Eigen::Vector4d plane;                 // map frame
  bool table = false, floor = false;
  Eigen::Vector2d a{0, 0}, b{0, 0};      // wall face: end points; table: min / max corner
  double z_top = 0.0;
  double area = 0.0;
};

std::vector<TruthSurface> Surfaces(const sim::World& w) {
  std::vector<TruthSurface> out;
  out.push_back({"floor", 0, {0, 0, 1, 0}, false, true});
  for (size_t i = 0; i < w.walls.size(); ++i) {
    const auto& wl = w.walls[i];
    const Eigen::Vector2d d = (wl.to - wl.from).normalized(), n(-d.y(), d.x());
    for (int side : {1, -1}) {
      TruthSurface s;
      s.name = "wall" + std::to_string(i) + (side > 0 ? "L" : "R");
      const Eigen::Vector2d nn = side * n;
      const Eigen::Vector2d off = nn * (wl.thickness / 2);
      s.a = wl.from + off;
      s.b = wl.to + off;
      s.plane = {nn.x(), nn.y(), 0, -nn.dot(s.a)};
      s.z_top = wl.height;
      out.push_back(s);
    }
  }
  // Doorways: coplanar wall faces whose gap holds a door's hinge are one wall.
  for (size_t i = 0; i < out.size(); ++i) out[i].same_as = static_cast<int>(i);
  auto root = [&out](int i) {
    while (out[i].same_as != i) i = out[i].same_as;
    return i;
  };
  for (size_t i = 1; i < out.size(); ++i)
    for (size_t j = i + 1; j < out.size(); ++j) {
      const TruthSurface &si = out[i], &sj = out[j];
      if (si.plane.head<3>().dot(sj.plane.head<3>()) < 1.0 - 1e-9 || std::abs(si.plane(3) - sj.plane(3)) > 1e-6)
        continue;
      const Eigen::Vector2d d = (si.b - si.a).normalized();
      const double i0 = std::min(d.dot(si.a), d.dot(si.b)), i1 = std::max(d.dot(si.a), d.dot(si.b));
      const double j0 = std::min(d.dot(sj.a), d.dot(sj.b)), j1 = std::max(d.dot(sj.a), d.dot(sj.b));
      const double g0 = std::min(i1, j1), g1 = std::max(i0, j0);  // the gap between them
      for (const auto& door : w.doors) {
        const double along = d.dot(door.hinge), across = std::abs(si.plane.head<2>().dot(door.hinge) + si.plane(3));
        if (across < 0.2 && along > g0 - 0.2 && along < g1 + 0.2) {
          out[root(static_cast<int>(j))].same_as = root(static_cast<int>(i));
          break;
        }
      }
    }
  for (size_t i = 0; i < out.size(); ++i) {
    out[i].same_as = root(static_cast<int>(i));
    if (out[i].same_as != static_cast<int>(i)) out[out[i].same_as].name += "+" + out[i].name;
  }
  for (const auto& t : w.tables) {
    TruthSurface s;
    s.same_as = static_cast<int>(out.size());
    s.name = t.name;
    s.table = true;
    s.plane = {0, 0, 1, -t.height};
    s.a = t.center - t.size / 2;  // tables are axis-aligned in the office (yaw 0)
    s.b = t.center + t.size / 2;
    s.z_top = t.height;
    s.area = t.size.x() * t.size.y();
    out.push_back(s);
  }
  return out;
}

// Index of the surface (its same_as) a map-frame plane with centroid c belongs to, or -1.
int LabelPlane(const std::vector<TruthSurface>& S, const Eigen::Vector4d& pl, const Eigen::Vector3d& c) {
  int best = -1;
  double best_d = 0.12;
  for (size_t i = 0; i < S.size(); ++i) {
    const auto& s = S[i];
    if (pl.head<3>().dot(s.plane.head<3>()) < std::cos(0.35)) continue;
    const double dist = std::abs(s.plane.head<3>().dot(c) + s.plane(3));
    if (dist >= best_d) continue;
    if (s.table) {
      if (c.x() < s.a.x() - 0.2 || c.x() > s.b.x() + 0.2 || c.y() < s.a.y() - 0.2 || c.y() > s.b.y() + 0.2)
        continue;
    } else if (!s.floor) {
      const Eigen::Vector2d d = (s.b - s.a).normalized();
      const double t = d.dot(c.head<2>() - s.a), len = (s.b - s.a).norm();
      if (t < -0.3 || t > len + 0.3 || c.z() > s.z_top + 0.2) continue;
    }
    best = static_cast<int>(i);
    best_d = dist;
  }
  return best >= 0 ? S[best].same_as : -1;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

std::string Fmt(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

}  // namespace

std::vector<Eigen::Vector2d> SlamLoop() {
  // Office: from the start west of Alice, down the corridor (south lane), through door 214 into
  // the lab, around both lab tables, back out and along the corridor's north lane.
  std::vector<Eigen::Vector2d> loop = {{2.0, -0.2}, {13.45, -0.2}, {13.45, 2.6}, {18.8, 2.6},
                                       {18.8, 6.5}, {12.3, 6.5},   {12.3, 2.6},  {13.45, 2.6}};
  loop.push_back({13.45, 0.55});
  loop.push_back({4.4, 0.55});
  loop.push_back({4.4, -0.2});
  return loop;
}

namespace {

// What the drive records per keyframe, for the scores.
struct Recording {
  std::vector<Pose2> truth_kf, odom_kf;
  std::vector<double> update_ms, frontend_ms;
  std::vector<double> plane_nees, line_nees;  // labelled measurements vs the true surface
  // Per measurement: (landmark id, truth label).
  std::vector<std::pair<int, int>> plane_assoc, line_assoc;
  int frames = 0;
};

// Labels a keyframe's plane measurements by the world geometry at the true pose xt.
void LabelPlanes(const std::vector<TruthSurface>& surfaces, const slam::SlamOptions& sopt,
                 const Eigen::Vector3d& xt, const std::vector<mapping::PlaneMeasurement>& planes,
                 const std::vector<int>& landmarks, Recording* rec) {
  for (size_t i = 0; i < planes.size(); ++i) {
    const auto& pm = planes[i];
    const Eigen::Vector4d pl = slam::PlaneToMap(xt, pm.coefficients);
    const int label = LabelPlane(surfaces, pl, slam::PointToMap(xt, pm.centroid));
    rec->plane_assoc.push_back({landmarks[i], label});
    if (label >= 0) {  // consistency of the measurement (with the SLAM's floors) vs the truth
      Eigen::Vector4d h = slam::PredictPlane(xt, surfaces[label].plane).h;
      if (h.head<3>().dot(pm.coefficients.head<3>()) < 0) h = -h;
      const auto P = slam::PlaneTangentProjection(pm.coefficients.head<3>());
      const Eigen::Vector3d e = P * (h - pm.coefficients);
      const double sn = sopt.plane_normal_sigma, sd = sopt.plane_offset_sigma;
      const Eigen::Matrix4d C =
          pm.covariance + Eigen::Vector4d(sn * sn, sn * sn, sn * sn, sd * sd).asDiagonal().toDenseMatrix();
      rec->plane_nees.push_back(e.dot((P * C * P.transpose()).ldlt().solve(e)));
    }
  }
}

// Labels a keyframe's laser line measurements by the world geometry at the true pose xt.
void LabelLines(const std::vector<TruthSurface>& surfaces, const slam::SlamOptions& sopt,
                const Eigen::Vector3d& xt, const std::vector<mapping::LineMeasurement>& lines,
                double scan_height, const std::vector<int>& landmarks, Recording* rec) {
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto& lm = lines[i];
    const Eigen::Vector2d ln = slam::LineToMap(xt, {lm.alpha, lm.range});
    const Eigen::Vector4d pl(std::cos(ln(0)), std::sin(ln(0)), 0, -ln(1));
    const Eigen::Vector2d mid = 0.5 * (lm.from + lm.to);
    const Eigen::Vector3d c = slam::PointToMap(xt, {mid.x(), mid.y(), scan_height});
    // The laser sees the wall face whose normal points at the robot.
    Eigen::Vector4d plf = pl;
    if (pl.head<3>().dot(Eigen::Vector3d(xt.x(), xt.y(), 0)) + pl(3) < 0) plf = -pl;
    const int label = LabelPlane(surfaces, plf, c);
    rec->line_assoc.push_back({landmarks[i], label});
    if (label >= 0) {
      const Eigen::Vector4d& sp = surfaces[label].plane;
      const auto pr = slam::PredictLine(xt, {std::atan2(sp(1), sp(0)), -sp(3)}, lm.alpha);
      const Eigen::Vector2d e = pr.h - Eigen::Vector2d(lm.alpha, lm.range);
      const Eigen::Matrix2d C =
          lm.covariance + Eigen::Vector2d(sopt.line_alpha_sigma * sopt.line_alpha_sigma,
                                          sopt.line_range_sigma * sopt.line_range_sigma)
                              .asDiagonal().toDenseMatrix();
      rec->line_nees.push_back(e.dot(C.ldlt().solve(e)));
    }
  }
}

// Drives the loop for `duration` s, feeding every due keyframe through the front end into slam.
Status Drive(sim::Simulator& sim, ScriptedDriver& driver, double dt, double duration,
             const std::vector<TruthSurface>& surfaces, const slam::SlamOptions& sopt,
             slam::SemanticSlam& slam, Recording* rec) {
  mapping::PlaneExtractionOptions popt;
  mapping::LineExtractionOptions lopt;
  lopt.max_range = 8.0;
  std::optional<LaserScan> last_scan;
  std::uint64_t line_seed = 1;
  while (sim.time() < duration - 1e-9) {
    sim.SetCommand(driver.Command(sim.true_pose(), sim.true_velocity(), dt));
    sim.Step();
    slam.AddOdometry(sim.odometry());
    if (auto s = sim.TakeFrontScan()) last_scan = *s;
    auto frame = sim.TakeRgbd();
    if (!frame || !last_scan || !slam.KeyframeDue()) continue;
    ++rec->frames;
    const auto t0 = std::chrono::steady_clock::now();
    auto planes = mapping::ExtractPlanes(*frame, popt);
    if (!planes) return std::unexpected(planes.error());
    auto lines = mapping::ExtractLines(*last_scan, lopt, line_seed++);
    const auto t1 = std::chrono::steady_clock::now();
    if (auto s = slam.AddKeyframeMeasurements(frame->stamp, *planes, lines); !s)
      return std::unexpected(s.error());
    const auto t2 = std::chrono::steady_clock::now();
    rec->frontend_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    rec->update_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    rec->truth_kf.push_back(sim.true_pose());
    rec->odom_kf.push_back(sim.odometry().pose);
    // Label the measurements by the world geometry at the true pose.
    const Eigen::Vector3d xt = slam::ToVector(sim.true_pose());
    const auto& rep = slam.LastUpdate();
    LabelPlanes(surfaces, sopt, xt, *planes, rep.plane_landmarks, rec);
    LabelLines(surfaces, sopt, xt, lines, last_scan->height, rep.line_landmarks, rec);
  }
  return {};
}

// Association accuracy: each landmark's surface is the majority label of its measurements.
double AssociationAccuracy(const std::vector<std::pair<int, int>>& assoc,
                           std::map<int, int>* majority, int* labeled) {
  std::map<int, std::map<int, int>> votes;
  for (auto [lm, label] : assoc)
    if (lm >= 0 && label >= 0) votes[lm][label]++;
  int correct = 0;
  *labeled = 0;
  for (auto& [lm, v] : votes) {
    int best = -1, cnt = 0, tot = 0;
    for (auto [label, c] : v) {
      tot += c;
      if (c > cnt) {
        cnt = c;
        best = label;
      }
    }
    (*majority)[lm] = best;
    correct += cnt;
    *labeled += tot;
  }
  return *labeled > 0 ? static_cast<double>(correct) / *labeled : 1.0;
}

struct Scores {
  double ate_odom = 0, ate_slam = 0;
  std::map<int, int> plane_major, line_major;
  int plane_labeled = 0, line_labeled = 0;
  double acc_planes = 0, acc_lines = 0, acc_all = 0;
  std::set<int> surfaces_seen;
  int unlabeled = 0;
  int split_surfaces = 0, labelled_plane_landmarks = 0;
  int n_planes = 0, n_lines = 0;
};

// Trajectory error, association accuracy and landmark counts against the world geometry.
Scores Score(const Recording& rec, const std::vector<Pose2>& traj,
             const std::vector<slam::Landmark>& landmarks) {
  Scores sc;
  // Trajectory errors at the keyframes.
  double se_o = 0, se_s = 0;
  for (size_t k = 0; k < traj.size(); ++k) {
    se_o += std::pow(rec.odom_kf[k].x - rec.truth_kf[k].x, 2) + std::pow(rec.odom_kf[k].y - rec.truth_kf[k].y, 2);
    se_s += std::pow(traj[k].x - rec.truth_kf[k].x, 2) + std::pow(traj[k].y - rec.truth_kf[k].y, 2);
  }
  const double n_kf = std::max<double>(1.0, traj.size());
  sc.ate_odom = std::sqrt(se_o / n_kf), sc.ate_slam = std::sqrt(se_s / n_kf);

  sc.acc_planes = AssociationAccuracy(rec.plane_assoc, &sc.plane_major, &sc.plane_labeled);
  sc.acc_lines = AssociationAccuracy(rec.line_assoc, &sc.line_major, &sc.line_labeled);
  sc.acc_all = (sc.acc_planes * sc.plane_labeled + sc.acc_lines * sc.line_labeled) /
               std::max(1, sc.plane_labeled + sc.line_labeled);
  for (auto [lm, label] : rec.plane_assoc)
    label >= 0 ? (void)sc.surfaces_seen.insert(label) : (void)++sc.unlabeled;

  // Plane landmarks per surface seen (majority label): > 1 means the surface was split.
  std::map<int, int> lm_per_surface;
  for (auto [lm, label] : sc.plane_major)
    if (label >= 0) lm_per_surface[label]++;
  for (auto [label, n] : lm_per_surface) {
    sc.labelled_plane_landmarks += n;
    sc.split_surfaces += n > 1;
  }
  for (const auto& l : landmarks) (l.kind == slam::LandmarkKind::kPlane ? sc.n_planes : sc.n_lines)++;
  return sc;
}

// Per table seen: its landmarks and hull area (JSON and table rows), and the three checks.
nlohmann::json ReportTables(const std::vector<TruthSurface>& surfaces, const Scores& sc,
                            const std::vector<slam::Landmark>& landmarks, ExperimentResult* r) {
  nlohmann::json tables = nlohmann::json::array();
  bool no_dup = true, tables_mapped = true;
  for (size_t si = 0; si < surfaces.size(); ++si) {
    if (!surfaces[si].table || !sc.surfaces_seen.count(static_cast<int>(si))) continue;
    std::vector<int> ids;
    for (auto [lm, label] : sc.plane_major)
      if (label == static_cast<int>(si)) ids.push_back(lm);
    double area = 0;
    for (int id : ids) area = std::max(area, mapping::HullArea(landmarks[id].hull));
    no_dup = no_dup && ids.size() <= 1;
    tables_mapped = tables_mapped && !ids.empty();
    tables.push_back({{"table", surfaces[si].name}, {"landmarks", ids}, {"hull_area_m2", area},
                      {"true_area_m2", surfaces[si].area},
                      {"area_ratio", area / surfaces[si].area}});
    r->table.push_back({"hull area " + surfaces[si].name + " (m^2)",
                        Fmt(area, 3) + " / true " + Fmt(surfaces[si].area, 3) + " (" +
                            std::to_string(ids.size()) + " landmark)"});
  }

  r->checks.push_back({"slam_ate_third_of_odometry", sc.ate_slam <= sc.ate_odom / 3.0,
                       "SLAM " + Fmt(sc.ate_slam, 4) + " m vs odometry " + Fmt(sc.ate_odom, 4) + " m"});
  r->checks.push_back({"association_accuracy", sc.acc_all >= 0.95,
                       Fmt(100 * sc.acc_all, 2) + "% of " + std::to_string(sc.plane_labeled + sc.line_labeled) +
                           " labelled measurements"});
  r->checks.push_back({"no_duplicate_table", no_dup && tables_mapped && !tables.empty(),
                       std::to_string(tables.size()) + " tables seen, each one landmark: " +
                           (no_dup && tables_mapped ? "yes" : "no")});
  return tables;
}

// Plot: truth, odometry, SLAM and the landmarks projected to the floor.
Status PlotSlam(const EvalContext& ctx, const OccupancyGrid& grid, const Recording& rec,
                const std::vector<Pose2>& traj, const std::vector<slam::Landmark>& landmarks,
                ExperimentResult* r) {
  std::vector<PlotPolygon> polys;
  for (const auto& l : landmarks) {
    PlotPolygon p;
    if (l.kind == slam::LandmarkKind::kPlane) {
      if (std::abs(l.plane(2)) > 0.9 && std::abs(l.plane(3)) < 0.2) continue;  // the floor
      for (const auto& v : l.hull) p.points.push_back(v.head<2>());
      const bool horizontal = std::abs(l.plane(2)) > 0.9;
      p.b = horizontal ? 0 : 200;
      p.g = horizontal ? 120 : 120;
      p.r = horizontal ? 255 : 0;
    } else {
      p.points = {l.line_from, l.line_to};
      p.closed = false;
      p.b = 160;
      p.g = 0;
      p.r = 160;
    }
    polys.push_back(p);
  }
  std::filesystem::create_directories(ctx.out_dir);
  const std::string plot = (std::filesystem::path(ctx.out_dir) / "slam_paths.png").string();
  if (auto s = PlotPathsOnGrid(grid,
                               {{"truth", rec.truth_kf, 40, 160, 40}, {"odometry", rec.odom_kf, 40, 40, 220},
                                {"SLAM", traj, 200, 60, 0}},
                               "slam: trajectories and landmarks (tables orange, walls blue, lines purple)",
                               plot, polys);
      !s)
    return std::unexpected(s.error());
  r->plots.push_back(plot);
  return {};
}

// The result JSON and the table's leading summary rows.
void ReportSummary(const EvalContext& ctx, sim::Simulator& sim, const slam::SlamOptions& sopt,
                   double duration, double wall, const Recording& rec, size_t keyframes,
                   const Scores& sc, const nlohmann::json& tables, ExperimentResult* r) {
  const auto& update_ms = rec.update_ms;
  const auto& frontend_ms = rec.frontend_ms;
  double mean_ms = 0;
  for (double v : update_ms) mean_ms += v;
  mean_ms /= std::max<size_t>(1, update_ms.size());
  double fe_mean = 0;
  for (double v : frontend_ms) fe_mean += v;
  fe_mean /= std::max<size_t>(1, frontend_ms.size());
  const double max_ms = update_ms.empty() ? 0 : *std::max_element(update_ms.begin(), update_ms.end());
  r->json = {
      {"experiment", "slam"},
      {"seed", ctx.seed},
      {"quick", ctx.quick},
      {"sim_duration_s", duration},
      {"wall_time_s", wall},
      {"keyframes", keyframes},
      {"contacts", sim.contact_count()},
      {"ate_rmse_m", {{"odometry", sc.ate_odom}, {"slam", sc.ate_slam}}},
      {"landmarks", {{"planes", sc.n_planes}, {"lines", sc.n_lines}}},
      {"planar_surfaces_seen", sc.surfaces_seen.size()},
      {"plane_landmarks_of_seen_surfaces", sc.labelled_plane_landmarks},
      {"surfaces_with_several_landmarks", sc.split_surfaces},
      {"plane_measurements", rec.plane_assoc.size()},
      {"plane_measurements_unlabelled", sc.unlabeled},
      {"association_accuracy",
       {{"all", sc.acc_all}, {"planes", sc.acc_planes}, {"lines", sc.acc_lines},
        {"labelled_planes", sc.plane_labeled}, {"labelled_lines", sc.line_labeled}}},
      {"tables", tables},
      // Normalized squared error of the labelled measurements against their true surface with
      // the covariance the SLAM uses (front end + floors); expected dof (planes 3, lines 2).
      {"measurement_nees",
       {{"planes", {{"mean", Mean(rec.plane_nees)}, {"p95", Percentile(rec.plane_nees, 0.95)}}},
        {"lines", {{"mean", Mean(rec.line_nees)}, {"p95", Percentile(rec.line_nees, 0.95)}}}}},
      {"update_ms", {{"mean", mean_ms}, {"p95", Percentile(update_ms, 0.95)}, {"max", max_ms}}},
      {"frontend_ms", {{"mean", fe_mean}, {"p95", Percentile(frontend_ms, 0.95)}}},
      {"slam_options",
       {{"keyframe_distance_m", sopt.keyframe_distance}, {"keyframe_angle_rad", sopt.keyframe_angle},
        {"window_keyframes", sopt.window_keyframes}, {"full_solve_every", sopt.full_solve_every}}},
  };
  r->table.insert(r->table.begin(),
                  {{"sim duration (s) / wall (s)", Fmt(duration, 1) + " / " + Fmt(wall, 1)},
                   {"keyframes", std::to_string(keyframes)},
                   {"ATE odometry (m)", Fmt(sc.ate_odom, 4)},
                   {"ATE SLAM (m)", Fmt(sc.ate_slam, 4)},
                   {"plane landmarks / surfaces seen", std::to_string(sc.n_planes) + " / " +
                                                           std::to_string(sc.surfaces_seen.size())},
                   {"plane landmarks of those surfaces / surfaces split",
                    std::to_string(sc.labelled_plane_landmarks) + " / " + std::to_string(sc.split_surfaces)},
                   {"line landmarks", std::to_string(sc.n_lines)},
                   {"association accuracy planes / lines (%)",
                    Fmt(100 * sc.acc_planes, 2) + " / " + Fmt(100 * sc.acc_lines, 2)},
                   {"update ms mean / p95 / max",
                    Fmt(mean_ms, 2) + " / " + Fmt(Percentile(update_ms, 0.95), 2) + " / " + Fmt(max_ms, 2)},
                   {"front end ms mean", Fmt(fe_mean, 2)}});
}

}  // namespace

Result<ExperimentResult> RunSlam(const EvalContext& ctx) {
  auto world = sim::ParseWorld(sim::DefaultWorldJson());
  if (!world) return std::unexpected(world.error());
  sim::SimulatorOptions options;
  options.seed = ctx.seed;
  options.enable_camera = true;
  options.enable_skeletons = false;
  auto simulator = sim::Simulator::Create(*world, options);
  if (!simulator) return std::unexpected(simulator.error());
  sim::Simulator& sim = **simulator;
  const OccupancyGrid grid = sim.StaticOccupancy();
  auto driver = ScriptedDriver::Create(SlamLoop(), grid, world->robot.radius);
  if (!driver) return std::unexpected(driver.error());
  const double duration = ctx.quick ? 65.0 : 2.0 * (driver->loop_length() / driver->cruise_speed()) + 30.0;

  slam::SlamOptions sopt;
  auto slam_or = slam::SemanticSlam::Create(sopt);
  if (!slam_or) return std::unexpected(slam_or.error());
  slam::SemanticSlam& slam = *slam_or;

  const std::vector<TruthSurface> surfaces = Surfaces(*world);
  Recording rec;
  const auto wall_start = std::chrono::steady_clock::now();
  if (auto s = Drive(sim, *driver, options.dt, duration, surfaces, sopt, slam, &rec); !s)
    return std::unexpected(s.error());
  if (auto s = slam.SolveFull(); !s) return std::unexpected(s.error());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  const std::vector<Pose2> traj = slam.Trajectory();
  const auto landmarks = slam.Landmarks();
  const Scores sc = Score(rec, traj, landmarks);

  ExperimentResult r;
  const nlohmann::json tables = ReportTables(surfaces, sc, landmarks, &r);
  if (auto s = PlotSlam(ctx, grid, rec, traj, landmarks, &r); !s) return std::unexpected(s.error());
  ReportSummary(ctx, sim, sopt, duration, wall, rec, traj.size(), sc, tables, &r);
  return r;
}

}  // namespace semnav::eval
