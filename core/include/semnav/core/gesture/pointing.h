// Pointing gestures and their targets (Cosgun & Christensen, §4.2 "Pointing gestures"; the error
// statistics are Table 2 of §5.2, read from config/pointing_stats.txt).
//
// Detection (§4.2): a pointing gesture is recognized while a labeling request waits (the detector
// is armed), when a forearm makes more than a fixed angle with the vertical axis and the elbow
// and hand stay almost stationary for a fixed duration. The gesture carries both rays the paper
// evaluates, elbow->hand and head->hand, with the origin at the hand, from joints averaged over
// the hold window.
//
// Target estimation (§4.2), the paper's construction with ONE documented deviation (the hand
// frame's roll about the ray, below):
//  - hand frame: origin at the hand, z along the ray;
//  - a candidate point p in that frame, (x, y, z): theta = atan2(x, z) ("horizontal"),
//    psi = atan2(y, z) ("vertical");
//  - correction: [theta - mu_theta, psi - mu_psi] with the statistics of the method and the
//    target category closest to the candidate;
//  - D_mah = sqrt(c^T S^-1 c).
// Hand frame roll (DEVIATION, measured; PointingEstimatorOptions::hand_frame): the paper builds
// ^{sensor}T_{hand} by the angle-axis (minimal) rotation taking the sensor's z onto the ray
// (kSensorZ, kept available). For rays pointing back toward the sensor that rotation is ~140 deg
// and twists the frame about the ray as the ray leaves the sensor's vertical plane (a ray 15 deg
// sideways: 30-50 deg), so "horizontal" and "vertical" mix, depending on the target and on where
// the camera stands -- which the user cannot know. Default kGravity: x horizontal, to the right of
// the ray (normalize(d x up)), y = z x x (about down), the paper's frame exactly when the ray lies
// in the sensor's vertical plane. Measured on simulated users whose aim error is defined in the
// body/gravity frame: the angles the paper frame measures differ from the user's own aim error by
// about 5-6 deg (sigma), the gravity frame's by the skeleton noise only (about 2 deg), and far
// fewer users keep the intended target within D_mah < 2 in the paper frame. Statistics trained in
// the paper frame absorb its twist only partly, into about twice as wide sigmas.
// The statistics must be measured in the frame the estimator uses: a table may declare its
// frame (`hand_frame` record) and PointingEstimator::Create refuses a mismatch.
// Covariance convention (DECIDED): the paper writes S = diag(sigma_theta, sigma_psi); with
// Table 2 giving standard deviations, the statistically correct covariance is
// S = diag(sigma_theta^2, sigma_psi^2), which is what we use: a candidate exactly one sigma off
// in theta (and at mu in psi) has D_mah = 1 (pinned by pointing_test.cpp).
// Sensor frame (DECIDED): the paper's skeletons come from OpenNI NITE, whose (default, mirrored)
// real-world frame has x to the sensor's left, y up, z away from the sensor, i.e. our camera
// optical frame (x right, y down) turned by pi about its z axis (NiteAxes). The hand frame is
// rotated from that frame. For a ray pointing back toward the sensor this gives hand x ~ the
// user's right and hand y ~ down, so theta > 0: the candidate lies to the user's right of the
// ray; psi > 0: below it. This is the only reading in which Table 2 agrees with the paper's prose
// (elbow-hand psi = +9.6: the ray points ~9 deg above the target; head-hand psi = -5.3: below).
// Rotating from the optical frame instead turns the hand frame by pi about the ray and flips
// both angles, so the table's means would be subtracted with the wrong sign.
// D_thresh = 2 (the paper's choice from Fig. 10). Decision: candidates with D_mah > D_thresh are
// dropped; none left -> kNone; one -> kTarget; several -> ratio test best / second best D_mah:
// above ambiguity_ratio -> kAmbiguous, else kTarget.
//
// Frames: a "working frame" W with z up and the floor at z = 0 (the robot base frame, in which
// the detector reports gestures, or the map frame after PointingGesture::Transformed).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::gesture {

enum class PointingMethod : int { kElbowHand = 0, kHeadHand = 1 };
constexpr int kPointingMethodCount = 2;
constexpr std::array<PointingMethod, kPointingMethodCount> kPointingMethods = {
    PointingMethod::kElbowHand, PointingMethod::kHeadHand};
// "elbow_hand" / "head_hand" (the names used in config/pointing_stats.txt).
const char* PointingMethodName(PointingMethod m);

// A pointing ray in the working frame: origin at the hand, unit direction, and the sensor
// orientation the hand frame is rotated from (columns: the sensor's x, y, z axes in W).
struct PointingRay {
  Eigen::Vector3d origin{0, 0, 0};     // m
  Eigen::Vector3d direction{0, 0, 1};  // unit
  Eigen::Matrix3d sensor_axes = Eigen::Matrix3d::Identity();
};

// The paper's hand frame (^{sensor}T_{hand}): columns of `axes` are the hand x, y, z axes in W.
struct HandFrame {
  Eigen::Vector3d origin{0, 0, 0};
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d ToHand(const Eigen::Vector3d& p_w) const {
    return axes.transpose() * (p_w - origin);
  }
};

// Axes (columns, in W) of the NITE skeleton frame given those of the camera optical frame:
// x_nite = -x_optical, y_nite = -y_optical, z_nite = z_optical.
Eigen::Matrix3d NiteAxes(const Eigen::Matrix3d& optical_axes);

// Hand frame of a ray: axes = R * sensor_axes where R is the angle-axis rotation by
// acos(z_s . d) about z_s x d (z_s = sensor z in W). When the ray is exactly anti-parallel to
// z_s the axis is undefined; we then rotate by pi about the sensor's x axis. Asserts a unit
// direction.
// kGravity (the estimator's default, a documented deviation, see the top of this file):
// x = normalize(d x up_W), y = d x x, i.e. x horizontal to the right of the ray and y about down.
// It equals the paper's frame when the ray lies in the sensor's vertical plane; the paper's frame
// twists about the ray as the ray leaves that plane, strongly so for rays pointing back toward the
// sensor (the minimal rotation is then ~140 deg: a 15 deg sideways ray twists it by ~30-50 deg),
// mixing theta and psi. Falls back to kSensorZ for a vertical ray.
enum class HandFrameReference { kSensorZ, kGravity };
// "sensor_z" / "gravity" (the names of the stats file's `hand_frame` record).
const char* HandFrameReferenceName(HandFrameReference r);
// No default: the estimator's frame is PointingEstimatorOptions::hand_frame.
HandFrame MakeHandFrame(const PointingRay& ray, HandFrameReference reference);

struct PointingAngles {
  double theta = 0.0;  // rad, atan2(x, z) in the hand frame
  double psi = 0.0;    // rad, atan2(y, z)
};
PointingAngles TargetAngles(const HandFrame& frame, const Eigen::Vector3d& p_w);

// Mean and standard deviation of the angle errors of one method at one target category (rad).
struct AngleErrorStats {
  double mu_theta = 0.0, sigma_theta = 0.0;  // rad
  double mu_psi = 0.0, sigma_psi = 0.0;      // rad
  Status Validate() const;                   // finite, sigmas > 0, |mu| < pi/2
};

// Mahalanobis distance of a candidate's angles: corrected subtracts the means first; the
// uncorrected distance uses mu = 0 with the same sigmas (the dashed curves of Fig. 10).
// S = diag(sigma_theta^2, sigma_psi^2). Angle differences are wrapped to (-pi, pi].
double MahalanobisDistance(const PointingAngles& a, const AngleErrorStats& s, bool corrected);

// The corrected pointing direction: the ray along which a point has angles (mu_theta, mu_psi),
// i.e. corrected angles (0, 0) (§4.3 intersects it with planes). Unit, in W.
Eigen::Vector3d CorrectedDirection(const HandFrame& frame, const AngleErrorStats& s);

// A target category of the statistics table: a location in the user frame (below) with the
// statistics of both methods, or no location (the pooled "All Targets" row, the fallback).
struct TargetCategory {
  std::string name;
  std::optional<Eigen::Vector3d> location;  // m, user frame; nullopt: the fallback row
  std::array<AngleErrorStats, kPointingMethodCount> stats;
};

// User frame (category locations): origin on the floor below the user's torso, x the user's
// horizontal facing, y to the user's left, z up (m).
struct UserFrame {
  Eigen::Vector3d origin{0, 0, 0};   // W, z = floor
  Eigen::Vector3d forward{1, 0, 0};  // W, horizontal unit
  Eigen::Vector3d ToUser(const Eigen::Vector3d& p_w) const;
};

struct PointingStatsTable {
  std::vector<TargetCategory> categories;  // file order; at most one without a location
  // The hand frame the statistics were measured in; nullopt: not declared (accepted with any).
  std::optional<HandFrameReference> hand_frame;
};

// config/pointing_stats.txt format (one record a line, '#' starts a comment, tokens separated by
// blanks; angles in DEGREES, positions in metres):
//   category NAME X Y Z      a located category, user frame
//   category NAME any        the fallback category (no location), at most one
//   stats NAME METHOD MU_THETA SIGMA_THETA MU_PSI SIGMA_PSI   METHOD: elbow_hand | head_hand
//   hand_frame gravity|sensor_z   optional, at most once: the frame the angles were measured in
// Every category needs a stats line for both methods, defined after its category line; names are
// unique; at least one category. kInvalidArgument with the line number on any violation.
Result<PointingStatsTable> ParsePointingStats(std::string_view text);
Result<PointingStatsTable> LoadPointingStats(const std::string& path);  // + kIo
// The file text of a table (ParsePointingStats(FormatPointingStats(t)) == t up to the printed
// precision, 0.01 deg and 1 mm); `header` is emitted first, each line prefixed with "# ".
std::string FormatPointingStats(const PointingStatsTable& table, std::string_view header = {});

// Statistics from observed angles of known targets (the training step of §5.2: "we computed the
// mean and standard deviations of the angular errors"): per angle the sample mean and the
// sample standard deviation (n - 1). kInvalidArgument for fewer than 2 samples, non-finite
// angles or a zero spread.
Result<AngleErrorStats> FitAngleErrorStats(const std::vector<PointingAngles>& samples);

// A pointing gesture (both rays) as emitted by the detector.
struct PointingGesture {
  double stamp = 0.0;       // s, stamp of the frame that completed the hold
  double hold_start = 0.0;  // s, first frame of the averaged window
  int frames = 0;           // skeleton frames averaged
  int user_id = 0;
  bool right_arm = true;
  PointingRay elbow_hand;  // W
  PointingRay head_hand;   // W
  UserFrame user;          // W
  const PointingRay& ray(PointingMethod m) const {
    return m == PointingMethod::kElbowHand ? elbow_hand : head_hand;
  }
  // The gesture in another frame: t maps W to the new frame (e.g. the robot pose, base -> map).
  PointingGesture Transformed(const Eigen::Isometry3d& t) const;
};

struct PointingDetectorOptions {
  // Minimum angle between the forearm (elbow->hand) and the downward vertical (rad), tested on
  // the joints averaged over the hold window: a hanging arm is ~0, a horizontal forearm pi/2.
  // The paper gives no value. 30 deg: pointing down at a table 0.75 m in front of the user has
  // the forearm ~35-75 deg from the vertical (sim users), a hanging arm ~0.
  double min_forearm_angle = 0.5236;  // rad (30 deg)
  // A single frame below this angle ends a hold (the arm is down) and re-enables firing after a
  // gesture. Per frame, not the paper's threshold: with 2 cm/axis joint noise a 0.27 m forearm's
  // direction jitters by ~6 deg per frame, so requiring every frame above min_forearm_angle
  // misses steep holds (measured: 1 of 170 sim gestures at the table).
  double release_angle = 0.2618;  // rad (15 deg), < min_forearm_angle
  // The hold: elbow and hand stay almost stationary for hold_duration (the paper's "fixed
  // duration"; not given): no frame in the window below release_angle, the averaged forearm
  // above min_forearm_angle, and the RMS distance of the elbow and of the hand to their window
  // means at most max_joint_spread. 1 s at 10 Hz = 10 frames; a 2 cm/axis joint noise alone
  // gives an RMS of ~3.3 cm, an arm sweeping at 0.2 m/s over 1 s adds ~5.8 cm.
  double hold_duration = 1.0;      // s
  double max_joint_spread = 0.05;  // m
  // Optional (not in the paper, off by default): the hand must be extended, |shoulder->hand| >=
  // min_extension * (|shoulder->elbow| + |elbow->hand|). ~0.75 rejects a raised forearm with the
  // hand at the body (e.g. holding the phone that issued the labeling request: ~0.6-0.7).
  double min_extension = 0.0;
  double max_frame_gap = 0.5;  // s, a longer gap between frames of a user restarts the window
  int min_frames = 3;          // frames in a hold window at least
  Status Validate() const;
};

// `frame` as seen from the world: its camera placed through `base_in_world`, the robot's pose
// when the frame was taken (the joints stay in the camera frame). Fed such frames, the detector
// tests "elbow and hand stay almost stationary" in the world rather than relative to the robot,
// so a base turning or creeping while the user holds the gesture does not break the hold, and
// gestures come out in the world frame (a robot turning slowly to keep facing the user moves a
// held hand by several cm/s in its base frame).
SkeletonFrame InWorldFrame(const SkeletonFrame& frame, const Eigen::Isometry3d& base_in_world);

// Pointing detector. Feed it skeleton frames in stamp order; it looks for holds only while
// armed (a labeling request waits) and emits one gesture per hold: after firing, that arm must
// drop below release_angle (or retract below min_extension) before it can fire again.
class PointingDetector {
 public:
  static Result<PointingDetector> Create(const PointingDetectorOptions& options = {});

  void Arm();     // a labeling request waits
  void Disarm();  // also clears the hold windows
  bool armed() const { return armed_; }

  // Joints are transformed to the base frame with frame.camera_in_base (z up, floor z = 0); the
  // rays' sensor_axes are the NITE axes of the camera in the base frame (NiteAxes). Returns the
  // gesture completed by this frame (the earliest-starting hold if several users/arms complete), or
  // nullopt. kInvalidArgument for a stamp older than the previous frame's (state is kept) or
  // non-finite joints of a skeleton (that skeleton is skipped and its windows reset; the error is
  // returned after the others were processed).
  Result<std::optional<PointingGesture>> Feed(const SkeletonFrame& frame);

  const PointingDetectorOptions& options() const { return options_; }

 private:
  struct Sample {
    double stamp;
    Eigen::Vector3d head, torso, left_shoulder, right_shoulder, shoulder, elbow, hand;
    Eigen::Matrix3d sensor_axes;
  };
  struct Window {
    std::deque<Sample> samples;
    bool latched = false;  // fired; waiting for the arm to drop
  };
  explicit PointingDetector(const PointingDetectorOptions& o) : options_(o) {}
  bool Released(const Sample& s) const;
  bool Raised(const Sample& mean) const;
  std::optional<PointingGesture> Update(Window* w, const Sample& s, int user_id, bool right);

  PointingDetectorOptions options_;
  bool armed_ = false;
  double last_stamp_ = -std::numeric_limits<double>::infinity();
  std::map<std::pair<int, bool>, Window> windows_;  // (user id, right arm)
};

// Forearm angle to the downward vertical (rad), the detector's criterion; exposed for tests.
double ForearmAngleFromVertical(const Eigen::Vector3d& elbow, const Eigen::Vector3d& hand);

struct PointingEstimatorOptions {
  double d_thresh = 2.0;  // Mahalanobis; paper §5.2 (the intended object's corrected D < 2)
  // Decision (§4.2, exactly): candidates with D_mah > d_thresh are filtered out; none left ->
  // kNone ("the user did not point to any targets"); one -> kTarget; several (D_mah <= d_thresh)
  // -> the ratio test: least / second-least D_mah above ambiguity_ratio -> kAmbiguous ("the robot
  // can resort to additional action, such as initiating a dialogue"), else kTarget (the least).
  // §5.2 reports ambiguity as the unintended object also being within D_thresh, i.e. it reads off
  // only the precondition of the ratio test (semnav-eval pointing reports both that fraction and
  // this rule's verdict). The paper gives no ratio value. 0.7 (what a robotics user expects: ask
  // only when the runner-up is nearly as close as the best): with the second candidate at the
  // threshold (D = 2) the best one is then at least exp((4 - 1.96) / 2) ~ 2.8 times as likely
  // under the Gaussian model; a ratio near 1 means the ray passes between the two. Not tuned on
  // the separation test (semnav-eval pointing estimator.ambiguity_ratio=R is the ablation).
  double ambiguity_ratio = 0.7;
  // Category choice: the located category closest to the candidate (user frame); candidates
  // farther than category_radius from every located category use the fallback ("All Targets")
  // row (without a fallback row: the closest located one). The paper prints only Target 2's row,
  // so with one located category this radius decides when its statistics apply; 0.5 m is a
  // documented choice (about a table target's reach).
  double category_radius = 0.5;  // m; inf: always the closest located category
  std::string force_category;    // non-empty: use this category for every candidate
  // Hand frame roll about the ray: gravity-aligned (default, a measured deviation from the paper,
  // see the top of this file) or the paper's angle-axis frame from the sensor z (kSensorZ).
  HandFrameReference hand_frame = HandFrameReference::kGravity;
  Status Validate() const;
};

// A candidate target: one point, or a point cloud (D_mah = the minimum over its points: a cloud
// is pointed at when any of its points is; the category is chosen at the cloud's centroid).
struct PointingTarget {
  int id = 0;
  std::vector<Eigen::Vector3d> points;  // W, at least one
};

struct CandidateScore {
  int id = 0;
  double d_mah = 0.0;              // corrected
  double d_mah_uncorrected = 0.0;  // mu = 0 (minimum over the cloud, may be another point)
  PointingAngles angles;           // raw angles of the point that scored d_mah
  size_t point_index = 0;          // that point's index in PointingTarget::points
  std::string category;            // statistics row used
};

enum class PointingDecision { kTarget, kAmbiguous, kNone };
const char* PointingDecisionName(PointingDecision d);  // "target", "ambiguous", "none"

struct PointingEstimate {
  PointingMethod method = PointingMethod::kElbowHand;
  std::vector<CandidateScore> ranked;  // ascending corrected d_mah
  PointingDecision decision = PointingDecision::kNone;
  int target_id = -1;  // kTarget: the chosen id; kAmbiguous: the best guess; kNone: -1
  double ratio = 0.0;  // best / second-best d_mah when >= 2 candidates are within d_thresh
};

// The paper's decision rule on ascending distances (shared with labeling::RankPlaneTargets).
// ratio_out: best / second best when both are within d_thresh, else 0. Distances below 1e-6 are
// numerical zeros and count as 1e-6 (a ray that hits inside two overlapping hulls scores ~1e-14
// for both: a tie, ratio 1, not whatever their rounding errors divide to).
PointingDecision Decide(const std::vector<double>& ascending_d, const PointingEstimatorOptions& o,
                        double* ratio_out = nullptr);

class PointingEstimator {
 public:
  // kInvalidArgument for bad options, an empty table, an unknown force_category or a table that
  // declares another hand frame than options.hand_frame.
  static Result<PointingEstimator> Create(PointingStatsTable table,
                                          const PointingEstimatorOptions& options = {});

  // Ranks the candidates for one ray of the gesture. kInvalidArgument for an empty candidate
  // list, a candidate without points or non-finite points.
  Result<PointingEstimate> Estimate(const PointingGesture& gesture, PointingMethod method,
                                    const std::vector<PointingTarget>& targets) const;

  // The statistics row for a candidate location (W) of a gesture's user; never null.
  const TargetCategory& CategoryFor(const UserFrame& user, const Eigen::Vector3d& p_w) const;
  const PointingStatsTable& table() const { return table_; }
  const PointingEstimatorOptions& options() const { return options_; }

 private:
  PointingEstimator(PointingStatsTable t, const PointingEstimatorOptions& o)
      : table_(std::move(t)), options_(o) {}
  PointingStatsTable table_;
  PointingEstimatorOptions options_;
};

}  // namespace semnav::gesture
