// The semantic-mapping pipeline of the server (paper §3): plane extraction from RGB-D frames, wall
// lines from the front laser, and the Ceres graph SLAM with JCBB association, on a worker thread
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
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "semnav/api/backend.h"
#include "semnav/core/mapping/line_extraction.h"
#include "semnav/core/mapping/plane_extraction.h"
#include "semnav/core/slam/semantic_slam.h"

namespace semnav::server {

struct MappingWorkerOptions {
  mapping::PlaneExtractionOptions planes;
  mapping::LineExtractionOptions lines;
  slam::SlamOptions slam;
  std::size_t max_pending_odometry = 4096;  // odometry samples buffered while a keyframe runs

  Status Validate() const;
};

using api::SemanticMapSnapshot;

class MappingWorker {
 public:
  // Called on the worker thread after each keyframe that changed landmarks.
  using ChangeSink =
      std::function<void(const std::vector<slam::Landmark>& changed, double stamp)>;

  // `restored`: the landmarks stored by a previous run (same map frame), seeded into the SLAM so a
  // restarted server has the same map and keeps refining it.
  static Result<std::unique_ptr<MappingWorker>> Create(
      const MappingWorkerOptions& options, ChangeSink sink,
      const std::vector<slam::Landmark>& restored = {});
  ~MappingWorker();

  void Start();
  void Stop();  // joins; an in-flight keyframe finishes first

  // Robot-loop thread; cheap. Every odometry sample, in order.
  void PushOdometry(const Odometry& odom);
  // Robot-loop thread; cheap. The newest camera frame and front scan; replaces an unprocessed one.
  void OfferFrame(std::shared_ptr<const RgbdFrame> frame, std::shared_ptr<const LaserScan> scan);

  std::shared_ptr<const SemanticMapSnapshot> Snapshot() const { return snapshot_.load(); }

 private:
  MappingWorker(const MappingWorkerOptions& options, slam::SemanticSlam slam, ChangeSink sink);
  void Run();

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

  std::atomic<std::shared_ptr<const SemanticMapSnapshot>> snapshot_;
  std::thread thread_;
  std::uint64_t line_seed_ = 1;
};

}  // namespace semnav::server
