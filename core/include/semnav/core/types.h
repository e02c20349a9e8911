// Common sensor and geometry types shared by every layer. Conventions: SI units, radians,
// right-handed map frame with x forward and z up; angles counter-clockwise. Every message carries
// the timestamp of the clock that produced it (the simulator's or the robot's), never wall time.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace semnav {

// Planar pose: position (m) and heading (rad, CCW from map x).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// Body-frame velocity of a unicycle base: linear (m/s, +x forward), angular (rad/s, CCW).
struct Twist2 {
  double linear = 0.0;
  double angular = 0.0;
};

// Wraps an angle to (-pi, pi].
double WrapAngle(double a);

// Pose composition a * b (b expressed in a's frame) and its inverse.
Pose2 Compose(const Pose2& a, const Pose2& b);
Pose2 Inverse(const Pose2& p);
// Transforms a point from the frame of `p` to the frame `p` is expressed in.
Eigen::Vector2d TransformPoint(const Pose2& p, const Eigen::Vector2d& local);

// A planar laser scan. Beam i points at angle_min + i * angle_increment in the sensor frame.
// A beam without a return holds +infinity; consumers must also tolerate NaN.
struct LaserScan {
  double stamp = 0.0;              // s
  Pose2 mount;                     // sensor pose in the robot base frame
  double height = 0.0;             // m, scan plane above the floor
  double angle_min = 0.0;          // rad
  double angle_increment = 0.0;    // rad
  double range_min = 0.0;          // m
  double range_max = 0.0;          // m
  std::vector<float> ranges;       // m

  double BeamAngle(size_t i) const { return angle_min + static_cast<double>(i) * angle_increment; }
};

// Pinhole intrinsics of a camera; pixel (u, v) with u to the right, v down.
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 0.0;  // px
  double fy = 0.0;  // px
  double cx = 0.0;  // px
  double cy = 0.0;  // px
};

// An RGB-D frame: organized cloud in the camera optical frame (z forward, x right, y down),
// row-major width*height, NaN where there is no depth; gray is the matching intensity image.
struct RgbdFrame {
  double stamp = 0.0;                         // s
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();  // optical frame in base
  CameraIntrinsics intrinsics;
  std::vector<Eigen::Vector3f> points;        // m
  std::vector<std::uint8_t> gray;             // 0..255, empty if not rendered
};

// Skeleton joints as delivered by a skeleton tracker (OpenNI NITE-like).
enum class Joint : int {
  kHead = 0,
  kNeck,
  kTorso,
  kLeftShoulder,
  kRightShoulder,
  kLeftElbow,
  kRightElbow,
  kLeftHand,
  kRightHand,
  kCount
};
constexpr int kJointCount = static_cast<int>(Joint::kCount);

struct Skeleton {
  int user_id = 0;                                 // tracker-assigned id
  std::array<Eigen::Vector3d, kJointCount> joints; // m, camera optical frame
  const Eigen::Vector3d& operator[](Joint j) const { return joints[static_cast<int>(j)]; }
};

struct SkeletonFrame {
  double stamp = 0.0;                                                  // s
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();    // optical frame in base
  std::vector<Skeleton> skeletons;
};

// Wheel odometry: pose integrated in the odometry frame (drifts), and measured body velocity.
struct Odometry {
  double stamp = 0.0;  // s
  Pose2 pose;
  Twist2 twist;
};

// 2D occupancy grid. Cell (col, row) covers x in [origin.x + col*res, +res), y likewise;
// row-major with row 0 at the lowest y. Values: 0 free, 100 occupied, -1 unknown.
struct OccupancyGrid {
  double resolution = 0.05;            // m per cell
  Eigen::Vector2d origin{0.0, 0.0};    // m, map-frame position of cell (0, 0)'s lower-left corner
  int width = 0;                       // cells
  int height = 0;                      // cells
  std::vector<std::int8_t> cells;

  static constexpr std::int8_t kFree = 0;
  static constexpr std::int8_t kOccupied = 100;
  static constexpr std::int8_t kUnknown = -1;

  bool InBounds(int col, int row) const { return col >= 0 && row >= 0 && col < width && row < height; }
  std::int8_t At(int col, int row) const { return cells[static_cast<size_t>(row) * width + col]; }
  // Cell containing a map-frame point; may be out of bounds.
  Eigen::Vector2i CellOf(const Eigen::Vector2d& p) const;
  Eigen::Vector2d CellCenter(int col, int row) const;
};

}  // namespace semnav
