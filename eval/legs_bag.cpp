#include "eval/legs_bag.h"

#include <geometry_msgs/PoseArray.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/LaserScan.h>

#include <cmath>
#include <exception>

namespace semnav::eval {

bool ReadLegBag(const std::string& path, std::vector<BagScan>* out, std::string* error) {
  out->clear();
  try {
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Read);
    // The labels carry no header stamp: each PoseArray is recorded just before the scan it
    // labels, so it is attached to the next scan in the bag.
    bool pending = false;
    BagScan label;
    rosbag::View view(bag);
    for (const rosbag::MessageInstance& m : view) {
      if (auto s = m.instantiate<sensor_msgs::LaserScan>()) {
        BagScan b;
        if (pending) {
          b = label;
          pending = false;
        }
        b.stamp = s->header.stamp.toSec();
        b.angle_min = s->angle_min;
        b.angle_increment = s->angle_increment;
        b.range_min = s->range_min;
        b.range_max = s->range_max;
        b.ranges = s->ranges;
        b.frame = s->header.frame_id;
        out->push_back(std::move(b));
      } else if (auto p = m.instantiate<geometry_msgs::PoseArray>()) {
        if (!pending) label = BagScan{};
        pending = true;
        label.labeled = true;
        label.label_frame = p->header.frame_id;
        for (const auto& q : p->poses) label.legs.push_back({q.position.x, q.position.y});
      }
    }
    bag.close();
  } catch (const std::exception& e) {
    *error = "cannot read bag " + path + ": " + e.what();
    return false;
  }
  return true;
}

}  // namespace semnav::eval
