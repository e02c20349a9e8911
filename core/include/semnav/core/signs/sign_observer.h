// Door-sign measurements from camera frames (Cosgun & Christensen 2018, §3.2): "The measurements
// consist of the pixel location in the image of the detected region's centroid, the image patch
// corresponding to the detected region, and the text string". The range comes from the RGB-D
// depth at the sign (the median depth of the box's central part); without depth there, from the
// laser beam whose bearing is closest to the centroid's ray, as the paper did ("the laser beam
// from the head laser which projects most closely to the image coordinates of the sign").
//
// SignObserver runs the chain on a frame: SignDetector -> SignReader (kept only with text) ->
// MeasureSign, and turns the result into slam::DoorSignObservation for the SLAM graph.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "semnav/core/signs/gray_image.h"
#include "semnav/core/signs/sign_detector.h"
#include "semnav/core/signs/sign_reader.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::signs {

struct SignMeasurementOptions {
  double inner_fraction = 0.6;  // central part of the box (per axis) whose depths are used
  int min_depth_pixels = 8;     // fewer finite depths there: use the laser
  // Depth noise model of the RGB-D camera (Kinect-like, as the simulator's):
  // sigma_z = depth_sigma0 + depth_sigma2 * (z - 0.4)^2, floored at depth_sigma_floor.
  double depth_sigma0 = 0.0012;           // m
  double depth_sigma2 = 0.0019;           // 1/m
  double depth_sigma_floor = 0.01;        // m (the median over a box, plate-thickness effects)
  double pixel_sigma = 3.0;               // px, centroid uncertainty across the ray (box jitter)
  double laser_range_sigma = 0.15;        // m along the ray: the laser hits the wall below the sign
  double max_laser_bearing_error = 0.03;  // rad between the centroid ray and the nearest beam

  Status Validate() const;
};

struct SignMeasurement {
  double stamp = 0.0;                     // s, the frame's stamp
  PixelBox box;                           // px, the detection
  Eigen::Vector2d centroid{0, 0};         // px (u, v) of the detected region's centre
  GrayImage patch;                        // the detected region
  std::string text;                       // normalized ("214 Robotics Lab")
  double text_confidence = 0.0;           // 0..1
  double detection_score = 0.0;           // SVM decision value
  Eigen::Vector3d point_camera{0, 0, 0};  // m, optical frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // m^2, optical frame
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();
  bool range_from_laser = false;

  slam::DoorSignObservation ToObservation() const;
};

// The 3-D measurement of a detected (and read) sign. kNotFound when neither depth nor a laser
// beam gives a range; kInvalidArgument for a frame without intrinsics or an empty box.
// `scan` (optional) is a planar scan taken at about the frame's time (its mount in the base).
Result<SignMeasurement> MeasureSign(const RgbdFrame& frame, const SignDetection& detection,
                                    const LaserScan* scan, const SignMeasurementOptions& options);

// Where a door sign can be seen: a plate of a door sign's size, mounted at door-sign height.
// The detector's windows whose sign box the frame's depth contradicts are not scored: a box h px
// tall at optical depth z is a plate h z / fy m tall, centred at the height above the floor (the
// base frame's z = 0) of the cloud point there. The depth is read at five points of the box (its
// centre and the centres of its quarters); the box is searched when one of them passes both
// tests, or when none has a depth (glass, a black plate, out of range: no depth, no gate).
struct SignSearchGateOptions {
  bool enabled = true;
  double min_plate_height = 0.10;  // m, plate heights searched (the simulator's plates: 0.15 m)
  double max_plate_height = 0.25;  // m
  double min_mount_height = 1.0;   // m, plate centre above the floor (the simulator's: 1.5 m)
  double max_mount_height = 2.1;   // m

  Status Validate() const;
};

// The gate of `options` over `frame` as a detector filter (SignDetector::Detect); null (search
// everything) when the gate is off or the frame has no organized cloud matching its image.
SignDetector::SignBoxFilter MakeSignSearchGate(const RgbdFrame& frame,
                                               const SignSearchGateOptions& options);

struct SignObserverOptions {
  SignDetectorOptions detector;
  SignSearchGateOptions gate;
  SignReaderOptions reader;
  SignMeasurementOptions measurement;
  // Fraction of the box added on each side of the patch read: the detector's box is off by up
  // to ~10 % of the plate (window stride), and text cut at the edge is lost.
  double patch_margin = 0.15;

  Status Validate() const;
};

// What one frame gave (for evaluation and logging).
struct SignFrameReport {
  std::vector<SignDetection> detections;
  std::vector<std::optional<SignReading>> readings;  // per detection, nullopt: not legible
  std::vector<SignMeasurement> measurements;         // the read and ranged ones
};

class SignObserver {
 public:
  // Loads the detector model (SignDetector::Load) and starts the reader (Tesseract).
  static Result<SignObserver> Create(const std::string& detector_model,
                                     const SignObserverOptions& options = {});
  SignObserver(SignDetector detector, SignReader reader, const SignObserverOptions& options);

  // Detect, read, measure. kInvalidArgument for a frame without a gray image.
  Result<SignFrameReport> Observe(const RgbdFrame& frame, const LaserScan* scan = nullptr);
  const SignDetector& detector() const { return detector_; }
  const SignObserverOptions& options() const { return options_; }

 private:
  SignDetector detector_;
  SignReader reader_;
  SignObserverOptions options_;
};

}  // namespace semnav::signs
