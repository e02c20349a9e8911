// Leg detection on REAL laser data (ROS1 bags from angusleigh/leg_tracker, BSD; see
// ../shared/data/README.md): a random forest over per-cluster features (core/people/leg_forest.h,
// after Leigh et al. 2015), trained on labelled clusters of the positive bags only.
//
//   semnav-eval train-legs [--bag FILE]...  trains the shipped model on every positive bag given
//       (default: ../shared/data/laser/positive_*.bag) and writes DIR/legs_forest.yml.gz
//       (`--out config` refreshes config/legs_forest.yml.gz). Bags whose name contains "neg" are
//       never trained on. On the default bags the shipped file must be this run's output byte
//       for byte: the training is deterministic (bags in name order, the simulated background
//       from fixed seeds, cv::RTrees from LegForestOptions::seed; the same bytes on one OpenCV
//       thread), and zlib writes its gzip header without a time stamp.
//   semnav-eval legs [--bag FILE]...  (0) audit of the data: labels in the scan's frame, labels
//       reproduced as our cluster centroids (they are leg_tracker's cluster centroids of the same
//       scan), scan geometry = sim::LegTrackerScanner(), scanner motion; (1)
//       leave-one-positive-bag-out: for every positive bag, the same training on the OTHER positive
//       bags, then leg recall on the held-out bag and false positives per scan on every negative
//       bag -- the checks; (2) the shipped config/legs_forest.yml.gz on every bag (negative bags: a
//       check, never trained on; positive bags: training bags of the shipped model, reported only);
//       legs_scans.png shows a scan of every bag with our clusters, the labels and the shipped
//       model's detections.
//
// Labels: a cluster whose centroid is within kPositiveRadius of a labelled leg is a leg, one
// farther than kNegativeRadius from every label is not (in between: ignored). Recall: a labelled
// leg counts as found when an accepted cluster centroid lies within 0.15 m (one cluster per leg);
// on a negative bag every accepted cluster is a false positive.
// Threshold (no evaluation bag involved): inner leave-one-bag-out over the TRAINING bags gives
// out-of-bag vote fractions for every training cluster; the threshold is the smallest vote
// fraction at which those training negatives give <= kTargetFpPerScan accepted clusters per scan.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "eval/bag_scan.h"
#include "eval/experiment.h"
#include "eval/legs_bag.h"
#include "eval/plot.h"
#include "eval/scripted_driver.h"
#include "semnav/core/people/laser_detectors.h"
#include "semnav/core/people/leg_forest.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {

namespace {

constexpr double kMatchRadius = 0.15;  // m, recall: accepted centroid to labelled leg
// m, training: cluster is a leg. The labels are the centroids of leg_tracker's clusters of the
// same scan (0.13 m beam-window Euclidean clustering, which RealClustering reproduces), so a
// labelled cluster's centroid coincides with its label to float precision.
constexpr double kPositiveRadius = 0.01;
constexpr double kLabelAgreement = 0.001;  // m, audit: label reproduced by one of our clusters
constexpr double kNegativeRadius = 0.3;    // m, training: cluster is background
constexpr double kSimSeconds = 40.0;       // s of simulated negatives per world
constexpr double kTargetFpPerScan = 0.1;   // out-of-bag training FP/scan the threshold aims for

// Held-out figures of the leave-one-bag-out folds on leg_tracker's bags as last measured: the
// floors of the regression checks while the targets (recall >= 0.8 at <= 0.1 FP/scan) are open
// (reported as targets, not checked). Training is deterministic; the margins (recall -10 %,
// FP/scan +15 %) absorb a changed tie-break, not a worse detector.
struct FoldBaseline {
  const char* held_out;  // bag name
  double recall;         // held-out leg recall
  double fp_per_scan;    // on the negative bag
};
constexpr FoldBaseline kFoldBaselines[] = {{"positive_1_extracted_pos", 0.0802, 0.393},
                                           {"positive_2_extracted_pos", 0.138, 0.522},
                                           {"positive_3_extracted_pos", 0.155, 0.253},
                                           {"positive_4_extracted_pos", 0.448, 1.17}};
constexpr double kShippedNegativeFpPerScan = 0.30;  // the shipped model on negative_2
const FoldBaseline* FindFoldBaseline(const std::string& bag) {
  for (const auto& b : kFoldBaselines)
    if (bag == b.held_out) return &b;
  return nullptr;
}

// Clustering for the real scanner (0.352 deg steps), the one the bags were labelled with:
// leg_tracker's cluster_dist_euclid (0.13 m) and min_points_per_cluster (3), joining returns
// over the beam window (SegmentationOptions::beam_window), not only consecutive beams.
people::SegmentationOptions RealClustering() {
  people::SegmentationOptions s;
  s.jump_distance = 0.13;
  s.min_points = 3;
  s.max_points = 400;
  s.max_range = 0.0;
  s.beam_window = true;
  return s;
}

struct Cluster {
  Eigen::Vector2d centroid{0, 0};  // m, sensor frame
  std::vector<double> f;           // kLegForestFeatureNames
};
struct ScanData {
  LaserScan scan;
  std::string frame;                  // ROS frame id of the scan
  std::vector<Eigen::Vector2d> legs;  // labelled legs (empty on negative bags)
  std::vector<Cluster> clusters;
};
struct Bag {
  std::string name, path;
  bool negative = false;
  std::vector<ScanData> scans;  // positive bags: labelled scans only
  // Audit of the labels against the scans (positive bags).
  long frame_mismatches = 0;     // labelled scans whose label frame_id != scan frame_id
  std::set<std::string> frames;  // scan frame ids
  long labels = 0, labels_reproduced = 0, labels_reproduced_consecutive = 0;
  double median_range_change = 0.0;  // m, median |dr| of a beam between consecutive scans
};

Result<Bag> ReadBag(const std::string& path, const people::LegDetectorOptions& opt) {
  std::vector<BagScan> raw;
  std::string err;
  if (!ReadLegBag(path, &raw, &err)) return MakeError(ErrorCode::kIo, err);
  Bag bag;
  bag.path = path;
  bag.name = std::filesystem::path(path).stem().string();
  bag.negative = bag.name.find("neg") != std::string::npos;
  for (const auto& b : raw) {
    if (!bag.negative && !b.labeled) continue;
    ScanData d;
    d.scan = ToLaserScan(b);
    d.frame = b.frame;
    for (const auto& [x, y] : b.legs) d.legs.push_back({x, y});
    bag.frames.insert(b.frame);
    if (b.labeled && b.label_frame != b.frame) ++bag.frame_mismatches;
    const auto segments = people::SegmentScan(d.scan, opt.segmentation);
    if (!bag.negative) {
      people::SegmentationOptions consecutive = opt.segmentation;
      consecutive.beam_window = false;
      const auto cons = people::SegmentScan(d.scan, consecutive);
      for (const auto& l : d.legs) {
        auto reproduced = [&](const std::vector<people::Segment>& segs) {
          for (const auto& s : segs)
            if ((s.centroid - l).norm() <= kLabelAgreement) return true;
          return false;
        };
        ++bag.labels;
        bag.labels_reproduced += reproduced(segments);
        bag.labels_reproduced_consecutive += reproduced(cons);
      }
    }
    // The same clusters and features as LegDetector::Candidates with a forest.
    for (const auto& s : segments) {
      if ((s.points.back() - s.points.front()).norm() > opt.max_width) continue;
      if (!people::ComputeSegmentFeatures(s)) continue;
      auto f = people::ClusterFeatureVector(s);
      if (!f) continue;
      d.clusters.push_back({s.centroid, std::move(*f)});
    }
    bag.scans.push_back(std::move(d));
  }
  // Is the scanner moving? Median over consecutive scans of the median |dr| of valid beams.
  // (Consecutive scans of the same scanner: negative_2 interleaves three.)
  std::vector<double> med;
  std::map<std::string, size_t> last;
  for (size_t k = 0; k < bag.scans.size(); ++k) {
    auto it = last.find(bag.scans[k].frame);
    const bool first = it == last.end();
    const size_t prev = first ? 0 : it->second;
    last[bag.scans[k].frame] = k;
    if (first) continue;
    const auto &a = bag.scans[prev].scan.ranges, &c = bag.scans[k].scan.ranges;
    std::vector<double> dr;
    for (size_t i = 0; i < std::min(a.size(), c.size()); ++i)
      if (std::isfinite(a[i]) && std::isfinite(c[i]) && a[i] > 0.05 && c[i] > 0.05)
        dr.push_back(std::abs(a[i] - c[i]));
    if (dr.empty()) continue;
    std::nth_element(dr.begin(), dr.begin() + dr.size() / 2, dr.end());
    med.push_back(dr[dr.size() / 2]);
  }
  if (!med.empty()) {
    std::nth_element(med.begin(), med.begin() + med.size() / 2, med.end());
    bag.median_range_change = med[med.size() / 2];
  }
  return bag;
}

double NearestLeg(const ScanData& s, const Eigen::Vector2d& p) {
  double d = 1e9;
  for (const auto& l : s.legs) d = std::min(d, (l - p).norm());
  return d;
}

struct Samples {
  std::vector<std::vector<double>> x;
  std::vector<int> y;
};

// Background clusters from the simulator rendered with the REAL scanner's geometry (768 beams of
// 0.352 deg over 270 deg, 11 m, 1 cm range noise): the office driven along the smoke loop and
// the people hall turning in place; clusters farther than kNegativeRadius from every simulated
// leg. Extra clutter the positive bags' rooms lack (tables, poles, door frames).
Result<Samples> SimNegatives(const people::LegDetectorOptions& opt, double duration) {
  Samples out;
  auto office = sim::ParseWorld(sim::DefaultWorldJson());
  if (!office) return std::unexpected(office.error());
  auto hall = sim::LoadWorldFile(std::string(SEMNAV_SOURCE_DIR) + "/sim/worlds/people_hall.json");
  if (!hall) return std::unexpected(hall.error());
  for (int w = 0; w < 2; ++w) {
    const sim::World& world = w == 0 ? *office : *hall;
    sim::SimulatorOptions o;
    o.seed = 11 + w;
    o.enable_camera = false;
    o.enable_skeletons = false;
    o.front_laser = sim::LegTrackerScanner();
    auto simulator = sim::Simulator::Create(world, o);
    if (!simulator) return std::unexpected(simulator.error());
    sim::Simulator& sim = **simulator;
    std::optional<ScriptedDriver> driver;
    if (w == 0) {
      auto d = ScriptedDriver::Create(SmokeLoop(), sim.StaticOccupancy(), world.robot.radius);
      if (!d) return std::unexpected(d.error());
      driver = *d;
    }
    while (sim.time() < duration) {
      sim.SetCommand(driver ? driver->Command(sim.true_pose(), sim.true_velocity(), o.dt)
                            : Twist2{0.0, 0.35});
      sim.Step();
      auto scan = sim.TakeFrontScan();
      if (!scan) continue;  // every scan of the 7.5 Hz scanner
      const Pose2 sensor = Compose(sim.true_pose(), scan->mount);
      const auto people = sim.people();
      for (const auto& s : people::SegmentScan(*scan, opt.segmentation)) {
        if ((s.points.back() - s.points.front()).norm() > opt.max_width) continue;
        if (s.centroid.norm() > 8.0) continue;
        const Eigen::Vector2d p = TransformPoint(sensor, s.centroid);
        double d = 1e9;
        for (const auto& t : people)
          d = std::min({d, (t.left_foot - p).norm(), (t.right_foot - p).norm()});
        if (d <= kNegativeRadius) continue;
        if (!people::ComputeSegmentFeatures(s)) continue;
        auto f = people::ClusterFeatureVector(s);
        if (!f) continue;
        out.x.push_back(std::move(*f));
        out.y.push_back(0);
      }
    }
  }
  return out;
}

// Labelled clusters of `bags`, followed by the simulated background `extra`.
Samples Collect(const std::vector<const Bag*>& bags, const Samples& extra) {
  Samples out;
  for (const Bag* b : bags)
    for (const auto& s : b->scans)
      for (const auto& c : s.clusters) {
        const double d = NearestLeg(s, c.centroid);
        if (d > kPositiveRadius && d <= kNegativeRadius) continue;
        out.x.push_back(c.f);
        out.y.push_back(d <= kPositiveRadius ? 1 : 0);
      }
  out.x.insert(out.x.end(), extra.x.begin(), extra.x.end());
  out.y.insert(out.y.end(), extra.y.begin(), extra.y.end());
  return out;
}

// Threshold from out-of-bag vote fractions of the training bags (see the file comment).
Result<double> ChooseThreshold(const std::vector<const Bag*>& train, const Samples& sim_negatives,
                               const people::LegForestOptions& fo, nlohmann::json* report) {
  std::vector<double> neg_p, pos_p;
  long scans = 0;
  for (size_t k = 0; k < train.size(); ++k) {
    std::vector<const Bag*> rest;
    for (size_t j = 0; j < train.size(); ++j)
      if (j != k) rest.push_back(train[j]);
    const Samples s = Collect(rest, sim_negatives);
    auto forest = people::LegForest::Train(s.x, s.y, fo, RealClustering(), 0.5);
    if (!forest) return std::unexpected(forest.error());
    for (const auto& sc : train[k]->scans) {
      ++scans;
      for (const auto& c : sc.clusters) {
        const double d = NearestLeg(sc, c.centroid);
        if (d > kNegativeRadius) neg_p.push_back(forest->Probability(c.f));
        if (d <= kPositiveRadius) pos_p.push_back(forest->Probability(c.f));
      }
    }
  }
  std::sort(neg_p.rbegin(), neg_p.rend());
  const size_t allowed = static_cast<size_t>(kTargetFpPerScan * static_cast<double>(scans));
  // Accept p >= t: t just above the (allowed+1)-th highest negative vote fraction.
  double t = allowed < neg_p.size() ? neg_p[allowed] + 1e-6 : 0.5;
  t = std::clamp(t, 0.05, 1.0);
  long hit = 0;
  for (double p : pos_p) hit += p >= t;
  (*report)["threshold"] = t;
  (*report)["threshold_rule"] =
      "smallest vote fraction giving <= " + std::to_string(kTargetFpPerScan) +
      " out-of-bag FP/scan on the training bags' background clusters";
  (*report)["oob_scans"] = scans;
  (*report)["oob_positive_cluster_recall"] = pos_p.empty() ? 0.0 : double(hit) / pos_p.size();
  return t;
}

// Trains on `train` (positive bags), threshold included.
Result<people::LegForest> TrainOn(const std::vector<const Bag*>& train,
                                  const Samples& sim_negatives, nlohmann::json* report) {
  // Smaller than leg_tracker's forest (100 trees of depth 20 split down to 2 samples: a 12 MB
  // YAML file here) so the shipped file stays small; held-out recall vs false positives was
  // the same within +-0.05 for 30/15/5, 50/15/5 and 30/20/2 (trees/depth/min samples).
  people::LegForestOptions fo;
  fo.num_trees = 40;
  fo.max_depth = 12;
  fo.min_sample_count = 5;
  auto t = ChooseThreshold(train, sim_negatives, fo, report);
  if (!t) return std::unexpected(t.error());
  const Samples s = Collect(train, sim_negatives);
  long npos = 0;
  for (int v : s.y) npos += v;
  (*report)["positives"] = npos;
  (*report)["negatives"] = static_cast<long>(s.y.size()) - npos;
  nlohmann::json names = nlohmann::json::array();
  for (const Bag* b : train) names.push_back(b->name);
  (*report)["training_bags"] = names;
  return people::LegForest::Train(s.x, s.y, fo, RealClustering(), *t);
}

struct BagScore {
  long scans = 0, labeled = 0, hit = 0, accepted = 0, unmatched = 0;
  double recall() const { return labeled ? double(hit) / labeled : 0.0; }
  double fp_per_scan() const { return scans ? double(accepted) / scans : 0.0; }
  nlohmann::json Json(bool negative) const {
    nlohmann::json j = nlohmann::json::object();
    j["scans"] = scans;
    j["accepted_clusters"] = accepted;
    if (negative) {
      j["false_positives_per_scan"] = fp_per_scan();
    } else {
      j["labeled_legs"] = labeled;
      j["found_legs"] = hit;
      j["recall"] = recall();
      // Not all are false: people may be unlabelled in the positive bags.
      j["unmatched_accepted_per_scan"] = scans ? double(unmatched) / scans : 0.0;
    }
    return j;
  }
};

// Runs the detector exactly as the server would (LegDetector::Candidates with the forest).
BagScore Score(const Bag& bag, const people::LegDetector& det) {
  BagScore r;
  for (const auto& s : bag.scans) {
    ++r.scans;
    std::vector<Eigen::Vector2d> acc;
    for (const auto& c : det.Candidates(s.scan))
      if (c.accepted) acc.push_back(c.centroid);
    r.accepted += static_cast<long>(acc.size());
    std::vector<bool> used(acc.size(), false);
    for (const auto& leg : s.legs) {
      ++r.labeled;
      int best = -1;
      double bd = kMatchRadius;
      for (size_t i = 0; i < acc.size(); ++i)
        if (!used[i] && (acc[i] - leg).norm() <= bd)
          bd = (acc[i] - leg).norm(), best = static_cast<int>(i);
      if (best >= 0) used[best] = true, ++r.hit;
    }
    for (bool u : used) r.unmatched += !u;
  }
  return r;
}

std::string Fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

Result<std::vector<Bag>> ReadBags(const EvalContext& ctx, const people::LegDetectorOptions& opt) {
  std::vector<std::string> paths = ctx.args;
  const auto data = std::filesystem::path(SEMNAV_SOURCE_DIR) / ".." / "shared" / "data" / "laser";
  if (paths.empty()) {
    if (!std::filesystem::is_directory(data))
      return MakeError(ErrorCode::kNotFound, "no --bag given and " + data.string() + " is absent");
    // leg_tracker's training bags only (*_pos.bag labels legs, *_neg.bag has no people); other
    // recordings there, such as the person-following benchmark, carry no leg labels.
    for (const auto& e : std::filesystem::directory_iterator(data)) {
      const std::string stem = e.path().stem().string();
      const bool training = stem.ends_with("_pos") || stem.ends_with("_neg");
      if (e.path().extension() == ".bag" && training) paths.push_back(e.path().string());
    }
    std::sort(paths.begin(), paths.end());
  }
  std::vector<Bag> bags;
  for (const auto& p : paths) {
    auto b = ReadBag(p, opt);
    if (!b) return std::unexpected(b.error());
    bags.push_back(std::move(*b));
  }
  return bags;
}

people::LegDetectorOptions RealDetectorOptions() {
  people::LegDetectorOptions o;
  o.segmentation = RealClustering();
  return o;
}

// The bags of `ctx` and the simulated background every training adds.
struct RealData {
  std::vector<Bag> bags;
  Samples sim_negatives;
};
Result<RealData> LoadRealData(const EvalContext& ctx, const people::LegDetectorOptions& opt) {
  auto bags = ReadBags(ctx, opt);
  if (!bags) return std::unexpected(bags.error());
  auto sim = SimNegatives(opt, kSimSeconds);
  if (!sim) return std::unexpected(sim.error());
  return RealData{std::move(*bags), std::move(*sim)};
}

}  // namespace

const char* kShippedLegForest = SEMNAV_SOURCE_DIR "/config/legs_forest.yml.gz";

Result<ExperimentResult> RunTrainLegs(const EvalContext& ctx) {
  const auto opt = RealDetectorOptions();
  auto data = LoadRealData(ctx, opt);
  if (!data) return std::unexpected(data.error());
  const std::vector<Bag>* bags = &data->bags;
  std::vector<const Bag*> train;
  for (const auto& b : *bags)
    if (!b.negative) train.push_back(&b);
  if (train.size() < 2)
    return MakeError(ErrorCode::kInvalidArgument, "train-legs needs >= 2 positive bags");
  ExperimentResult res;
  nlohmann::json report;
  auto forest = TrainOn(train, data->sim_negatives, &report);
  if (!forest) return std::unexpected(forest.error());
  std::filesystem::create_directories(ctx.out_dir);
  const std::string path = (std::filesystem::path(ctx.out_dir) / "legs_forest.yml.gz").string();
  const std::string shipped = ReadFileBytes(kShippedLegForest);  // before `--out config` writes
  if (auto st = forest->Save(path); !st) return std::unexpected(st.error());
  auto loaded = people::LegForest::Load(path);  // what ships is what was checked
  if (!loaded) return std::unexpected(loaded.error());
  report["model_file"] = path;
  report["model_bytes"] = static_cast<long>(std::filesystem::file_size(path));
  res.json = report;
  res.table = {
      {"training bags", std::to_string(train.size()) + " positive"},
      {"clusters +/-", std::to_string(report["positives"].get<long>()) + " / " +
                           std::to_string(report["negatives"].get<long>())},
      {"threshold (vote fraction)", Fmt(loaded->threshold())},
      {"out-of-bag leg-cluster recall", Fmt(report["oob_positive_cluster_recall"])},
      {"model", path + " (" + std::to_string(report["model_bytes"].get<long>()) + " bytes)"}};
  res.checks.push_back({"model reloads", true, path});
  if (ctx.args.empty())  // the shipped model's bags
    res.checks.push_back(ShippedFileCheck("legs_forest.yml.gz", shipped, ReadFileBytes(path),
                                          "semnav-eval train-legs --out config"));
  return res;
}

namespace {

// (0) Audit of the data pipeline: labels paired with the right scan and frame, and our
// clustering reproduces the clusters the labels were made from.
void AuditData(const std::vector<Bag>& bags, ExperimentResult& res) {
  nlohmann::json audit = nlohmann::json::object();
  const auto geometry = sim::LegTrackerScanner();
  long geometry_mismatch = 0;
  for (const auto& b : bags) {
    for (const auto& sc : b.scans)
      geometry_mismatch += sc.scan.ranges.size() != static_cast<size_t>(geometry.beams) ||
                           std::abs(sc.scan.angle_min - geometry.angle_min) > 1e-5 ||
                           std::abs(sc.scan.angle_increment - geometry.angle_increment) > 1e-7 ||
                           std::abs(sc.scan.range_max - geometry.range_max) > 1e-3;
    nlohmann::json a = nlohmann::json::object();
    a["frames"] = b.frames;
    a["scans"] = static_cast<long>(b.scans.size());
    a["median_consecutive_range_change_m"] = b.median_range_change;
    if (!b.negative) {
      a["labels"] = b.labels;
      a["label_frame_mismatches"] = b.frame_mismatches;
      a["labels_reproduced_beam_window"] = b.labels_reproduced;
      a["labels_reproduced_consecutive_beams"] = b.labels_reproduced_consecutive;
      const double agree = b.labels ? double(b.labels_reproduced) / b.labels : 0.0;
      res.table.push_back({"audit " + b.name + " labels = our cluster centroids",
                           Fmt(agree) + " (" + std::to_string(b.labels_reproduced) + "/" +
                               std::to_string(b.labels) + "; consecutive beams " +
                               std::to_string(b.labels_reproduced_consecutive) + ")"});
      res.checks.push_back({"audit " + b.name + " labels in the scan's frame",
                            b.frame_mismatches == 0, std::to_string(b.frame_mismatches)});
      // 0.98: a few labels at 4.4-4.9 m differ (leg_tracker's search also reaches back
      // beyond the asin window there); a label matched to the wrong scan or frame gives ~0.
      res.checks.push_back({"audit " + b.name + " >= 98% of labels are our cluster centroids",
                            agree >= 0.98, Fmt(agree)});
    }
    res.table.push_back(
        {"audit " + b.name + " median |dr| between scans (m)", Fmt(b.median_range_change)});
    audit[b.name] = a;
  }
  audit["scans_not_matching_sim_LegTrackerScanner"] = geometry_mismatch;
  res.checks.push_back({"audit scanner geometry = sim::LegTrackerScanner()", geometry_mismatch == 0,
                        std::to_string(geometry_mismatch) + " scans differ"});
  res.json["audit"] = audit;
}

// (1) Leave one positive bag out.
Status LeaveOneBagOut(const RealData& data_ref, const std::vector<const Bag*>& positives,
                      const std::vector<const Bag*>& negatives,
                      const people::LegDetectorOptions& opt, ExperimentResult& res) {
  const RealData* data = &data_ref;
  nlohmann::json folds = nlohmann::json::array();
  for (const Bag* held : positives) {
    std::vector<const Bag*> train;
    for (const Bag* b : positives)
      if (b != held) train.push_back(b);
    if (train.empty()) break;
    nlohmann::json fold;
    auto forest = TrainOn(train, data->sim_negatives, &fold);
    if (!forest) return std::unexpected(forest.error());
    auto det = people::LegDetector::Create(opt, *forest);
    if (!det) return std::unexpected(det.error());
    const BagScore r = Score(*held, *det);
    fold["held_out"] = held->name;
    fold["held_out_score"] = r.Json(false);
    const std::string tag = "fold " + held->name;
    res.table.push_back({tag + " recall", Fmt(r.recall()) + " (" + std::to_string(r.hit) + "/" +
                                              std::to_string(r.labeled) + ")"});
    res.targets.push_back(
        {tag + " held-out leg recall >= 0.8", r.recall() >= 0.8, Fmt(r.recall())});
    const FoldBaseline* base = FindFoldBaseline(held->name);
    if (base)
      res.checks.push_back({tag + " no regression: held-out recall >= " + Fmt(0.9 * base->recall),
                            r.recall() >= 0.9 * base->recall, Fmt(r.recall())});
    for (const Bag* n : negatives) {
      const BagScore f = Score(*n, *det);
      fold["negative_bags"][n->name] = f.Json(true);
      res.table.push_back({tag + " " + n->name + " FP/scan", Fmt(f.fp_per_scan())});
      res.targets.push_back(
          {tag + " " + n->name + " FP/scan <= 0.1", f.fp_per_scan() <= 0.1, Fmt(f.fp_per_scan())});
      if (base && n->name == "negative_2_neg")
        res.checks.push_back(
            {tag + " " + n->name + " no regression: FP/scan <= " + Fmt(1.15 * base->fp_per_scan),
             f.fp_per_scan() <= 1.15 * base->fp_per_scan, Fmt(f.fp_per_scan())});
    }
    folds.push_back(fold);
  }
  res.json["leave_one_bag_out"] = folds;
  return OkStatus();
}

// (2) The shipped model on every bag.
void ScoreShipped(const std::vector<Bag>& bags, const people::LegForest& shipped,
                  const people::LegDetector& det, ExperimentResult& res) {
  nlohmann::json per_bag = nlohmann::json::object();
  for (const auto& b : bags) {
    const BagScore r = Score(b, det);
    per_bag[b.name] = r.Json(b.negative);
    per_bag[b.name]["used_for_training"] = !b.negative;
    if (b.negative) {
      res.table.push_back({"shipped " + b.name + " FP/scan",
                           Fmt(r.fp_per_scan()) + " (" + std::to_string(r.scans) + " scans)"});
      res.targets.push_back({"shipped model " + b.name + " FP/scan <= 0.1", r.fp_per_scan() <= 0.1,
                             Fmt(r.fp_per_scan())});
      if (b.name == "negative_2_neg")
        res.checks.push_back(
            {"shipped model " + b.name +
                 " no regression: FP/scan <= " + Fmt(1.15 * kShippedNegativeFpPerScan),
             r.fp_per_scan() <= 1.15 * kShippedNegativeFpPerScan, Fmt(r.fp_per_scan())});
    } else {
      res.table.push_back({"shipped " + b.name + " recall (training bag)", Fmt(r.recall())});
    }
  }
  res.json["shipped_model"] = {
      {"file", kShippedLegForest}, {"threshold", shipped.threshold()}, {"bags", per_bag}};
}

// A middle labelled scan of every bag (the negative bag: its scan with the most false
// positives) with our clusters, the labels and the shipped model's accepted clusters.
std::vector<ScanPanel> ScanPanels(const std::vector<Bag>& bags, const people::LegDetector& det,
                                  const people::LegDetectorOptions& opt) {
  std::vector<ScanPanel> panels;
  for (const auto& b : bags) {
    if (b.scans.empty()) continue;
    size_t pick = b.scans.size() / 2;
    if (b.negative) {
      size_t most = 0;
      for (size_t k = 0; k < b.scans.size(); ++k) {
        size_t n = 0;
        for (const auto& c : det.Candidates(b.scans[k].scan)) n += c.accepted;
        if (n > most) most = n, pick = k;
      }
    }
    const ScanData& sd = b.scans[pick];
    ScanPanel p;
    p.title = b.name + " scan " + std::to_string(pick) + " (" + sd.frame + ")";
    for (size_t i = 0; i < sd.scan.ranges.size(); ++i) {
      const double r = sd.scan.ranges[i];
      if (std::isfinite(r) && r > sd.scan.range_min && r < sd.scan.range_max)
        p.returns.push_back(
            r * Eigen::Vector2d(std::cos(sd.scan.BeamAngle(i)), std::sin(sd.scan.BeamAngle(i))));
    }
    for (const auto& seg : people::SegmentScan(sd.scan, opt.segmentation))
      p.clusters.push_back(seg.points);
    p.labels = sd.legs;
    for (const auto& c : det.Candidates(sd.scan))
      if (c.accepted) p.accepted.push_back(c.centroid);
    panels.push_back(std::move(p));
  }
  return panels;
}

Status PlotPanels(const EvalContext& ctx, const std::vector<ScanPanel>& panels,
                  ExperimentResult& res) {
  std::filesystem::create_directories(ctx.out_dir);
  const std::string png = (std::filesystem::path(ctx.out_dir) / "legs_scans.png").string();
  ScanPlotOptions po;
  po.title =
      "real laser bags: returns (grey), our clusters (colours), labels (red, 0.15 m), "
      "shipped model's legs (green)";
  po.match_radius = kMatchRadius;
  if (auto st = PlotScans(panels, po, png); !st) return std::unexpected(st.error());
  res.plots.push_back(png);
  return OkStatus();
}

}  // namespace

Result<ExperimentResult> RunLegs(const EvalContext& ctx) {
  const auto opt = RealDetectorOptions();
  auto data = LoadRealData(ctx, opt);
  if (!data) return std::unexpected(data.error());
  const std::vector<Bag>* bags = &data->bags;
  std::vector<const Bag*> positives, negatives;
  for (const auto& b : *bags) (b.negative ? negatives : positives).push_back(&b);
  ExperimentResult res;
  res.json["match_radius_m"] = kMatchRadius;
  res.json["source"] = "angusleigh/leg_tracker test bags (BSD), ../shared/data/laser";
  AuditData(*bags, res);
  if (auto st = LeaveOneBagOut(*data, positives, negatives, opt, res); !st)
    return std::unexpected(st.error());

  // (2) The shipped model.
  auto shipped = people::LegForest::Load(kShippedLegForest);
  if (!shipped) return std::unexpected(shipped.error());
  auto det = people::LegDetector::Create(opt, *shipped);
  if (!det) return std::unexpected(det.error());
  ScoreShipped(*bags, *shipped, *det, res);

  const std::vector<ScanPanel> panels = ScanPanels(*bags, *det, opt);
  if (!panels.empty())
    if (auto st = PlotPanels(ctx, panels, res); !st) return std::unexpected(st.error());
  return res;
}

}  // namespace semnav::eval
