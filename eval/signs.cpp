// semnav-eval signs: door signs end to end (paper §3.2, Fig. 2) with the shipped detector model
// (config/sign_detector.yml) and the local Tesseract reader.
//   1. detector + OCR on HELD-OUT frames: sim/worlds/signs_hall.json, seed --seed + 1000, the
//      look-left/look-right tour: detection precision/recall (IoU >= 0.5 against the signs
//      Simulator::SignsInView labels as detectable) and the OCR exact-match rate on the correctly
//      detected signs (the reading must equal "<room> <name>" exactly, unread counts as a miss);
//   2. a tour of the office (seed --seed, ScriptedDriver on the true pose, the camera looking left
//      and right): odometry, wall lines (front laser) and the signs the SignObserver measures in
//      every second camera frame go into SemanticSlam; at the end the door-sign landmarks are
//      compared with the world's signs: each sign must be mapped once, with its text, within
//      0.3 m of its plate centre (the full tour covers all five office signs, --quick the four
//      along the main corridor).
// Writes signs.json and signs_map.png (trajectory, mapped signs and truth).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "eval/sign_tour.h"
#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/signs/sign_observer.h"
#include "semnav/core/signs/sign_text.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {
namespace {

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The plate centre (front face) of a world sign, map frame.
Eigen::Vector3d PlateCentre(const sim::DoorSign& s) {
  const Eigen::Vector2d n(std::cos(s.facing), std::sin(s.facing));
  const Eigen::Vector2d c = s.position + s.thickness * n;
  return {c.x(), c.y(), s.height};
}

// Part 1: the detector and the reader on the held-out hall frames.
struct HeldOut {
  SignTourOptions tour;
  DetectionCounts pr;
  long frames = 0, reads = 0, exact = 0, unread = 0;
  double observe_ms = 0;
  nlohmann::json misreads = nlohmann::json::array();
  double ocr_rate() const { return reads ? static_cast<double>(exact) / reads : 0.0; }
};

Result<HeldOut> ScoreHeldOut(const EvalContext& ctx, signs::SignObserver& observer,
                             const sim::World& hall, double min_h) {
  HeldOut h;
  h.tour.seed = ctx.seed + 1000;
  h.tour.frame_stride = 2;
  h.tour.duration = ctx.quick ? 50.0 : 95.0;
  auto st = RunSignTour(
      hall, HallSignLoop(), h.tour, nullptr,
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>& scan) -> Status {
        ++h.frames;
        const auto t0 = std::chrono::steady_clock::now();
        auto rep = observer.Observe(f, scan ? &*scan : nullptr);
        h.observe_ms += Ms(t0);
        if (!rep) return std::unexpected(rep.error());
        const auto truth = sim.SignsInView();
        const auto match = ScoreDetections(rep->detections, truth, f.intrinsics, min_h, &h.pr);
        for (size_t d = 0; d < match.size(); ++d) {
          if (match[d] < 0) continue;
          ++h.reads;
          const std::string want = TruthText(truth[match[d]]);
          const auto& r = rep->readings[d];
          if (!r) {
            ++h.unread;
          } else if (r->text == want) {
            ++h.exact;
          } else if (h.misreads.size() < 20) {
            h.misreads.push_back(
                {{"truth", want}, {"read", r->text}, {"confidence", r->confidence}});
          }
        }
        return OkStatus();
      });
  if (!st) return std::unexpected(st.error());
  return h;
}

// Part 2: the office tour through SemanticSlam, solved.
struct OfficeTour {
  SignTourOptions tour;
  std::vector<slam::Landmark> landmarks;
  std::vector<Pose2> traj, truth_kf;    // keyframes: SLAM and true poses
  std::map<int, long> seen_detectable;  // door index -> frames where it was detectable
  long frames = 0, sign_measurements = 0, laser_ranged = 0;
  double observe_ms = 0;
  int contacts = 0;
  Eigen::Matrix<double, 6, 1> calib;
};

Result<OfficeTour> MapOfficeTour(const EvalContext& ctx, signs::SignObserver& observer,
                                 const sim::World& office, double min_h) {
  OfficeTour o;
  o.tour.seed = ctx.seed;
  o.tour.frame_stride = 2;
  o.tour.duration = ctx.quick ? 90.0 : 215.0;
  auto slam_or = slam::SemanticSlam::Create({});
  if (!slam_or) return std::unexpected(slam_or.error());
  slam::SemanticSlam& slam = *slam_or;
  mapping::LineExtractionOptions lopt;
  lopt.max_range = 8.0;
  std::uint64_t line_seed = 1;
  auto st = RunSignTour(
      office, OfficeSignLoop(ctx.quick), o.tour,
      [&](const sim::Simulator& sim) -> Status {
        slam.AddOdometry(sim.odometry());
        return OkStatus();
      },
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>& scan) -> Status {
        ++o.frames;
        for (const auto& s : sim.SignsInView())
          if (Detectable(s, f.intrinsics, min_h)) o.seen_detectable[s.door]++;
        if (scan && slam.KeyframeDue()) {
          const auto lines = mapping::ExtractLines(*scan, lopt, line_seed++);
          if (auto s = slam.AddKeyframeMeasurements(f.stamp, {}, lines); !s) return s;
          o.truth_kf.push_back(sim.true_pose());
        }
        if (o.truth_kf.empty()) return OkStatus();
        const auto t0 = std::chrono::steady_clock::now();
        auto rep = observer.Observe(f, scan ? &*scan : nullptr);
        o.observe_ms += Ms(t0);
        if (!rep) return std::unexpected(rep.error());
        std::vector<slam::DoorSignObservation> obs;
        for (const auto& m : rep->measurements) {
          obs.push_back(m.ToObservation());
          o.laser_ranged += m.range_from_laser;
        }
        o.sign_measurements += static_cast<long>(obs.size());
        if (!obs.empty())
          if (auto r = slam.AddDoorSigns(obs); !r) return std::unexpected(r.error());
        return OkStatus();
      },
      &o.contacts);
  if (!st) return std::unexpected(st.error());
  if (auto s = slam.SolveFull(); !s) return std::unexpected(s.error());
  o.landmarks = slam.Landmarks();
  o.traj = slam.Trajectory();
  o.calib = slam.CameraCalibration();
  return o;
}

// The mapped door signs against the world's signs.
struct SignScores {
  std::vector<const slam::Landmark*> mapped;  // the door-sign landmarks
  nlohmann::json per_sign = nlohmann::json::array();
  nlohmann::json extra = nlohmann::json::array();  // mapped farther than 1.5 m from every sign
  bool all_ok = true;
  int expected = 0, correct = 0;
  double max_err = 0;
  std::vector<PlotPolygon> polys;  // truth diamonds and mapped squares
};

// The squares and diamonds of the map plot around `c`: half size `h`, colour b, g, r.
PlotPolygon Marker(const Eigen::Vector2d& c, bool diamond, double h, int b, int g, int r) {
  PlotPolygon p;
  if (diamond)
    p.points = {c + Eigen::Vector2d(-h, 0), c + Eigen::Vector2d(0, h), c + Eigen::Vector2d(h, 0),
                c + Eigen::Vector2d(0, -h)};
  else
    p.points = {c + Eigen::Vector2d(-h, -h), c + Eigen::Vector2d(h, -h), c + Eigen::Vector2d(h, h),
                c + Eigen::Vector2d(-h, h)};
  p.b = b, p.g = g, p.r = r;
  return p;
}

SignScores CompareSigns(const sim::World& office, const OfficeTour& o) {
  SignScores sc;
  for (const auto& l : o.landmarks)
    if (l.kind == slam::LandmarkKind::kDoorSign) sc.mapped.push_back(&l);
  std::vector<bool> claimed(sc.mapped.size(), false);
  for (size_t d = 0; d < office.doors.size(); ++d) {
    if (!office.doors[d].sign) continue;
    const sim::DoorSign& s = *office.doors[d].sign;
    const Eigen::Vector3d truth = PlateCentre(s);
    const std::string want = TruthText(s);
    const auto seen = o.seen_detectable.find(static_cast<int>(d));
    const bool in_tour = seen != o.seen_detectable.end();
    std::vector<int> near;
    for (size_t i = 0; i < sc.mapped.size(); ++i)
      if ((sc.mapped[i]->point - truth).head<2>().norm() < 1.5) {
        near.push_back(static_cast<int>(i));
        claimed[i] = true;
      }
    nlohmann::json j = {{"door", office.doors[d].name},
                        {"truth_text", want},
                        {"truth_position", {truth.x(), truth.y(), truth.z()}},
                        {"frames_detectable", in_tour ? seen->second : 0},
                        {"landmarks_within_1.5m", near.size()}};
    // Truth: a green diamond, under the mapped sign's square.
    sc.polys.push_back(Marker(truth.head<2>(), true, 0.25, 0, 160, 0));
    bool ok = false;
    if (!near.empty()) {
      const slam::Landmark& l = *sc.mapped[near.front()];
      const double err = (l.point - truth).norm();
      ok = near.size() == 1 && l.text == want && err < 0.3;
      j["landmark_id"] = l.id;
      j["text"] = l.text;
      j["position"] = {l.point.x(), l.point.y(), l.point.z()};
      j["error_m"] = err;
      j["observations"] = l.observations;
      sc.max_err = std::max(sc.max_err, err);
      sc.polys.push_back(Marker(l.point.head<2>(), false, 0.12, 200, 60, 20));
    }
    j["expected_in_tour"] = in_tour;
    j["mapped_once_right_text_within_0.3m"] = ok;
    if (in_tour) {
      ++sc.expected;
      sc.correct += ok;
      sc.all_ok = sc.all_ok && ok;
    }
    sc.per_sign.push_back(j);
  }
  for (size_t i = 0; i < sc.mapped.size(); ++i)
    if (!claimed[i])
      sc.extra.push_back(
          {{"id", sc.mapped[i]->id},
           {"text", sc.mapped[i]->text},
           {"position",
            {sc.mapped[i]->point.x(), sc.mapped[i]->point.y(), sc.mapped[i]->point.z()}}});
  return sc;
}

nlohmann::json HeldOutJson(const HeldOut& h) {
  const DetectionCounts& pr = h.pr;
  return {{"world", "sim/worlds/signs_hall.json"},
          {"seed", h.tour.seed},
          {"frames", h.frames},
          {"detection",
           {{"true_positives", pr.tp},
            {"false_positives", pr.fp},
            {"detectable_signs", pr.truth},
            {"ignored", pr.ignored},
            {"precision", pr.precision()},
            {"recall", pr.recall()}}},
          {"ocr",
           {{"detected_signs", h.reads},
            {"exact_match", h.exact},
            {"unread", h.unread},
            {"exact_match_rate", h.ocr_rate()},
            {"misreads", h.misreads}}},
          {"observe_ms_per_frame", h.frames ? h.observe_ms / h.frames : 0.0}};
}

nlohmann::json OfficeTourJson(const EvalContext& ctx, const OfficeTour& o, const SignScores& sc,
                              double ate) {
  const auto& calib = o.calib;
  return {{"seed", o.tour.seed},
          {"duration_s", o.tour.duration},
          {"quick_loop", ctx.quick},
          {"frames_observed", o.frames},
          {"keyframes", o.traj.size()},
          {"contacts", o.contacts},
          {"sign_measurements", o.sign_measurements},
          {"laser_ranged_measurements", o.laser_ranged},
          {"door_sign_landmarks", sc.mapped.size()},
          {"signs", sc.per_sign},
          {"extra_landmarks", sc.extra},
          {"signs_expected", sc.expected},
          {"signs_correct", sc.correct},
          {"max_error_m", sc.max_err},
          {"ate_rmse_m", ate},
          {"camera_calibration", {calib(0), calib(1), calib(2), calib(3), calib(4), calib(5)}},
          {"observe_ms_per_frame", o.frames ? o.observe_ms / o.frames : 0.0}};
}

void AddTableAndChecks(const HeldOut& h, const OfficeTour& o, const SignScores& sc, double ate,
                       ExperimentResult* res) {
  const DetectionCounts& pr = h.pr;
  const double ocr_rate = h.ocr_rate();
  res->table = {
      {"held-out detection precision / recall", FixedPoint(pr.precision()) + " / " +
                                                    FixedPoint(pr.recall()) + " (" +
                                                    std::to_string(pr.truth) + " detectable)"},
      {"held-out OCR exact match on detected signs",
       FixedPoint(ocr_rate) + " (" + std::to_string(h.exact) + "/" + std::to_string(h.reads) + ")"},
      {"office: signs mapped once, right text, < 0.3 m",
       std::to_string(sc.correct) + " / " + std::to_string(sc.expected)},
      {"office: door-sign landmarks (extra)",
       std::to_string(sc.mapped.size()) + " (" + std::to_string(sc.extra.size()) + ")"},
      {"office: max sign error (m)", FixedPoint(sc.max_err)},
      {"office: keyframe ATE (m)", FixedPoint(ate)},
      {"observe ms per frame (hall / office)",
       FixedPoint(h.frames ? h.observe_ms / h.frames : 0.0, 1) + " / " +
           FixedPoint(o.frames ? o.observe_ms / o.frames : 0.0, 1)}};
  for (const auto& j : sc.per_sign)
    if (j.contains("error_m"))
      res->table.push_back({"  " + j["truth_text"].get<std::string>(),
                            "'" + j["text"].get<std::string>() + "' " +
                                FixedPoint(j["error_m"].get<double>()) + " m"});
  res->checks.push_back({"every office sign of the tour mapped once, right text, < 0.3 m",
                         sc.all_ok && sc.expected > 0,
                         std::to_string(sc.correct) + "/" + std::to_string(sc.expected)});
  res->checks.push_back(
      {"no extra door-sign landmarks", sc.extra.empty(), std::to_string(sc.extra.size())});
  res->checks.push_back(
      {"held-out detector precision >= 0.9", pr.precision() >= 0.9, FixedPoint(pr.precision())});
  res->checks.push_back(
      {"held-out detector recall >= 0.8", pr.recall() >= 0.8, FixedPoint(pr.recall())});
  res->checks.push_back({"held-out OCR exact match >= 0.6", ocr_rate >= 0.6, FixedPoint(ocr_rate)});
}

}  // namespace

Result<ExperimentResult> RunSigns(const EvalContext& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string model = std::string(SEMNAV_SOURCE_DIR) + "/config/sign_detector.yml";
  auto observer = signs::SignObserver::Create(model);
  if (!observer) return std::unexpected(observer.error());
  const double min_h = observer->options().detector.min_sign_height;
  auto office = sim::ParseWorld(sim::DefaultWorldJson());
  if (!office) return std::unexpected(office.error());
  auto hall = LoadHallWorld();
  if (!hall) return std::unexpected(hall.error());

  // 1. Held-out detection and reading.
  auto held = ScoreHeldOut(ctx, *observer, *hall, min_h);
  if (!held) return std::unexpected(held.error());
  // 2. The office tour, mapped.
  auto tour = MapOfficeTour(ctx, *observer, *office, min_h);
  if (!tour) return std::unexpected(tour.error());
  const SignScores sc = CompareSigns(*office, *tour);

  const std::vector<Pose2>& traj = tour->traj;
  const std::vector<Pose2>& truth_kf = tour->truth_kf;
  double se = 0;
  for (size_t k = 0; k < traj.size() && k < truth_kf.size(); ++k)
    se += std::pow(traj[k].x - truth_kf[k].x, 2) + std::pow(traj[k].y - truth_kf[k].y, 2);
  const double ate = std::sqrt(se / std::max<size_t>(1, traj.size()));

  std::filesystem::create_directories(ctx.out_dir);
  ExperimentResult res;
  const std::string plot = (std::filesystem::path(ctx.out_dir) / "signs_map.png").string();
  sim::SimulatorOptions so;
  auto plot_sim = sim::Simulator::Create(*office, so);
  if (!plot_sim) return std::unexpected(plot_sim.error());
  if (auto s = PlotPathsOnGrid(
          (*plot_sim)->StaticOccupancy(),
          {{"truth", truth_kf, 40, 160, 40}, {"SLAM", traj, 200, 60, 0}},
          "signs: office tour, mapped door signs (blue squares) vs truth (green)", plot, sc.polys);
      !s)
    return std::unexpected(s.error());
  res.plots.push_back(plot);

  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.json = {{"experiment", "signs"},
              {"seed", ctx.seed},
              {"quick", ctx.quick},
              {"model_file", model},
              {"held_out", HeldOutJson(*held)},
              {"office_tour", OfficeTourJson(ctx, *tour, sc, ate)},
              {"wall_time_s", wall}};
  AddTableAndChecks(*held, *tour, sc, ate, &res);
  return res;
}

}  // namespace semnav::eval
