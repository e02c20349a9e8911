// semnav-eval train-pointing (Cosgun & Christensen §5.2, Table 2): the pointing error statistics
// the estimator reads, measured the way the paper measured them -- users point at known targets,
// the robot's own pipeline turns skeletons into rays, and per method and target the mean and
// standard deviation of the target's angles in the hand frame are computed.
//
//   users:    6 training users (the paper: six), per-user pointing seeds
//             pointing_scene::TrainingUserSeed(--seed, u): disjoint from every evaluation user
//             of `semnav-eval pointing`. Their style is drawn inside the simulator and never read
//             here: only skeleton frames (-> PointingDetector) and the target positions are used,
//             as the paper used skeletons and surveyed target points.
//   targets:  7 (the paper: 4 on the table, 3 on the wall; Fig. 8 gives no coordinates, so these
//             are ASSUMED, user frame, m): target_1..4 on the table top (z 0.75) at (0.75, +0.45),
//             (0.75, 0) = target_2 where the separation test's cans stand, (0.75, -0.45),
//             (1.05, 0); target_5..7 on a wall 1.5 m to the user's right at z 1.2 and x 0.5, 1.0,
//             1.5.
//   gestures: 5 per user and target (--quick: 2), each one armed detector hold (the paper used
//             30 frames of one gesture; a hold here averages ~10 frames, and the estimator scores
//             such averaged rays, so its statistics are measured on them).
// Output DIR/pointing_stats.txt (gravity-aligned hand frame: the estimator's default) and
// DIR/pointing_stats_sensor_z.txt (the paper's angle-axis frame, for the ablation), each with the
// seven located categories and the pooled all_targets fallback row, and train-pointing.json.
// `semnav-eval train-pointing --out config` refreshes the shipped tables; check "shipped table is
// this run's output" (full run only) compares them byte for byte.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "eval/experiment.h"
#include "eval/pointing_scene.h"
#include "semnav/core/gesture/pointing.h"

#ifndef SEMNAV_CONFIG_DIR
#define SEMNAV_CONFIG_DIR "config"
#endif

namespace semnav::eval {
namespace {

namespace ps = pointing_scene;
using gesture::HandFrameReference;
using gesture::PointingAngles;
using gesture::PointingMethod;

constexpr double kDeg = M_PI / 180.0;
constexpr int kTrainingUsers = 6;

std::string StatsFileName(HandFrameReference f) {
  return f == HandFrameReference::kGravity ? "pointing_stats.txt" : "pointing_stats_sensor_z.txt";
}

constexpr std::array<HandFrameReference, 2> kFrames = {HandFrameReference::kGravity,
                                                       HandFrameReference::kSensorZ};

// samples[frame][method][target]
using SampleGrid = std::array<std::array<std::vector<std::vector<PointingAngles>>, 2>, 2>;

struct Collected {
  SampleGrid samples;
  int missed = 0, total = 0;
  nlohmann::json users = nlohmann::json::array();
};

// The training users point at every target; each ray's target angles in both hand frames.
Status Collect(const EvalContext& ctx, const std::vector<ps::TrainingTarget>& targets,
               int per_target, Collected* c) {
  auto& samples = c->samples;
  for (auto& f : samples)
    for (auto& m : f) m.assign(targets.size(), {});

  auto world = ps::MakeWorld({});
  if (!world) return std::unexpected(world.error());
  for (int u = 0; u < kTrainingUsers; ++u) {
    const std::uint64_t pseed = ps::TrainingUserSeed(ctx.seed, u);
    // One simulator per user: the same user throughout, its own gesture/joint noise stream.
    auto sim = ps::MakeSimulator(*world, pseed, pseed);
    if (!sim) return std::unexpected(sim.error());
    auto det = gesture::PointingDetector::Create();  // the robot's, fresh for each user's clock
    if (!det) return std::unexpected(det.error());
    auto n = ps::PointAtEach(
        sim->get(), &*det, targets, per_target,
        [&](size_t k, const Eigen::Vector3d& target, const gesture::PointingGesture& g,
            const sim::GestureAim&) {
          for (int f = 0; f < 2; ++f)
            for (PointingMethod m : gesture::kPointingMethods) {
              const auto frame = gesture::MakeHandFrame(g.ray(m), kFrames[f]);
              samples[f][static_cast<int>(m)][k].push_back(gesture::TargetAngles(frame, target));
            }
        });
    if (!n) return std::unexpected(n.error());
    c->total += n->total;
    c->missed += n->missed;
    const int user_missed = n->missed;
    c->users.push_back({{"pointing_seed", pseed}, {"missed_gestures", user_missed}});
  }
  return {};
}

// One category's stats for both rays (and its JSON entry, appended to *cats).
Result<gesture::TargetCategory> FitCategory(
    const std::string& name, std::optional<Eigen::Vector3d> loc,
    const std::array<const std::vector<PointingAngles>*, 2>& s, nlohmann::json* cats) {
  gesture::TargetCategory c;
  c.name = name;
  c.location = loc;
  nlohmann::json cj = {{"name", name}};
  if (loc) cj["location_user_frame"] = {loc->x(), loc->y(), loc->z()};
  for (PointingMethod m : gesture::kPointingMethods) {
    const int mi = static_cast<int>(m);
    auto st = gesture::FitAngleErrorStats(*s[mi]);
    if (!st) return std::unexpected(Error{st.error().code, name + ": " + st.error().message});
    c.stats[mi] = *st;
    cj[gesture::PointingMethodName(m)] = {{"n", s[mi]->size()},
                                          {"mu_theta_deg", st->mu_theta / kDeg},
                                          {"sigma_theta_deg", st->sigma_theta / kDeg},
                                          {"mu_psi_deg", st->mu_psi / kDeg},
                                          {"sigma_psi_deg", st->sigma_psi / kDeg}};
  }
  cats->push_back(cj);
  return c;
}

// Frame f's table: one category per target, then the pooled all_targets row.
Status FitTable(const std::vector<ps::TrainingTarget>& targets, const SampleGrid& samples, int f,
                gesture::PointingStatsTable* table, nlohmann::json* cats) {
  table->hand_frame = kFrames[f];
  std::array<std::vector<PointingAngles>, 2> pooled;
  for (size_t k = 0; k < targets.size(); ++k) {
    for (int mi = 0; mi < 2; ++mi)
      pooled[mi].insert(pooled[mi].end(), samples[f][mi][k].begin(), samples[f][mi][k].end());
    auto c = FitCategory(targets[k].name, targets[k].user,
                         {&samples[f][0][k], &samples[f][1][k]}, cats);
    if (!c) return std::unexpected(c.error());
    table->categories.push_back(*c);
  }
  auto all = FitCategory("all_targets", std::nullopt, {&pooled[0], &pooled[1]}, cats);
  if (!all) return std::unexpected(all.error());
  table->categories.push_back(*all);
  return {};
}

// The stats file text of frame f's table, with its generated-file header.
std::string FormatTable(const EvalContext& ctx, int per_target, int f,
                        const gesture::PointingStatsTable& table) {
  char hdr[2048];
  std::snprintf(
      hdr, sizeof hdr,
      "Pointing-gesture error statistics (Cosgun & Christensen, section 5.2, Table 2), read by\n"
      "semnav::gesture::LoadPointingStats (format: "
      "core/include/semnav/core/gesture/pointing.h).\n"
      "GENERATED by `semnav-eval train-pointing --seed %llu --out DIR`\n"
      "(eval/train_pointing.cpp); do not edit by hand.\n"
      "Angles in DEGREES: mean (mu) and sample standard deviation (sigma) of the horizontal\n"
      "(theta) and vertical (psi) angle of the intended target in the %s\n"
      "hand frame of each ray (elbow->hand, head->hand), from %d simulated training users x %d\n"
      "gestures per target (pointing seeds %llu..%llu, never an evaluation\n"
      "user); rays from the core PointingDetector on the simulated skeletons, targets at their\n"
      "surveyed positions. Category locations: USER frame (origin on the floor below the torso,\n"
      "x the user's facing, y to the user's left, z up; m); all_targets pools every gesture\n"
      "(the fallback row). The paper's own Table 2 numbers: pointing_stats_table2.txt.",
      static_cast<unsigned long long>(ctx.seed),
      kFrames[f] == HandFrameReference::kGravity ? "gravity-aligned (the estimator's default)"
                                                 : "paper's angle-axis (sensor_z)",
      kTrainingUsers, per_target,
      static_cast<unsigned long long>(ps::TrainingUserSeed(ctx.seed, 0)),
      static_cast<unsigned long long>(ps::TrainingUserSeed(ctx.seed, kTrainingUsers - 1)));
  return gesture::FormatPointingStats(table, hdr);
}

// Checks that text parses back to a valid table for frame f, writes it, and reports it.
Status WriteTable(const EvalContext& ctx, int f, const gesture::PointingStatsTable& table,
                  const std::string& text, const nlohmann::json& cats, ExperimentResult* res) {
  // The written text must parse back to a valid table for its frame.
  auto back = gesture::ParsePointingStats(text);
  if (!back) return std::unexpected(back.error());
  gesture::PointingEstimatorOptions eo;
  eo.hand_frame = kFrames[f];
  if (auto e = gesture::PointingEstimator::Create(*back, eo); !e)
    return std::unexpected(e.error());
  const std::string name = StatsFileName(kFrames[f]);
  const std::string path = (std::filesystem::path(ctx.out_dir) / name).string();
  const std::string shipped = ReadFileBytes(SEMNAV_CONFIG_DIR "/" + name);
  {
    std::ofstream out(path);
    out << text;
    if (!out) return MakeError(ErrorCode::kIo, "cannot write " + path);
  }
  const char* fname = gesture::HandFrameReferenceName(kFrames[f]);
  res->json["tables"][fname] = {{"file", path}, {"categories", cats}};
  if (!ctx.quick)
    res->checks.push_back(
        ShippedFileCheck(name, shipped, text, "semnav-eval train-pointing --out config"));
  for (const auto& c : table.categories) {
    if (c.name != "target_2" && c.name != "all_targets") continue;
    for (PointingMethod m : gesture::kPointingMethods) {
      const auto& s = c.stats[static_cast<int>(m)];
      char v[128];
      std::snprintf(v, sizeof v, "%+.1f / %.1f / %+.1f / %.1f", s.mu_theta / kDeg,
                    s.sigma_theta / kDeg, s.mu_psi / kDeg, s.sigma_psi / kDeg);
      res->table.push_back({std::string(fname) + " " + c.name + " " +
                                gesture::PointingMethodName(m) +
                                " mu/sigma theta, mu/sigma psi (deg)",
                            v});
    }
  }
  return {};
}

}  // namespace

Result<ExperimentResult> RunTrainPointing(const EvalContext& ctx) {
  const int per_target = ctx.quick ? 2 : 5;
  const auto& targets = ps::TrainingTargets();
  Collected col;
  if (auto st = Collect(ctx, targets, per_target, &col); !st) return std::unexpected(st.error());
  const int missed = col.missed, total = col.total;

  ExperimentResult res;
  nlohmann::json& j = res.json;
  j["paper"] = "Cosgun & Christensen, section 5.2, Table 2 (pointing error statistics)";
  j["training_users"] = col.users;
  j["gestures_per_user_and_target"] = per_target;
  // The detector is not what is trained here (semnav-eval pointing checks that every gesture of
  // the separation test fires it); a missed training gesture only drops a sample. Measured:
  // 210 of 210 (209 of 210 before the tracker-aware population of sim/pointing_user.h).
  res.checks.push_back({"at least 95% of the training gestures detected", missed <= total / 20,
                        std::to_string(total - missed) + " of " + std::to_string(total)});
  res.table.push_back({"training users / targets / gestures each",
                       std::to_string(kTrainingUsers) + " / " + std::to_string(targets.size()) +
                           " / " + std::to_string(per_target)});
  std::filesystem::create_directories(ctx.out_dir);
  for (int f = 0; f < 2; ++f) {
    gesture::PointingStatsTable table;
    nlohmann::json cats = nlohmann::json::array();
    if (auto st = FitTable(targets, col.samples, f, &table, &cats); !st)
      return std::unexpected(st.error());
    const std::string text = FormatTable(ctx, per_target, f, table);
    if (auto st = WriteTable(ctx, f, table, text, cats, &res); !st)
      return std::unexpected(st.error());
  }
  return res;
}

}  // namespace semnav::eval
