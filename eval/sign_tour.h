// Door-sign experiments (paper §3.2), shared by `semnav-eval train-signs` and `semnav-eval signs`:
// a scripted tour of a world whose camera looks left and right (the mast pans to about +-83 deg
// and dwells there, so the robot sees the walls' signs from the front as it passes), the ground
// truth labels of the signs in each frame (Simulator::SignsInView), and detector scoring.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/signs/sign_detector.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav::eval {

struct SignTourOptions {
  std::uint64_t seed = 1;
  double duration = 60.0;        // s of sim time
  double speed = 0.35;           // m/s, scripted driver cruise speed
  double pan = 1.45;             // rad, the mast looks to +pan and -pan in turn
  double pan_half_period = 2.2;  // s per side (the mast slews 3 rad/s, then dwells)
  int frame_stride = 1;          // every n-th camera frame is handed on
  bool sweep = false;            // true: a sinusoidal sweep (more view angles, for training)
};

// Called on every sim step (odometry, scans) and on every frame_stride-th camera frame.
using StepFn = std::function<Status(const sim::Simulator&)>;
using FrameFn = std::function<Status(const sim::Simulator&, const RgbdFrame&,
                                     const std::optional<LaserScan>& last_front_scan)>;

// Drives `loop` (ScriptedDriver on the true pose) in `world` for options.duration; stops early on
// a callback error. Reports the base's contact count through *contacts (may be null).
Status RunSignTour(const sim::World& world, const std::vector<Eigen::Vector2d>& loop,
                   const SignTourOptions& options, const StepFn& on_step, const FrameFn& on_frame,
                   int* contacts = nullptr);

// Tours: the office corridor (quick: 210, 212, 214, 211) or the whole office incl. the north
// corridor (216); the held-out hall (sim/worlds/signs_hall.json) both ways.
std::vector<Eigen::Vector2d> OfficeSignLoop(bool quick);
std::vector<Eigen::Vector2d> HallSignLoop();
// The slam experiment's office loop through lab 214 around its tables (defined in slam.cpp).
std::vector<Eigen::Vector2d> SlamLoop();
// The simulator-side world files.
Result<sim::World> LoadHallWorld();

// A labelled sign the detector must find: most of the plate visible (>= 90 %), entirely inside the
// image, at most 60 deg off its normal and at least min_height px tall. Others are "don't care".
bool Detectable(const sim::SignInView& s, const CameraIntrinsics& k, double min_height);
signs::PixelBox BoxOf(const sim::SignInView& s);
// "214 Robotics Lab": the text a perfect reading of the sign gives (normalized).
std::string TruthText(const sim::SignInView& s);
std::string TruthText(const sim::DoorSign& s);

// v with `prec` decimals (tables of the sign experiments).
std::string FixedPoint(double v, int prec = 3);

struct DetectionCounts {
  long tp = 0, fp = 0, truth = 0, ignored = 0;
  double precision() const { return tp + fp ? static_cast<double>(tp) / (tp + fp) : 1.0; }
  double recall() const { return truth ? static_cast<double>(tp) / truth : 1.0; }
};
// Greedy one-to-one matching (IoU >= 0.5) of detections to the detectable signs; a detection
// overlapping only a "don't care" sign (IoU >= 0.3 or centre inside it) is ignored. Returns, per
// detection, the index into `signs` it matched (-1 = false positive or ignored).
std::vector<int> ScoreDetections(const std::vector<signs::SignDetection>& detections,
                                 const std::vector<sim::SignInView>& signs,
                                 const CameraIntrinsics& k, double min_height,
                                 DetectionCounts* counts);

}  // namespace semnav::eval
