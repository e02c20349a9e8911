// semnav-eval train-detectors: trains the laser leg and torso detectors (paper §4.1) on simulated
// scans labelled by simulator ground truth, writes the parameter file (DIR/people_detectors.txt;
// `--out config` refreshes the shipped config/people_detectors.txt) and train-detectors.json,
// and reports precision/recall on HELD-OUT scans of a different world and seed. The full run
// (not --quick) at seed 1 must write the shipped file byte for byte (the simulator is seeded).
//   training: sim/worlds/people_hall.json (8 people walking/standing/turning, tables, poles),
//             seed = --seed, robot turning in place at the hall centre
//   held-out: the office world (sim/worlds/office.json, built in), seed = --seed + 1000, robot
//             driving the smoke loop
// Segment labels: a front-scan segment is a leg if its centroid is within 0.1 m of a true leg
// centre, background if farther than 0.3 m from every leg (in between: ignored); a back-scan
// segment is a torso if its centroid is within 0.2 m of a true torso centre, background if
// farther than 0.5 m. Model: mean and variance of the positives' features, weight = 1/variance,
// threshold = the score maximizing segment-level F1 on the training set.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "eval/experiment.h"
#include "eval/people_train.h"
#include "eval/scripted_driver.h"
#include "semnav/core/people/laser_detectors.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {
namespace {

using people::FeatureModel;

using Sample = FeatureSample;

// Legs: squared Mahalanobis distance (full covariance) instead of the diagonal weighted sum.
constexpr bool kFullCovariance = true;

// Per-person visibility in a scan: number of returns near the person's legs / torso.
int ReturnsNear(const LaserScan& scan, const Pose2& robot, const Eigen::Vector2d& c,
                double radius) {
  int n = 0;
  const Pose2 sensor = Compose(robot, scan.mount);
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    if (!std::isfinite(r)) continue;
    const double a = scan.BeamAngle(i);
    const Eigen::Vector2d p = TransformPoint(sensor, {r * std::cos(a), r * std::sin(a)});
    n += (p - c).norm() <= radius;
  }
  return n;
}

struct PrCounts {
  long tp = 0, fp = 0, fn = 0, truth = 0;
  double precision() const { return tp + fp ? double(tp) / (tp + fp) : 1.0; }
  double recall() const { return truth ? double(tp) / truth : 1.0; }
  nlohmann::json Json() const {
    return {{"true_positives", tp},    {"false_positives", fp},    {"false_negatives", fn},
            {"visible_people", truth}, {"precision", precision()}, {"recall", recall()}};
  }
};

// Greedy nearest matching of detections (map frame) to visible people; detections near an
// invisible (occluded) person are neither true nor false positives.
void ScorePeople(const std::vector<Eigen::Vector2d>& dets,
                 const std::vector<Eigen::Vector2d>& people, const std::vector<bool>& visible,
                 double gate, PrCounts* c) {
  std::vector<bool> used(people.size(), false);
  for (const auto& d : dets) {
    int best = -1;
    double bd = gate;
    for (size_t j = 0; j < people.size(); ++j) {
      if (used[j]) continue;
      const double dist = (people[j] - d).norm();
      if (dist <= bd) bd = dist, best = static_cast<int>(j);
    }
    if (best < 0) {
      ++c->fp;
    } else {
      used[best] = true;
      if (visible[best]) ++c->tp;
    }
  }
  for (size_t j = 0; j < people.size(); ++j)
    if (visible[j]) {
      ++c->truth;
      if (!used[j]) ++c->fn;
    }
}

struct RunSpec {
  sim::World world;
  std::uint64_t seed;
  double duration;
  bool drive_loop;  // smoke loop (office) vs turning in place
};

// Steps a simulation and calls `on_front(scan, sim)` / `on_back(scan, sim)` for every scan.
template <typename Front, typename Back>
Status RunSim(const RunSpec& spec, Front on_front, Back on_back) {
  sim::SimulatorOptions options;
  options.seed = spec.seed;
  options.enable_camera = false;
  options.enable_skeletons = false;
  auto simulator = sim::Simulator::Create(spec.world, options);
  if (!simulator) return std::unexpected(simulator.error());
  sim::Simulator& sim = **simulator;
  std::optional<ScriptedDriver> driver;
  if (spec.drive_loop) {
    auto d = ScriptedDriver::Create(SmokeLoop(), sim.StaticOccupancy(), spec.world.robot.radius);
    if (!d) return std::unexpected(d.error());
    driver = *d;
  }
  while (sim.time() < spec.duration - 1e-9) {
    sim.SetCommand(driver ? driver->Command(sim.true_pose(), sim.true_velocity(), options.dt)
                          : Twist2{0.0, 0.35});
    sim.Step();
    if (auto s = sim.TakeFrontScan()) on_front(*s, sim);
    if (auto s = sim.TakeBackScan()) on_back(*s, sim);
  }
  return OkStatus();
}

// Visibility rule of the held-out evaluation: >= 3 returns near the feet, within 8 m.
bool LegsVisible(const LaserScan& scan, const Pose2& robot, const Eigen::Vector2d& left,
                 const Eigen::Vector2d& right, const Eigen::Vector2d& centre) {
  const int n = ReturnsNear(scan, robot, left, 0.09) + ReturnsNear(scan, robot, right, 0.09);
  return n >= 3 && (centre - Eigen::Vector2d(robot.x, robot.y)).norm() < 8.0;
}

// One training front scan: its scored candidates and the ground truth.
struct TrainScan {
  Pose2 robot;
  double stamp = 0.0;
  std::vector<people::LegCandidate> candidates;
  std::vector<Eigen::Vector2d> people;
  std::vector<bool> visible;
};

// The leg threshold is chosen for the detector's actual output: the full pipeline (score ->
// accept -> pair legs / single-leg fallback) is run on the TRAINING scans for candidate
// thresholds (quantiles of the training positives' scores) and the one maximizing the smaller of
// person-level precision and recall on the training world is kept. Nothing held-out is used.
Result<double> PersonLevelLegThreshold(const people::LegDetectorOptions& opt,
                                       const FeatureModel& model,
                                       const std::vector<Sample>& samples,
                                       const std::vector<TrainScan>& scans,
                                       nlohmann::json* report) {
  std::vector<double> pos;
  for (const auto& s : samples)
    if (s.positive) pos.push_back(model.Score(s.f));
  std::sort(pos.begin(), pos.end());
  if (pos.empty()) return model.threshold;
  double best_f1 = -1.0, best_t = model.threshold, best_p = 0.0, best_r = 0.0;
  for (int q = 500; q <= 995; q += 5) {
    const double t = pos[std::min(pos.size() - 1, pos.size() * q / 1000)] * (1.0 + 1e-9) + 1e-12;
    FeatureModel m = model;
    m.threshold = t;
    auto det = people::LegDetector::Create(opt, m);
    if (!det) return std::unexpected(det.error());
    PrCounts pr;
    for (const auto& sc : scans) {
      std::vector<people::LegCandidate> acc;
      for (const auto& c : sc.candidates)
        if (m.Score(c.feature_vector) <= t)
          acc.push_back(c), acc.back().score = m.Score(c.feature_vector);
      std::vector<Eigen::Vector2d> dets;
      for (const auto& d : det->PairLegs(acc, sc.stamp))
        dets.push_back(TransformPoint(sc.robot, d.position));
      ScorePeople(dets, sc.people, sc.visible, 0.4, &pr);
    }
    const double p = pr.precision(), r = pr.recall();
    const double f1 = std::min(p, r);  // balanced: the expectations bound both P and R
    if (f1 > best_f1) best_f1 = f1, best_t = t, best_p = p, best_r = r;
  }
  (*report)["segment_f1_threshold"] = model.threshold;
  (*report)["threshold"] = best_t;
  (*report)["threshold_rule"] =
      "max min(precision, recall), person level, on the training scans (pairing included)";
  (*report)["train_person_precision"] = best_p;
  (*report)["train_person_recall"] = best_r;
  (*report)["train_person_f1"] = best_f1;
  return best_t;
}

}  // namespace

people::FeatureModel PlaceholderModel(const std::vector<std::string>& names) {
  return {names,
          std::vector<double>(names.size(), 0.0),
          std::vector<double>(names.size(), 1.0),
          1.0,
          {}};
}

people::FeatureModel FitFeatureModel(const std::vector<FeatureSample>& samples,
                                     const std::vector<std::string>& names, nlohmann::json* report,
                                     bool full_covariance) {
  const size_t k = names.size();
  people::FeatureModel m;
  m.features = names;
  m.mean.assign(k, 0.0);
  m.weight.assign(k, 0.0);
  std::vector<double> var(k, 0.0);
  long npos = 0, nneg = 0;
  for (const auto& s : samples) {
    if (!s.positive) {
      ++nneg;
      continue;
    }
    ++npos;
    for (size_t i = 0; i < k; ++i) m.mean[i] += s.f[i];
  }
  for (auto& v : m.mean) v /= std::max(1L, npos);
  for (const auto& s : samples)
    if (s.positive)
      for (size_t i = 0; i < k; ++i) var[i] += (s.f[i] - m.mean[i]) * (s.f[i] - m.mean[i]);
  for (size_t i = 0; i < k; ++i) {
    var[i] = std::max(var[i] / std::max(1L, npos - 1), 1e-8);
    m.weight[i] = 1.0 / var[i];
  }
  if (full_covariance) {
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(k, k);
    for (const auto& s : samples) {
      if (!s.positive) continue;
      Eigen::VectorXd d(k);
      for (size_t i = 0; i < k; ++i) d(i) = s.f[i] - m.mean[i];
      cov += d * d.transpose();
    }
    cov /= static_cast<double>(std::max(1L, npos - 1));
    for (size_t i = 0; i < k; ++i) cov(i, i) = std::max(cov(i, i), 1e-8) * (1.0 + 1e-3);
    Eigen::MatrixXd prec = cov.ldlt().solve(Eigen::MatrixXd::Identity(k, k));
    prec = 0.5 * (prec + prec.transpose());
    m.precision.assign(prec.data(), prec.data() + k * k);  // symmetric: order irrelevant
    for (size_t i = 0; i < k; ++i)
      for (size_t j = i + 1; j < k; ++j) m.precision[j * k + i] = m.precision[i * k + j];
  }
  // Threshold: maximize F1 over the sorted scores.
  std::vector<std::pair<double, bool>> scored;
  for (const auto& s : samples) scored.push_back({m.Score(s.f), s.positive});
  std::sort(scored.begin(), scored.end());
  long tp = 0, fp = 0;
  double best_f1 = -1, best_t = 1.0, best_p = 0, best_r = 0;
  for (size_t i = 0; i < scored.size(); ++i) {
    (scored[i].second ? tp : fp)++;
    if (i + 1 < scored.size() && scored[i + 1].first == scored[i].first) continue;
    if (!std::isfinite(scored[i].first)) break;
    const double p = double(tp) / (tp + fp), r = double(tp) / std::max(1L, npos);
    const double f1 = p + r > 0 ? 2 * p * r / (p + r) : 0;
    if (f1 > best_f1) {
      best_f1 = f1, best_p = p, best_r = r;
      const double next = i + 1 < scored.size() && std::isfinite(scored[i + 1].first)
                              ? scored[i + 1].first
                              : scored[i].first * 1.01 + 1e-9;
      best_t = 0.5 * (scored[i].first + next);
    }
  }
  m.threshold = std::max(best_t, 1e-6);
  nlohmann::json stddev = nlohmann::json::array();
  for (double v : var) stddev.push_back(std::sqrt(v));
  *report = {
      {"distance", full_covariance ? "mahalanobis (full covariance)" : "weighted sum (diagonal)"},
      {"positives", npos},
      {"negatives", nneg},
      {"features", names},
      {"mean", m.mean},
      {"stddev", stddev},
      {"threshold", m.threshold},
      {"segment_precision", best_p},
      {"segment_recall", best_r},
      {"segment_f1", best_f1}};
  return m;
}

namespace {

// Segments and scans collected on the training run.
struct TrainingData {
  std::vector<Sample> leg_samples, torso_samples;
  std::vector<TrainScan> leg_scans;
  long front_scans = 0, back_scans = 0;
};

// Runs the training simulation and labels every front (leg) and back (torso) segment.
Status CollectTraining(const EvalContext& ctx, const RunSpec& train,
                       const people::LegDetectorOptions& leg_opt,
                       const people::TorsoDetectorOptions& torso_opt, TrainingData& data) {
  // Candidates are scored with a placeholder model while collecting features.
  const FeatureModel dummy_legs = PlaceholderModel(kSimLegFeatures);
  FeatureModel dummy_torso{{},
                           std::vector<double>(people::kTorsoFeatureCount, 0.0),
                           std::vector<double>(people::kTorsoFeatureCount, 1.0),
                           1.0,
                           {}};
  auto leg_collect = people::LegDetector::Create(leg_opt, dummy_legs);
  auto torso_collect = people::TorsoDetector::Create(torso_opt, dummy_torso);
  if (!leg_collect) return std::unexpected(leg_collect.error());
  if (!torso_collect) return std::unexpected(torso_collect.error());

  return RunSim(
      train,
      [&](const LaserScan& scan, const sim::Simulator& sim) {
        if (ctx.quick && data.front_scans % 2) {  // quick: every other scan
          ++data.front_scans;
          return;
        }
        ++data.front_scans;
        const Pose2 robot = sim.true_pose();
        const auto truth = sim.people();
        TrainScan ts;
        ts.robot = robot;
        ts.stamp = scan.stamp;
        for (const auto& t : truth) {
          ts.people.push_back(0.5 * (t.left_foot + t.right_foot));
          ts.visible.push_back(
              LegsVisible(scan, robot, t.left_foot, t.right_foot, ts.people.back()));
        }
        ts.candidates = leg_collect->Candidates(scan);
        data.leg_scans.push_back(ts);
        for (const auto& c : ts.candidates) {
          const Eigen::Vector2d p = TransformPoint(robot, c.centroid);
          double dmin = 1e9;
          for (const auto& t : truth)
            dmin = std::min({dmin, (t.left_foot - p).norm(), (t.right_foot - p).norm()});
          if (dmin > 0.1 && dmin < 0.3) continue;
          data.leg_samples.push_back({c.feature_vector, dmin <= 0.1});
        }
      },
      [&](const LaserScan& scan, const sim::Simulator& sim) {
        ++data.back_scans;
        const Pose2 robot = sim.true_pose();
        const auto truth = sim.people();
        for (const auto& c : torso_collect->Candidates(scan)) {
          // Label by the segment centroid (the candidate position is the ellipse centre).
          const Eigen::Vector2d p = TransformPoint(robot, c.position);
          double dmin = 1e9;
          for (const auto& t : truth)
            dmin = std::min(dmin, (Eigen::Vector2d(t.pose.x, t.pose.y) - p).norm());
          if (dmin > 0.2 && dmin < 0.5) continue;
          // Failed ellipse fits are background by construction (never accepted).
          std::vector<double> f =
              c.ellipse_ok ? c.features : std::vector<double>(people::kTorsoFeatureCount, NAN);
          data.torso_samples.push_back({f, dmin <= 0.2 && c.ellipse_ok});
        }
      });
}

// Fits the leg and torso models into params (reports into leg_report / torso_report) and
// writes them to DIR/people_detectors.txt; returns that path.
Result<std::string> FitAndSaveModels(const EvalContext& ctx,
                                     const people::LegDetectorOptions& leg_opt,
                                     const TrainingData& data, people::DetectorParams& params,
                                     nlohmann::json& leg_report, nlohmann::json& torso_report) {
  // NaN feature rows (failed fits) are excluded from the fit but scored as +inf.
  std::vector<Sample> torso_fit;
  for (const auto& s : data.torso_samples)
    if (std::isfinite(s.f[0])) torso_fit.push_back(s);
  const std::vector<std::string> torso_names(std::begin(people::kTorsoFeatureNames),
                                             std::end(people::kTorsoFeatureNames));
  params.models["legs"] =
      FitFeatureModel(data.leg_samples, kSimLegFeatures, &leg_report, kFullCovariance);
  {
    auto t = PersonLevelLegThreshold(leg_opt, params.models["legs"], data.leg_samples,
                                     data.leg_scans, &leg_report);
    if (!t) return std::unexpected(t.error());
    params.models["legs"].threshold = *t;
  }
  params.models["torso"] = FitFeatureModel(torso_fit, torso_names, &torso_report);
  torso_report["failed_ellipse_fits"] =
      static_cast<long>(data.torso_samples.size() - torso_fit.size());
  // The real scanner (0.352 deg, 11 m) has its own random-forest leg model: `semnav-eval
  // train-legs` (legs.cpp), config/legs_forest.yml.
  std::filesystem::create_directories(ctx.out_dir);
  const std::string params_path =
      (std::filesystem::path(ctx.out_dir) / "people_detectors.txt").string();
  if (auto s = people::SaveDetectorParams(params, params_path); !s)
    return std::unexpected(s.error());
  return params_path;
}

// Person-level counts of the held-out run.
struct HeldOutCounts {
  PrCounts leg_pr, torso_pr;
  long front = 0, back = 0;
};

// Reloads the written parameter file and scores its detectors on the held-out run.
Status EvaluateHeldOut(const RunSpec& held, const std::string& params_path,
                       const people::LegDetectorOptions& leg_opt,
                       const people::TorsoDetectorOptions& torso_opt, HeldOutCounts& ho) {
  // Reload what was written: the held-out evaluation uses exactly the file's contents.
  auto loaded = people::LoadDetectorParams(params_path);
  if (!loaded) return std::unexpected(loaded.error());
  auto legs = people::LegDetector::Create(leg_opt, *loaded->Get("legs"));
  auto torso = people::TorsoDetector::Create(torso_opt, *loaded->Get("torso"));
  if (!legs) return std::unexpected(legs.error());
  if (!torso) return std::unexpected(torso.error());

  return RunSim(
      held,
      [&](const LaserScan& scan, const sim::Simulator& sim) {
        ++ho.front;
        const Pose2 robot = sim.true_pose();
        std::vector<Eigen::Vector2d> dets, truth;
        std::vector<bool> visible;
        for (const auto& d : legs->Detect(scan)) dets.push_back(TransformPoint(robot, d.position));
        for (const auto& t : sim.people()) {
          truth.push_back(0.5 * (t.left_foot + t.right_foot));
          visible.push_back(LegsVisible(scan, robot, t.left_foot, t.right_foot, truth.back()));
        }
        ScorePeople(dets, truth, visible, 0.4, &ho.leg_pr);
      },
      [&](const LaserScan& scan, const sim::Simulator& sim) {
        ++ho.back;
        const Pose2 robot = sim.true_pose();
        std::vector<Eigen::Vector2d> dets, truth;
        std::vector<bool> visible;
        for (const auto& d : torso->Detect(scan)) dets.push_back(TransformPoint(robot, d.position));
        for (const auto& t : sim.people()) {
          truth.push_back({t.pose.x, t.pose.y});
          visible.push_back(ReturnsNear(scan, robot, truth.back(), 0.26) >= 5 &&
                            (truth.back() - Eigen::Vector2d(robot.x, robot.y)).norm() < 8.0);
        }
        ScorePeople(dets, truth, visible, 0.4, &ho.torso_pr);
      });
}

// The printed table and the held-out checks.
void ReportTrainDetectors(people::DetectorParams& params, const nlohmann::json& leg_report,
                          const nlohmann::json& torso_report, const HeldOutCounts& ho,
                          ExperimentResult& res) {
  const PrCounts& leg_pr = ho.leg_pr;
  const PrCounts& torso_pr = ho.torso_pr;
  auto fmt = [](double v) {
    std::ostringstream o;
    o.precision(4);
    o << v;
    return o.str();
  };
  res.table = {
      {"train legs +/- segments", std::to_string(leg_report["positives"].get<long>()) + " / " +
                                      std::to_string(leg_report["negatives"].get<long>())},
      {"train legs threshold", fmt(params.models["legs"].threshold)},
      {"train legs segment P/R",
       fmt(leg_report["segment_precision"]) + " / " + fmt(leg_report["segment_recall"])},
      {"train torso +/- segments", std::to_string(torso_report["positives"].get<long>()) + " / " +
                                       std::to_string(torso_report["negatives"].get<long>())},
      {"train torso threshold", fmt(params.models["torso"].threshold)},
      {"train torso segment P/R",
       fmt(torso_report["segment_precision"]) + " / " + fmt(torso_report["segment_recall"])},
      {"held-out legs person P/R", fmt(leg_pr.precision()) + " / " + fmt(leg_pr.recall()) + " (" +
                                       std::to_string(leg_pr.truth) + " visible)"},
      {"held-out torso person P/R", fmt(torso_pr.precision()) + " / " + fmt(torso_pr.recall()) +
                                        " (" + std::to_string(torso_pr.truth) + " visible)"},
  };
  res.checks.push_back(
      {"held-out legs precision >= 0.9", leg_pr.precision() >= 0.9, fmt(leg_pr.precision())});
  res.checks.push_back(
      {"held-out legs recall >= 0.9", leg_pr.recall() >= 0.9, fmt(leg_pr.recall())});
  res.checks.push_back(
      {"held-out torso precision >= 0.9", torso_pr.precision() >= 0.9, fmt(torso_pr.precision())});
  res.checks.push_back(
      {"held-out torso recall >= 0.9", torso_pr.recall() >= 0.9, fmt(torso_pr.recall())});
}

}  // namespace

Result<ExperimentResult> RunTrainDetectors(const EvalContext& ctx) {
  ExperimentResult res;
  auto hall = sim::LoadWorldFile(std::string(SEMNAV_SOURCE_DIR) + "/sim/worlds/people_hall.json");
  if (!hall) return std::unexpected(hall.error());
  auto office = sim::ParseWorld(sim::DefaultWorldJson());
  if (!office) return std::unexpected(office.error());

  const people::LegDetectorOptions leg_opt;
  const people::TorsoDetectorOptions torso_opt;
  TrainingData data;
  const RunSpec train{*hall, ctx.seed, ctx.quick ? 30.0 : 90.0, false};
  if (auto st = CollectTraining(ctx, train, leg_opt, torso_opt, data); !st)
    return std::unexpected(st.error());

  nlohmann::json leg_report, torso_report;
  people::DetectorParams params;
  // Read before `--out config` overwrites it.
  const std::string shipped = ReadFileBytes(SEMNAV_SOURCE_DIR "/config/people_detectors.txt");
  auto params_path = FitAndSaveModels(ctx, leg_opt, data, params, leg_report, torso_report);
  if (!params_path) return std::unexpected(params_path.error());

  // Held-out: the office, another seed, the robot driving the smoke loop.
  HeldOutCounts ho;
  const RunSpec held{*office, ctx.seed + 1000, ctx.quick ? 40.0 : 120.0, true};
  if (auto st = EvaluateHeldOut(held, *params_path, leg_opt, torso_opt, ho); !st)
    return std::unexpected(st.error());

  res.json = {{"training",
               {
                   {"world", "sim/worlds/people_hall.json"},
                   {"seed", ctx.seed},
                   {"duration_s", train.duration},
                   {"front_scans", data.front_scans},
                   {"back_scans", data.back_scans},
                   {"legs", leg_report},
                   {"torso", torso_report},
               }},
              {"held_out",
               {{"world", "office (sim/worlds/office.json)"},
                {"seed", held.seed},
                {"duration_s", held.duration},
                {"front_scans", ho.front},
                {"back_scans", ho.back},
                {"legs_person_level", ho.leg_pr.Json()},
                {"torso_person_level", ho.torso_pr.Json()},
                {"match_gate_m", 0.4},
                {"visibility_range_m", 8.0}}},
              {"params_file", *params_path}};
  ReportTrainDetectors(params, leg_report, torso_report, ho, res);
  if (!ctx.quick && ctx.seed == 1)  // the shipped parameters' run
    res.checks.push_back(ShippedFileCheck("people_detectors.txt", shipped,
                                          ReadFileBytes(*params_path),
                                          "semnav-eval train-detectors --out config"));
  return res;
}

}  // namespace semnav::eval
