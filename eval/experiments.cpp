#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "eval/experiment.h"

namespace semnav::eval {

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Check ShippedFileCheck(const std::string& name, const std::string& shipped,
                       const std::string& written, const std::string& refresh) {
  if (shipped == written)
    return {"shipped config/" + name + " is this run's output", true, "identical"};
  std::string detail = shipped.empty()
                           ? "config/" + name + " is absent or empty"
                           : "differs (" + std::to_string(shipped.size()) + " bytes shipped, " +
                                 std::to_string(written.size()) + " written)";
  return {"shipped config/" + name + " is this run's output", false,
          detail + ": refresh with `" + refresh + "`"};
}

Result<std::vector<std::pair<std::string, double>>> ParseNumericOverrides(
    const std::vector<std::string>& args) {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos)
      return MakeError(ErrorCode::kInvalidArgument, "expected NAME=VALUE: " + a);
    char* end = nullptr;
    const double v = std::strtod(a.c_str() + eq + 1, &end);
    if (!end || *end || end == a.c_str() + eq + 1 || !std::isfinite(v))
      return MakeError(ErrorCode::kInvalidArgument, "not a number: " + a);
    out.emplace_back(a.substr(0, eq), v);
  }
  return out;
}

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> kAll = {
      {"smoke",
       "drive the simulated robot along a scripted path for 60 s of sim time; report sim speed "
       "(x real time) and the final odometry pose error against truth",
       RunSmoke},
      {"slam",
       "drive an office loop through the lab with noisy odometry; planes (RGB-D) and wall lines "
       "(laser) through the front end into the factor-graph SLAM; ATE vs odometry, landmark "
       "counts, JCBB association accuracy, table hulls, per-keyframe update times",
       RunSlam},
      {"follow",
       "person following (paper 5.1, Table 1, Fig. 7): 7 simulated subjects x 3 laps of an "
       "L-shaped corridor, robot perception only (scans -> leg/torso detectors -> tracker -> "
       "FollowTask); distance traversed, avg/min following distance, collisions, track losses",
       RunFollow},
      {"train-detectors",
       "train the laser leg/torso detectors on simulated scans labelled by ground truth; write "
       "people_detectors.txt; precision/recall on held-out scans (office world, other seed)",
       RunTrainDetectors},
      {"train-legs",
       "train-legs [--bag FILE]...: train the random-forest leg classifier for the real scanner on "
       "the labelled positive ROS1 bags; write legs_forest.yml (--out config: the shipped one)",
       RunTrainLegs},
      {"legs",
       "legs [--bag FILE]...: leg detector on real ROS1 laser bags: leave-one-positive-bag-out "
       "recall vs /leg_cluster_positions and false positives per scan on negative bags; the "
       "shipped config/legs_forest.yml on every bag",
       RunLegs},
      {"planes",
       "planes FILE.pcd...: plane extraction on real PCD clouds (organized: normals + OMPS + "
       "hulls; "
       "unorganized: RANSAC), planes.json with coefficients, inliers, hull area, ms per frame",
       RunPlanes},
      {"movingai",
       "movingai MAP SCEN [MAP SCEN]...: grid A* on Moving AI benchmark scenarios; every path "
       "length vs optimal_length (1e-4), movingai.json with mismatches, max error, ms per query",
       RunMovingAi},
      {"planner",
       "human-aware planner (paper 6.1.2, Fig. 13): office with left/center/right corridors and "
       "four people in three configurations; corridor chosen, static/dynamic path length, min "
       "distance to people, SFM refinement, groups; planner.json and planner_{a,b,c}.png",
       RunPlanner},
      {"train-pointing",
       "pointing error statistics (paper 5.2, Table 2): 6 simulated training users point 5x at "
       "7 targets (4 table, 3 wall); core detector rays; mean/sd of the target angles per ray "
       "and target; write pointing_stats.txt (gravity hand frame) and "
       "pointing_stats_sensor_z.txt (paper frame); `--out config` refreshes the shipped tables",
       RunTrainPointing},
      {"pointing-population",
       "pointing-population [NAME=VALUE]...: the simulated users' total pointing error (paper "
       "5.2, Table 2's sigma pools bias + per-gesture spread + tracker noise) measured on 200 "
       "users x 7 targets (--quick: 400 users, target_2) with the core detector; across-user, "
       "within-user and tracker parts; checks target_2 against Table 2",
       RunPointingPopulation},
      {"pointing",
       "object separation test (paper 5.2, Fig. 10): a fresh simulated user (not a training "
       "user) points 5x at each of two cans 2-30 cm apart; core detector + estimator with the "
       "trained statistics (and the paper-frame / Table 2 ablations); D_mah intended/other, "
       "corrected/uncorrected, ambiguity; pointing.json, pointing_{elbow_hand,head_hand}.png",
       RunPointing},
      {"train-signs",
       "train the HOG + linear SVM door-sign detector (paper 3.2) on office camera frames "
       "labelled by ground truth; write sign_detector.yml; precision/recall on held-out frames "
       "(sim/worlds/signs_hall.json, other seed)",
       RunTrainSigns},
      {"signs",
       "door signs (paper 3.2): detector precision/recall (held-out hall), Tesseract exact-match "
       "rate on detected signs, and an office tour mapping every sign (door_sign landmarks, "
       "position error vs truth, text); signs.json",
       RunSigns},
      {"context",
       "context-aware following (paper 6.2, Tables 3-4, Figs. 15-16): labeling stop at an "
       "unlabeled table and door passing through a spring door, each with the behaviours on and "
       "off; time until the camera sees arm + table, label landed, time to pass the door, "
       "doorway blocking, deadlock; context.json, context_{labeling,door}_{on,off}.png",
       RunContext},
      {"tracking",
       "tracking --bag FILE --labels FILE.gt.csv [--scan-topic T] [--odom-topic T] [--min-angle "
       "DEG --max-angle DEG] [--model FILE]: the server's PeoplePipeline (leg detector + Kalman "
       "tracker, config/people_detectors.txt) replayed on a real ROS1 recording, its confirmed "
       "tracks scored against the labelled people with CLEAR-MOT (0.75 m): MOTA, MOTP, misses, "
       "false positives, id switches, fragmentations, followed person tracked fraction; "
       "tracking.json, tracking.png",
       RunTracking,
       {"labels", "scan-topic", "odom-topic", "min-angle", "max-angle", "model"}},
  };
  return kAll;
}

}  // namespace semnav::eval
