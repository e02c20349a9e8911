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
  SignTourOptions held;
  held.seed = ctx.seed + 1000;
  held.frame_stride = 2;
  held.duration = ctx.quick ? 50.0 : 95.0;
  DetectionCounts pr;
  long held_frames = 0, reads = 0, exact = 0, unread = 0;
  double observe_ms = 0;
  nlohmann::json misreads = nlohmann::json::array();
  auto st = RunSignTour(
      *hall, HallSignLoop(), held, nullptr,
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>& scan) -> Status {
        ++held_frames;
        const auto t0 = std::chrono::steady_clock::now();
        auto rep = observer->Observe(f, scan ? &*scan : nullptr);
        observe_ms += Ms(t0);
        if (!rep) return std::unexpected(rep.error());
        const auto truth = sim.SignsInView();
        const auto match = ScoreDetections(rep->detections, truth, f.intrinsics, min_h, &pr);
        for (size_t d = 0; d < match.size(); ++d) {
          if (match[d] < 0) continue;
          ++reads;
          const std::string want = TruthText(truth[match[d]]);
          const auto& r = rep->readings[d];
          if (!r) {
            ++unread;
          } else if (r->text == want) {
            ++exact;
          } else if (misreads.size() < 20) {
            misreads.push_back({{"truth", want}, {"read", r->text}, {"confidence", r->confidence}});
          }
        }
        return OkStatus();
      });
  if (!st) return std::unexpected(st.error());
  const double ocr_rate = reads ? static_cast<double>(exact) / reads : 0.0;

  // 2. The office tour, mapped.
  SignTourOptions tour;
  tour.seed = ctx.seed;
  tour.frame_stride = 2;
  tour.duration = ctx.quick ? 90.0 : 215.0;
  auto slam_or = slam::SemanticSlam::Create({});
  if (!slam_or) return std::unexpected(slam_or.error());
  slam::SemanticSlam& slam = *slam_or;
  mapping::LineExtractionOptions lopt;
  lopt.max_range = 8.0;
  std::uint64_t line_seed = 1;
  std::vector<Pose2> truth_kf;
  std::map<int, long> seen_detectable;  // door index -> frames where it was detectable
  long tour_frames = 0, sign_measurements = 0, laser_ranged = 0;
  double tour_observe_ms = 0;
  int contacts = 0;
  st = RunSignTour(
      *office, OfficeSignLoop(ctx.quick), tour,
      [&](const sim::Simulator& sim) -> Status {
        slam.AddOdometry(sim.odometry());
        return OkStatus();
      },
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>& scan) -> Status {
        ++tour_frames;
        for (const auto& s : sim.SignsInView())
          if (Detectable(s, f.intrinsics, min_h)) seen_detectable[s.door]++;
        if (scan && slam.KeyframeDue()) {
          const auto lines = mapping::ExtractLines(*scan, lopt, line_seed++);
          if (auto s = slam.AddKeyframeMeasurements(f.stamp, {}, lines); !s) return s;
          truth_kf.push_back(sim.true_pose());
        }
        if (truth_kf.empty()) return OkStatus();
        const auto t0 = std::chrono::steady_clock::now();
        auto rep = observer->Observe(f, scan ? &*scan : nullptr);
        tour_observe_ms += Ms(t0);
        if (!rep) return std::unexpected(rep.error());
        std::vector<slam::DoorSignObservation> obs;
        for (const auto& m : rep->measurements) {
          obs.push_back(m.ToObservation());
          laser_ranged += m.range_from_laser;
        }
        sign_measurements += static_cast<long>(obs.size());
        if (!obs.empty())
          if (auto r = slam.AddDoorSigns(obs); !r) return std::unexpected(r.error());
        return OkStatus();
      },
      &contacts);
  if (!st) return std::unexpected(st.error());
  if (auto s = slam.SolveFull(); !s) return std::unexpected(s.error());

  // Mapped door signs against the world's signs.
  const auto landmarks = slam.Landmarks();
  std::vector<const slam::Landmark*> mapped;
  for (const auto& l : landmarks)
    if (l.kind == slam::LandmarkKind::kDoorSign) mapped.push_back(&l);
  std::vector<bool> claimed(mapped.size(), false);
  nlohmann::json per_sign = nlohmann::json::array();
  bool all_ok = true;
  int expected = 0, correct = 0;
  double max_err = 0;
  std::vector<PlotPolygon> polys;
  for (size_t d = 0; d < office->doors.size(); ++d) {
    if (!office->doors[d].sign) continue;
    const sim::DoorSign& s = *office->doors[d].sign;
    const Eigen::Vector3d truth = PlateCentre(s);
    const std::string want = TruthText(s);
    const bool in_tour = seen_detectable.count(static_cast<int>(d)) > 0;
    std::vector<int> near;
    for (size_t i = 0; i < mapped.size(); ++i)
      if ((mapped[i]->point - truth).head<2>().norm() < 1.5) {
        near.push_back(static_cast<int>(i));
        claimed[i] = true;
      }
    nlohmann::json j = {{"door", office->doors[d].name},
                        {"truth_text", want},
                        {"truth_position", {truth.x(), truth.y(), truth.z()}},
                        {"frames_detectable", in_tour ? seen_detectable[static_cast<int>(d)] : 0},
                        {"landmarks_within_1.5m", near.size()}};
    PlotPolygon t;  // truth: a green diamond, under the mapped sign's square
    const Eigen::Vector2d tc = truth.head<2>();
    t.points = {tc + Eigen::Vector2d(-0.25, 0), tc + Eigen::Vector2d(0, 0.25),
                tc + Eigen::Vector2d(0.25, 0), tc + Eigen::Vector2d(0, -0.25)};
    t.b = 0, t.g = 160, t.r = 0;
    polys.push_back(t);
    bool ok = false;
    if (!near.empty()) {
      const slam::Landmark& l = *mapped[near.front()];
      const double err = (l.point - truth).norm();
      ok = near.size() == 1 && l.text == want && err < 0.3;
      j["landmark_id"] = l.id;
      j["text"] = l.text;
      j["position"] = {l.point.x(), l.point.y(), l.point.z()};
      j["error_m"] = err;
      j["observations"] = l.observations;
      max_err = std::max(max_err, err);
      PlotPolygon p;
      const Eigen::Vector2d c = l.point.head<2>();
      p.points = {c + Eigen::Vector2d(-0.12, -0.12), c + Eigen::Vector2d(0.12, -0.12),
                  c + Eigen::Vector2d(0.12, 0.12), c + Eigen::Vector2d(-0.12, 0.12)};
      p.b = 200, p.g = 60, p.r = 20;
      polys.push_back(p);
    }
    j["expected_in_tour"] = in_tour;
    j["mapped_once_right_text_within_0.3m"] = ok;
    if (in_tour) {
      ++expected;
      correct += ok;
      all_ok = all_ok && ok;
    }
    per_sign.push_back(j);
  }
  nlohmann::json extra = nlohmann::json::array();
  for (size_t i = 0; i < mapped.size(); ++i)
    if (!claimed[i])
      extra.push_back(
          {{"id", mapped[i]->id},
           {"text", mapped[i]->text},
           {"position", {mapped[i]->point.x(), mapped[i]->point.y(), mapped[i]->point.z()}}});

  const auto traj = slam.Trajectory();
  double se = 0;
  for (size_t k = 0; k < traj.size() && k < truth_kf.size(); ++k)
    se += std::pow(traj[k].x - truth_kf[k].x, 2) + std::pow(traj[k].y - truth_kf[k].y, 2);
  const double ate = std::sqrt(se / std::max<size_t>(1, traj.size()));
  const auto calib = slam.CameraCalibration();

  std::filesystem::create_directories(ctx.out_dir);
  ExperimentResult res;
  const std::string plot = (std::filesystem::path(ctx.out_dir) / "signs_map.png").string();
  sim::SimulatorOptions so;
  auto plot_sim = sim::Simulator::Create(*office, so);
  if (!plot_sim) return std::unexpected(plot_sim.error());
  if (auto s = PlotPathsOnGrid(
          (*plot_sim)->StaticOccupancy(),
          {{"truth", truth_kf, 40, 160, 40}, {"SLAM", traj, 200, 60, 0}},
          "signs: office tour, mapped door signs (blue squares) vs truth (green)", plot, polys);
      !s)
    return std::unexpected(s.error());
  res.plots.push_back(plot);

  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.json = {
      {"experiment", "signs"},
      {"seed", ctx.seed},
      {"quick", ctx.quick},
      {"model_file", model},
      {"held_out",
       {{"world", "sim/worlds/signs_hall.json"},
        {"seed", held.seed},
        {"frames", held_frames},
        {"detection",
         {{"true_positives", pr.tp},
          {"false_positives", pr.fp},
          {"detectable_signs", pr.truth},
          {"ignored", pr.ignored},
          {"precision", pr.precision()},
          {"recall", pr.recall()}}},
        {"ocr",
         {{"detected_signs", reads},
          {"exact_match", exact},
          {"unread", unread},
          {"exact_match_rate", ocr_rate},
          {"misreads", misreads}}},
        {"observe_ms_per_frame", held_frames ? observe_ms / held_frames : 0.0}}},
      {"office_tour",
       {{"seed", tour.seed},
        {"duration_s", tour.duration},
        {"quick_loop", ctx.quick},
        {"frames_observed", tour_frames},
        {"keyframes", traj.size()},
        {"contacts", contacts},
        {"sign_measurements", sign_measurements},
        {"laser_ranged_measurements", laser_ranged},
        {"door_sign_landmarks", mapped.size()},
        {"signs", per_sign},
        {"extra_landmarks", extra},
        {"signs_expected", expected},
        {"signs_correct", correct},
        {"max_error_m", max_err},
        {"ate_rmse_m", ate},
        {"camera_calibration", {calib(0), calib(1), calib(2), calib(3), calib(4), calib(5)}},
        {"observe_ms_per_frame", tour_frames ? tour_observe_ms / tour_frames : 0.0}}},
      {"wall_time_s", wall}};
  res.table = {
      {"held-out detection precision / recall", FixedPoint(pr.precision()) + " / " +
                                                    FixedPoint(pr.recall()) + " (" +
                                                    std::to_string(pr.truth) + " detectable)"},
      {"held-out OCR exact match on detected signs",
       FixedPoint(ocr_rate) + " (" + std::to_string(exact) + "/" + std::to_string(reads) + ")"},
      {"office: signs mapped once, right text, < 0.3 m",
       std::to_string(correct) + " / " + std::to_string(expected)},
      {"office: door-sign landmarks (extra)",
       std::to_string(mapped.size()) + " (" + std::to_string(extra.size()) + ")"},
      {"office: max sign error (m)", FixedPoint(max_err)},
      {"office: keyframe ATE (m)", FixedPoint(ate)},
      {"observe ms per frame (hall / office)",
       FixedPoint(held_frames ? observe_ms / held_frames : 0.0, 1) + " / " +
           FixedPoint(tour_frames ? tour_observe_ms / tour_frames : 0.0, 1)}};
  for (const auto& j : per_sign)
    if (j.contains("error_m"))
      res.table.push_back({"  " + j["truth_text"].get<std::string>(),
                           "'" + j["text"].get<std::string>() + "' " +
                               FixedPoint(j["error_m"].get<double>()) + " m"});
  res.checks.push_back({"every office sign of the tour mapped once, right text, < 0.3 m",
                        all_ok && expected > 0,
                        std::to_string(correct) + "/" + std::to_string(expected)});
  res.checks.push_back(
      {"no extra door-sign landmarks", extra.empty(), std::to_string(extra.size())});
  res.checks.push_back(
      {"held-out detector precision >= 0.9", pr.precision() >= 0.9, FixedPoint(pr.precision())});
  res.checks.push_back(
      {"held-out detector recall >= 0.8", pr.recall() >= 0.8, FixedPoint(pr.recall())});
  res.checks.push_back({"held-out OCR exact match >= 0.6", ocr_rate >= 0.6, FixedPoint(ocr_rate)});
  return res;
}

}  // namespace semnav::eval
