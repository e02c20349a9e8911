// How well the robot's laser scans, placed at its believed pose, agree with the occupancy map of
// the building (a likelihood field in the sense of Thrun et al., Probabilistic Robotics §6.4,
// thresholded): the fraction of beam end points within a tolerance of an occupied cell, pooled
// over a window of recent scans, with hysteresis between agreeing and disagreeing. A robot
// whose start pose in a shared map is wrong sees walls where the map has none: its scans
// disagree, and what it maps must not be written into the shared map (server: map_write_gate.h).
#pragma once

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::localization {

struct ScanAgreementOptions {
  // m: a beam end point agrees when the centre of an occupied cell lies within this distance
  // (about the map's resolution plus the pose error a localized robot keeps).
  double tolerance = 0.15;
  // Occupancy (0..100) at or above which a cell is occupied (map_server's occupied_thresh 0.65).
  int occupied_threshold = 65;
  // A scan counts only with at least this many end points the map can judge (on the grid, on a
  // known cell or within tolerance of an occupied one); fewer: too few beams.
  std::size_t min_beams = 30;
  std::size_t window = 10;          // scans, the most recent, pooled
  std::size_t min_valid_scans = 5;  // counting scans in the window needed for a verdict
  // Hysteresis on the pooled fraction (0..1): a robot not agreeing starts agreeing at or above
  // agree_above; an agreeing one stops below disagree_below (<= agree_above).
  double agree_above = 0.8;
  double disagree_below = 0.6;

  Status Validate() const;
};

enum class AgreementState {
  kUnknown,      // no verdict yet: too few scans with enough beams on the map
  kAgreeing,     // the scans agree with the map
  kDisagreeing,  // they do not: the believed pose is wrong (or the building changed)
};
const char* AgreementStateName(AgreementState state);  // "unknown", "agreeing", "disagreeing"

// One scan against the map.
struct ScanScore {
  std::size_t beams = 0;     // end points the map can judge
  std::size_t agreeing = 0;  // of those, within tolerance of an occupied cell
};

// Distance from each cell centre to the nearest occupied cell centre (m; +inf without any), the
// exact Euclidean distance transform of Felzenszwalb & Huttenlocher (2012).
std::vector<float> OccupiedDistanceField(const OccupancyGrid& map, int occupied_threshold);

class ScanAgreement {
 public:
  // kInvalidArgument for invalid options or an empty or inconsistent map.
  static Result<ScanAgreement> Create(const OccupancyGrid& map,
                                      const ScanAgreementOptions& options = {});

  // The end points of `scan` taken with the base at `base_pose` (map frame) against the map.
  ScanScore Score(const LaserScan& scan, const Pose2& base_pose) const;
  // Adds a scan to the window; the state after it.
  AgreementState Add(const LaserScan& scan, const Pose2& base_pose);
  // Forgets the window (the pose was set anew): kUnknown until new scans decide.
  void Reset();

  AgreementState state() const { return state_; }
  // The pooled fraction of agreeing end points over the window's counting scans; 0 with none.
  double fraction() const { return fraction_; }
  // Why the state is what it is, e.g. "62% of 4210 beam end points within 0.15 m of an occupied
  // cell (agreeing from 80%)".
  std::string reason() const;
  const ScanAgreementOptions& options() const { return options_; }

 private:
  ScanAgreement(const OccupancyGrid& map, const ScanAgreementOptions& options);

  ScanAgreementOptions options_;
  OccupancyGrid map_;
  std::vector<float> distance_;  // m, per cell: OccupiedDistanceField
  std::deque<ScanScore> window_;
  AgreementState state_ = AgreementState::kUnknown;
  double fraction_ = 0.0;
  std::size_t valid_scans_ = 0, pooled_beams_ = 0;
};

}  // namespace semnav::localization
