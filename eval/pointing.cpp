// semnav-eval pointing (Cosgun & Christensen §5.2, Fig. 10): the object separation test. Two
// cans stand side by side on a table between the robot and the user; their separation (the gap
// between the cans, edge to edge: the paper could not go below 2 cm "because of the limitations
// of our perception system", which only makes sense for a gap) runs 2..15 cm in 1 cm steps and
// 15..30 cm in 5 cm steps; at each separation the user points five times at each can.
//
// The user is the simulator's per-user pointing model (sim/pointing_user.h) with a fresh seed:
// its bias and spread are drawn from the population, never given to the estimator, and it is
// never one of the training users of `semnav-eval train-pointing` (disjoint seed ranges,
// pointing_scene.h; checked). The robot side is the core only: skeleton frames ->
// PointingDetector (armed for each gesture, as when a labeling request waits) ->
// PointingEstimator, for both rays. The can centres are the simulator's ground truth (the paper
// segmented them from the point cloud); the robot stands still at its true pose (base = map).
//
// Estimators (the same gestures scored by each; JSON "methods"/<ray>/<estimator>):
//  - "trained_gravity_frame" (the checks and the Fig. 10 plots): the estimator's defaults (the
//    gravity-aligned hand frame, pointing.h) with config/pointing_stats.txt, the statistics
//    measured on the six training users by `semnav-eval train-pointing`;
//  - "trained_paper_frame": the paper's angle-axis hand frame with the statistics measured in
//    that frame on the same training gestures (config/pointing_stats_sensor_z.txt);
//  - "table2_paper_frame": the paper's frame with the paper's own Table 2 numbers
//    (config/pointing_stats_table2.txt), the configuration before the deviation;
//  - "trained_gravity_frame_literal_s": the first with the paper's S = diag(sigma) read
//    literally (sigmas in degrees; the estimator's S is diag(sigma^2)).
//
// Output pointing.json: per method, estimator and separation the D_mah of the intended and of
// the other can, corrected and uncorrected (mean over the 10 gestures, and each gesture), the
// fraction flagged ambiguous / chosen correctly / none; pointing_elbow_hand.png and
// pointing_head_hand.png like Fig. 10 (intended green, other red, solid corrected, dashed
// uncorrected); per separation also the fraction of gestures whose OTHER can is within D_thresh
// as well (the paper's §5.2 reading of ambiguity; the ratio test of §4.2 flags a subset). Checks
// on this user (the paper's first two observations, on the per-separation means that Fig. 10
// plots): the intended can has the lower D_mah at every separation; its corrected D_mah is below
// D_thresh = 2 at every separation. The third ("ambiguous only at 2 cm,
// none from 3 cm") is reported, not checked: no estimator with Table 2's sigma can meet it.
//
// The population check ("population_check", "paper_claims", pointing_ambiguity_<ray>.png):
// users drawn from the simulator's Table 2 population, another user for every gesture
// (SeparationCheckOptions::users_quick per separation with --quick, users without), scored by
// the estimator with S = diag(sigma^2) and with the literal S = diag(sigma), against the
// prediction of pointing_prediction.h (numerical integration over the population's error, not
// sampling): per ray, row and separation, and over all separations, the fractions flagged
// ambiguous, with the intended can chosen, and with the intended can within D_thresh, each
// within the binomial acceptance bounds of the predicted probability (its range over the
// population's sigma x (1 -+ 7%)), at a family false-alarm probability of 1% (Bonferroni). Also
// reported: the separation from which the predicted ambiguous fraction stays below 1%.
//
// Without --quick the one-user test is repeated for 20 more fresh users to show how typical the
// first one is ("users_sweep", with each user's largest flagged separation). Ablations
// (NAME=VALUE; the checks are meant for the defaults): users=N (sweep), sample_users=N (the
// population check, per separation), sim.between_user_fraction=F, estimator.ambiguity_ratio=R,
// prediction.grid_step_deg=D, prediction.spread_nodes=N.
#include "semnav/core/gesture/pointing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "eval/pointing_prediction.h"
#include "eval/pointing_scene.h"

#ifndef SEMNAV_CONFIG_DIR
#define SEMNAV_CONFIG_DIR "config"
#endif

namespace semnav::eval {
namespace {

using gesture::PointingDecision;
using gesture::PointingMethod;

constexpr double kDeg = M_PI / 180.0;
constexpr double kCanRadius = 0.033;  // m (sim default can)
constexpr double kCanHeight = 0.122;  // m
// The scene is pointing_scene.h's; the cans stand side by side (along y) in the middle of the
// table, 0.75 m in front of the user (training target_2 of config/pointing_stats.txt).
namespace ps = pointing_scene;
namespace pp = pointing_prediction;
constexpr int kGesturesPerCan = 5;
constexpr int kSweepUsers = 20;
constexpr std::uint64_t kUserSeed = 20250;  // fresh users: pointing_seed = kUserSeed + ctx.seed

std::vector<double> Separations() {
  std::vector<double> s;
  for (int cm = 2; cm <= 15; ++cm) s.push_back(cm / 100.0);
  for (int cm = 20; cm <= 30; cm += 5) s.push_back(cm / 100.0);
  return s;
}

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

Result<sim::World> MakeWorld(double separation) {
  const double y = 0.5 * separation + kCanRadius;
  return ps::MakeWorld({{"can_0", {ps::kTableX, y}}, {"can_1", {ps::kTableX, -y}}});
}

constexpr int kEstimators = 4;
struct EstimatorConfig {
  const char* key;    // JSON
  const char* label;  // table rows
  const char* stats_file;
  gesture::HandFrameReference frame;
  // The paper's S = diag(sigma) read literally (sigmas in degrees) instead of diag(sigma^2).
  bool literal_s = false;
};
const std::array<EstimatorConfig, kEstimators> kConfigs = {{
    {"trained_gravity_frame", "", "pointing_stats.txt", gesture::HandFrameReference::kGravity},
    {"trained_paper_frame", " [paper frame, trained]", "pointing_stats_sensor_z.txt",
     gesture::HandFrameReference::kSensorZ},
    {"table2_paper_frame", " [paper frame, Table 2]", "pointing_stats_table2.txt",
     gesture::HandFrameReference::kSensorZ},
    {"trained_gravity_frame_literal_s", " [S = diag(sigma)]", "pointing_stats.txt",
     gesture::HandFrameReference::kGravity, true},
}};
constexpr int kLiteralEstimator = 3;

// One gesture scored by one estimator (index = method).
struct Scores {
  std::array<double, 2> d_int{}, d_oth{}, d_int_unc{}, d_oth_unc{};
  std::array<PointingDecision, 2> decision{};
  std::array<bool, 2> chose_intended{};
  std::array<std::string, 2> category;
  std::array<gesture::PointingAngles, 2> measured{};  // raw angles of the intended can
};

struct GestureResult {
  int target = 0;
  bool detected = false;
  std::array<Scores, kEstimators> by;  // kConfigs order
  sim::GestureAim aim;                 // truth
};

struct SeparationResult {
  double separation = 0;
  std::vector<GestureResult> gestures;
};

struct MethodSummary {  // per separation, means over the detected gestures
  std::vector<double> d_int, d_oth, d_int_unc, d_oth_unc, ambiguous, correct, none;
  std::vector<double> frac_int_lower, frac_int_below;  // per gesture
  // Gestures whose OTHER can is within D_thresh too: the paper's §5.2 reading of ambiguity
  // ("some distances for the unintended object at 2cm separation is also below D_mah < 2"),
  // the precondition of the §4.2 ratio test (`ambiguous` is the ratio test's verdict).
  std::vector<double> frac_oth_below;
};

struct UserRun {
  std::uint64_t pointing_seed = 0;
  sim::PointingStyle style;
  std::vector<SeparationResult> seps;
  int missed = 0;
};

Result<UserRun> RunUser(const EvalContext& ctx, std::uint64_t pointing_seed,
                        const sim::PointingPopulation& population,
                        const std::vector<gesture::PointingEstimator>& estimators,
                        const gesture::PointingDetectorOptions& det_opts,
                        const std::vector<double>& separations) {
  UserRun run;
  run.pointing_seed = pointing_seed;
  for (size_t si = 0; si < separations.size(); ++si) {
    auto world = MakeWorld(separations[si]);
    if (!world) return std::unexpected(world.error());
    // New gesture noise and joint noise at every separation, the same user throughout.
    auto sim = ps::MakeSimulator(*world, ctx.seed * 1000 + si, pointing_seed, population);
    if (!sim) return std::unexpected(sim.error());
    auto& s = **sim;
    run.style = *s.PointingStyleOf(1);
    auto det = gesture::PointingDetector::Create(det_opts);
    if (!det) return std::unexpected(det.error());
    std::array<Eigen::Vector3d, 2> cans;
    for (int k = 0; k < 2; ++k) {
      const auto& obj = s.world().objects[k];
      cans[k] = {obj.center.x(), obj.center.y(), obj.base + 0.5 * kCanHeight};
    }
    SeparationResult sr;
    sr.separation = separations[si];
    for (int g = 0; g < 2 * kGesturesPerCan; ++g) {
      GestureResult gr;
      gr.target = g % 2;  // alternate between the cans
      auto got = ps::PointOnce(&s, &*det, cans[gr.target], &gr.aim);
      if (!got) return std::unexpected(got.error());
      if (!*got) {
        ++run.missed;
        sr.gestures.push_back(gr);
        continue;
      }
      gr.detected = true;
      const gesture::PointingGesture& gm = **got;
      const std::vector<gesture::PointingTarget> targets = {{0, {cans[0]}}, {1, {cans[1]}}};
      for (int e = 0; e < kEstimators; ++e) {
        Scores& sc = gr.by[e];
        for (PointingMethod m : gesture::kPointingMethods) {
          auto est = estimators[e].Estimate(gm, m, targets);
          if (!est) return std::unexpected(est.error());
          const int mi = static_cast<int>(m);
          for (const auto& c : est->ranked) {
            if (c.id == gr.target) {
              sc.d_int[mi] = c.d_mah, sc.d_int_unc[mi] = c.d_mah_uncorrected;
              sc.category[mi] = c.category;
              sc.measured[mi] = c.angles;
            } else {
              sc.d_oth[mi] = c.d_mah, sc.d_oth_unc[mi] = c.d_mah_uncorrected;
            }
          }
          sc.decision[mi] = est->decision;
          sc.chose_intended[mi] =
              est->decision == PointingDecision::kTarget && est->target_id == gr.target;
        }
      }
      sr.gestures.push_back(gr);
    }
    run.seps.push_back(std::move(sr));
  }
  return run;
}

MethodSummary Summarize(const UserRun& run, int e, int mi, double d_thresh) {
  MethodSummary m;
  for (const auto& sr : run.seps) {
    double a = 0, b = 0, c = 0, d = 0, amb = 0, ok = 0, none = 0, lower = 0, below = 0;
    double oth_below = 0;
    int n = 0;
    for (const auto& gr : sr.gestures) {
      if (!gr.detected) continue;
      const Scores& g = gr.by[e];
      ++n;
      a += g.d_int[mi], b += g.d_oth[mi], c += g.d_int_unc[mi], d += g.d_oth_unc[mi];
      amb += g.decision[mi] == PointingDecision::kAmbiguous;
      none += g.decision[mi] == PointingDecision::kNone;
      ok += g.chose_intended[mi];
      lower += g.d_int[mi] < g.d_oth[mi];
      below += g.d_int[mi] < d_thresh;
      oth_below += g.d_oth[mi] <= d_thresh;
    }
    const double k = n > 0 ? 1.0 / n : NAN;
    m.d_int.push_back(a * k), m.d_oth.push_back(b * k);
    m.d_int_unc.push_back(c * k), m.d_oth_unc.push_back(d * k);
    m.ambiguous.push_back(amb * k), m.correct.push_back(ok * k), m.none.push_back(none * k);
    m.frac_int_lower.push_back(lower * k), m.frac_int_below.push_back(below * k);
    m.frac_oth_below.push_back(oth_below * k);
  }
  return m;
}

constexpr double kAmbiguityMaxSeparation = 0.04;  // m: "only at the smallest separations"

struct CheckOutcome {
  bool lower = true, below = true, ambiguity = true;
  std::string lower_detail, below_detail, ambiguity_detail;
};

CheckOutcome Evaluate(const MethodSummary& m, const std::vector<double>& seps, double d_thresh) {
  CheckOutcome c;
  for (size_t i = 0; i < seps.size(); ++i) {
    const double cm = seps[i] * 100;
    if (!(m.d_int[i] < m.d_oth[i])) {
      c.lower = false;
      c.lower_detail += Fmt("%g cm: %.2f vs %.2f; ", cm, m.d_int[i], m.d_oth[i]);
    }
    if (!(m.d_int[i] < d_thresh)) {
      c.below = false;
      c.below_detail += Fmt("%g cm: %.2f; ", cm, m.d_int[i]);
    }
    if (seps[i] > kAmbiguityMaxSeparation + 1e-9 && m.ambiguous[i] > 0) {
      c.ambiguity = false;
      c.ambiguity_detail += Fmt("%g cm: %.0f%%; ", cm, 100 * m.ambiguous[i]);
    }
  }
  for (std::string* d : {&c.lower_detail, &c.below_detail, &c.ambiguity_detail})
    if (d->size() >= 2) d->resize(d->size() - 2);  // the last "; "
  return c;
}

nlohmann::json StyleJson(const sim::PointingStyle& s) {
  nlohmann::json j;
  for (PointingMethod m : gesture::kPointingMethods) {
    const int k = static_cast<int>(m);
    j[gesture::PointingMethodName(m)] = {{"bias_theta_deg", s.bias_theta[k] / kDeg},
                                         {"bias_psi_deg", s.bias_psi[k] / kDeg},
                                         {"sigma_theta_deg", s.sigma_theta[k] / kDeg},
                                         {"sigma_psi_deg", s.sigma_psi[k] / kDeg}};
  }
  j["extension"] = s.extension;
  return j;
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

// The decision rules checked: the estimator's S = diag(sigma^2) and the paper's formula read
// literally, S = diag(sigma) with sigma in degrees (same statistics, D_thresh and ratio).
struct CheckedRow {
  const char* key;
  const char* label;
  int estimator;  // kConfigs index
  pp::Covariance covariance;
};
constexpr int kRows = 2;
const std::array<CheckedRow, kRows> kCheckedRows = {{
    {"variance_s", "S = diag(sigma^2)", 0, pp::Covariance::kVariance},
    {"paper_literal_s", "S = diag(sigma)", kLiteralEstimator, pp::Covariance::kPaperLiteral},
}};

pp::PredictionOptions DefaultPrediction() {
  pp::PredictionOptions o;
  // The sd of the hand's distance to the intended can between gestures (the arm's extension
  // and the head-hand error move the hand; measured on the `--quick` sample, seeds 1-3:
  // 0.037-0.038 m).
  o.hand_distance_sd = 0.038;  // m
  // Total sigma x (1 -+ 0.07): pointing-population measures the simulated users' total sigma at
  // x0.936-x1.046 of Table 2's (about 3% of it sampling scatter).
  o.sigma_margin = 0.07;
  return o;
}

struct SeparationCheckOptions {
  int users = 600;        // gestures per separation, each by another user
  int users_quick = 150;  // --quick
  // The prediction's nominal hand (m) in the frame of the user facing the can pointed at
  // (x forward, y left, z up; origin on the floor below the torso): the mean ray origin of the
  // detector's gestures (measured on the `--quick` sample, seeds 1-3, to 1 mm).
  Eigen::Vector3d hand_user{0.363, 0.046, 1.182};
  double hand_tolerance = 0.02;  // m: the sample's mean hand must lie this close to hand_user
  // The sd of the heading of the user frame the detector estimates from the shoulders (rad):
  // it decides which statistics row the other can gets near a category boundary (measured on
  // the `--quick` sample, seeds 1-3: 1.21-1.26 deg).
  double facing_sd = 1.24 * M_PI / 180.0;  // rad
  pp::PredictionOptions prediction = DefaultPrediction();
  // Probability that any of the comparisons fails by chance when the prediction is right
  // (Bonferroni: each comparison is tested at family_alpha / comparisons, two-sided).
  double family_alpha = 0.01;
  // The prediction's "no ambiguity from" separation: the predicted fraction below this.
  double negligible_fraction = 0.01;
  Status Validate() const {
    if (!(users >= 20 && users <= 5000 && users_quick >= 20 && users_quick <= users))
      return MakeError(ErrorCode::kInvalidArgument,
                       "separation check: need 20 <= users_quick <= users");
    if (!hand_user.allFinite() || !(hand_tolerance > 0 && hand_tolerance < 0.2))
      return MakeError(ErrorCode::kInvalidArgument, "separation check: bad hand or tolerance");
    if (!(facing_sd >= 0 && facing_sd < 0.5))
      return MakeError(ErrorCode::kInvalidArgument, "separation check: facing_sd in [0, 0.5) rad");
    if (!(family_alpha > 0 && family_alpha < 0.5))
      return MakeError(ErrorCode::kInvalidArgument, "separation check: family_alpha in (0, 0.5)");
    if (!(negligible_fraction > 0 && negligible_fraction < 0.5))
      return MakeError(ErrorCode::kInvalidArgument,
                       "separation check: negligible_fraction in (0, 0.5)");
    return prediction.Validate();
  }
};

}  // namespace

// NAME=VALUE overrides (ablations; the checks are defined for the defaults): users (sweep size),
// sim.between_user_fraction, estimator.ambiguity_ratio.
struct Overrides {
  int sweep_users = kSweepUsers;
  SeparationCheckOptions check;
  sim::PointingPopulation population;
  gesture::PointingEstimatorOptions estimator;  // defaults: D_thresh 2, closest row, gravity
};

Status ApplyOverrides(const std::vector<std::string>& args, Overrides* o) {
  auto parsed = ParseNumericOverrides(args);
  if (!parsed) return std::unexpected(parsed.error());
  for (const auto& [k, v] : *parsed) {
    if (k == "users" && v >= 1 && v <= 1000)
      o->sweep_users = static_cast<int>(v);
    else if (k == "sample_users" && v >= 20 && v <= 5000)
      o->check.users = o->check.users_quick = static_cast<int>(v);
    else if (k == "prediction.grid_step_deg")
      o->check.prediction.grid_step = v * kDeg;
    else if (k == "prediction.spread_nodes" && v >= 1 && v <= 201)
      o->check.prediction.spread_nodes = static_cast<int>(v);
    else if (k == "sim.between_user_fraction")
      o->population.between_user_fraction = v;
    else if (k == "estimator.ambiguity_ratio")
      o->estimator.ambiguity_ratio = v;
    else
      return MakeError(ErrorCode::kInvalidArgument, "unknown or out-of-range option " + k);
  }
  if (auto st = o->population.Validate(); !st) return st;
  if (auto st = o->check.Validate(); !st) return st;
  return o->estimator.Validate();
}

namespace {

// The estimators of kConfigs, each with its stats file and hand frame.
Result<std::vector<gesture::PointingEstimator>> LoadEstimators(
    const gesture::PointingEstimatorOptions& est_opts) {
  std::vector<gesture::PointingEstimator> estimators;
  for (const EstimatorConfig& c : kConfigs) {
    auto table = gesture::LoadPointingStats(std::string(SEMNAV_CONFIG_DIR "/") + c.stats_file);
    if (!table) return std::unexpected(table.error());
    if (c.literal_s) {
      // D^2 = (d / 1 deg)^2 / (sigma / 1 deg): the estimator's diag(sigma'^2) with
      // sigma' = sqrt(sigma / 1 deg) deg is exactly the paper's formula read literally.
      for (auto& cat : table->categories)
        for (auto& st : cat.stats) {
          st.sigma_theta = pp::EffectiveSigma(st.sigma_theta, pp::Covariance::kPaperLiteral);
          st.sigma_psi = pp::EffectiveSigma(st.sigma_psi, pp::Covariance::kPaperLiteral);
        }
    }
    gesture::PointingEstimatorOptions o = est_opts;
    o.hand_frame = c.frame;
    auto e = gesture::PointingEstimator::Create(*table, o);
    if (!e) return std::unexpected(e.error());
    estimators.push_back(*e);
  }
  return estimators;
}

// What one run shares between its report steps.
struct Setup {
  const EvalContext& ctx;
  const Overrides& ov;
  const gesture::PointingEstimatorOptions& est_opts;
  const gesture::PointingDetectorOptions& det_opts;
  const std::vector<gesture::PointingEstimator>& estimators;
  const std::vector<double>& seps;
  std::vector<double> seps_cm;
};

// The scene, user, estimator and detector parameters, and the primary user's checks.
void ReportSetup(const Setup& su, const UserRun& primary, ExperimentResult* res) {
  const auto& est_opts = su.est_opts;
  const auto& det_opts = su.det_opts;
  nlohmann::json& j = res->json;
  j["paper"] = "Cosgun & Christensen, section 5.2 object separation test (Fig. 10)";
  for (const EstimatorConfig& c : kConfigs)
    j["estimators"][c.key] = {
        {"stats_file", std::string("config/") + c.stats_file},
        {"hand_frame", gesture::HandFrameReferenceName(c.frame)},
        {"covariance", c.literal_s ? "diag(sigma), sigma in degrees (the paper's formula read "
                                     "literally)"
                                   : "diag(sigma^2)"}};
  j["target_positions"] =
      "simulator ground truth: can centres at half height (the paper segmented them from the "
      "point cloud); robot at its true pose";
  j["separation_definition"] = "gap between the cans (edge to edge); centres are gap + 2 r apart";
  j["scene"] = {{"robot", {0, 0, 0}},
                {"table_center", {ps::kTableX, 0}},
                {"table_height_m", ps::kTableHeight},
                {"user", {ps::kUserX, 0, M_PI}},
                {"user_height_m", ps::kUserHeight},
                {"can_radius_m", kCanRadius},
                {"cans_in_front_of_user_m", ps::kUserX - ps::kTableX},
                {"gestures_per_can", kGesturesPerCan},
                {"point_duration_s", ps::kPointDuration}};
  j["user"] = {{"pointing_seed", primary.pointing_seed},
               {"style_truth", StyleJson(primary.style)},
               {"missed_gestures", primary.missed},
               {"note",
                "drawn by the simulator from its own population model; the estimator only reads "
                "stats_file"}};
  j["overrides"] = su.ctx.args;
  j["sim_between_user_fraction"] = su.ov.population.between_user_fraction;
  j["estimator"] = {{"d_thresh", est_opts.d_thresh},
                    {"ambiguity_ratio", est_opts.ambiguity_ratio},
                    {"category_radius_m", est_opts.category_radius},
                    {"checked", kConfigs[0].key}};
  j["detector"] = {{"min_forearm_angle_deg", det_opts.min_forearm_angle / kDeg},
                   {"release_angle_deg", det_opts.release_angle / kDeg},
                   {"hold_duration_s", det_opts.hold_duration},
                   {"max_joint_spread_m", det_opts.max_joint_spread},
                   {"min_extension", det_opts.min_extension}};
  j["separations_cm"] = su.seps_cm;

  res->checks.push_back({"evaluation user is not a training user",
                         !ps::IsTrainingUserSeed(primary.pointing_seed),
                         "pointing seed " + std::to_string(primary.pointing_seed) +
                             " (training seeds >= " + std::to_string(ps::kTrainingSeedBase) + ")"});
  int total = 0;
  for (const auto& sr : primary.seps) total += static_cast<int>(sr.gestures.size());
  res->checks.push_back(
      {"all gestures detected", primary.missed == 0,
       Fmt("%.0f of %.0f gestures fired the armed detector", total - primary.missed, total)});
  res->table.push_back({"user (pointing seed)", std::to_string(primary.pointing_seed)});
  res->table.push_back({"gestures detected", Fmt("%.0f / %.0f", total - primary.missed, total)});
}

// Per separation of ray mi and estimator e: the summary and each gesture's scores.
nlohmann::json PerSeparationJson(const UserRun& primary, const MethodSummary& s, int e, int mi,
                                 const std::vector<double>& seps_cm) {
  nlohmann::json per = nlohmann::json::array();
  for (size_t i = 0; i < seps_cm.size(); ++i) {
    nlohmann::json gj = nlohmann::json::array();
    for (const auto& gr : primary.seps[i].gestures) {
      if (!gr.detected) {
        gj.push_back({{"target", gr.target}, {"detected", false}});
        continue;
      }
      const Scores& g = gr.by[e];
      const auto& aim = mi == 0 ? gr.aim.elbow_hand : gr.aim.head_hand;
      gj.push_back({{"target", gr.target},
                    {"intended_corrected", g.d_int[mi]},
                    {"other_corrected", g.d_oth[mi]},
                    {"intended_uncorrected", g.d_int_unc[mi]},
                    {"other_uncorrected", g.d_oth_unc[mi]},
                    {"decision", gesture::PointingDecisionName(g.decision[mi])},
                    {"chose_intended", g.chose_intended[mi]},
                    {"category", g.category[mi]},
                    {"measured_theta_deg", g.measured[mi].theta / kDeg},
                    {"measured_psi_deg", g.measured[mi].psi / kDeg},
                    {"truth_aim_theta_deg", aim.theta / kDeg},
                    {"truth_aim_psi_deg", aim.psi / kDeg}});
    }
    per.push_back({{"separation_cm", seps_cm[i]},
                   {"intended_corrected", s.d_int[i]},
                   {"other_corrected", s.d_oth[i]},
                   {"intended_uncorrected", s.d_int_unc[i]},
                   {"other_uncorrected", s.d_oth_unc[i]},
                   {"ambiguous_fraction", s.ambiguous[i]},
                   {"correct_fraction", s.correct[i]},
                   {"none_fraction", s.none[i]},
                   {"gestures_intended_lower_fraction", s.frac_int_lower[i]},
                   {"gestures_intended_below_thresh_fraction", s.frac_int_below[i]},
                   {"other_below_thresh_fraction", s.frac_oth_below[i]},
                   {"gestures", gj}});
  }
  return per;
}

// Diagnostic: the angles the estimator measures for the intended can minus the simulated
// user's true aim error (the simulator's gravity-aligned frame at the hand). The gravity
// frame leaves only skeleton noise; the paper's angle-axis frame adds its twist about the
// ray (pointing.h), which depends on the target and the camera pose.
void ReportAimDiagnostic(const UserRun& primary, int e, int mi, const std::string& name,
                         nlohmann::json* mj, ExperimentResult* res) {
  double st = 0, sp = 0, st2 = 0, sp2 = 0;
  int n = 0;
  for (const auto& sr : primary.seps)
    for (const auto& gr : sr.gestures) {
      if (!gr.detected) continue;
      const auto& aim = mi == 0 ? gr.aim.elbow_hand : gr.aim.head_hand;
      const double dt = (gr.by[e].measured[mi].theta - aim.theta) / kDeg;
      const double dp = (gr.by[e].measured[mi].psi - aim.psi) / kDeg;
      st += dt, sp += dp, st2 += dt * dt, sp2 += dp * dp, ++n;
    }
  const double k = n > 0 ? 1.0 / n : NAN;
  const double mt = st * k, mp = sp * k;
  const double sdt = std::sqrt(std::max(0.0, st2 * k - mt * mt));
  const double sdp = std::sqrt(std::max(0.0, sp2 * k - mp * mp));
  (*mj)["measured_minus_user_aim_deg"] = {
      {"theta_mean", mt}, {"theta_sd", sdt}, {"psi_mean", mp}, {"psi_sd", sdp}};
  res->table.push_back({name + kConfigs[e].label + " measured - user aim theta / psi (deg)",
                        Fmt("%+.1f +- %.1f / %+.1f +- %.1f", mt, sdt, mp, sdp)});
}

// The summary of ray `name` with estimator e in the JSON and the table.
void ReportSummary(const std::string& tag, const MethodSummary& s, const CheckOutcome& c,
                   nlohmann::json* mj, ExperimentResult* res) {
  (*mj)["mean_intended_corrected"] = Mean(s.d_int);
  (*mj)["mean_intended_uncorrected"] = Mean(s.d_int_unc);
  (*mj)["chose_intended"] = Mean(s.correct);
  (*mj)["paper_observations"] = {{"intended_lower", c.lower},
                                 {"intended_corrected_below_2", c.below},
                                 {"ambiguous_only_up_to_4cm", c.ambiguity}};
  res->table.push_back({tag + " intended D corrected / uncorrected",
                        Fmt("%.2f / %.2f", Mean(s.d_int), Mean(s.d_int_unc))});
  res->table.push_back(
      {tag + " other D corrected at 2 / 5 / 10 / 30 cm",
       Fmt("%.2f / %.2f / %.2f / %.2f", s.d_oth[0], s.d_oth[3], s.d_oth[8], s.d_oth.back())});
  res->table.push_back(
      {tag + " ambiguous at 2 / 3 / 4 cm, above 4 cm",
       Fmt("%.0f%% / %.0f%% / %.0f%%, %.0f%%", 100 * s.ambiguous[0], 100 * s.ambiguous[1],
           100 * s.ambiguous[2],
           100 * Mean(std::vector<double>(s.ambiguous.begin() + 3, s.ambiguous.end())))});
  res->table.push_back(
      {tag + " other can within D_thresh at 2 / 3 / 4 cm, above 4 cm",
       Fmt("%.0f%% / %.0f%% / %.0f%%, %.0f%%", 100 * s.frac_oth_below[0], 100 * s.frac_oth_below[1],
           100 * s.frac_oth_below[2],
           100 * Mean(std::vector<double>(s.frac_oth_below.begin() + 3, s.frac_oth_below.end())))});
  res->table.push_back({tag + " chose the intended can", Fmt("%.0f%%", 100 * Mean(s.correct))});
}

// A line plot written to the output directory and listed in the result.
Status WritePlot(const Setup& su, const std::vector<LineSeries>& series, const LinePlotOptions& po,
                 const std::string& file, ExperimentResult* res) {
  const std::string plot = (std::filesystem::path(su.ctx.out_dir) / file).string();
  if (auto st = PlotLines(series, po, plot); !st) return std::unexpected(st.error());
  res->plots.push_back(plot);
  return {};
}

// The paper's first two observations as checks (the third reported), and the Fig. 10 plot, for
// ray mi.
Status ReportChecksAndPlot(const Setup& su, const std::string& name, int mi, const MethodSummary& s,
                           const CheckOutcome& c, ExperimentResult* res) {
  res->checks.push_back(
      {name + ": intended can has the lower D_mah at every separation", c.lower,
       c.lower ? Fmt("per gesture: %.0f%% lower", 100 * Mean(s.frac_int_lower)) : c.lower_detail});
  res->checks.push_back(
      {name + ": corrected intended D_mah < 2 at every separation", c.below,
       (c.below ? Fmt("max mean %.2f", *std::max_element(s.d_int.begin(), s.d_int.end()))
                : c.below_detail) +
           Fmt("; per gesture: %.0f%% below 2", 100 * Mean(s.frac_int_below))});
  // The paper's third observation is not a check: the population prediction below shows that
  // no estimator with Table 2's sigma can meet it (JSON "paper_claims").
  res->table.push_back({name + ": paper's \"ambiguous only at separations <= 4 cm\"",
                        c.ambiguity ? std::string("met by this user")
                                    : "not met by this user: " + c.ambiguity_detail});
  LinePlotOptions po;
  po.title = "Object separation test, " + std::string(mi == 0 ? "Elbow-Hand" : "Head-Hand") +
             " (cf. Fig. 10)";
  po.x_label = "separation (cm)";
  po.y_label = "Mahalanobis distance";
  po.y_refs = {su.est_opts.d_thresh};
  const auto& seps_cm = su.seps_cm;
  const std::vector<LineSeries> series = {
      {"intended, corrected", seps_cm, s.d_int, 0, 160, 0, false},
      {"other, corrected", seps_cm, s.d_oth, 0, 0, 220, false},
      {"intended, uncorrected", seps_cm, s.d_int_unc, 0, 160, 0, true},
      {"other, uncorrected", seps_cm, s.d_oth_unc, 0, 0, 220, true}};
  return WritePlot(su, series, po, "pointing_" + name + ".png", res);
}

// Every ray and estimator of the primary user: JSON, table rows, checks and plots.
Status ReportMethods(const Setup& su, const UserRun& primary, ExperimentResult* res) {
  for (PointingMethod m : gesture::kPointingMethods) {
    const int mi = static_cast<int>(m);
    const std::string name = gesture::PointingMethodName(m);
    for (int e = 0; e < kEstimators; ++e) {
      const MethodSummary s = Summarize(primary, e, mi, su.est_opts.d_thresh);
      nlohmann::json per = PerSeparationJson(primary, s, e, mi, su.seps_cm);
      const CheckOutcome c = Evaluate(s, su.seps, su.est_opts.d_thresh);
      nlohmann::json& mj = res->json["methods"][name][kConfigs[e].key];
      ReportAimDiagnostic(primary, e, mi, name, &mj, res);
      mj["per_separation"] = per;
      ReportSummary(name + kConfigs[e].label, s, c, &mj, res);
      if (e != 0) continue;  // the checks and Fig. 10 are for the estimator's configuration
      if (auto st = ReportChecksAndPlot(su, name, mi, s, c, res); !st) return st;
    }
  }
  return {};
}

// One sweep user's outcome for one ray and estimator.
nlohmann::json SweepUserJson(const MethodSummary& s, const CheckOutcome& c,
                             const std::vector<double>& seps_cm) {
  double mx = 0;
  for (size_t i = 0; i < seps_cm.size(); ++i)
    if (s.ambiguous[i] > 0) mx = seps_cm[i];
  return {{"intended_lower", c.lower},
          {"intended_below_2", c.below},
          {"ambiguity_small_only", c.ambiguity},
          {"mean_intended_corrected", Mean(s.d_int)},
          {"mean_intended_uncorrected", Mean(s.d_int_unc)},
          {"gestures_intended_below_2", Mean(s.frac_int_below)},
          {"ambiguous_above_4cm",
           Mean(std::vector<double>(s.ambiguous.begin() + 3, s.ambiguous.end()))},
          {"other_below_thresh_above_4cm",
           Mean(std::vector<double>(s.frac_oth_below.begin() + 3, s.frac_oth_below.end()))},
          {"max_ambiguous_separation_cm", mx},
          {"chose_intended", Mean(s.correct)}};
}

// How typical is this user: the same test for more fresh users.
Status RunSweep(const Setup& su, ExperimentResult* res) {
  const auto& ctx = su.ctx;
  const auto& ov = su.ov;
  nlohmann::json users = nlohmann::json::array();
  // [estimator][method]
  std::array<std::array<int, 2>, kEstimators> pass_lower{}, pass_below{}, pass_amb{};
  for (int u = 1; u <= ov.sweep_users; ++u) {
    auto run = RunUser(ctx, kUserSeed + ctx.seed + 7919 * u, ov.population, su.estimators,
                       su.det_opts, su.seps);
    if (!run) return std::unexpected(run.error());
    nlohmann::json uj = {{"pointing_seed", run->pointing_seed},
                         {"style_truth", StyleJson(run->style)},
                         {"missed_gestures", run->missed}};
    for (PointingMethod m : gesture::kPointingMethods) {
      const int mi = static_cast<int>(m);
      for (int e = 0; e < kEstimators; ++e) {
        const MethodSummary s = Summarize(*run, e, mi, su.est_opts.d_thresh);
        const CheckOutcome c = Evaluate(s, su.seps, su.est_opts.d_thresh);
        pass_lower[e][mi] += c.lower, pass_below[e][mi] += c.below;
        pass_amb[e][mi] += c.ambiguity;
        uj[gesture::PointingMethodName(m)][kConfigs[e].key] = SweepUserJson(s, c, su.seps_cm);
      }
    }
    users.push_back(uj);
  }
  res->json["users_sweep"] = users;
  for (PointingMethod m : gesture::kPointingMethods) {
    const int mi = static_cast<int>(m);
    for (int e = 0; e < kEstimators; ++e)
      res->table.push_back({std::string(gesture::PointingMethodName(m)) + kConfigs[e].label +
                                " sweep: users passing lower / below 2 / ambiguity",
                            Fmt("%.0f / %.0f / %.0f of %.0f", pass_lower[e][mi], pass_below[e][mi],
                                pass_amb[e][mi], ov.sweep_users)});
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// The population check. Users drawn from the simulator's Table 2 population, another user for
// every gesture (at the cans in turn), scored by the estimator, against the prediction by
// numerical integration over the same population's error (pointing_prediction.h). Every outcome
// is an independent draw, so binomial bounds apply, per separation and to the totals.

// Sample users: [kSampleSeedBase, kPopulationSeedBase), never a training or population user.
constexpr std::uint64_t kSampleSeedBase = 300'000'000;
std::uint64_t SampleUserSeed(std::uint64_t seed, int u) {
  return kSampleSeedBase + 100'000 * seed + static_cast<std::uint64_t>(u);
}

// Can k's centre (m, map) at a separation (the gap) s: side by side across the table.
Eigen::Vector3d CanCentre(double s, int k) {
  const double y = 0.5 * s + kCanRadius;
  return {ps::kTableX, k == 0 ? y : -y, ps::kTableHeight + 0.5 * kCanHeight};
}

// The frame of the user facing `can`: while pointing the user turns to the can it points at
// (the simulator turns the body toward the target), origin on the floor below the torso, the
// heading turned by `heading_error` (rad; the detector estimates it from the shoulders).
struct Facing {
  Eigen::Vector3d origin, forward, left;
  Eigen::Vector3d ToUser(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - origin;
    return {d.dot(forward), d.dot(left), d.z()};
  }
  Eigen::Vector3d FromUser(const Eigen::Vector3d& u) const {
    return origin + u.x() * forward + u.y() * left + u.z() * Eigen::Vector3d::UnitZ();
  }
};
Facing FacingCan(const Eigen::Vector3d& can, double heading_error = 0) {
  Facing f;
  f.origin = {ps::kUserX, 0.0, 0.0};
  const double yaw = std::atan2(can.y() - f.origin.y(), can.x() - f.origin.x()) + heading_error;
  f.forward = {std::cos(yaw), std::sin(yaw), 0.0};
  f.left = {-std::sin(yaw), std::cos(yaw), 0.0};
  return f;
}

// The estimator's category choice (§5.2: the statistics of the closest target category), restated
// for the prediction: the closest located category within `radius` of p (user frame), else the
// fallback row, else the closest located one. Index into table.categories.
int CategoryIndex(const gesture::PointingStatsTable& table, const Eigen::Vector3d& p_user,
                  double radius) {
  int closest = -1, fallback = -1;
  double best = INFINITY;
  for (size_t i = 0; i < table.categories.size(); ++i) {
    const auto& loc = table.categories[i].location;
    if (!loc) {
      fallback = static_cast<int>(i);
      continue;
    }
    const double d = (*loc - p_user).norm();
    if (d < best) best = d, closest = static_cast<int>(i);
  }
  return closest >= 0 && (best <= radius || fallback < 0) ? closest : fallback;
}

struct CanCounts {
  int n = 0, ambiguous = 0, correct = 0, within = 0;
  int other_off_target2 = 0;  // gestures whose other can got another row than target_2
};
// [row][ray][separation][intended can]
using SampleCounts = std::array<std::array<std::vector<std::array<CanCounts, 2>>, 2>, kRows>;

struct PopulationSample {
  SampleCounts counts;
  int users = 0, gestures = 0, missed = 0;
  Eigen::Vector3d hand_sum = Eigen::Vector3d::Zero();  // frame of the user facing the can
  double dist_sum = 0, dist_sum2 = 0;                  // hand to intended can
  double facing_sum = 0, facing_sum2 = 0;              // detector's heading error (rad)
};

// One sample gesture scored by both rows and both rays into `out`.
Status ScoreSampleGesture(const Setup& su, const gesture::PointingGesture& g,
                          const std::array<Eigen::Vector3d, 2>& cans, int target, size_t si,
                          PopulationSample* out) {
  const Eigen::Vector3d hand = g.elbow_hand.origin;  // both rays start at the hand
  const Facing facing = FacingCan(cans[target]);
  out->hand_sum += facing.ToUser(hand);
  const double dist = (hand - cans[target]).norm();
  out->dist_sum += dist, out->dist_sum2 += dist * dist;
  const double heading_error =
      std::atan2(facing.forward.cross(g.user.forward).z(), facing.forward.dot(g.user.forward));
  out->facing_sum += heading_error, out->facing_sum2 += heading_error * heading_error;
  const std::vector<gesture::PointingTarget> targets = {{0, {cans[0]}}, {1, {cans[1]}}};
  for (int r = 0; r < kRows; ++r)
    for (PointingMethod m : gesture::kPointingMethods) {
      auto est = su.estimators[kCheckedRows[r].estimator].Estimate(g, m, targets);
      if (!est) return std::unexpected(est.error());
      CanCounts& c = out->counts[r][static_cast<int>(m)][si][target];
      ++c.n;
      c.ambiguous += est->decision == PointingDecision::kAmbiguous;
      c.correct += est->decision == PointingDecision::kTarget && est->target_id == target;
      for (const auto& cand : est->ranked) {
        if (cand.id == target) c.within += cand.d_mah <= su.est_opts.d_thresh;
        if (cand.id != target) c.other_off_target2 += cand.category != "target_2";
      }
    }
  return {};
}

Result<PopulationSample> SamplePopulation(const Setup& su, int users) {
  PopulationSample out;
  out.users = users;
  for (auto& row : out.counts)
    for (auto& ray : row) ray.assign(su.seps.size(), {});
  std::vector<sim::World> worlds;
  for (double s : su.seps) {
    auto w = MakeWorld(s);
    if (!w) return std::unexpected(w.error());
    worlds.push_back(std::move(*w));
  }
  for (int u = 0; u < users; ++u)
    for (size_t si = 0; si < su.seps.size(); ++si) {
      // Another user at every separation: all gestures are independent draws.
      const std::uint64_t pseed =
          SampleUserSeed(su.ctx.seed, u * static_cast<int>(su.seps.size()) + static_cast<int>(si));
      auto sim = ps::MakeSimulator(worlds[si], pseed * 100 + si, pseed, su.ov.population);
      if (!sim) return std::unexpected(sim.error());
      auto det = gesture::PointingDetector::Create(su.det_opts);
      if (!det) return std::unexpected(det.error());
      std::array<Eigen::Vector3d, 2> cans;
      for (int k = 0; k < 2; ++k) {
        const auto& obj = (*sim)->world().objects[k];
        cans[k] = {obj.center.x(), obj.center.y(), obj.base + 0.5 * kCanHeight};
        if ((cans[k] - CanCentre(su.seps[si], k)).norm() > 1e-6)
          return MakeError(ErrorCode::kInternal,
                           "the world's can is not where the prediction has it");
      }
      const int target = static_cast<int>((u + si) % 2);
      sim::GestureAim aim;
      auto got = ps::PointOnce(sim->get(), &*det, cans[target], &aim, /*settle=*/false);
      if (!got) return std::unexpected(got.error());
      ++out.gestures;
      if (!*got) {
        ++out.missed;
        continue;
      }
      if (auto st = ScoreSampleGesture(su, **got, cans, target, si, &out); !st)
        return std::unexpected(st.error());
    }
  return out;
}

pp::RayPopulation RayPopulationOf(const sim::PointingPopulation& p, int k) {
  pp::RayPopulation r;
  r.mu_theta = p.mu_theta_deg[k] * kDeg, r.mu_psi = p.mu_psi_deg[k] * kDeg;
  r.sigma_theta = p.sigma_theta_deg[k] * kDeg, r.sigma_psi = p.sigma_psi_deg[k] * kDeg;
  r.tracker_sigma_theta = p.tracker_sigma_theta_deg[k] * kDeg;
  r.tracker_sigma_psi = p.tracker_sigma_psi_deg[k] * kDeg;
  r.between_user_fraction = p.between_user_fraction;
  r.spread_log_sigma = p.spread_log_sigma;
  return r;
}

// The rule of row r (covariance, D_thresh, ratio); the statistics rows are the cans' categories.
pp::Rule RuleOf(const Setup& su, int r) {
  pp::Rule rule;
  rule.covariance = kCheckedRows[r].covariance;
  rule.d_thresh = su.est_opts.d_thresh;
  rule.ambiguity_ratio = su.est_opts.ambiguity_ratio;
  return rule;
}

// The prediction at separation s for a gesture of ray mi at can k: the hand at its nominal place
// for a user facing can k; each can's statistics row by the category rule in the user frame the
// detector estimates, whose heading error (sd facing_sd) is integrated over (33 nodes on +-4 sd).
struct CanPrediction {
  pp::Prediction p;
  double other_off_target2 = 0;  // P(the other can gets another row than target_2)
};
Result<CanPrediction> PredictAt(const Setup& su, const SeparationCheckOptions& o,
                                const pp::RayPopulation& pop, pp::Rule rule, int mi, double s,
                                int k, bool margins = true) {
  const gesture::PointingStatsTable& table = su.estimators[0].table();  // the trained sigmas
  const Eigen::Vector3d can = CanCentre(s, k), other = CanCentre(s, 1 - k);
  std::map<std::pair<int, int>, double> rows;  // (intended row, other row) -> probability
  std::vector<double> z, w;
  pp::NormalNodes(o.facing_sd > 0 ? 33 : 1, 4.0, &z, &w);
  if (o.facing_sd == 0) z = {0.0}, w = {1.0};
  for (size_t n = 0; n < z.size(); ++n) {
    const Facing f = FacingCan(can, o.facing_sd * z[n]);
    rows[{CategoryIndex(table, f.ToUser(can), su.est_opts.category_radius),
          CategoryIndex(table, f.ToUser(other), su.est_opts.category_radius)}] += w[n];
  }
  pp::Scene scene;
  scene.hand = FacingCan(can).FromUser(o.hand_user);
  scene.intended = can, scene.other = other;
  pp::PredictionOptions po = o.prediction;
  if (!margins) po.sigma_margin = 0;
  CanPrediction out;
  pp::Probabilities* acc[3] = {&out.p.nominal, &out.p.low, &out.p.high};
  for (const auto& [pair, weight] : rows) {
    rule.stats = table.categories[pair.first].stats[mi];
    rule.other_stats = table.categories[pair.second].stats[mi];
    auto p = pp::Predict(pop, rule, scene, po);
    if (!p) return std::unexpected(p.error());
    const pp::Probabilities* got[3] = {&p->nominal, &p->low, &p->high};
    for (int v = 0; v < 3; ++v) {
      acc[v]->ambiguous += weight * got[v]->ambiguous;
      acc[v]->correct += weight * got[v]->correct;
      acc[v]->intended_within += weight * got[v]->intended_within;
    }
    if (table.categories[pair.second].name != "target_2") out.other_off_target2 += weight;
  }
  return out;
}

// The smallest separation (m, to 1 mm) from which the predicted ambiguous fraction (both cans
// alike) stays below o.negligible_fraction; NaN when not within 1 m. `at_seps`: that fraction at
// su.seps, which brackets it (beyond the largest, 1 cm steps).
Result<double> NegligibleFrom(const Setup& su, const SeparationCheckOptions& o,
                              const pp::RayPopulation& pop, const pp::Rule& rule, int mi,
                              const std::vector<double>& at_seps) {
  auto amb = [&](double s) -> Result<double> {
    double a = 0;
    for (int k = 0; k < 2; ++k) {
      auto p = PredictAt(su, o, pop, rule, mi, s, k, false);
      if (!p) return std::unexpected(p.error());
      a += 0.5 * p->p.nominal.ambiguous;
    }
    return a;
  };
  double lo = 0.0, hi = su.seps.front();
  for (size_t i = 0; i < su.seps.size(); ++i)
    if (at_seps[i] >= o.negligible_fraction)
      lo = su.seps[i], hi = i + 1 < su.seps.size() ? su.seps[i + 1] : NAN;
  for (double s = lo + 0.01; std::isnan(hi) && s <= 1.0 + 1e-9; s += 0.01) {
    auto a = amb(s);
    if (!a) return std::unexpected(a.error());
    (*a < o.negligible_fraction ? hi : lo) = s;
  }
  if (std::isnan(hi)) return hi;
  while (hi - lo > 0.001) {
    const double mid = 0.5 * (lo + hi);
    auto a = amb(mid);
    if (!a) return std::unexpected(a.error());
    (*a < o.negligible_fraction ? hi : lo) = mid;
  }
  return hi;
}

// One compared quantity, at one separation or over all of them.
struct Comparison {
  int n = 0, k = 0, k_lo = 0, k_hi = 0;
  double predicted = 0, predicted_lo = 0, predicted_hi = 0;
  bool pass = false;
  double measured() const { return n > 0 ? static_cast<double>(k) / n : NAN; }
  nlohmann::json Json() const {
    return {{"predicted", predicted},         {"predicted_range", {predicted_lo, predicted_hi}},
            {"measured", measured()},         {"count", k},
            {"accepted_count", {k_lo, k_hi}}, {"pass", pass}};
  }
};

// Predicted against measured for one row and ray: JSON, checks, table rows and plot data.
struct RowRayResult {
  // The gestures flagged ambiguous, with the intended can chosen, with the intended can within
  // D_thresh: per separation and the totals over all separations.
  std::vector<Comparison> ambiguous, correct, within;
  Comparison ambiguous_all, correct_all, within_all;
  std::vector<double> other_row_predicted, other_row_measured;  // other can not target_2
  double negligible_from = NAN;                                 // m
};

Result<RowRayResult> CompareRowRay(const Setup& su, const SeparationCheckOptions& o,
                                   const PopulationSample& sample, int r, int mi, double alpha) {
  RowRayResult out;
  const pp::RayPopulation pop = RayPopulationOf(su.ov.population, mi);
  const pp::Rule rule = RuleOf(su, r);
  std::vector<double> equal_weight;  // predicted ambiguous, both cans alike
  for (size_t si = 0; si < su.seps.size(); ++si) {
    Comparison a, c, w;
    double off = 0, off_meas = 0, equal = 0;
    for (int k = 0; k < 2; ++k) {
      const CanCounts& cc = sample.counts[r][mi][si][k];
      auto cp = PredictAt(su, o, pop, rule, mi, su.seps[si], k);
      if (!cp) return std::unexpected(cp.error());
      const pp::Prediction& p = cp->p;
      a.n += cc.n, a.k += cc.ambiguous, c.n += cc.n, c.k += cc.correct, w.n += cc.n;
      w.k += cc.within;
      a.predicted += cc.n * p.nominal.ambiguous;
      a.predicted_lo += cc.n * p.low.ambiguous, a.predicted_hi += cc.n * p.high.ambiguous;
      c.predicted += cc.n * p.nominal.correct;
      c.predicted_lo += cc.n * p.low.correct, c.predicted_hi += cc.n * p.high.correct;
      w.predicted += cc.n * p.nominal.intended_within;
      w.predicted_lo += cc.n * p.low.intended_within;
      w.predicted_hi += cc.n * p.high.intended_within;
      off += cc.n * cp->other_off_target2;
      off_meas += cc.other_off_target2;
      equal += 0.5 * p.nominal.ambiguous;
    }
    equal_weight.push_back(equal);
    for (Comparison* x : {&a, &c, &w}) {
      if (x->n == 0) continue;
      x->predicted /= x->n, x->predicted_lo /= x->n, x->predicted_hi /= x->n;
      x->pass = pp::BinomialAccepts(x->k, {{x->n, x->predicted_lo, x->predicted_hi}}, alpha,
                                    &x->k_lo, &x->k_hi);
    }
    out.ambiguous.push_back(a);
    out.correct.push_back(c);
    out.within.push_back(w);
    out.other_row_predicted.push_back(a.n > 0 ? off / a.n : NAN);
    out.other_row_measured.push_back(a.n > 0 ? off_meas / a.n : NAN);
  }
  // The totals: independent gestures at every separation (one user each), a sum of binomials.
  for (auto [per, all] :
       {std::pair(&out.ambiguous, &out.ambiguous_all), std::pair(&out.correct, &out.correct_all),
        std::pair(&out.within, &out.within_all)}) {
    std::vector<pp::BinomialGroup> groups;
    for (const Comparison& c : *per) {
      all->n += c.n, all->k += c.k;
      all->predicted += c.n * c.predicted;
      all->predicted_lo += c.n * c.predicted_lo, all->predicted_hi += c.n * c.predicted_hi;
      groups.push_back({c.n, c.predicted_lo, c.predicted_hi});
    }
    all->predicted /= std::max(1, all->n), all->predicted_lo /= std::max(1, all->n);
    all->predicted_hi /= std::max(1, all->n);
    all->pass = pp::BinomialAccepts(all->k, groups, alpha, &all->k_lo, &all->k_hi);
  }
  auto neg = NegligibleFrom(su, o, pop, rule, mi, equal_weight);
  if (!neg) return std::unexpected(neg.error());
  out.negligible_from = *neg;
  return out;
}

// The "at every separation" check of one quantity, naming the separations that fail.
Check CompareCheck(const std::string& name, const std::vector<Comparison>& v,
                   const std::vector<double>& seps_cm) {
  Check ch{name, true, ""};
  std::string fails;
  int ok = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].n > 0 && v[i].pass) {
      ++ok;
      continue;
    }
    ch.passed = false;
    fails += Fmt("%g cm: %.0f of %.0f, accepted ", seps_cm[i], v[i].k, v[i].n) +
             Fmt("%.0f-%.0f; ", v[i].k_lo, v[i].k_hi);
  }
  ch.detail =
      Fmt("%.0f of %.0f separations within the binomial bounds", ok, static_cast<double>(v.size()));
  if (!fails.empty()) ch.detail += ": " + fails.substr(0, fails.size() - 2);
  return ch;
}

std::string PctList(const std::vector<Comparison>& v, const std::vector<size_t>& idx,
                    bool measured) {
  std::string s;
  for (size_t i : idx) {
    if (!s.empty()) s += " / ";
    s += Fmt("%.0f", 100 * (measured ? v[i].measured() : v[i].predicted));
  }
  return s + "%";
}

// The paper's §5.2 claims beside the prediction and the sample, verdicts from the numbers: a
// claim holds for a row and ray when the predicted fraction of gestures against it stays below
// o.negligible_fraction (from 3 cm for the ambiguity; at every separation for D_mah < 2).
nlohmann::json PaperClaims(const Setup& su, const SeparationCheckOptions& o,
                           const std::array<std::array<RowRayResult, 2>, kRows>& rr) {
  const size_t i3 = static_cast<size_t>(
      std::find_if(su.seps_cm.begin(), su.seps_cm.end(), [](double c) { return c >= 3; }) -
      su.seps_cm.begin());
  // The cans' centres seen from the nominal hand at 3 cm (deg).
  const Eigen::Vector3d hand = FacingCan(CanCentre(0.03, 0)).FromUser(o.hand_user);
  const double apart =
      std::acos(std::clamp(
          (CanCentre(0.03, 0) - hand).normalized().dot((CanCentre(0.03, 1) - hand).normalized()),
          -1.0, 1.0)) /
      kDeg;
  nlohmann::json amb = nlohmann::json::object(), within = nlohmann::json::object();
  std::array<bool, kRows> amb_holds{}, within_holds{};
  for (int r = 0; r < kRows; ++r) {
    amb_holds[r] = within_holds[r] = true;
    for (PointingMethod m : gesture::kPointingMethods) {
      const int mi = static_cast<int>(m);
      const RowRayResult& x = rr[r][mi];
      double max_from3 = 0, max_outside = 0;
      for (size_t i = i3; i < x.ambiguous.size(); ++i)
        max_from3 = std::max(max_from3, x.ambiguous[i].predicted);
      for (const Comparison& w : x.within) max_outside = std::max(max_outside, 1 - w.predicted);
      const bool a_ok = max_from3 < o.negligible_fraction;
      const bool w_ok = max_outside < o.negligible_fraction;
      amb_holds[r] = amb_holds[r] && a_ok, within_holds[r] = within_holds[r] && w_ok;
      double half_width = NAN;  // the D <= D_thresh ellipse's half width in theta (deg)
      for (const auto& c : su.estimators[0].table().categories)
        if (c.name == "target_2")
          half_width = su.est_opts.d_thresh *
                       pp::EffectiveSigma(c.stats[mi].sigma_theta, kCheckedRows[r].covariance) /
                       kDeg;
      const std::string key = std::string(kCheckedRows[r].key) + "/" + PointingMethodName(m);
      amb[key] = {{"predicted_ambiguous_at_2cm", x.ambiguous[0].predicted},
                  {"predicted_ambiguous_at_3cm", x.ambiguous[i3].predicted},
                  {"measured_ambiguous_at_3cm", x.ambiguous[i3].measured()},
                  {"predicted_max_ambiguous_from_3cm", max_from3},
                  {"predicted_below_negligible_from_cm", 100 * x.negligible_from},
                  {"ellipse_half_width_theta_deg", half_width},
                  {"holds", a_ok}};
      within[key] = {{"predicted_intended_within", x.within[0].predicted},
                     {"measured_intended_within", x.within_all.measured()},
                     {"holds", w_ok}};
    }
  }
  auto verdicts = [](const std::array<bool, kRows>& h) {
    nlohmann::json v;
    for (int r = 0; r < kRows; ++r) v[kCheckedRows[r].key] = h[r] ? "holds" : "contradicted";
    return v;
  };
  return nlohmann::json::array(
      {{{"claim",
         "ambiguous only at 2 cm; for 3 cm or more the unintended can is always over "
         "D_thresh (no ambiguity)"},
        {"paper", "Fig. 10, one user, 5 gestures per can and separation"},
        {"verdict", verdicts(amb_holds)},
        {"cans_apart_from_hand_at_3cm_deg", apart},
        {"why",
         "the D <= D_thresh ellipse is 2 x ellipse_half_width_theta_deg wide; when that exceeds "
         "the cans' angular separation a ray between them has both cans within D_thresh at a "
         "ratio near 1, so a population drawn from Table 2 is flagged ambiguous up to "
         "predicted_below_negligible_from_cm"},
        {"negligible_fraction", o.negligible_fraction},
        {"rows", amb}},
       {{"claim", "the corrected D_mah of the intended can is always below 2"},
        {"paper", "Fig. 10 (per-separation means of one user)"},
        {"verdict", verdicts(within_holds)},
        {"why",
         "per gesture the intended can is within D_thresh only with probability "
         "predicted_intended_within (P(chi2_2 <= 4) = 0.86 if the statistics matched a Gaussian "
         "population exactly); the literal S = diag(sigma) narrows the ellipse well below the "
         "population's spread"},
        {"negligible_fraction", o.negligible_fraction},
        {"rows", within}}});
}

// Fig. 10's ambiguity as predicted and measured, both rows, for ray mi.
Status PlotAmbiguity(const Setup& su, int mi,
                     const std::array<std::array<RowRayResult, 2>, kRows>& rr,
                     ExperimentResult* res) {
  const std::string name = gesture::PointingMethodName(static_cast<PointingMethod>(mi));
  std::vector<LineSeries> series;
  const unsigned char col[kRows][3] = {{200, 90, 0}, {0, 120, 230}};  // BGR
  const char* kShort[kRows] = {"diag(s^2)", "diag(s)"};
  for (int r = 0; r < kRows; ++r) {
    const RowRayResult& x = rr[r][mi];
    std::vector<double> pred, meas, lo, hi;
    for (const Comparison& c : x.ambiguous) {
      pred.push_back(c.predicted), meas.push_back(c.measured());
      lo.push_back(c.n > 0 ? static_cast<double>(c.k_lo) / c.n : NAN);
      hi.push_back(c.n > 0 ? static_cast<double>(c.k_hi) / c.n : NAN);
    }
    const std::string label = kShort[r];
    const auto [b, g, rd] = std::tuple(col[r][0], col[r][1], col[r][2]);
    series.push_back({label + " predicted", su.seps_cm, pred, b, g, rd, false, false});
    series.push_back({label + " measured", su.seps_cm, meas, b, g, rd, true, true});
    if (r != 0) continue;  // the literal row's bounds hug zero
    series.push_back({label + " accepted", su.seps_cm, lo, 170, 170, 170, true, false});
    series.push_back({"", su.seps_cm, hi, 170, 170, 170, true, false});
  }
  LinePlotOptions po;
  po.title = "Ambiguous gestures, " + std::string(mi == 0 ? "Elbow-Hand" : "Head-Hand") +
             ", users drawn from Table 2: predicted vs measured";
  po.x_label = "separation (cm)";
  po.y_label = "fraction ambiguous";
  po.width = 1100;
  return WritePlot(su, series, po, "pointing_ambiguity_" + name + ".png", res);
}

// The population sample against the prediction: JSON, checks, table rows and plots.
Status RunPopulationCheck(const Setup& su, const SeparationCheckOptions& o, ExperimentResult* res) {
  const int users = su.ctx.quick ? o.users_quick : o.users;
  auto sample = SamplePopulation(su, users);
  if (!sample) return std::unexpected(sample.error());
  // Per row, ray and quantity (3): every separation and the total.
  const int comparisons = kRows * 2 * 3 * (static_cast<int>(su.seps.size()) + 1);
  const double alpha = o.family_alpha / comparisons;

  std::array<std::array<RowRayResult, 2>, kRows> rr;
  nlohmann::json& j = res->json["population_check"];
  const int detected = sample->gestures - sample->missed;
  const Eigen::Vector3d hand_mean = sample->hand_sum / std::max(1, detected);
  const double dist_mean = sample->dist_sum / std::max(1, detected);
  const double dist_sd =
      std::sqrt(std::max(0.0, sample->dist_sum2 / std::max(1, detected) - dist_mean * dist_mean));
  j["users_per_separation"] = users;
  j["user_seeds"] = {SampleUserSeed(su.ctx.seed, 0),
                     SampleUserSeed(su.ctx.seed, users * static_cast<int>(su.seps.size()) - 1)};
  j["gestures"] = sample->gestures;
  j["missed_gestures"] = sample->missed;
  j["design"] =
      "users_per_separation users at every separation, another user for every gesture, at the two "
      "cans in turn: every gesture is an independent draw from the population";
  j["comparisons"] = comparisons;
  j["family_alpha"] = o.family_alpha;
  j["alpha_per_comparison"] = alpha;
  j["prediction"] = {
      {"method",
       "numerical integration over the measured-error distribution (pointing_prediction.h)"},
      {"grid_step_deg", o.prediction.grid_step / kDeg},
      {"spread_nodes", o.prediction.spread_nodes},
      {"hand_user_frame_m", {o.hand_user.x(), o.hand_user.y(), o.hand_user.z()}},
      {"hand_distance_sd_m", o.prediction.hand_distance_sd},
      {"facing_sd_deg", o.facing_sd / kDeg},
      {"sigma_margin", o.prediction.sigma_margin}};
  const double facing_mean = sample->facing_sum / std::max(1, detected);
  const double facing_sd = std::sqrt(
      std::max(0.0, sample->facing_sum2 / std::max(1, detected) - facing_mean * facing_mean));
  j["sample_hand"] = {{"mean_user_frame_m", {hand_mean.x(), hand_mean.y(), hand_mean.z()}},
                      {"distance_to_intended_mean_m", dist_mean},
                      {"distance_to_intended_sd_m", dist_sd},
                      {"detector_heading_error_mean_deg", facing_mean / kDeg},
                      {"detector_heading_error_sd_deg", facing_sd / kDeg}};
  res->checks.push_back({"separation sample: at least 95% of the gestures detected",
                         sample->missed <= sample->gestures / 20,
                         Fmt("%.0f of %.0f", detected, sample->gestures)});
  const double hand_off = (hand_mean - o.hand_user).norm();
  res->checks.push_back(
      {"separation sample: the mean hand is where the prediction has it",
       hand_off <= o.hand_tolerance,
       Fmt("%.3f m from the nominal hand (tolerance %.2f m); distance to the can sd %.3f m",
           hand_off, o.hand_tolerance, dist_sd)});

  for (int r = 0; r < kRows; ++r)
    for (PointingMethod m : gesture::kPointingMethods) {
      const int mi = static_cast<int>(m);
      auto x = CompareRowRay(su, o, *sample, r, mi, alpha);
      if (!x) return std::unexpected(x.error());
      rr[r][mi] = *x;
      const std::string name = PointingMethodName(m);
      const std::string tag = name + " [" + kCheckedRows[r].label + "]";
      nlohmann::json per = nlohmann::json::array();
      for (size_t i = 0; i < su.seps.size(); ++i)
        per.push_back(
            {{"separation_cm", su.seps_cm[i]},
             {"n", x->ambiguous[i].n},
             {"ambiguous", x->ambiguous[i].Json()},
             {"correct", x->correct[i].Json()},
             {"intended_within", x->within[i].Json()},
             {"other_can_not_target_2_row",
              {{"predicted", x->other_row_predicted[i]}, {"measured", x->other_row_measured[i]}}}});
      nlohmann::json& rj = j["rows"][kCheckedRows[r].key];
      rj["covariance"] = pp::CovarianceName(kCheckedRows[r].covariance);
      rj["estimator"] = kConfigs[kCheckedRows[r].estimator].key;
      rj[name] = {{"per_separation", per},
                  {"all_separations",
                   {{"n", x->ambiguous_all.n},
                    {"ambiguous", x->ambiguous_all.Json()},
                    {"correct", x->correct_all.Json()},
                    {"intended_within", x->within_all.Json()}}},
                  {"predicted_ambiguous_below_negligible_from_cm", 100 * x->negligible_from}};
      res->checks.push_back(CompareCheck(
          tag + ": ambiguous fraction as predicted at every separation", x->ambiguous, su.seps_cm));
      res->checks.push_back(
          CompareCheck(tag + ": intended-can fraction as predicted at every separation", x->correct,
                       su.seps_cm));
      res->checks.push_back(
          CompareCheck(tag + ": intended-within-D_thresh fraction as predicted at every separation",
                       x->within, su.seps_cm));
      for (auto [what, c] :
           {std::pair("ambiguous", &x->ambiguous_all), std::pair("intended-can", &x->correct_all),
            std::pair("intended-within-D_thresh", &x->within_all)})
        res->checks.push_back(
            {tag + ": " + what + " gestures over all separations as predicted", c->pass,
             Fmt("%.0f of %.0f, predicted %.1f, ", c->k, c->n, c->predicted * c->n) +
                 Fmt("accepted %.0f-%.0f", c->k_lo, c->k_hi)});
      const std::vector<size_t> show = {0, 1, 3, 6, 8, 13};  // 2, 3, 5, 8, 10, 15 cm
      res->table.push_back(
          {tag + " ambiguous at 2/3/5/8/10/15 cm, predicted", PctList(x->ambiguous, show, false)});
      res->table.push_back(
          {tag + " ambiguous at 2/3/5/8/10/15 cm, measured", PctList(x->ambiguous, show, true)});
      res->table.push_back(
          {tag + " intended can chosen at 2/3/5/8/10/15 cm, predicted / measured",
           PctList(x->correct, show, false) + " / " + PctList(x->correct, show, true)});
      res->table.push_back({tag + " predicted ambiguous below 1% from",
                            std::isnan(x->negligible_from)
                                ? std::string("never within 1 m")
                                : Fmt("%.1f cm", 100 * x->negligible_from)});
    }
  res->table.push_back({"separation sample: users x separations (missed)",
                        Fmt("%.0f x %.0f (%.0f missed)", users, static_cast<double>(su.seps.size()),
                            sample->missed)});
  res->json["paper_claims"] = PaperClaims(su, o, rr);
  for (int mi = 0; mi < 2; ++mi)
    if (auto st = PlotAmbiguity(su, mi, rr, res); !st) return st;
  return {};
}

}  // namespace

Result<ExperimentResult> RunPointing(const EvalContext& ctx) {
  Overrides ov;
  if (auto st = ApplyOverrides(ctx.args, &ov); !st) return std::unexpected(st.error());
  const gesture::PointingEstimatorOptions est_opts = ov.estimator;
  auto estimators = LoadEstimators(est_opts);
  if (!estimators) return std::unexpected(estimators.error());
  const gesture::PointingDetectorOptions det_opts;
  const std::vector<double> seps = Separations();

  auto primary = RunUser(ctx, kUserSeed + ctx.seed, ov.population, *estimators, det_opts, seps);
  if (!primary) return std::unexpected(primary.error());

  Setup su{ctx, ov, est_opts, det_opts, *estimators, seps, {}};
  for (double s : seps) su.seps_cm.push_back(std::round(s * 1000) / 10);
  ExperimentResult res;
  ReportSetup(su, *primary, &res);

  std::filesystem::create_directories(ctx.out_dir);
  if (auto st = ReportMethods(su, *primary, &res); !st) return std::unexpected(st.error());
  // The population sample against the prediction (both rows).
  if (auto st = RunPopulationCheck(su, ov.check, &res); !st) return std::unexpected(st.error());
  // How typical is this user: the same test for more fresh users (not with --quick).
  if (!ctx.quick) {
    if (auto st = RunSweep(su, &res); !st) return std::unexpected(st.error());
  }
  return res;
}

}  // namespace semnav::eval
