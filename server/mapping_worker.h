// The semantic-mapping pipeline of the server (paper §3): plane extraction from RGB-D frames, wall
// lines from the front laser, door signs (§3.2: HOG + SVM detection, Tesseract reading and the
// sign's depth in every frame the worker takes, attached to the latest keyframe), and the Ceres
// graph SLAM with JCBB association, on a worker thread
// of its own so the robot loop keeps its rate (a keyframe costs far more than a control period).
// The robot loop offers every camera frame; the worker takes the newest one when it is free and
// turns it into a keyframe when the robot has moved enough. Landmark changes are persisted by a
// callback on the worker thread (off the control path).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "semnav/api/backend.h"
#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/signs/sign_observer.h"
#include "semnav/core/slam/semantic_slam.h"

// The shipped door-sign detector model (semnav-eval train-signs --out config).
#ifdef SEMNAV_CONFIG_DIR
#define SEMNAV_SIGN_MODEL_DEFAULT SEMNAV_CONFIG_DIR "/sign_detector.yml"
#else
#define SEMNAV_SIGN_MODEL_DEFAULT "config/sign_detector.yml"
#endif

namespace semnav::server {

struct MappingWorkerOptions {
  mapping::PlaneExtractionOptions planes;
  mapping::LineExtractionOptions lines;
  slam::SlamOptions slam;
  std::size_t max_pending_odometry = 4096;  // odometry samples buffered while a keyframe runs
  // Door signs (paper 3.2): detected, read and measured in every frame the worker takes (with a
  // gray image), added to the SLAM as door_sign landmarks. Empty model path: no door signs.
  std::string sign_model = SEMNAV_SIGN_MODEL_DEFAULT;
  signs::SignObserverOptions signs;

  Status Validate() const;
};

using api::SemanticMapSnapshot;

class MappingWorker {
 public:
  // Called on the worker thread after each keyframe that changed landmarks.
  using ChangeSink =
      std::function<void(const std::vector<slam::Landmark>& changed, double stamp)>;
  // Persists a label change (nullopt = remove the label) before it becomes visible; a failure
  // leaves the map unchanged. Called on the caller's thread of SetLabel.
  using LabelSink = std::function<Status(int id, const std::optional<std::string>& label)>;
  // Persists a new object landmark (with its model) before it becomes visible; a failure leaves
  // the map unchanged. Called on the caller's thread of AddObject.
  using ObjectSink = std::function<Status(const slam::Landmark& object)>;

  // Object landmarks (paper 4.3) are not SLAM landmarks: the worker keeps them beside the graph
  // (the paper assumes objects unique and static) and publishes them in every snapshot. Their
  // ids start at kFirstObjectId, far above the SLAM's (which count up from 0 by one per new
  // plane / line / sign), so the two never collide.
  static constexpr int kFirstObjectId = 1000000;

  // `restored`: the landmarks stored by a previous run (same map frame), seeded into the SLAM so a
  // restarted server has the same map and keeps refining it.
  static Result<std::unique_ptr<MappingWorker>> Create(
      const MappingWorkerOptions& options, ChangeSink sink,
      const std::vector<slam::Landmark>& restored = {}, LabelSink label_sink = {},
      ObjectSink object_sink = {});
  ~MappingWorker();

  void Start();
  void Stop();  // joins; an in-flight keyframe finishes first

  // Robot-loop thread; cheap. Every odometry sample, in order.
  void PushOdometry(const Odometry& odom);
  // Robot-loop thread; cheap. The newest camera frame and front scan; replaces an unprocessed one.
  void OfferFrame(std::shared_ptr<const RgbdFrame> frame, std::shared_ptr<const LaserScan> scan);

  std::shared_ptr<const SemanticMapSnapshot> Snapshot() const { return snapshot_.load(); }

  // Any thread. The stamp (s, sim time) of the frame the worker is processing now, or +infinity
  // while it waits for one. The simulation's mapping lockstep (RobotLoopOptions::
  // sim_mapping_max_lag) holds the sim clock while this is too old.
  double BusyFrameStamp() const { return busy_stamp_.load(); }

  // Any thread. Frames the worker skipped because a stage threw (e.g. std::bad_alloc): the
  // robot keeps running on the last published map; each one is reported on stderr with its
  // stage ("semnav-mapper: <stage> failed on the frame at <t> s (skipped): <what>").
  std::size_t FailedFrames() const { return failed_frames_.load(); }

  // Any thread. Sets (or, with nullopt, removes) the label of landmark `id` (paper §4.3): the
  // label is normalized, persisted through the LabelSink, then published in a new snapshot
  // (version + 1) before this returns. The SLAM keeps refining the geometry; labels live in an
  // overlay applied to every snapshot. kNotFound for an unknown id, kInvalidArgument for a bad
  // label, the sink's error if storing fails (nothing changes then).
  Result<slam::Landmark> SetLabel(int id, const std::optional<std::string>& label);
  // Any thread. The same for a label already stored by someone else (another robot on a shared
  // database): published without going through the LabelSink.
  Result<slam::Landmark> ApplyStoredLabel(int id, const std::optional<std::string>& label);

  // Any thread. Adds an object landmark (kind kObject) for `model` (map frame; its label, which
  // must be valid, becomes the landmark's label): a new id, point = the model's centroid,
  // persisted through the ObjectSink, then published (version + 1) before this returns.
  // kInvalidArgument for an invalid model or label, the sink's error if storing fails.
  Result<slam::Landmark> AddObject(const semantic_map::ObjectModel& model, double stamp);

 private:
  MappingWorker(const MappingWorkerOptions& options, slam::SemanticSlam slam, ChangeSink sink,
                LabelSink label_sink, ObjectSink object_sink);
  // The published landmarks: the SLAM's, then the objects, with the label overlay applied.
  void ComposeLandmarks(std::vector<slam::Landmark>& landmarks) const;  // publish_mutex_ held
  void Run();
  void ApplyLabels(std::vector<slam::Landmark>& landmarks) const;  // publish_mutex_ held
  // SetLabel / ApplyStoredLabel: through the LabelSink first when `persist`.
  Result<slam::Landmark> PublishLabel(int id, const std::optional<std::string>& label,
                                      bool persist);
  void ObserveSigns(const RgbdFrame& frame, const LaserScan* scan);  // worker thread
  // One frame: odometry, signs, then (on a keyframe) planes, lines, SLAM and the publication.
  // `stage` names the step running, for the report when one throws.
  void ProcessFrame(const std::deque<Odometry>& odometry, const RgbdFrame& frame,
                    const LaserScan* scan, std::size_t dropped, const char** stage);
  std::atomic<std::size_t> failed_frames_{0};

  MappingWorkerOptions options_;
  slam::SemanticSlam slam_;
  ChangeSink sink_;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Odometry> odometry_;
  std::shared_ptr<const RgbdFrame> frame_;
  std::shared_ptr<const LaserScan> scan_;
  bool stop_ = false;
  std::size_t dropped_ = 0;
  std::atomic<double> busy_stamp_{std::numeric_limits<double>::infinity()};

  LabelSink label_sink_;
  // Serializes snapshot publication (worker keyframes vs. label changes) and guards labels_.
  mutable std::mutex publish_mutex_;
  std::map<int, std::string> labels_;  // id -> label ("" = removed); authoritative over SLAM's
  ObjectSink object_sink_;
  std::vector<slam::Landmark> objects_;  // kObject landmarks, by id
  int next_object_id_ = kFirstObjectId;
  std::atomic<std::shared_ptr<const SemanticMapSnapshot>> snapshot_;
  std::thread thread_;
  std::uint64_t line_seed_ = 1;
  std::optional<signs::SignObserver> signs_;  // worker thread only (Tesseract is not shared)
};

}  // namespace semnav::server
