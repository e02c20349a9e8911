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
//    (config/pointing_stats_table2.txt), the configuration before the deviation.
//
// Output pointing.json: per method, estimator and separation the D_mah of the intended and of
// the other can, corrected and uncorrected (mean over the 10 gestures, and each gesture), the
// fraction flagged ambiguous / chosen correctly / none; pointing_elbow_hand.png and
// pointing_head_hand.png like Fig. 10 (intended green, other red, solid corrected, dashed
// uncorrected). Checks (the paper's three observations, on the per-separation means that Fig. 10
// plots): the intended can has the lower D_mah at every separation; its corrected D_mah is below
// D_thresh = 2 at every separation; gestures are flagged ambiguous only at the smallest
// separations (none above 4 cm). Also reported per separation: the fraction of gestures whose
// OTHER can is within D_thresh as well (the paper's §5.2 reading of ambiguity; the ratio test of
// §4.2 flags a subset). Without --quick the whole test is repeated for 20 more fresh users to
// show how typical the first one is ("users_sweep", with each user's largest flagged
// separation). Ablations (NAME=VALUE; the checks are meant for the defaults): users=N (sweep),
// sim.between_user_fraction=F, estimator.ambiguity_ratio=R.
#include "semnav/core/gesture/pointing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>

#include "eval/experiment.h"
#include "eval/plot.h"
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

constexpr int kEstimators = 3;
struct EstimatorConfig {
  const char* key;    // JSON
  const char* label;  // table rows
  const char* stats_file;
  gesture::HandFrameReference frame;
};
const std::array<EstimatorConfig, kEstimators> kConfigs = {{
    {"trained_gravity_frame", "", "pointing_stats.txt", gesture::HandFrameReference::kGravity},
    {"trained_paper_frame", " [paper frame, trained]", "pointing_stats_sensor_z.txt",
     gesture::HandFrameReference::kSensorZ},
    {"table2_paper_frame", " [paper frame, Table 2]", "pointing_stats_table2.txt",
     gesture::HandFrameReference::kSensorZ},
}};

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

}  // namespace

// NAME=VALUE overrides (ablations; the checks are defined for the defaults): users (sweep size),
// sim.between_user_fraction, estimator.ambiguity_ratio.
struct Overrides {
  int sweep_users = kSweepUsers;
  sim::PointingPopulation population;
  gesture::PointingEstimatorOptions estimator;  // defaults: D_thresh 2, closest row, gravity
};

Status ApplyOverrides(const std::vector<std::string>& args, Overrides* o) {
  auto parsed = ParseNumericOverrides(args);
  if (!parsed) return std::unexpected(parsed.error());
  for (const auto& [k, v] : *parsed) {
    if (k == "users" && v >= 1 && v <= 1000)
      o->sweep_users = static_cast<int>(v);
    else if (k == "sim.between_user_fraction")
      o->population.between_user_fraction = v;
    else if (k == "estimator.ambiguity_ratio")
      o->estimator.ambiguity_ratio = v;
    else
      return MakeError(ErrorCode::kInvalidArgument, "unknown or out-of-range option " + k);
  }
  if (auto st = o->population.Validate(); !st) return st;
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
    j["estimators"][c.key] = {{"stats_file", std::string("config/") + c.stats_file},
                              {"hand_frame", gesture::HandFrameReferenceName(c.frame)}};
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
  res->table.push_back({tag + " other can within D_thresh at 2 / 3 / 4 cm, above 4 cm",
                        Fmt("%.0f%% / %.0f%% / %.0f%%, %.0f%%", 100 * s.frac_oth_below[0],
                            100 * s.frac_oth_below[1], 100 * s.frac_oth_below[2],
                            100 * Mean(std::vector<double>(s.frac_oth_below.begin() + 3,
                                                           s.frac_oth_below.end())))});
  res->table.push_back({tag + " chose the intended can", Fmt("%.0f%%", 100 * Mean(s.correct))});
}

// The paper's three observations as checks, and the Fig. 10 plot, for ray mi.
Status ReportChecksAndPlot(const Setup& su, const std::string& name, int mi,
                           const MethodSummary& s, const CheckOutcome& c, ExperimentResult* res) {
  res->checks.push_back({name + ": intended can has the lower D_mah at every separation",
                         c.lower,
                         c.lower ? Fmt("per gesture: %.0f%% lower", 100 * Mean(s.frac_int_lower))
                                 : c.lower_detail});
  res->checks.push_back(
      {name + ": corrected intended D_mah < 2 at every separation", c.below,
       (c.below ? Fmt("max mean %.2f", *std::max_element(s.d_int.begin(), s.d_int.end()))
                : c.below_detail) +
           Fmt("; per gesture: %.0f%% below 2", 100 * Mean(s.frac_int_below))});
  res->checks.push_back(
      {name + ": ambiguous only at separations <= 4 cm", c.ambiguity,
       c.ambiguity ? Fmt("ambiguous at 2/3/4 cm: %.0f/%.0f/%.0f%%", 100 * s.ambiguous[0],
                         100 * s.ambiguous[1], 100 * s.ambiguous[2])
                   : c.ambiguity_detail});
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
  const std::string plot =
      (std::filesystem::path(su.ctx.out_dir) / ("pointing_" + name + ".png")).string();
  if (auto st = PlotLines(series, po, plot); !st) return std::unexpected(st.error());
  res->plots.push_back(plot);
  return {};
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
                            Fmt("%.0f / %.0f / %.0f of %.0f", pass_lower[e][mi],
                                pass_below[e][mi], pass_amb[e][mi], ov.sweep_users)});
  }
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
  // How typical is this user: the same test for more fresh users (not with --quick).
  if (!ctx.quick) {
    if (auto st = RunSweep(su, &res); !st) return std::unexpected(st.error());
  }
  return res;
}

}  // namespace semnav::eval
