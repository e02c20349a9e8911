// semnav-eval legs [--bag FILE]... : the leg detector on REAL laser data (ROS1 bags from
// angusleigh/leg_tracker, BSD; see ../shared/data/README.md). For each positive bag: leg-level
// recall against /leg_cluster_positions (an accepted leg candidate within 0.15 m of a labelled
// leg counts; the labels are individual legs, so individual candidates are scored, not pairs);
// for negative bags (name contains "neg"): accepted candidates per scan = false positives per
// scan. Bags are read with Debian's ROS1 rosbag_storage (no hand-written parser).
// Default bags: ../shared/data/laser/*.bag of the source tree. Parameters:
// config/people_detectors.txt (model "legs_real" if present, else "legs").
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "eval/experiment.h"
#include "eval/legs_bag.h"
#include "eval/people_train.h"
#include "semnav/core/people/laser_detectors.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {

namespace {

Result<std::vector<LaserScan>> ReadBag(const std::string& path, std::vector<BagScan>* raw) {
  std::string err;
  if (!ReadLegBag(path, raw, &err)) return MakeError(ErrorCode::kIo, err);
  std::vector<LaserScan> scans;
  for (const auto& b : *raw) {
    LaserScan s;
    s.stamp = b.stamp;
    s.angle_min = b.angle_min;
    s.angle_increment = b.angle_increment;
    s.range_min = b.range_min;
    s.range_max = b.range_max;
    s.ranges = b.ranges;
    scans.push_back(std::move(s));
  }
  return scans;
}

}  // namespace

Result<people::FeatureModel> TrainRealLegModel(const std::vector<std::string>& bag_paths,
                                               nlohmann::json* report) {
  const people::FeatureModel dummy = PlaceholderModel(kRealLegFeatures);
  auto det = people::LegDetector::Create(people::LegDetectorOptions{}, dummy);
  if (!det) return std::unexpected(det.error());
  std::vector<FeatureSample> samples;
  long scans = 0;
  for (const auto& path : bag_paths) {
    std::vector<BagScan> raw;
    auto s = ReadBag(path, &raw);
    if (!s) return std::unexpected(s.error());
    for (size_t k = 0; k < s->size(); ++k) {
      if (!raw[k].labeled) continue;
      ++scans;
      for (const auto& c : det->Candidates((*s)[k])) {
        double dmin = 1e9;
        for (const auto& [x, y] : raw[k].legs) dmin = std::min(dmin, (c.centroid - Eigen::Vector2d(x, y)).norm());
        if (dmin > 0.1 && dmin < 0.3) continue;
        samples.push_back({c.feature_vector, dmin <= 0.1});
      }
    }
  }
  auto m = FitFeatureModel(samples, kRealLegFeatures, report, /*full_covariance=*/true);
  (*report)["scans"] = scans;
  return m;
}

Result<ExperimentResult> RunLegs(const EvalContext& ctx) {
  std::vector<std::string> bags = ctx.args;
  const std::filesystem::path data = std::filesystem::path(SEMNAV_SOURCE_DIR) / ".." / "shared" / "data" / "laser";
  if (bags.empty()) {
    if (!std::filesystem::is_directory(data))
      return MakeError(ErrorCode::kNotFound, "no --bag given and " + data.string() + " is absent");
    for (const auto& e : std::filesystem::directory_iterator(data))
      if (e.path().extension() == ".bag") bags.push_back(e.path().string());
    std::sort(bags.begin(), bags.end());
  }
  const std::string params_path = std::string(SEMNAV_SOURCE_DIR) + "/config/people_detectors.txt";
  auto params = people::LoadDetectorParams(params_path);
  if (!params) return std::unexpected(params.error());
  std::string model_name = params->models.count("legs_real") ? "legs_real" : "legs";
  people::LegDetectorOptions opt;
  auto det = people::LegDetector::Create(opt, *params->Get(model_name));
  if (!det) return std::unexpected(det.error());

  ExperimentResult res;
  res.json["params_file"] = params_path;
  res.json["model"] = model_name;
  res.json["match_radius_m"] = 0.15;
  res.json["source"] = "angusleigh/leg_tracker test bags (BSD), ../shared/data/laser";
  nlohmann::json per_bag = nlohmann::json::object();
  auto fmt = [](double v) {
    std::ostringstream o;
    o.precision(4);
    o << v;
    return o.str();
  };
  for (const auto& path : bags) {
    std::vector<BagScan> raw;
    auto scans = ReadBag(path, &raw);
    if (!scans) return std::unexpected(scans.error());
    const std::string name = std::filesystem::path(path).stem().string();
    const bool negative = name.find("neg") != std::string::npos;
    long nscans = 0, labeled = 0, hit = 0, accepted = 0, unmatched = 0;
    for (size_t k = 0; k < scans->size(); ++k) {
      const BagScan& ls = raw[k];
      if (!negative && !ls.labeled) continue;
      ++nscans;
      std::vector<Eigen::Vector2d> acc;
      for (const auto& c : det->Candidates((*scans)[k]))
        if (c.accepted) acc.push_back(c.centroid);
      accepted += static_cast<long>(acc.size());
      std::vector<bool> used(acc.size(), false);
      for (const auto& [lx, ly] : ls.legs) {
        const Eigen::Vector2d leg(lx, ly);
        ++labeled;
        int best = -1;
        double bd = 0.15;
        for (size_t i = 0; i < acc.size(); ++i)
          if (!used[i] && (acc[i] - leg).norm() <= bd) bd = (acc[i] - leg).norm(), best = static_cast<int>(i);
        if (best >= 0) used[best] = true, ++hit;
      }
      for (bool u : used) unmatched += !u;
    }
    const double recall = labeled ? double(hit) / labeled : 0.0;
    const double fpps = nscans ? double(negative ? accepted : unmatched) / nscans : 0.0;
    nlohmann::json j = {{"scans", nscans}, {"labeled_legs", labeled}, {"accepted_candidates", accepted},
                        {"negative_bag", negative}};
    if (negative) {
      j["false_positives_per_scan"] = fpps;
      res.table.push_back({name + " FP/scan", fmt(fpps) + " (" + std::to_string(nscans) + " scans)"});
      res.checks.push_back({name + " false positives per scan <= 0.1", fpps <= 0.1, fmt(fpps)});
    } else {
      j["recall"] = recall;
      j["unmatched_accepted_per_scan"] = fpps;  // not all are false: other people are unlabelled
      res.table.push_back({name + " leg recall", fmt(recall) + " (" + std::to_string(hit) + "/" +
                                                     std::to_string(labeled) + ", " +
                                                     std::to_string(nscans) + " scans)"});
      res.checks.push_back({name + " leg recall >= 0.8", recall >= 0.8, fmt(recall)});
    }
    const bool training = std::find(kRealTrainingBags.begin(), kRealTrainingBags.end(), name) !=
                          kRealTrainingBags.end() && model_name == "legs_real";
    j["used_for_training"] = training;
    if (training) {  // reported, but the expectations apply to held-out bags only
      res.checks.back().name += " [training bag, not a check]";
      res.checks.back().passed = true;
    }
    per_bag[name] = j;
  }
  res.json["bags"] = per_bag;
  return res;
}

}  // namespace semnav::eval
