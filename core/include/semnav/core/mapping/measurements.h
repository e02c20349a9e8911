// Landmark measurements produced by the mapping front end (paper §3.1) and consumed by the SLAM
// back end: planes from RGB-D clouds and wall lines from the laser, in the robot BASE frame at
// the measurement's stamp. A plane is p = [n, hull] with n = [a, b, c, d] (unit normal (a, b, c),
// a*x + b*y + c*z + d = 0) and the vertices of the convex hull of its inliers.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace semnav::mapping {

struct PlaneMeasurement {
  double stamp = 0.0;                                 // s
  Eigen::Vector4d coefficients{0, 0, 1, 0};           // [a, b, c, d], |(a,b,c)| = 1, base frame
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity() * 1e-4;  // of the coefficients
  std::vector<Eigen::Vector3d> hull;                  // m, base frame, convex hull vertices (ordered)
  int inliers = 0;                                    // points supporting the plane
  Eigen::Vector3d centroid{0, 0, 0};                  // m, base frame, of the inliers
};

// A wall line from the planar laser: a segment in the base frame's xy plane.
struct LineMeasurement {
  double stamp = 0.0;                                 // s
  Eigen::Vector2d from{0, 0}, to{0, 0};               // m, base frame end points
  // Infinite-line parameters: unit normal (cos a, sin a) and distance r >= 0, with
  // x cos a + y sin a = r, and their covariance.
  double alpha = 0.0;                                 // rad
  double range = 0.0;                                 // m
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity() * 1e-4;  // of (alpha, range)
  int inliers = 0;
};

}  // namespace semnav::mapping
