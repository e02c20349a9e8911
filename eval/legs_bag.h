// Reading the labelled real laser bags (ROS1, angusleigh/leg_tracker) for `semnav-eval legs`.
// Compiled as C++17 in its own library (Debian's ROS1 message headers use
// std::allocator<void>::rebind, removed in C++20), so this header uses only the standard library.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace semnav::eval {

struct BagScan {
  double stamp = 0.0;  // s
  double angle_min = 0.0, angle_increment = 0.0, range_min = 0.0, range_max = 0.0;
  std::vector<float> ranges;
  std::string frame, label_frame;                // ROS frame ids of the scan and of the labels
  bool labeled = false;                          // a /leg_cluster_positions message belongs here
  std::vector<std::pair<double, double>> legs;   // m, labelled leg positions (x, y)
};

// All sensor_msgs/LaserScan messages of a bag, each with the geometry_msgs/PoseArray labels
// recorded just before it attached (the labels have no header stamp). Returns false and sets *error if unreadable.
bool ReadLegBag(const std::string& path, std::vector<BagScan>* out, std::string* error);

}  // namespace semnav::eval
