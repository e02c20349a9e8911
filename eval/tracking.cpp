// Person-level tracking on a real laser recording, scored with CLEAR-MOT (eval/clear_mot.h) the
// way the benchmark of Leigh et al. 2015 scores it (angusleigh/leg_tracker_benchmarks):
//
//   semnav-eval tracking [--bag FILE.bag] [--labels FILE.gt.csv] [--scan-topic T]
//       [--odom-topic T] [--min-angle DEG --max-angle DEG] [--model FILE] [--out DIR]
//
// The bag's scans (and odometry, when a topic is given) are replayed in bag order through the
// server's own people pipeline (server::PeoplePipeline with the shipped
// config/people_detectors.txt, or --model FILE): OnFrontScan(scan, robot pose), then
// Predict(stamp) and Tracks(), as RobotLoop::Tick does. Without odometry the robot stays at the
// origin; the scan is mounted at the robot's origin (the labels are in the laser frame). The
// confirmed tracks after scan k, in the laser frame of scan k, are scored against the labels of
// scan_idx k (labels are recorded halfway between two scans; scan_idx says which scan they
// label). Scans before the first or after the last labelled scan are not scored; an unlabelled
// scan inside that span scores its tracks as false positives. With --min-angle/--max-angle only
// labels and tracks whose bearing in the laser frame lies in the window are scored.
//
// Writes DIR/tracking.json (CLEAR-MOT totals, the followed person's tracked fractions, timing, a
// stage-by-stage diagnosis of the labelled person: returns, clusters, accepted legs, detections,
// tracks; pipeline variants replayed with the core classes, each with its reason; the leg
// detector on simulated legs seen by the simulator's laser and by this recording's scanner),
// DIR/tracking.png (tracks over labels, scan by scan) and DIR/tracking_scans.png (scans where the
// person is missed and tracked). Defaults: the shared following recording. The checks are the
// targets for people on real recordings (docs/experiments.md, "tracking"); the variants and the
// diagnosis are reported, never checked.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "eval/bag_scan.h"
#include "eval/clear_mot.h"
#include "eval/experiment.h"
#include "eval/legs_bag.h"
#include "eval/plot.h"
#include "people_pipeline.h"
#include "semnav/core/people/laser_detectors.h"
#include "semnav/core/people/leg_forest.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNearLabel = 0.5;     // m, diagnosis: a return/cluster/leg/detection of the person
constexpr double kFarFromLabel = 1.0;  // m, diagnosis: an accepted leg this far is clutter

// The targets for people on real recordings (docs/experiments.md, "tracking").
constexpr double kMinMota = 0.6;
constexpr double kMinTargetTracked = 0.95;
constexpr long kMaxTargetIdSwitches = 2;
constexpr double kMaxMotp = 0.15;      // m
constexpr double kMaxMsPerScan = 1.0;  // ms, the benchmark's real-time budget

// The server pipeline's figures on the shared following recording as last measured, the floor
// its regression checks hold while the followed-person targets above are still open (reported
// as targets, not checked): the followed person tracked in 0.920 of the labelled scans with 8
// identity switches. The margins (-0.02, +2) absorb a changed tie-break, not a worse tracker.
struct RecordingBaseline {
  const char* stem;  // bag file name without .bag
  long scans;        // scans on the scan topic
  double target_tracked;
  long target_id_switches;
};
constexpr RecordingBaseline kBaselines[] = {{"person_following_outdoor_1", 7170, 0.900, 10}};
// A label is recorded after its scan and before the next one (the benchmark's annotation tool).
constexpr double kMinLabelsBetweenScans = 0.99;

struct TrackingOptions {
  std::string bag;                // ROS1 bag
  std::string labels;             // CSV scan_idx,bag_time,person_id,x,y (laser frame)
  std::string scan_topic;         // empty: the bag's only LaserScan topic
  std::string odom_topic;         // empty: no odometry, the robot stays at the origin
  double min_angle_deg = -180.0;  // deg, scoring window: bearing in the laser frame
  double max_angle_deg = 180.0;   // deg
  std::string detector_params = SEMNAV_SOURCE_DIR "/config/people_detectors.txt";
  double match_radius = 0.75;  // m, CLEAR-MOT match (the benchmark's)
  double target_radius = 0.5;  // m, the stricter tracked fraction

  Status Validate() const {
    auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
    if (bag.empty() || labels.empty()) return bad("tracking: a bag and its labels are needed");
    if (!(min_angle_deg >= -180.0 && max_angle_deg <= 180.0 && min_angle_deg < max_angle_deg))
      return bad("tracking: need -180 <= --min-angle < --max-angle <= 180 (deg)");
    if (!odom_topic.empty() && odom_topic == scan_topic)
      return bad("tracking: --odom-topic and --scan-topic must differ");
    if (!(match_radius > 0.0 && target_radius > 0.0)) return bad("tracking: radii must be > 0");
    return OkStatus();
  }
};

Result<double> ParseDegrees(const std::string& name, const std::string& v) {
  std::size_t used = 0;
  double d = 0.0;
  try {
    d = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(d))
    return MakeError(ErrorCode::kInvalidArgument, "--" + name + " needs degrees, got '" + v + "'");
  return d;
}

Result<TrackingOptions> ParseTrackingOptions(const EvalContext& ctx) {
  TrackingOptions o;
  if (ctx.args.size() > 1)
    return MakeError(ErrorCode::kInvalidArgument, "tracking takes one bag (--bag FILE)");
  const auto data = std::filesystem::path(SEMNAV_SOURCE_DIR) / ".." / "shared" / "data" / "laser";
  o.bag = ctx.args.empty() ? (data / "person_following_outdoor_1.bag").string() : ctx.args[0];
  for (const auto& [name, value] : ctx.options) {
    if (name == "labels") {
      o.labels = value;
    } else if (name == "scan-topic") {
      o.scan_topic = value;
    } else if (name == "odom-topic") {
      o.odom_topic = value;
    } else if (name == "model") {
      o.detector_params = value;
    } else if (name == "min-angle" || name == "max-angle") {
      auto d = ParseDegrees(name, value);
      if (!d) return std::unexpected(d.error());
      (name == "min-angle" ? o.min_angle_deg : o.max_angle_deg) = *d;
    }
  }
  if (o.labels.empty() && o.bag.ends_with(".bag"))
    o.labels = o.bag.substr(0, o.bag.size() - 4) + ".gt.csv";
  if (auto st = o.Validate(); !st) return std::unexpected(st.error());
  return o;
}

// ---------------------------------------------------------------- the recording

struct Recording {
  std::string topic, frame;
  std::vector<LaserScan> scans;   // in bag order, mount at the robot's origin
  std::vector<double> bag_times;  // s, recording time of each scan
  std::vector<Pose2> poses;       // robot pose at each scan (odometry frame; origin without)
  long odom_messages = 0, poses_clamped = 0, stamps_not_increasing = 0;
  std::vector<TrackLabel> labels;
};

Result<Recording> LoadRecording(const TrackingOptions& o) {
  std::vector<BagScan> raw;
  std::vector<BagOdom> odom;
  Recording rec;
  std::string err;
  if (!ReadScanBag(o.bag, o.scan_topic, o.odom_topic, &raw, &odom, &rec.topic, &err))
    return MakeError(ErrorCode::kIo, err);
  if (!o.odom_topic.empty() && odom.empty())
    return MakeError(ErrorCode::kInvalidArgument, o.bag + ": no odometry on " + o.odom_topic);
  std::sort(odom.begin(), odom.end(),
            [](const BagOdom& a, const BagOdom& b) { return a.stamp < b.stamp; });
  rec.odom_messages = static_cast<long>(odom.size());
  rec.frame = raw.front().frame;
  for (size_t k = 0; k < raw.size(); ++k) {
    const BagScan& b = raw[k];
    LaserScan s = ToLaserScan(b);
    if (k > 0 && !(s.stamp > rec.scans.back().stamp)) ++rec.stamps_not_increasing;
    bool clamped = false;
    if (!odom.empty()) {
      const BagOdom p = OdomAt(odom, s.stamp, &clamped);
      rec.poses.push_back({p.x, p.y, p.yaw});
    } else {
      rec.poses.push_back(Pose2{});
    }
    rec.poses_clamped += clamped;
    rec.bag_times.push_back(b.bag_time);
    rec.scans.push_back(std::move(s));
  }
  auto labels = LoadTrackLabels(o.labels);
  if (!labels) return std::unexpected(labels.error());
  rec.labels = std::move(*labels);
  for (const auto& l : rec.labels)
    if (l.scan_idx >= static_cast<long>(rec.scans.size()))
      return MakeError(ErrorCode::kInvalidArgument,
                       o.labels + ": scan_idx " + std::to_string(l.scan_idx) + " but the bag has " +
                           std::to_string(rec.scans.size()) + " scans on " + rec.topic);
  if (rec.labels.empty()) return MakeError(ErrorCode::kInvalidArgument, o.labels + ": no labels");
  return rec;
}

std::string Fmt(double v, int precision = 4) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

// Labels recorded after their scan and before the next one: the pairing of the CSV is the bag's.
void AuditRecording(const Recording& rec, ExperimentResult& res) {
  long between = 0;
  for (const auto& l : rec.labels) {
    const auto k = static_cast<size_t>(l.scan_idx);
    const double next = k + 1 < rec.bag_times.size() ? rec.bag_times[k + 1] : INFINITY;
    between += l.bag_time >= rec.bag_times[k] && l.bag_time <= next;
  }
  const double frac = static_cast<double>(between) / static_cast<double>(rec.labels.size());
  res.checks.push_back(
      {"audit: labels recorded between their scan and the next", frac >= kMinLabelsBetweenScans,
       Fmt(frac) + " (" + std::to_string(between) + "/" + std::to_string(rec.labels.size()) + ")"});
  nlohmann::json a;
  a["scan_topic"] = rec.topic;
  a["scan_frame"] = rec.frame;
  a["bag_scans"] = rec.scans.size();
  a["beams"] = rec.scans.front().ranges.size();
  a["angle_min_deg"] = rec.scans.front().angle_min * 180.0 / kPi;
  a["angle_increment_deg"] = rec.scans.front().angle_increment * 180.0 / kPi;
  a["range_max_m"] = rec.scans.front().range_max;
  a["odometry_messages"] = rec.odom_messages;
  a["poses_outside_odometry_span"] = rec.poses_clamped;
  a["scan_stamps_not_increasing"] = rec.stamps_not_increasing;
  a["labels_between_scan_and_next"] = frac;
  // The scanner's returns: invalid beams, single dropouts inside an object (an invalid beam
  // whose two neighbours are valid and closer than the leg segmentation's 0.08 m jump), and
  // neighbouring beams with the identical range (effective resolution coarser than the step).
  long beams = 0, invalid = 0, dropouts = 0, pairs = 0, identical = 0;
  const double jump = people::SegmentationOptions{}.jump_distance;
  for (const auto& scan : rec.scans) {
    const auto& r = scan.ranges;
    auto valid = [&](size_t i) {
      return std::isfinite(r[i]) && r[i] > scan.range_min && r[i] < scan.range_max;
    };
    for (size_t i = 0; i < r.size(); ++i) {
      ++beams;
      invalid += !valid(i);
      if (i + 1 < r.size() && valid(i) && valid(i + 1)) ++pairs, identical += r[i] == r[i + 1];
      if (i > 0 && i + 1 < r.size() && !valid(i) && valid(i - 1) && valid(i + 1) &&
          std::abs(r[i - 1] - r[i + 1]) < jump)
        ++dropouts;
    }
  }
  a["invalid_beam_fraction"] = beams ? double(invalid) / beams : 0.0;
  a["isolated_dropouts_per_scan"] = double(dropouts) / static_cast<double>(rec.scans.size());
  a["identical_neighbour_range_fraction"] = pairs ? double(identical) / pairs : 0.0;
  res.json["recording"] = a;
}

// ---------------------------------------------------------------- replay

struct Replay {
  std::vector<std::vector<MotPoint>> tracks;  // confirmed, laser frame of each scan
  std::vector<double> ms;                     // pipeline time per scan

  // Records scan k's confirmed tracks (odometry frame) in its laser frame, and the time since t0.
  void Record(const Recording& rec, size_t k, const std::vector<people::Track>& confirmed,
              std::chrono::steady_clock::time_point t0) {
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const Pose2 laser_from_odom = Inverse(Compose(rec.poses[k], rec.scans[k].mount));
    for (const auto& t : confirmed)
      tracks[k].push_back({t.id, TransformPoint(laser_from_odom, t.position())});
  }
};

Result<Replay> ReplayPipeline(const Recording& rec, const TrackingOptions& o) {
  auto pipeline = server::PeoplePipeline::Load(o.detector_params);
  if (!pipeline) return std::unexpected(pipeline.error());
  Replay r;
  r.tracks.resize(rec.scans.size());
  r.ms.reserve(rec.scans.size());
  for (size_t k = 0; k < rec.scans.size(); ++k) {
    const LaserScan& scan = rec.scans[k];
    const auto t0 = std::chrono::steady_clock::now();
    pipeline->OnFrontScan(scan, rec.poses[k]);
    pipeline->Predict(scan.stamp);
    r.Record(rec, k, pipeline->Tracks(), t0);
  }
  return r;
}

// Accepted legs the detector turned into no person (neither paired nor confident enough alone)
// that fall in the gate of a confirmed track of `tracker` (already predicted to the scan):
// single-leg observations (covariance single_sigma^2) that may update a track, never start one.
std::vector<people::Detection> GatedUnpairedLegs(const std::vector<people::LegCandidate>& legs,
                                                 const std::vector<people::Detection>& people,
                                                 const people::LegDetector& det,
                                                 const people::PeopleTracker& tracker,
                                                 const Pose2& pose, double stamp) {
  const auto& lo = det.options();
  const auto& to = tracker.options();
  const double r2 =
      lo.single_sigma * lo.single_sigma + to.min_measurement_sigma * to.min_measurement_sigma;
  std::vector<people::Detection> out;
  for (const auto& leg : legs) {
    bool used = false;
    for (const auto& p : people)
      used = used || (p.position - leg.position).norm() <= 0.5 * lo.max_leg_separation + 1e-9;
    if (used) continue;
    const Eigen::Vector2d z = TransformPoint(pose, leg.position);
    bool gated = false;
    for (const auto& t : tracker.AllTracks()) {
      if (!t.confirmed) continue;
      const Eigen::Matrix2d S =
          t.covariance.topLeftCorner<2, 2>() + r2 * Eigen::Matrix2d::Identity();
      const Eigen::Vector2d y = z - t.position();
      gated = gated || y.dot(S.inverse() * y) <= to.gate_chi2;
    }
    if (!gated) continue;
    people::Detection d;
    d.stamp = stamp;
    d.position = leg.position;
    d.covariance = Eigen::Matrix2d::Identity() * lo.single_sigma * lo.single_sigma;
    d.score = leg.score;
    out.push_back(d);
  }
  return out;
}

// The same replay with the core classes (detector -> tracker) instead of the server's
// PeoplePipeline: for pipeline variants. With the pipeline's detector and TrackerOptions{} it
// must reproduce ReplayPipeline exactly (checked). legs_update_tracks: also GatedUnpairedLegs.
Replay ReplayCore(const Recording& rec, const people::LegDetector& det,
                  const people::TrackerOptions& options, bool legs_update_tracks) {
  people::PeopleTracker tracker(options);
  Replay r;
  r.tracks.resize(rec.scans.size());
  for (size_t k = 0; k < rec.scans.size(); ++k) {
    const LaserScan& scan = rec.scans[k];
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<people::LegCandidate> legs;
    for (auto& c : det.Candidates(scan))
      if (c.accepted) legs.push_back(std::move(c));
    std::vector<people::Detection> people = det.PairLegs(legs, scan.stamp);
    if (legs_update_tracks) {
      tracker.Predict(scan.stamp);
      const auto extra = GatedUnpairedLegs(legs, people, det, tracker, rec.poses[k], scan.stamp);
      people.insert(people.end(), extra.begin(), extra.end());
    }
    tracker.Update(scan.stamp, rec.poses[k], people);
    tracker.Predict(scan.stamp);
    r.Record(rec, k, tracker.Tracks(), t0);
  }
  return r;
}

bool SameTracks(const Replay& a, const Replay& b) {
  if (a.tracks.size() != b.tracks.size()) return false;
  for (size_t k = 0; k < a.tracks.size(); ++k) {
    if (a.tracks[k].size() != b.tracks[k].size()) return false;
    for (size_t i = 0; i < a.tracks[k].size(); ++i)
      if (a.tracks[k][i].id != b.tracks[k][i].id ||
          (a.tracks[k][i].position - b.tracks[k][i].position).norm() > 1e-9)
        return false;
  }
  return true;
}

// ---------------------------------------------------------------- scoring

bool InWindow(const Eigen::Vector2d& p, const TrackingOptions& o) {
  const double a = std::atan2(p.y(), p.x()) * 180.0 / kPi;
  return a >= o.min_angle_deg && a <= o.max_angle_deg;
}

std::vector<MotPoint> Windowed(const std::vector<MotPoint>& v, const TrackingOptions& o) {
  std::vector<MotPoint> out;
  for (const auto& p : v)
    if (InWindow(p.position, o)) out.push_back(p);
  return out;
}

// One scored scan.
struct ScanScore {
  long scan = 0;
  std::vector<MotPoint> labels, tracks;  // scored (in the window)
  MotFrame frame;                        // at match_radius
  bool target_labelled = false, target_matched = false, target_matched_strict = false;
  double target_nearest = INFINITY;  // m, nearest confirmed track to the target label
  int target_track = -1;             // its match at match_radius
};

struct Scores {
  long first = 0, last = 0;  // scored span of scan indices
  std::optional<ClearMot> mot, strict;
  std::optional<int> target;  // the person id when one person is labelled
  std::vector<ScanScore> scans;
};

Result<Scores> ScoreTracks(const Recording& rec, const Replay& rp, const TrackingOptions& o) {
  Scores s;
  std::map<long, std::vector<MotPoint>> by_scan;
  std::set<int> ids;
  for (const auto& l : rec.labels) {
    by_scan[l.scan_idx].push_back({l.person_id, l.position});
    ids.insert(l.person_id);
  }
  if (ids.size() == 1) s.target = *ids.begin();
  s.first = by_scan.begin()->first;
  s.last = by_scan.rbegin()->first;
  auto mot = ClearMot::Create({o.match_radius});
  auto strict = ClearMot::Create({o.target_radius});
  if (!mot || !strict) return MakeError(ErrorCode::kInvalidArgument, "tracking: bad radius");
  s.mot = std::move(*mot);
  s.strict = std::move(*strict);
  for (long k = s.first; k <= s.last; ++k) {
    ScanScore sc;
    sc.scan = k;
    if (auto it = by_scan.find(k); it != by_scan.end()) sc.labels = Windowed(it->second, o);
    sc.tracks = Windowed(rp.tracks[k], o);
    auto f = s.mot->AddFrame(sc.labels, sc.tracks);
    if (!f) return std::unexpected(f.error());
    auto g = s.strict->AddFrame(sc.labels, sc.tracks);
    if (!g) return std::unexpected(g.error());
    sc.frame = std::move(*f);
    if (s.target)
      for (const auto& l : sc.labels) {
        if (l.id != *s.target) continue;
        sc.target_labelled = true;
        sc.target_matched = sc.frame.matches.count(l.id) > 0;
        sc.target_matched_strict = g->matches.count(l.id) > 0;
        if (sc.target_matched) sc.target_track = sc.frame.matches.at(l.id);
        for (const auto& t : sc.tracks)
          sc.target_nearest = std::min(sc.target_nearest, (t.position - l.position).norm());
      }
    s.scans.push_back(std::move(sc));
  }
  return s;
}

// ---------------------------------------------------------------- diagnosis

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Where the followed person is lost, stage by stage, in the labelled scans: returns near the
// label, clusters of the detector's segmentation near it, candidates (clusters narrow enough to
// be scored), accepted legs, person detections, confirmed tracks. The detector is built from the
// same parameter file as the pipeline (LegDetector::Create({}, legs model), as Load does).
struct Stages {
  long labelled = 0, returns = 0, clusters = 0, candidates = 0, legs = 0, two_legs = 0,
       detections = 0, tracked = 0;
  long scans = 0, clutter_legs = 0, clutter_detections = 0;
  std::vector<double> cluster_counts, cluster_widths, candidate_scores;
  std::vector<std::vector<double>> z;  // per feature: (f - mean) * sqrt(weight), near candidates
  std::vector<int> stage;              // per scored scan: highest stage reached (-1: unlabelled)
  // What the detector made of the person, per labelled scan (all / not tracked), kOutcomeNames.
  std::array<long, 6> outcome{}, outcome_missed{};
  long near_candidates = 0, near_accepted = 0;
  long dropout_near = 0;  // labelled scans with a single-beam dropout inside the person
};

// A cluster near the label this wide holds both legs (one leg: ~0.1-0.15 m).
constexpr double kMergedWidth = 0.2;  // m
constexpr const char* kOutcomeNames[] = {"a_person_detection",
                                         "two_or_more_accepted_legs_unpaired",
                                         "one_accepted_leg_too_weak_alone",
                                         "no_accepted_leg_a_merged_cluster_wider_than_0_2m",
                                         "no_accepted_leg_only_narrow_clusters",
                                         "no_cluster"};

Result<people::LegDetector> DiagnosticDetector(const TrackingOptions& o,
                                               const people::LegDetectorOptions& options = {}) {
  auto params = people::LoadDetectorParams(o.detector_params);
  if (!params) return std::unexpected(params.error());
  auto model = params->Get("legs");
  if (!model) return std::unexpected(model.error());
  return people::LegDetector::Create(options, *model);
}

void DiagnoseScan(const LaserScan& scan, const ScanScore& sc, const Eigen::Vector2d& label,
                  const people::LegDetector& det, Stages& st) {
  ++st.labelled;
  int stage = 0;
  bool returns = false, dropout = false;
  const auto& rs = scan.ranges;
  auto valid = [&](size_t i) {
    return std::isfinite(rs[i]) && rs[i] > scan.range_min && rs[i] < scan.range_max;
  };
  auto point = [&](size_t i) {
    const double a = scan.BeamAngle(i);
    return Eigen::Vector2d(rs[i] * Eigen::Vector2d(std::cos(a), std::sin(a)));
  };
  const double jump = det.options().segmentation.jump_distance;
  for (size_t i = 0; i < rs.size(); ++i) {
    if (!valid(i)) {
      // A single invalid beam between two returns of the same object near the person.
      dropout = dropout || (i > 0 && i + 1 < rs.size() && valid(i - 1) && valid(i + 1) &&
                            (point(i - 1) - point(i + 1)).norm() < jump &&
                            (point(i - 1) - label).norm() < kNearLabel);
      continue;
    }
    returns = returns || (point(i) - label).norm() < kNearLabel;
  }
  st.dropout_near += dropout;
  long near_clusters = 0;
  for (const auto& seg : people::SegmentScan(scan, det.options().segmentation))
    if ((seg.centroid - label).norm() < kNearLabel) {
      ++near_clusters;
      st.cluster_widths.push_back((seg.points.back() - seg.points.front()).norm());
    }
  st.cluster_counts.push_back(static_cast<double>(near_clusters));
  long near_candidates = 0, near_legs = 0;
  bool merged = false;
  const auto& model = det.model();
  if (st.z.empty()) st.z.resize(model.features.size());
  for (const auto& c : det.Candidates(scan)) {
    const double d = (c.centroid - label).norm();
    if (d >= kNearLabel) {
      st.clutter_legs += c.accepted && d > kFarFromLabel;
      continue;
    }
    ++near_candidates;
    near_legs += c.accepted;
    merged = merged || c.features.width > kMergedWidth;
    st.candidate_scores.push_back(c.score / det.score_threshold());
    for (size_t i = 0; i < model.features.size() && i < c.feature_vector.size(); ++i)
      st.z[i].push_back((c.feature_vector[i] - model.mean[i]) * std::sqrt(model.weight[i]));
  }
  bool detection = false;
  for (const auto& d : det.Detect(scan)) {
    const double dist = (d.position - label).norm();
    detection = detection || dist < kNearLabel;
    st.clutter_detections += dist > kFarFromLabel;
  }
  if (returns) ++st.returns, stage = 1;
  if (returns && near_clusters > 0) ++st.clusters, stage = 2;
  if (stage == 2 && near_candidates > 0) ++st.candidates, stage = 3;
  if (stage == 3 && near_legs > 0) ++st.legs, stage = 4;
  if (near_legs >= 2) ++st.two_legs;
  if (stage == 4 && detection) ++st.detections, stage = 5;
  if (sc.target_matched) ++st.tracked, stage = 6;
  st.stage.push_back(stage);
  const int outcome = detection         ? 0
                      : near_legs >= 2  ? 1
                      : near_legs == 1  ? 2
                      : merged          ? 3
                      : near_candidates ? 4
                                        : 5;
  ++st.outcome[outcome];
  if (!sc.target_matched) ++st.outcome_missed[outcome];
  st.near_candidates += near_candidates;
  st.near_accepted += near_legs;
}

Result<Stages> Diagnose(const Recording& rec, const Scores& s, const TrackingOptions& o) {
  auto det = DiagnosticDetector(o);
  if (!det) return std::unexpected(det.error());
  Stages st;
  for (const auto& sc : s.scans) {
    ++st.scans;
    const MotPoint* target = nullptr;
    for (const auto& l : sc.labels)
      if (s.target && l.id == *s.target) target = &l;
    if (!target) {
      st.stage.push_back(-1);
      continue;
    }
    DiagnoseScan(rec.scans[sc.scan], sc, target->position, *det, st);
  }
  return st;
}

nlohmann::json StagesJson(const Stages& st, const people::FeatureModel& model) {
  const double n = std::max<long>(1, st.labelled);
  nlohmann::json j;
  j["near_label_m"] = kNearLabel;
  j["labelled_scans"] = st.labelled;
  j["fraction_with_returns_near"] = st.returns / n;
  j["fraction_with_a_cluster_near"] = st.clusters / n;
  j["fraction_with_a_scored_candidate_near"] = st.candidates / n;
  j["fraction_with_an_accepted_leg_near"] = st.legs / n;
  j["fraction_with_two_accepted_legs_near"] = st.two_legs / n;
  j["fraction_with_a_person_detection_near"] = st.detections / n;
  j["fraction_tracked"] = st.tracked / n;
  j["median_clusters_near"] = Median(st.cluster_counts);
  j["median_cluster_width_near_m"] = Median(st.cluster_widths);
  j["median_candidate_score_over_threshold"] = Median(st.candidate_scores);
  j["fraction_with_a_single_beam_dropout_in_the_person"] = st.dropout_near / n;
  j["candidates_near_accepted"] =
      st.near_candidates ? double(st.near_accepted) / st.near_candidates : 0.0;
  nlohmann::json all = nlohmann::json::object(), missed = nlohmann::json::object();
  long n_missed = 0;
  for (long m : st.outcome_missed) n_missed += m;
  for (size_t i = 0; i < st.outcome.size(); ++i) {
    all[kOutcomeNames[i]] = st.outcome[i] / n;
    missed[kOutcomeNames[i]] = st.outcome_missed[i];
  }
  j["detector_outcome_fraction_of_labelled_scans"] = all;
  j["detector_outcome_in_untracked_scans"] = missed;
  j["untracked_scans"] = n_missed;
  const double scans = std::max<long>(1, st.scans);
  j["accepted_legs_farther_than_1m_per_scan"] = st.clutter_legs / scans;
  j["detections_farther_than_1m_per_scan"] = st.clutter_detections / scans;
  nlohmann::json z = nlohmann::json::object();
  for (size_t i = 0; i < st.z.size() && i < model.features.size(); ++i)
    z[model.features[i]] = Median(st.z[i]);
  j["median_feature_deviation_near_sigmas"] = z;
  return j;
}

// ---------------------------------------------------------------- report

void PerScanOutcome(const Scores& s, const Replay& rp, const TrackingOptions& o,
                    ExperimentResult& res) {
  const MotTotals& m = s.mot->totals();
  res.json["scans"] = m.frames;
  res.json["labels"] = m.objects;
  res.json["scored_scan_span"] = {s.first, s.last};
  res.json["match_radius_m"] = o.match_radius;
  res.json["angle_window_deg"] = {o.min_angle_deg, o.max_angle_deg};
  res.json["mota"] = m.Mota();
  res.json["motp_m"] = m.Motp();
  res.json["matches"] = m.matches;
  res.json["false_positives"] = m.false_positives;
  res.json["misses"] = m.misses;
  res.json["id_switches"] = m.id_switches;
  res.json["fragmentations"] = m.fragmentations;
  long unlabelled = 0, fp_unlabelled = 0;
  for (const auto& sc : s.scans)
    if (sc.labels.empty()) ++unlabelled, fp_unlabelled += sc.frame.false_positives;
  res.json["scored_scans_without_labels"] = unlabelled;
  res.json["false_positives_in_scans_without_labels"] = fp_unlabelled;
  std::vector<double> ms = rp.ms;
  const double total = std::accumulate(ms.begin(), ms.end(), 0.0);
  res.json["ms_per_scan"] = ms.empty() ? 0.0 : total / static_cast<double>(ms.size());
  std::sort(ms.begin(), ms.end());
  res.json["ms_per_scan_p99"] = ms.empty() ? 0.0 : ms[ms.size() * 99 / 100];
}

void TargetJson(const Scores& s, ExperimentResult& res) {
  if (!s.target) {
    for (const char* k :
         {"target_tracked_fraction", "target_tracked_fraction_0_5m", "target_id_switches"})
      res.json[k] = nullptr;
    return;
  }
  const auto& objs = s.mot->objects();
  const auto& strict = s.strict->objects();
  const auto it = objs.find(*s.target);
  const MotObjectTotals t = it == objs.end() ? MotObjectTotals{} : it->second;
  const auto jt = strict.find(*s.target);
  const long strict_matches = jt == strict.end() ? 0 : jt->second.matches;
  const double n = std::max<long>(1, t.frames);
  res.json["target_person_id"] = *s.target;
  res.json["target_labelled_scans"] = t.frames;
  res.json["target_tracked_fraction"] = t.matches / n;
  res.json["target_tracked_fraction_0_5m"] = strict_matches / n;
  res.json["target_id_switches"] = t.id_switches;
  res.json["target_fragmentations"] = t.fragmentations;
  res.json["target_tracks"] = t.hypotheses.size();
  long run = 0, best = 0;
  std::vector<double> err;
  for (const auto& sc : s.scans) {
    if (!sc.target_labelled) continue;
    run = sc.target_matched ? run + 1 : 0;
    best = std::max(best, run);
    if (sc.target_matched) err.push_back(sc.frame.distances.at(*s.target));
  }
  res.json["target_longest_tracked_run_scans"] = best;
  res.json["target_median_error_m"] = err.empty() ? NAN : Median(err);
}

void AddChecksAndTable(const Scores& s, const std::string& stem, ExperimentResult& res) {
  const auto& j = res.json;
  const double mota = j["mota"], motp = j["motp_m"];
  res.checks.push_back({"MOTA >= 0.6", mota >= kMinMota, Fmt(mota, 3)});
  res.checks.push_back({"MOTP <= 0.15 m", motp <= kMaxMotp, Fmt(motp, 3) + " m"});
  const double ms = j["ms_per_scan"];
  res.checks.push_back(
      {"detection + tracking <= 1 ms per scan (mean)", ms <= kMaxMsPerScan, Fmt(ms, 3) + " ms"});
  if (s.target) {
    const double tf = j["target_tracked_fraction"];
    const long sw = j["target_id_switches"];
    res.targets.push_back({"followed person tracked in >= 95% of labelled scans",
                           tf >= kMinTargetTracked, Fmt(tf, 3)});
    res.targets.push_back(
        {"followed person <= 2 id switches", sw <= kMaxTargetIdSwitches, std::to_string(sw)});
    for (const auto& b : kBaselines) {
      if (stem != b.stem || j["scans"].get<long>() != b.scans) continue;
      res.checks.push_back({"no regression: followed person tracked >= " + Fmt(b.target_tracked, 3),
                            tf >= b.target_tracked, Fmt(tf, 3)});
      res.checks.push_back(
          {"no regression: followed person id switches <= " + std::to_string(b.target_id_switches),
           sw <= b.target_id_switches, std::to_string(sw)});
    }
  }
  auto row = [&](const std::string& k, const std::string& v) { res.table.push_back({k, v}); };
  row("scored scans / labels",
      std::to_string(j["scans"].get<long>()) + " / " + std::to_string(j["labels"].get<long>()));
  row("MOTA", Fmt(mota, 3));
  row("MOTP (m)", Fmt(motp, 3));
  row("misses / false positives", std::to_string(j["misses"].get<long>()) + " / " +
                                      std::to_string(j["false_positives"].get<long>()));
  row("id switches / fragmentations", std::to_string(j["id_switches"].get<long>()) + " / " +
                                          std::to_string(j["fragmentations"].get<long>()));
  if (s.target) {
    row("followed person tracked (0.75 m / 0.5 m)",
        Fmt(j["target_tracked_fraction"], 3) + " / " + Fmt(j["target_tracked_fraction_0_5m"], 3));
    row("followed person id switches / tracks",
        std::to_string(j["target_id_switches"].get<long>()) + " / " +
            std::to_string(j["target_tracks"].get<long>()));
  }
  row("ms per scan (mean / p99)", Fmt(j["ms_per_scan"], 3) + " / " + Fmt(j["ms_per_scan_p99"], 3));
}

// ---------------------------------------------------------------- variants

// Hz, 1 / the median interval between scan stamps.
double ScanRate(const Recording& rec) {
  std::vector<double> dt;
  for (size_t k = 1; k < rec.scans.size(); ++k)
    dt.push_back(rec.scans[k].stamp - rec.scans[k - 1].stamp);
  const double m = Median(dt);
  return m > 0.0 ? 1.0 / m : 0.0;
}

// A change to the pipeline, replayed with the core classes. `why` is the reason for it, which
// must not be this recording's score.
struct Variant {
  std::string name, why;
  bool forest = false;  // the shipped leg forest instead of the parameter file's leg model
  people::TrackerOptions tracker;
  bool legs_update_tracks = false;  // ReplayCore's single-leg updates of confirmed tracks
  bool bridge_dropouts = false;     // segmentation over the beam window (bridges invalid beams)
};

// The tracker's time constants for births and tentative tracks scaled by `factor` (> 1: longer).
people::TrackerOptions TimingScaled(double factor) {
  people::TrackerOptions t;
  t.birth_window *= factor;
  t.tentative_timeout *= factor;
  return t;
}

Result<people::LegDetector> VariantDetector(const Variant& v, const TrackingOptions& o) {
  people::LegDetectorOptions lo;
  lo.segmentation.beam_window = v.bridge_dropouts;
  if (!v.forest) return DiagnosticDetector(o, lo);
  auto forest = people::LegForest::Load(SEMNAV_SOURCE_DIR "/config/legs_forest.yml.gz");
  if (!forest) return std::unexpected(forest.error());
  return people::LegDetector::Create({}, *forest);
}

// The scores of a replay: the keys of tracking.json's totals and of the followed person.
Result<nlohmann::json> Summary(const Recording& rec, const Replay& rp, const TrackingOptions& o) {
  auto s = ScoreTracks(rec, rp, o);
  if (!s) return std::unexpected(s.error());
  ExperimentResult r;
  PerScanOutcome(*s, rp, o, r);
  TargetJson(*s, r);
  nlohmann::json j;
  for (const char* k :
       {"mota", "motp_m", "misses", "false_positives", "false_positives_in_scans_without_labels",
        "id_switches", "fragmentations", "target_tracked_fraction", "target_tracked_fraction_0_5m",
        "target_id_switches", "target_tracks", "ms_per_scan"})
    j[k] = r.json[k];
  return j;
}

std::vector<Variant> Variants(const Recording& rec) {
  // The tracker's defaults were set with the simulator's front laser: 4 hits within 0.5 s is
  // 4 of 20 scans at its rate, a tentative track survives 8 scans without a hit. At this
  // scanner's rate the same seconds demand 4 hits in a handful of scans.
  const double sim_rate = sim::LaserOptions{}.rate;
  const double rate = ScanRate(rec);
  const double factor = rate > 0.0 ? std::max(1.0, sim_rate / rate) : 1.0;
  const std::string scans = "birth_window and tentative_timeout x" + Fmt(factor, 3) +
                            ": the same number of scans as at the simulator's " + Fmt(sim_rate, 3) +
                            " Hz front laser (this scanner: " + Fmt(rate, 3) + " Hz)";
  const std::string forest =
      "the random-forest leg classifier (config/legs_forest.yml.gz) trained on leg_tracker's real "
      "positive bags of a 0.352 deg scanner, this scanner's resolution, with their 0.13 m "
      "clustering";
  const std::string legs =
      "an accepted leg that forms no person updates a confirmed track whose gate it falls in "
      "(never starts one): a person's legs observed one at a time, as Leigh et al.'s joint leg "
      "tracker "
      "uses them; from behind at 1-2 m a walker's legs rarely give a pair in one scan";
  const std::string bridge =
      "clusters over the beam window (SegmentationOptions::beam_window, the model's 0.08 m jump): "
      "an invalid beam inside a leg no longer splits it; this scanner drops single returns inside "
      "objects (recording.isolated_dropouts_per_scan), the simulator never does";
  const people::TrackerOptions same;
  const people::TrackerOptions in_scans = TimingScaled(factor);
  return {{"server", "the shipped pipeline through the core classes", false, same},
          {"tracker_timing_in_scans", scans, false, in_scans},
          {"single_legs_update_tracks", legs, false, same, true},
          {"segmentation_bridges_dropouts", bridge, false, same, false, true},
          {"bridges_dropouts_and_single_legs", bridge + "; " + legs, false, same, true, true},
          {"timing_in_scans_and_single_legs", scans + "; " + legs, false, in_scans, true},
          {"forest", forest, true, same},
          {"forest_timing_in_scans_and_single_legs", forest + "; " + scans + "; " + legs, true,
           in_scans, true}};
}

Status RunVariants(const Recording& rec, const Replay& server, const TrackingOptions& o,
                   ExperimentResult& res) {
  nlohmann::json out = nlohmann::json::array();
  for (const Variant& v : Variants(rec)) {
    auto det = VariantDetector(v, o);
    if (!det) return std::unexpected(det.error());
    const Replay rp = ReplayCore(rec, *det, v.tracker, v.legs_update_tracks);
    if (v.name == "server")
      res.checks.push_back({"the core replay reproduces the server's PeoplePipeline",
                            SameTracks(rp, server), "same confirmed tracks in every scan"});
    auto j = Summary(rec, rp, o);
    if (!j) return std::unexpected(j.error());
    (*j)["name"] = v.name;
    (*j)["why"] = v.why;
    res.table.push_back(
        {"variant " + v.name,
         "MOTA " + Fmt((*j)["mota"], 3) + ", MOTP " + Fmt((*j)["motp_m"], 3) + ", tracked " +
             Fmt((*j)["target_tracked_fraction"], 3) + " / " +
             Fmt((*j)["target_tracked_fraction_0_5m"], 3) + ", switches " +
             (*j)["target_id_switches"].dump() + ", FP " + (*j)["false_positives"].dump() + " (" +
             (*j)["false_positives_in_scans_without_labels"].dump() + " unlabelled scans)"});
    out.push_back(*j);
  }
  res.json["variants"] = out;
  return OkStatus();
}

// ---------------------------------------------------------------- the scanner in the simulator

// How the pipeline's leg detector does on SIMULATED legs seen by the simulator's front laser and
// by a laser with this recording's geometry and rate (sim/worlds/people_hall.json, the training
// world of train-detectors, at another seed, the robot turning in place so that people cross the
// narrow field of view): if the two agree, the distance model is not
// bound to the 0.25 deg scanner it was trained with, and what it misses on the recording comes
// from real legs, not from the resolution.
struct SimScanner {
  long leg_segments = 0, accepted = 0, visible = 0, detected = 0, scans = 0, far_detections = 0;
  std::vector<double> scores;  // score / threshold of the leg segments
};

Result<SimScanner> RunSimScanner(const sim::LaserOptions& laser, const people::LegDetector& det,
                                 double duration) {
  auto world = sim::LoadWorldFile(SEMNAV_SOURCE_DIR "/sim/worlds/people_hall.json");
  if (!world) return std::unexpected(world.error());
  sim::SimulatorOptions so;
  so.seed = 1001;
  so.enable_camera = false;
  so.enable_skeletons = false;
  so.front_laser = laser;
  auto simulator = sim::Simulator::Create(*world, so);
  if (!simulator) return std::unexpected(simulator.error());
  sim::Simulator& sim = **simulator;
  SimScanner r;
  while (sim.time() < duration) {
    sim.SetCommand(Twist2{0.0, 0.35});
    sim.Step();
    auto scan = sim.TakeFrontScan();
    if (!scan) continue;
    ++r.scans;
    const Pose2 robot = sim.true_pose();
    const auto people = sim.people();
    for (const auto& c : det.Candidates(*scan)) {
      const Eigen::Vector2d p = TransformPoint(robot, c.centroid);
      bool leg = false;
      for (const auto& t : people)
        leg = leg || (t.left_foot - p).norm() < 0.1 || (t.right_foot - p).norm() < 0.1;
      if (!leg) continue;
      ++r.leg_segments;
      r.accepted += c.accepted;
      r.scores.push_back(c.score / det.score_threshold());
    }
    const auto dets = det.Detect(*scan);
    for (const auto& t : people) {
      const Eigen::Vector2d centre = 0.5 * (t.left_foot + t.right_foot);
      int near = 0;
      const Pose2 sensor = Compose(robot, scan->mount);
      for (size_t i = 0; i < scan->ranges.size(); ++i) {
        const double rr = scan->ranges[i];
        if (!std::isfinite(rr) || rr >= scan->range_max) continue;
        const Eigen::Vector2d q = TransformPoint(
            sensor,
            rr * Eigen::Vector2d(std::cos(scan->BeamAngle(i)), std::sin(scan->BeamAngle(i))));
        near += (q - t.left_foot).norm() < 0.09 || (q - t.right_foot).norm() < 0.09;
      }
      if (near < 3) continue;
      ++r.visible;
      bool found = false;
      for (const auto& d : dets)
        found = found || (TransformPoint(robot, d.position) - centre).norm() < 0.4;
      r.detected += found;
    }
    for (const auto& d : dets) {
      const Eigen::Vector2d p = TransformPoint(robot, d.position);
      double nearest = INFINITY;
      for (const auto& t : people)
        nearest = std::min(nearest, (0.5 * (t.left_foot + t.right_foot) - p).norm());
      r.far_detections += nearest > 1.0;
    }
  }
  return r;
}

Status SimScannerCheck(const Recording& rec, const TrackingOptions& o, ExperimentResult& res) {
  auto det = DiagnosticDetector(o);
  if (!det) return std::unexpected(det.error());
  sim::LaserOptions mine;  // the recording's scanner, the simulator's noise and mounting
  const LaserScan& s0 = rec.scans.front();
  mine.angle_min = s0.angle_min;
  mine.angle_increment = s0.angle_increment;
  mine.beams = static_cast<int>(s0.ranges.size());
  mine.range_min = std::max(0.02, s0.range_min);
  mine.range_max = s0.range_max;
  mine.rate = ScanRate(rec);
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, laser] :
       {std::pair<std::string, sim::LaserOptions>{"simulator_front_laser", {}},
        {"this_recordings_scanner", mine}}) {
    auto r = RunSimScanner(laser, *det, 60.0);
    if (!r) return std::unexpected(r.error());
    nlohmann::json j;
    j["angle_increment_deg"] = laser.angle_increment * 180.0 / kPi;
    j["rate_hz"] = laser.rate;
    j["scans"] = r->scans;
    j["leg_segments"] = r->leg_segments;
    j["leg_segments_accepted"] = r->leg_segments ? double(r->accepted) / r->leg_segments : 0.0;
    j["median_leg_score_over_threshold"] = Median(r->scores);
    j["visible_people"] = r->visible;
    j["person_detection_rate"] = r->visible ? double(r->detected) / r->visible : 0.0;
    j["detections_farther_than_1m_per_scan"] =
        r->scans ? double(r->far_detections) / r->scans : 0.0;
    res.table.push_back({"sim legs, " + name,
                         "accepted " + Fmt(j["leg_segments_accepted"], 3) + ", person detected " +
                             Fmt(j["person_detection_rate"], 3) + " per scan"});
    out[name] = j;
  }
  res.json["simulated_legs_by_scanner"] = out;
  return OkStatus();
}

// tracking.png: bearing and range of the label and the tracks, the nearest track's error and the
// pipeline stage the person reached, scan by scan.
Status PlotTimeline(const Scores& s, const Stages& st, const TrackingOptions& o,
                    const std::string& path) {
  StripSeries lab_b{"label", {}, {}, 60, 60, 230, 2},
      hit_b{"matched track", {}, {}, 40, 170, 40, 1},
      oth_b{"other tracks", {}, {}, 170, 170, 170, 1};
  StripSeries lab_r = lab_b, hit_r = hit_b, oth_r = oth_b;
  StripSeries err_ok{"matched", {}, {}, 40, 170, 40, 1}, err_miss{"missed", {}, {}, 60, 60, 230, 1};
  StripSeries stage{"highest stage reached", {}, {}, 120, 60, 20, 1};
  size_t labelled = 0;
  for (const auto& sc : s.scans) {
    const double x = static_cast<double>(sc.scan);
    for (const auto& t : sc.tracks) {
      const bool hit = sc.target_track == t.id;
      const double b = std::atan2(t.position.y(), t.position.x()) * 180.0 / kPi;
      (hit ? hit_b : oth_b).x.push_back(x), (hit ? hit_b : oth_b).y.push_back(b);
      (hit ? hit_r : oth_r).x.push_back(x), (hit ? hit_r : oth_r).y.push_back(t.position.norm());
    }
    for (const auto& l : sc.labels) {
      lab_b.x.push_back(x),
          lab_b.y.push_back(std::atan2(l.position.y(), l.position.x()) * 180 / kPi);
      lab_r.x.push_back(x), lab_r.y.push_back(l.position.norm());
    }
    if (sc.target_labelled) {
      auto& e = sc.target_matched ? err_ok : err_miss;
      e.x.push_back(x), e.y.push_back(std::min(sc.target_nearest, 2.0));
    }
    if (labelled < st.stage.size() && st.stage[labelled] >= 0)
      stage.x.push_back(x), stage.y.push_back(st.stage[labelled]);
    ++labelled;
  }
  std::vector<StripPanel> panels = {
      {"bearing (deg)", -60, 60, {oth_b, lab_b, hit_b}, {o.min_angle_deg, o.max_angle_deg}},
      {"range (m)", 0, 6, {oth_r, lab_r, hit_r}, {}},
      {"nearest track to the label (m, 2 = none)",
       0,
       2.05,
       {err_miss, err_ok},
       {o.target_radius, o.match_radius}},
      {"stage: 0 no return, 1 returns, 2 cluster, 3 candidate, 4 leg, 5 detection, 6 tracked",
       -0.3,
       6.3,
       {stage},
       {}}};
  StripPlotOptions po;
  po.title = "tracking: the server's PeoplePipeline on " +
             std::filesystem::path(o.bag).filename().string() + ", confirmed tracks vs labels";
  po.x_label = "scan index";
  return PlotStrips(panels, po, path);
}

// tracking_scans.png: four labelled scans where the person is missed and two where it is tracked.
Status PlotExamples(const Recording& rec, const Scores& s, const TrackingOptions& o,
                    const std::string& path) {
  auto det = DiagnosticDetector(o);
  if (!det) return std::unexpected(det.error());
  std::vector<const ScanScore*> missed, tracked;
  for (const auto& sc : s.scans)
    if (sc.target_labelled) (sc.target_matched ? tracked : missed).push_back(&sc);
  std::vector<const ScanScore*> picks;
  for (int i = 0; i < 4 && !missed.empty(); ++i)
    picks.push_back(missed[(2 * i + 1) * missed.size() / 8]);
  for (int i = 0; i < 2 && !tracked.empty(); ++i)
    picks.push_back(tracked[(2 * i + 1) * tracked.size() / 4]);
  std::vector<ScanPanel> panels;
  for (const ScanScore* sc : picks) {
    const LaserScan& scan = rec.scans[sc->scan];
    ScanPanel p;
    p.title = "scan " + std::to_string(sc->scan) + (sc->target_matched ? " tracked" : " missed");
    for (size_t i = 0; i < scan.ranges.size(); ++i) {
      const double r = scan.ranges[i];
      if (std::isfinite(r) && r > scan.range_min && r < scan.range_max)
        p.returns.push_back(
            r * Eigen::Vector2d(std::cos(scan.BeamAngle(i)), std::sin(scan.BeamAngle(i))));
    }
    for (const auto& seg : people::SegmentScan(scan, det->options().segmentation))
      p.clusters.push_back(seg.points);
    for (const auto& l : sc->labels) p.labels.push_back(l.position);
    for (const auto& c : det->Candidates(scan))
      if (c.accepted) p.accepted.push_back(c.centroid);
    panels.push_back(std::move(p));
  }
  if (panels.empty()) return OkStatus();
  ScanPlotOptions po;
  po.title = "returns (grey), clusters (colours), label (red ring " + Fmt(kNearLabel, 2) +
             " m), accepted legs (green)";
  po.half_width = 1.6;
  po.center_x = 1.5;
  po.match_radius = kNearLabel;
  po.panel_px = 460;
  return PlotScans(panels, po, path);
}

}  // namespace

Result<ExperimentResult> RunTracking(const EvalContext& ctx) {
  auto opt = ParseTrackingOptions(ctx);
  if (!opt) return std::unexpected(opt.error());
  auto rec = LoadRecording(*opt);
  if (!rec) return std::unexpected(rec.error());
  ExperimentResult res;
  res.json["bag"] = opt->bag;
  res.json["labels_file"] = opt->labels;
  res.json["detector_params"] = opt->detector_params;
  res.json["pipeline"] =
      "server::PeoplePipeline (LegDetector + PeopleTracker, default TrackerOptions): "
      "OnFrontScan(scan, pose), Predict(stamp), Tracks() per scan";
  AuditRecording(*rec, res);
  auto rp = ReplayPipeline(*rec, *opt);
  if (!rp) return std::unexpected(rp.error());
  auto scores = ScoreTracks(*rec, *rp, *opt);
  if (!scores) return std::unexpected(scores.error());
  PerScanOutcome(*scores, *rp, *opt, res);
  TargetJson(*scores, res);
  auto stages = Diagnose(*rec, *scores, *opt);
  if (!stages) return std::unexpected(stages.error());
  auto det = DiagnosticDetector(*opt);
  if (!det) return std::unexpected(det.error());
  res.json["diagnosis"] = StagesJson(*stages, det->model());
  AddChecksAndTable(*scores, std::filesystem::path(opt->bag).stem().string(), res);
  if (auto st = RunVariants(*rec, *rp, *opt, res); !st) return std::unexpected(st.error());
  if (auto st = SimScannerCheck(*rec, *opt, res); !st) return std::unexpected(st.error());

  std::filesystem::create_directories(ctx.out_dir);
  const std::string png = (std::filesystem::path(ctx.out_dir) / "tracking.png").string();
  if (auto st = PlotTimeline(*scores, *stages, *opt, png); !st) return std::unexpected(st.error());
  res.plots.push_back(png);
  const std::string ex = (std::filesystem::path(ctx.out_dir) / "tracking_scans.png").string();
  if (auto st = PlotExamples(*rec, *scores, *opt, ex); !st) return std::unexpected(st.error());
  if (std::filesystem::exists(ex)) res.plots.push_back(ex);
  return res;
}

}  // namespace semnav::eval
