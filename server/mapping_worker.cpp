#include "mapping_worker.h"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <unordered_set>

#include "semnav/core/semantic_map/label.h"

namespace semnav::server {

Status MappingWorkerOptions::Validate() const {
  if (auto s = planes.Validate(); !s) return s;
  if (auto s = lines.Validate(); !s) return s;
  if (auto s = slam.Validate(); !s) return s;
  if (auto s = signs.Validate(); !s) return s;
  if (max_pending_odometry == 0)
    return MakeError(ErrorCode::kInvalidArgument, "max_pending_odometry must be > 0");
  return OkStatus();
}

Result<std::unique_ptr<MappingWorker>> MappingWorker::Create(
    const MappingWorkerOptions& options, ChangeSink sink,
    const std::vector<slam::Landmark>& restored, LabelSink label_sink, ObjectSink object_sink) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto slam = slam::SemanticSlam::Create(options.slam);
  if (!slam) return std::unexpected(slam.error());
  std::vector<slam::Landmark> graph, objects;
  for (const auto& l : restored)
    (l.kind == slam::LandmarkKind::kObject ? objects : graph).push_back(l);
  if (!graph.empty()) {
    if (auto s = slam->RestoreLandmarks(graph); !s) return std::unexpected(s.error());
  }
  for (const auto& o : objects) {
    if (!o.object)
      return MakeError(ErrorCode::kInvalidArgument,
                       "restored object landmark " + std::to_string(o.id) + " has no model");
  }
  auto worker = std::unique_ptr<MappingWorker>(new MappingWorker(
      options, std::move(*slam), std::move(sink), std::move(label_sink), std::move(object_sink)));
  worker->objects_ = std::move(objects);
  for (const auto& o : worker->objects_)
    worker->next_object_id_ = std::max(worker->next_object_id_, o.id + 1);
  if (!options.sign_model.empty()) {
    auto observer = signs::SignObserver::Create(options.sign_model, options.signs);
    if (!observer) return std::unexpected(observer.error());
    worker->signs_.emplace(std::move(*observer));
  }
  for (const auto& l : restored)
    if (!l.label.empty()) worker->labels_[l.id] = l.label;
  if (!restored.empty()) {
    auto snap = std::make_shared<SemanticMapSnapshot>();
    snap->version = 1;
    snap->landmarks = worker->slam_.Landmarks();
    worker->ComposeLandmarks(snap->landmarks);
    worker->snapshot_.store(std::move(snap));
  }
  return worker;
}

MappingWorker::MappingWorker(const MappingWorkerOptions& options, slam::SemanticSlam slam,
                             ChangeSink sink, LabelSink label_sink, ObjectSink object_sink)
    : options_(options),
      slam_(std::move(slam)),
      sink_(std::move(sink)),
      label_sink_(std::move(label_sink)),
      object_sink_(std::move(object_sink)) {
  snapshot_.store(std::make_shared<const SemanticMapSnapshot>());
}

MappingWorker::~MappingWorker() { Stop(); }

void MappingWorker::Start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "semnav-mapper");  // for top -H and the load test
    Run();
  });
}

void MappingWorker::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MappingWorker::PushOdometry(const Odometry& odom) {
  std::lock_guard lock(mutex_);
  odometry_.push_back(odom);
  // Odometry poses are cumulative, so dropping the oldest samples only coarsens the travelled
  // distance the keyframe test sees; it never loses motion.
  while (odometry_.size() > options_.max_pending_odometry) odometry_.pop_front();
}

void MappingWorker::OfferFrame(std::shared_ptr<const RgbdFrame> frame,
                               std::shared_ptr<const LaserScan> scan) {
  {
    std::lock_guard lock(mutex_);
    if (frame_) ++dropped_;
    frame_ = std::move(frame);
    scan_ = std::move(scan);
  }
  wake_.notify_one();
}

void MappingWorker::Run() {
  for (;;) {
    std::deque<Odometry> odometry;
    std::shared_ptr<const RgbdFrame> frame;
    std::shared_ptr<const LaserScan> scan;
    std::size_t dropped = 0;
    busy_stamp_.store(std::numeric_limits<double>::infinity());  // idle until the next frame
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || frame_ != nullptr; });
      if (stop_) return;
      busy_stamp_.store(frame_->stamp);
      frame = std::move(frame_);
      scan = std::move(scan_);
      frame_.reset();
      scan_.reset();
      // Odometry up to the frame's stamp; later samples wait for the next frame.
      while (!odometry_.empty() && odometry_.front().stamp <= frame->stamp + 1e-9) {
        odometry.push_back(odometry_.front());
        odometry_.pop_front();
      }
      dropped = dropped_;
    }
    const char* stage = "odometry";
    try {
      ProcessFrame(odometry, *frame, scan.get(), dropped, &stage);
    } catch (const std::exception& e) {
      // A robot must not lose its server to one bad frame (measured: a browser scenario run
      // ended with the server gone after the mapper asked for 32 GiB); the map stays as last
      // published and the next frame is processed afresh.
      failed_frames_.fetch_add(1);
      std::fprintf(stderr, "semnav-mapper: %s failed on the frame at %.3f s (skipped): %s\n", stage,
                   frame->stamp, e.what());
    }
  }
}

void MappingWorker::ProcessFrame(const std::deque<Odometry>& odometry, const RgbdFrame& frame,
                                 const LaserScan* scan, std::size_t dropped, const char** stage) {
  for (const auto& o : odometry) slam_.AddOdometry(o);
  *stage = "door signs";
  if (!odometry.empty()) ObserveSigns(frame, scan);
  if (odometry.empty() || !slam_.KeyframeDue()) return;

  const auto t0 = std::chrono::steady_clock::now();
  *stage = "plane extraction";
  auto planes = mapping::ExtractPlanes(frame, options_.planes);
  std::vector<mapping::LineMeasurement> lines;
  *stage = "line extraction";
  if (scan) lines = mapping::ExtractLines(*scan, options_.lines, line_seed_++);
  if (!planes) return;  // a bad frame: skip the keyframe, keep mapping
  *stage = "SLAM";
  if (!slam_.AddKeyframeMeasurements(frame.stamp, *planes, lines)) return;
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  *stage = "publishing";
  auto changes = slam_.TakeChanges();
  std::lock_guard publish(publish_mutex_);
  const auto previous = snapshot_.load();
  auto s = std::make_shared<SemanticMapSnapshot>();
  s->version = previous->version + (changes.empty() ? 0 : 1);
  s->landmarks = slam_.Landmarks();
  ComposeLandmarks(s->landmarks);
  s->trajectory = slam_.Trajectory();
  s->map_from_odom = Compose(slam_.CurrentPose(), Inverse(odometry.back().pose));
  s->last_update_ms = ms;
  s->keyframes = previous->keyframes + 1;
  s->dropped_frames = dropped;

  // Stored before it is visible, so a label request for a landmark the API shows finds it in
  // the database. The SLAM's landmarks carry no user labels: storage keeps the stored ones.
  if (!changes.empty() && sink_) {
    std::unordered_set<int> ids;
    for (const auto& c : changes) ids.insert(c.landmark_id);
    std::vector<slam::Landmark> changed;
    for (const auto& l : s->landmarks)
      if (ids.count(l.id)) changed.push_back(l);
    sink_(changed, frame.stamp);
  }
  snapshot_.store(std::move(s));
}

void MappingWorker::ObserveSigns(const RgbdFrame& frame, const LaserScan* scan) {
  if (!signs_ || frame.gray.empty() || slam_.KeyframeStamps().empty()) return;
  auto report = signs_->Observe(frame, scan);
  if (!report || report->measurements.empty()) return;  // a bad frame: keep mapping
  std::vector<slam::DoorSignObservation> obs;
  for (const auto& m : report->measurements) obs.push_back(m.ToObservation());
  (void)slam_.AddDoorSigns(obs);  // published with the next keyframe
}

void MappingWorker::ComposeLandmarks(std::vector<slam::Landmark>& landmarks) const {
  landmarks.insert(landmarks.end(), objects_.begin(), objects_.end());
  ApplyLabels(landmarks);
}

Result<slam::Landmark> MappingWorker::AddObject(const semantic_map::ObjectModel& model,
                                                double stamp) {
  if (auto s = model.Validate(); !s) return std::unexpected(s.error());
  auto label = semantic_map::NormalizeLabel(model.label);
  if (!label) return std::unexpected(label.error());
  std::lock_guard publish(publish_mutex_);
  slam::Landmark l;
  l.id = next_object_id_;
  l.kind = slam::LandmarkKind::kObject;
  l.point = model.centroid;
  l.label = *label;
  l.first_seen = l.last_seen = stamp;
  l.observations = 1;
  auto m = std::make_shared<semantic_map::ObjectModel>(model);
  m->label = *label;
  l.object = std::move(m);
  if (object_sink_) {
    if (auto st = object_sink_(l); !st) return std::unexpected(st.error());
  }
  ++next_object_id_;
  objects_.push_back(l);
  labels_[l.id] = l.label;
  const auto previous = snapshot_.load();
  auto s = std::make_shared<SemanticMapSnapshot>(*previous);
  s->landmarks.push_back(l);
  ++s->version;
  snapshot_.store(std::move(s));
  return l;
}

void MappingWorker::ApplyLabels(std::vector<slam::Landmark>& landmarks) const {
  for (auto& l : landmarks) {
    if (auto it = labels_.find(l.id); it != labels_.end()) l.label = it->second;
  }
}

Result<slam::Landmark> MappingWorker::SetLabel(int id, const std::optional<std::string>& label) {
  return PublishLabel(id, label, /*persist=*/true);
}

Result<slam::Landmark> MappingWorker::ApplyStoredLabel(int id,
                                                       const std::optional<std::string>& label) {
  return PublishLabel(id, label, /*persist=*/false);
}

Result<slam::Landmark> MappingWorker::PublishLabel(int id, const std::optional<std::string>& label,
                                                   bool persist) {
  std::optional<std::string> normalized;
  if (label) {
    auto n = semantic_map::NormalizeLabel(*label);
    if (!n) return std::unexpected(n.error());
    normalized = std::move(*n);
  }
  std::lock_guard publish(publish_mutex_);
  const auto previous = snapshot_.load();
  auto s = std::make_shared<SemanticMapSnapshot>(*previous);
  auto it = std::find_if(s->landmarks.begin(), s->landmarks.end(),
                         [&](const slam::Landmark& l) { return l.id == id; });
  if (it == s->landmarks.end())
    return MakeError(ErrorCode::kNotFound, "no landmark with id " + std::to_string(id));
  if (persist && label_sink_) {
    if (auto st = label_sink_(id, normalized); !st) return std::unexpected(st.error());
  }
  labels_[id] = normalized.value_or("");
  it->label = labels_[id];
  ++s->version;
  slam::Landmark out = *it;
  snapshot_.store(std::move(s));
  return out;
}

}  // namespace semnav::server
