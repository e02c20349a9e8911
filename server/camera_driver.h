// The simulated RGB-D camera's driver: renders the simulator's camera exposures
// (sim::RgbdExposure, captured by Simulator::Step at the frame's stamp) on a thread of its own,
// "semnav-camera", and hands the finished frames to the robot loop, so the loop never waits for a
// render -- a real camera driver delivers frames asynchronously too. A frame keeps the sim stamp
// it was exposed at. At most one exposure waits for the renderer: a newer one replaces it and the
// older counts as dropped, as a camera whose driver cannot keep up drops frames (no queue grows).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "loop_stats.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"
#include "semnav/sim/simulator.h"

namespace semnav::server {

struct CameraDriverOptions {
  std::size_t max_ready = 4;  // finished frames kept until the loop takes them; oldest dropped
  // The render thread runs at the process's priority. Measured (60 s semnav_load, load average
  // 5-8): niceness +5 for it and the mapper cut the camera to 1.5 frames/s (render p50 625 ms)
  // and gave the loop nothing (the API's io threads took the CPU); the loop's cure is its own
  // real-time priority (RobotLoopOptions::realtime_priority).
  LoopStatsOptions render_stats;  // window of the render-time statistics (health)

  Status Validate() const;
};

struct CameraDriverStats {
  std::uint64_t exposed = 0;   // exposures handed to the driver
  std::uint64_t rendered = 0;  // frames rendered
  std::uint64_t dropped = 0;   // exposures replaced before rendering + frames never taken
  // Wall time of one render, s, over the statistics window.
  double render_p50 = 0.0, render_p99 = 0.0, render_max = 0.0;
};

class CameraDriver {
 public:
  static Result<std::unique_ptr<CameraDriver>> Create(const CameraDriverOptions& options);
  ~CameraDriver();
  CameraDriver(const CameraDriver&) = delete;
  CameraDriver& operator=(const CameraDriver&) = delete;

  void Start();  // spawns the render thread
  void Stop();   // joins it (a render in progress finishes); waiters get nullptr

  // Any thread; cheap (a move). Queues an exposure for rendering, replacing one still waiting.
  void Expose(sim::RgbdExposure exposure);
  // Any thread; never blocks on a render. The finished frames, oldest first.
  std::vector<std::shared_ptr<const RgbdFrame>> TakeReady();
  // Blocks until the frame exposed at `stamp` (s, sim time) is rendered and returns it with the
  // older finished frames dropped; nullptr when that exposure was replaced or the driver stopped.
  // For lockstep delivery (deterministic runs): the frame reaches the loop at the tick it would
  // have with inline rendering, while the render still overlaps the rest of the loop's tick.
  std::shared_ptr<const RgbdFrame> WaitFor(double stamp);

  CameraDriverStats Stats() const;

 private:
  explicit CameraDriver(const CameraDriverOptions& options);
  void Run();

  CameraDriverOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;  // the render thread: an exposure or stop
  std::condition_variable done_;  // waiters: a frame finished or stop
  std::optional<sim::RgbdExposure> pending_;
  std::optional<double> rendering_;  // stamp of the exposure being rendered
  std::deque<std::shared_ptr<const RgbdFrame>> ready_;
  bool stop_ = false;
  std::uint64_t exposed_ = 0, rendered_ = 0, dropped_ = 0;
  LoopStats render_stats_;
  std::thread thread_;
};

}  // namespace semnav::server
