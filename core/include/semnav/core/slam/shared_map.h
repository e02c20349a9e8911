// Several robots mapping one building into one shared semantic map: which stored landmark a
// robot's own landmark is (association in the shared map frame, with the gates of the SLAM's
// data association), and how a robot's newest estimate of a stored landmark is merged into the
// stored one so that what another robot contributed is kept (hulls and line extents grow, a
// stored label stays). Pure algorithm: no I/O, deterministic.
#pragma once

#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/status.h"

namespace semnav::slam {

// What the SLAM's gates (SlamOptions) do not cover when two robots' estimates are compared.
struct SharedAssociationOptions {
  // How far two robots' map frames may disagree (1 sigma), added to both estimates' own
  // uncertainty: the shared frame of robots started at the same pose (or localized in one map).
  double frame_sigma_xy = 0.05;     // m
  double frame_sigma_theta = 0.02;  // rad
  double max_sign_distance = 0.5;   // m, between door signs whose texts match
  double max_point_distance = 0.3;  // m, between point landmarks

  Status Validate() const;
};

// The index in `stored` of the landmark `mine` (a robot's own estimate, map frame) is, or -1.
// A candidate must have mine's kind and pass the gates SemanticSlam pairs a measurement with a
// landmark by (`gates`):
//   planes: normals within max_normal_angle, offsets within max_offset_difference, hulls within
//     hull_margin of each other in the stored plane, and the chi-square gate (3 dof, JCBB's
//     confidence) on the normal and offset differences, with both estimates' variances
//     (covariance_diag), the measurement floors plane_normal_sigma / plane_offset_sigma of each
//     and the frame disagreement;
//   lines: the same face (from -> to in the same direction), alpha within max_normal_angle,
//     range within max_offset_difference, at most line_gap between the segments along the line,
//     and the chi-square gate (2 dof) with line_alpha_sigma / line_range_sigma;
//   door signs: texts that match (signs::SignTextsMatch, gates.sign_text) and at most
//     max_sign_distance apart;
//   points: at most max_point_distance apart.
// Objects are never associated (each labeled object is its own). The candidate with the smallest
// chi-square value (signs, points: distance) wins.
int AssociateStoredLandmark(const Landmark& mine, const std::vector<Landmark>& stored,
                            const SlamOptions& gates, const SharedAssociationOptions& options = {});

// `incoming` (a robot's newest estimate of the landmark stored as `stored`, same kind) merged
// with the stored one: the id is stored's; the parameters (plane, line alpha / range, point),
// covariance and object model are incoming's; a plane's hull is the convex hull of both hulls on
// the incoming plane (mapping::GrowHull); a line's extent spans both segments along the incoming
// line, oriented as incoming's; the stamps span both (first_seen the earlier, last_seen the
// later), observations is the larger count; a stored label stays (incoming's only fills an
// empty one), as does a stored door-sign text when incoming has none. Of another kind: incoming,
// with stored's id and label rule.
Landmark MergeStoredLandmark(const Landmark& stored, const Landmark& incoming);

}  // namespace semnav::slam
