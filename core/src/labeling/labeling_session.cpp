#include "semnav/core/labeling/labeling_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace semnav::labeling {
namespace {

constexpr std::size_t kMaxCandidatesShown = 5;

Eigen::Isometry3d PlanarPose(const Pose2& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.x, p.y, 0.0);
  t.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

// A ratio in words: two decimals ("0.97"), what a person reads in the app.
std::string Fixed2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

}  // namespace

const char* LabelingStateName(LabelingState s) {
  switch (s) {
    case LabelingState::kWaiting: return "waiting";
    case LabelingState::kLocating:
      return "locating";
    case LabelingState::kCommitting: return "committing";
    case LabelingState::kAmbiguous: return "ambiguous";
    case LabelingState::kLabeled: return "labeled";
    case LabelingState::kNoTarget: return "no_target";
    case LabelingState::kTimedOut: return "timed_out";
    case LabelingState::kCanceled: return "canceled";
    case LabelingState::kFailed: return "failed";
  }
  return "unknown";
}

Status LabelingOptions::Validate() const {
  if (!(gesture_timeout > 0) || !std::isfinite(gesture_timeout) || !(confirmation_timeout > 0) ||
      !std::isfinite(confirmation_timeout))
    return MakeError(ErrorCode::kInvalidArgument, "labeling timeouts must be finite > 0");
  if (history == 0) return MakeError(ErrorCode::kInvalidArgument, "history must be > 0");
  if (auto s = detector.Validate(); !s) return s;
  if (auto s = objects.Validate(); !s) return s;
  return planes.Validate();
}

Result<LabelingManager> LabelingManager::Create(
    std::shared_ptr<const gesture::PointingEstimator> estimator, const LabelingOptions& options) {
  if (!estimator) return MakeError(ErrorCode::kInvalidArgument, "no pointing estimator");
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto detector = gesture::PointingDetector::Create(options.detector);
  if (!detector) return std::unexpected(detector.error());
  return LabelingManager(std::move(estimator), std::move(*detector), options);
}

LabelingManager::LabelingManager(std::shared_ptr<const gesture::PointingEstimator> estimator,
                                 gesture::PointingDetector detector,
                                 const LabelingOptions& options)
    : estimator_(std::move(estimator)), detector_(std::move(detector)), options_(options) {}

LabelingRecord* LabelingManager::Find(std::uint64_t id) {
  for (auto& r : records_)
    if (r.id == id) return &r;
  return nullptr;
}

LabelingRecord* LabelingManager::Active() {
  for (auto& r : records_)
    if (!IsFinal(r.state)) return &r;
  return nullptr;
}

void LabelingManager::SetState(LabelingRecord& r, LabelingState s, const std::string& reason,
                               double stamp) {
  r.state = s;
  r.reason = reason;
  r.updated = stamp;
  events_.push_back({r.id, s, r.label, reason, stamp});
  if (s != LabelingState::kWaiting) detector_.Disarm();
}

Result<LabelingRecord> LabelingManager::Start(const std::string& label, const std::string& kind,
                                              double stamp) {
  if (label.empty()) return MakeError(ErrorCode::kInvalidArgument, "label is empty");
  if (kind != "plane" && kind != "object")
    return MakeError(ErrorCode::kInvalidArgument, "kind must be 'plane' or 'object'");
  if (LabelingRecord* a = Active()) {
    locate_.erase(a->id);
    SetState(*a, LabelingState::kCanceled, "superseded", stamp);
  }
  LabelingRecord r;
  r.id = next_id_++;
  r.label = label;
  r.kind = kind;
  r.created = r.updated = stamp;
  r.deadline = stamp + options_.gesture_timeout;
  r.method = gesture::PointingMethodName(options_.method);
  records_.push_back(r);
  events_.push_back({r.id, r.state, r.label, "", stamp});
  while (records_.size() > options_.history && IsFinal(records_.front().state)) {
    object_models_.erase(records_.front().id);
    records_.erase(records_.begin());
  }
  detector_.Disarm();  // a fresh hold window
  detector_.Arm();
  return r;
}

Result<LabelingRecord> LabelingManager::Confirm(std::uint64_t id, int candidate_id, double stamp) {
  LabelingRecord* r = Find(id);
  if (!r) return MakeError(ErrorCode::kNotFound, "no labeling session " + std::to_string(id));
  if (r->state != LabelingState::kAmbiguous) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     std::string("session is ") + LabelingStateName(r->state) +
                         ", only an ambiguous session takes a confirmation");
  }
  const bool known =
      std::any_of(r->candidates.begin(), r->candidates.end(),
                  [&](const LabelCandidate& c) { return c.candidate_id == candidate_id; });
  if (!known) {
    return MakeError(ErrorCode::kInvalidArgument,
                     (r->kind == "object" ? "candidate " : "landmark ") +
                         std::to_string(candidate_id) + " is not among the candidates");
  }
  if (r->kind == "object") {
    const auto& models = object_models_[r->id];
    auto it = models.find(candidate_id);
    if (it == models.end() || !it->second) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       "candidate " + std::to_string(candidate_id) + " has no object model");
    }
    auto model = std::make_shared<ObjectModel>(*it->second);
    model->label = r->label;
    r->object = std::move(model);
  } else {
    r->landmark_id = candidate_id;
  }
  SetState(*r, LabelingState::kCommitting, "confirmed by the user", stamp);
  return *r;
}

Result<LabelingRecord> LabelingManager::Cancel(std::uint64_t id, double stamp) {
  LabelingRecord* r = Find(id);
  if (!r) return MakeError(ErrorCode::kNotFound, "no labeling session " + std::to_string(id));
  if (IsFinal(r->state)) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     std::string("session has already ended (") + LabelingStateName(r->state) + ")");
  }
  if (r->state == LabelingState::kCommitting)
    return MakeError(ErrorCode::kFailedPrecondition, "the label is being stored");
  locate_.erase(id);
  SetState(*r, LabelingState::kCanceled, "canceled by the user", stamp);
  return *r;
}

void LabelingManager::Decide(LabelingRecord& r, const gesture::PointingGesture& g,
                             const std::vector<slam::Landmark>& landmarks, double stamp) {
  const gesture::PointingRay& ray = g.ray(options_.method);
  r.has_ray = true;
  r.ray_origin = ray.origin;
  auto ranked = RankPlaneTargets(*estimator_, g, options_.method, landmarks, options_.planes);
  // The corrected direction for the viewer: the statistics row of the best candidate (or of
  // where the ray points 2 m out when there is none).
  const Eigen::Vector3d probe =
      ranked && !ranked->ranked.empty() && ranked->ranked.front().hits_plane
          ? ranked->ranked.front().intersection
          : Eigen::Vector3d(ray.origin + 2.0 * ray.direction);
  const auto& category = estimator_->CategoryFor(g.user, probe);
  r.ray_direction = gesture::CorrectedDirection(
      gesture::MakeHandFrame(ray, estimator_->options().hand_frame),
      category.stats[static_cast<int>(options_.method)]);
  if (!ranked) {
    SetState(r, LabelingState::kNoTarget, "cannot score the planes: " + ranked.error().message,
             stamp);
    return;
  }
  r.candidates.clear();
  const double thresh = estimator_->options().d_thresh;
  for (const auto& s : ranked->ranked) {
    if (!std::isfinite(s.d_mah)) continue;
    if (ranked->decision == gesture::PointingDecision::kAmbiguous && s.d_mah > thresh) break;
    if (r.candidates.size() >= kMaxCandidatesShown) break;
    LabelCandidate c;
    c.candidate_id = c.landmark_id = s.landmark_id;
    c.d_mah = s.d_mah;
    c.d_mah_uncorrected = s.d_mah_uncorrected;
    c.inside_hull = s.inside_hull;
    r.candidates.push_back(c);
  }
  switch (ranked->decision) {
    case gesture::PointingDecision::kTarget:
      r.landmark_id = ranked->landmark_id;
      SetState(r, LabelingState::kCommitting, "", stamp);
      break;
    case gesture::PointingDecision::kAmbiguous:
      r.landmark_id = ranked->landmark_id;
      r.deadline = stamp + options_.confirmation_timeout;
      SetState(r, LabelingState::kAmbiguous,
               "the gesture fits several landmarks (D_mah ratio " + Fixed2(ranked->ratio) +
                   "); confirm one",
               stamp);
      break;
    case gesture::PointingDecision::kNone:
      SetState(r, LabelingState::kNoTarget,
               landmarks.empty() ? "no plane landmarks mapped yet"
                                 : "the gesture points at no plane landmark (all D_mah > " +
                                       std::to_string(thresh).substr(0, 4) + ")",
               stamp);
      break;
  }
}

void LabelingManager::Tick(double stamp, const SkeletonFrame* frame, const Pose2& robot,
                           const std::vector<slam::Landmark>& landmarks) {
  LabelingRecord* r = Active();
  if (!r) return;
  if ((r->state == LabelingState::kWaiting || r->state == LabelingState::kAmbiguous) &&
      stamp > r->deadline) {
    SetState(*r, LabelingState::kTimedOut,
             r->state == LabelingState::kWaiting ? "no pointing gesture in time"
                                                 : "no confirmation in time",
             stamp);
    return;
  }
  if (r->state != LabelingState::kWaiting || !frame) return;
  // In the map frame: the hold is tested on the world positions of elbow and hand.
  auto g = detector_.Feed(gesture::InWorldFrame(*frame, PlanarPose(robot)));
  if (!g || !g->has_value()) return;  // a bad frame is skipped like no frame
  const gesture::PointingGesture& gm = **g;
  if (r->kind == "object") {
    const gesture::PointingRay& ray = gm.ray(options_.method);
    r->has_ray = true;
    r->ray_origin = ray.origin;
    // Until the objects are known: the corrected direction with the row of where the raw ray
    // points 1 m out.
    const auto& category = estimator_->CategoryFor(gm.user, ray.origin + ray.direction);
    r->ray_direction =
        gesture::CorrectedDirection(gesture::MakeHandFrame(ray, estimator_->options().hand_frame),
                                    category.stats[static_cast<int>(options_.method)]);
    locate_[r->id] = gm;
    SetState(*r, LabelingState::kLocating, "segmenting the objects in view", stamp);
    return;
  }
  Decide(*r, gm, landmarks, stamp);
}

std::optional<LabelingManager::LocateRequest> LabelingManager::PendingLocate() const {
  for (const auto& r : records_) {
    if (r.state != LabelingState::kLocating) continue;
    if (auto it = locate_.find(r.id); it != locate_.end()) return LocateRequest{r.id, it->second};
  }
  return std::nullopt;
}

Result<ObjectLocateResult> LabelingManager::LocateObjects(
    const gesture::PointingEstimator& estimator, const LabelingOptions& options,
    const gesture::PointingGesture& gesture_map, const RgbdFrame& frame,
    const Eigen::Isometry3d& base_in_map) {
  auto targets = RankObjectTargets(estimator, gesture_map, options.method, frame, base_in_map,
                                   options.objects);
  if (!targets) return std::unexpected(targets.error());
  ObjectLocateResult out;
  out.targets = std::move(*targets);
  const double thresh = estimator.options().d_thresh;
  for (std::size_t i = 0; i < out.targets.ranked.size(); ++i) {
    const auto& s = out.targets.ranked[i];
    const bool wanted = (i == 0 || s.d_mah <= thresh) && i < kMaxCandidatesShown;
    if (!wanted) {
      out.models.push_back(nullptr);
      out.describe_errors.emplace_back();
      continue;
    }
    auto model = DescribeObject(
        frame, out.targets.scene.clusters[static_cast<std::size_t>(s.cluster)], options.objects);
    if (model) {
      out.models.push_back(std::make_shared<const ObjectModel>(std::move(*model)));
      out.describe_errors.emplace_back();
    } else {
      out.models.push_back(nullptr);
      out.describe_errors.push_back(model.error().message);
    }
  }
  return out;
}

void LabelingManager::ObjectsLocated(std::uint64_t id, const Result<ObjectLocateResult>& result,
                                     double stamp) {
  LabelingRecord* r = Find(id);
  std::optional<gesture::PointingGesture> g;
  if (auto it = locate_.find(id); it != locate_.end()) g = it->second, locate_.erase(it);
  if (!r || r->state != LabelingState::kLocating) return;
  if (!result) {
    SetState(*r, LabelingState::kNoTarget, "no object found: " + result.error().message, stamp);
    return;
  }
  const ObjectTargetResult& t = result->targets;
  const double thresh = estimator_->options().d_thresh;
  // The corrected direction with the statistics row of the best cluster.
  if (!t.ranked.empty() && g) {
    const gesture::PointingRay& ray = g->ray(options_.method);
    const auto& best = t.scene.clusters[static_cast<std::size_t>(t.ranked.front().cluster)];
    const auto& category = estimator_->CategoryFor(g->user, best.centroid);
    r->ray_direction =
        gesture::CorrectedDirection(gesture::MakeHandFrame(ray, estimator_->options().hand_frame),
                                    category.stats[static_cast<int>(options_.method)]);
  }
  r->candidates.clear();
  auto& models = object_models_[id];
  models.clear();
  for (std::size_t i = 0; i < t.ranked.size(); ++i) {
    const auto& s = t.ranked[i];
    if (t.decision == gesture::PointingDecision::kAmbiguous && s.d_mah > thresh) break;
    if (r->candidates.size() >= kMaxCandidatesShown) break;
    const ObjectCluster& c = t.scene.clusters[static_cast<std::size_t>(s.cluster)];
    LabelCandidate cand;
    cand.candidate_id = s.cluster;
    cand.d_mah = s.d_mah;
    cand.d_mah_uncorrected = s.d_mah_uncorrected;
    cand.has_box = true;
    cand.position = c.centroid;
    cand.min = c.min;
    cand.max = c.max;
    r->candidates.push_back(cand);
    if (i < result->models.size() && result->models[i]) models[s.cluster] = result->models[i];
  }
  auto describe_error = [&](int cluster) {
    for (std::size_t i = 0; i < t.ranked.size() && i < result->describe_errors.size(); ++i)
      if (t.ranked[i].cluster == cluster) return result->describe_errors[i];
    return std::string("not described");
  };
  switch (t.decision) {
    case gesture::PointingDecision::kTarget: {
      auto it = models.find(t.cluster);
      if (it == models.end()) {
        SetState(*r, LabelingState::kFailed,
                 "cannot model the object: " + describe_error(t.cluster), stamp);
        return;
      }
      auto model = std::make_shared<ObjectModel>(*it->second);
      model->label = r->label;
      r->object = std::move(model);
      SetState(*r, LabelingState::kCommitting, "", stamp);
      break;
    }
    case gesture::PointingDecision::kAmbiguous:
      r->deadline = stamp + options_.confirmation_timeout;
      SetState(
          *r, LabelingState::kAmbiguous,
          "the gesture fits several objects (D_mah ratio " + Fixed2(t.ratio) + "); confirm one",
          stamp);
      break;
    case gesture::PointingDecision::kNone:
      SetState(*r, LabelingState::kNoTarget,
               "the gesture points at none of the " + std::to_string(t.scene.clusters.size()) +
                   " objects on the table (all D_mah > " + std::to_string(thresh).substr(0, 4) +
                   ")",
               stamp);
      break;
  }
}

std::optional<LabelingRecord> LabelingManager::PendingCommit() const {
  for (const auto& r : records_)
    if (r.state == LabelingState::kCommitting) return r;
  return std::nullopt;
}

void LabelingManager::Committed(std::uint64_t id, double stamp, std::optional<int> landmark_id) {
  if (LabelingRecord* r = Find(id); r && r->state == LabelingState::kCommitting) {
    if (landmark_id) r->landmark_id = *landmark_id;
    SetState(*r, LabelingState::kLabeled, "", stamp);
  }
}

void LabelingManager::CommitFailed(std::uint64_t id, const std::string& reason, double stamp) {
  if (LabelingRecord* r = Find(id); r && r->state == LabelingState::kCommitting)
    SetState(*r, LabelingState::kFailed, reason, stamp);
}

std::optional<LabelingRecord> LabelingManager::Get(std::uint64_t id) const {
  for (const auto& r : records_)
    if (r.id == id) return r;
  return std::nullopt;
}

std::vector<LabelingRecord> LabelingManager::List() const {
  return {records_.rbegin(), records_.rend()};
}

std::vector<LabelingEvent> LabelingManager::TakeEvents() {
  std::vector<LabelingEvent> out;
  out.swap(events_);
  return out;
}

}  // namespace semnav::labeling
