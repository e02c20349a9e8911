// semnav-eval pointing-population (Cosgun & Christensen §5.2, Table 2): is the simulated user
// population as accurate as the paper's users? Table 2's sigma is the spread over ALL gestures of
// all its users at a target (per-user bias + per-gesture spread + skeleton-tracker noise, pooled),
// so the simulated population must show that total where the robot measures it: rays from the
// core PointingDetector on the simulated skeletons, the target's angles in the estimator's
// (gravity-aligned) hand frame, exactly as `semnav-eval train-pointing` measures them, but for
// many users instead of six, so the sample spread is the population's.
//
//   users:    `users` (default 200, --quick 400) population users, pointing seeds
//             pointing_scene::PopulationUserSeed(--seed, u): neither training users nor the
//             evaluation users of `semnav-eval pointing`;
//   targets:  the seven training targets of train-pointing (--quick: target_2 only, where the
//             object separation test's cans stand);
//   gestures: `gestures` (default 2) per user and target.
// Per ray, target and angle: the total mean and sd (every gesture), the across-user sd (of the
// user means, less the within part) and the within-user sd, and the tracker part (measured angle
// minus the simulator's true aim of that gesture). Checks (target_2, both rays, both angles):
// the total sigma is within 10% of Table 2's Target 2 sigma (the sample sd of 400 users x 2
// gestures scatters by ~3% from seed to seed: seeds 1-3 measured x0.93..x1.06; before the
// tracker-aware decomposition elbow-hand theta measured x1.12 with 800 users), the total mean
// within 1.5 deg of its mu (the simulator is parameterised with Table 2's Target 2 column for
// every target).
// Overrides (NAME=VALUE): users, gestures, sim.between_user_fraction, sim.spread_log_sigma,
// sim.tracker_scale (multiplies the tracker sigmas the population subtracts; 0: none).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "eval/experiment.h"
#include "eval/pointing_scene.h"
#include "semnav/core/gesture/pointing.h"

namespace semnav::eval {
namespace {

namespace ps = pointing_scene;
using gesture::PointingMethod;

constexpr double kDeg = M_PI / 180.0;

struct Overrides {
  int users = 200;
  int gestures = 2;
  sim::PointingPopulation population;
};

Status Apply(const std::vector<std::string>& args, bool quick, Overrides* o) {
  if (quick) o->users = 400;
  double tracker_scale = 1.0;
  auto parsed = ParseNumericOverrides(args);
  if (!parsed) return std::unexpected(parsed.error());
  for (const auto& [k, v] : *parsed) {
    if (k == "users" && v >= 2 && v <= 5000)
      o->users = static_cast<int>(v);
    else if (k == "gestures" && v >= 2 && v <= 50)
      o->gestures = static_cast<int>(v);
    else if (k == "sim.between_user_fraction")
      o->population.between_user_fraction = v;
    else if (k == "sim.spread_log_sigma")
      o->population.spread_log_sigma = v;
    else if (k == "sim.tracker_scale" && v >= 0)
      tracker_scale = v;
    else
      return MakeError(ErrorCode::kInvalidArgument, "unknown or out-of-range option " + k);
  }
  for (auto* s : {&o->population.tracker_sigma_theta_deg, &o->population.tracker_sigma_psi_deg})
    for (double& x : *s) x *= tracker_scale;
  return o->population.Validate();
}

// One angle's samples, grouped by user.
struct Samples {
  std::vector<std::vector<double>> by_user;  // deg
  std::vector<double> tracker;               // measured - true aim, deg
};

struct Spread {
  double mean = NAN, sd = NAN, between_sd = NAN, within_sd = NAN, tracker_sd = NAN;
  int n = 0;
};

Spread Analyze(const Samples& s) {
  Spread r;
  double sum = 0, sum2 = 0, within2 = 0;
  int within_dof = 0, users = 0;
  std::vector<double> means;
  for (const auto& u : s.by_user) {
    if (u.empty()) continue;
    double m = 0;
    for (double x : u) m += x, sum += x, sum2 += x * x, ++r.n;
    m /= u.size();
    for (double x : u) within2 += (x - m) * (x - m);
    within_dof += static_cast<int>(u.size()) - 1;
    means.push_back(m);
    ++users;
  }
  if (r.n < 2) return r;
  r.mean = sum / r.n;
  r.sd = std::sqrt(std::max(0.0, (sum2 - r.n * r.mean * r.mean) / (r.n - 1)));
  r.within_sd = within_dof > 0 ? std::sqrt(within2 / within_dof) : NAN;
  // Var(user means) = between^2 + within^2 / g (g gestures a user).
  double mm = 0, mv = 0;
  for (double m : means) mm += m;
  mm /= users;
  for (double m : means) mv += (m - mm) * (m - mm);
  mv /= std::max(1, users - 1);
  const double g = static_cast<double>(r.n) / users;
  const double w2 = std::isfinite(r.within_sd) ? r.within_sd * r.within_sd : 0.0;
  r.between_sd = std::sqrt(std::max(0.0, mv - w2 / g));
  if (s.tracker.size() >= 2) {
    double tm = 0, tv = 0;
    for (double x : s.tracker) tm += x;
    tm /= s.tracker.size();
    for (double x : s.tracker) tv += (x - tm) * (x - tm);
    r.tracker_sd = std::sqrt(tv / (s.tracker.size() - 1));
  }
  return r;
}

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0, double e = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d, e);
  return buf;
}

// samples[method][angle 0 theta / 1 psi][target]; the last target index pools all targets.
using SampleGrid = std::array<std::array<std::vector<Samples>, 2>, 2>;

struct Collected {
  SampleGrid samples;
  int missed = 0, total = 0, inexact = 0;
};

// Every population user points at every target; the detector's rays' angles go into the grid.
Status Collect(const EvalContext& ctx, const Overrides& ov,
               const std::vector<ps::TrainingTarget>& targets, Collected* c) {
  const size_t nt = targets.size();
  auto& samples = c->samples;
  for (auto& m : samples)
    for (auto& a : m) {
      a.assign(nt + 1, {});
      for (auto& s : a) s.by_user.assign(ov.users, {});
    }

  auto world = ps::MakeWorld({});
  if (!world) return std::unexpected(world.error());
  for (int u = 0; u < ov.users; ++u) {
    const std::uint64_t pseed = ps::PopulationUserSeed(ctx.seed, u);
    auto sim = ps::MakeSimulator(*world, pseed, pseed, ov.population);
    if (!sim) return std::unexpected(sim.error());
    auto det = gesture::PointingDetector::Create();
    if (!det) return std::unexpected(det.error());
    auto n = ps::PointAtEach(
        sim->get(), &*det, targets, ov.gestures,
        [&](size_t k, const Eigen::Vector3d& target, const gesture::PointingGesture& g,
            const sim::GestureAim& aim) {
          c->inexact += !(*sim)->people()[0].pointing_arm_exact;
          for (PointingMethod m : gesture::kPointingMethods) {
            const int mi = static_cast<int>(m);
            const auto frame =
                gesture::MakeHandFrame(g.ray(m), gesture::HandFrameReference::kGravity);
            const gesture::PointingAngles a = gesture::TargetAngles(frame, target);
            const sim::AimAngles& truth = mi == 0 ? aim.elbow_hand : aim.head_hand;
            const std::array<double, 2> meas = {a.theta / kDeg, a.psi / kDeg};
            const std::array<double, 2> tru = {truth.theta / kDeg, truth.psi / kDeg};
            for (int ang = 0; ang < 2; ++ang)
              for (size_t slot : {k, nt}) {
                samples[mi][ang][slot].by_user[u].push_back(meas[ang]);
                samples[mi][ang][slot].tracker.push_back(meas[ang] - tru[ang]);
              }
          }
        });
    if (!n) return std::unexpected(n.error());
    c->total += n->total;
    c->missed += n->missed;
  }
  return {};
}

// The run's parameters and gesture counts, and the detection check.
void ReportHeader(const Overrides& ov, size_t nt, const Collected& c, ExperimentResult* res) {
  nlohmann::json& j = res->json;
  j["paper"] = "Cosgun & Christensen, section 5.2, Table 2: total spread of the simulated users";
  j["users"] = ov.users;
  j["gestures_per_user_and_target"] = ov.gestures;
  j["gestures"] = c.total;
  j["missed_gestures"] = c.missed;
  j["inexact_arm_poses"] = c.inexact;
  j["hand_frame"] = "gravity";
  const auto& p = ov.population;
  j["population"] = {{"mu_theta_deg", p.mu_theta_deg},
                     {"sigma_theta_deg", p.sigma_theta_deg},
                     {"mu_psi_deg", p.mu_psi_deg},
                     {"sigma_psi_deg", p.sigma_psi_deg},
                     {"tracker_sigma_theta_deg", p.tracker_sigma_theta_deg},
                     {"tracker_sigma_psi_deg", p.tracker_sigma_psi_deg},
                     {"between_user_fraction", p.between_user_fraction},
                     {"spread_log_sigma", p.spread_log_sigma}};
  res->table.push_back(
      {"users x targets x gestures", Fmt("%.0f x %.0f x %.0f (%.0f missed)", ov.users,
                                         static_cast<double>(nt), ov.gestures, c.missed)});
  res->checks.push_back({"at least 95% of the gestures detected", c.missed <= c.total / 20,
                         Fmt("%.0f of %.0f", c.total - c.missed, c.total)});
}

// Per ray, target and angle: the spread in the JSON; Table 2 rows and checks where it has them.
void ReportSpreads(const std::vector<ps::TrainingTarget>& targets, const SampleGrid& samples,
                   ExperimentResult* res) {
  // Table 2 (deg): [method][angle] = {mu, sigma}, Target 2 and All Targets.
  const double t2[2][2][2] = {{{-3.8, 6.6}, {11.3, 10.9}}, {{10.2, 6.7}, {-5.7, 8.0}}};
  const double all[2][2][2] = {{{-11.2, 7.6}, {9.6, 6.3}}, {{-2.4, 9.6}, {-5.3, 6.4}}};
  const char* kAngle[2] = {"theta", "psi"};
  const size_t nt = targets.size();
  nlohmann::json& j = res->json;
  for (PointingMethod m : gesture::kPointingMethods) {
    const int mi = static_cast<int>(m);
    const std::string mname = gesture::PointingMethodName(m);
    for (size_t k = 0; k <= nt; ++k) {
      const std::string tname = k < nt ? targets[k].name : "all_targets";
      if (k == nt && nt == 1) continue;  // the same gestures
      for (int ang = 0; ang < 2; ++ang) {
        const Spread s = Analyze(samples[mi][ang][k]);
        j["spread"][mname][tname][kAngle[ang]] = {{"n", s.n},
                                                  {"mean_deg", s.mean},
                                                  {"sd_deg", s.sd},
                                                  {"between_user_sd_deg", s.between_sd},
                                                  {"within_user_sd_deg", s.within_sd},
                                                  {"tracker_sd_deg", s.tracker_sd}};
        const bool t2row = tname == "target_2";
        const bool allrow = tname == "all_targets";
        if (!t2row && !allrow) continue;
        const double(&ref)[2] = t2row ? t2[mi][ang] : all[mi][ang];
        res->table.push_back({mname + " " + tname + " " + kAngle[ang] +
                                  " mean / sd (between, within, tracker) vs Table 2 (deg)",
                              Fmt("%+.1f / %.2f (%.1f, %.1f, %.1f)", s.mean, s.sd, s.between_sd,
                                  s.within_sd, s.tracker_sd) +
                                  Fmt(" vs %+.1f / %.1f", ref[0], ref[1])});
        if (!t2row) continue;
        const double ratio = s.sd / ref[1];
        res->checks.push_back(
            {mname + " target_2 " + kAngle[ang] + ": total sigma within 10% of Table 2",
             std::abs(ratio - 1.0) <= 0.10, Fmt("%.2f vs %.1f deg (x%.3f)", s.sd, ref[1], ratio)});
        res->checks.push_back(
            {mname + " target_2 " + kAngle[ang] + ": mean within 1.5 deg of Table 2",
             std::abs(s.mean - ref[0]) <= 1.5, Fmt("%+.2f vs %+.1f deg", s.mean, ref[0])});
      }
    }
  }
}

}  // namespace

Result<ExperimentResult> RunPointingPopulation(const EvalContext& ctx) {
  Overrides ov;
  if (auto st = Apply(ctx.args, ctx.quick, &ov); !st) return std::unexpected(st.error());
  std::vector<ps::TrainingTarget> targets = ps::TrainingTargets();
  if (ctx.quick) targets = {targets[1]};

  Collected c;
  if (auto st = Collect(ctx, ov, targets, &c); !st) return std::unexpected(st.error());

  ExperimentResult res;
  ReportHeader(ov, targets.size(), c, &res);
  ReportSpreads(targets, c.samples, &res);
  std::filesystem::create_directories(ctx.out_dir);
  return res;
}

}  // namespace semnav::eval
