// Landmarks and object models re-expressed in another map frame: a robot whose SLAM frame is
// placed anew in the building's frame (the start pose set again) expresses its map there.
#pragma once

#include "semnav/core/semantic_map/object_model.h"
#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/types.h"

namespace semnav::slam {

// `landmark` (frame B) in frame A, where `a_from_b` is B's pose in A (a planar motion: a
// rotation about z and a translation in the floor plane). Planes, hulls, lines (end points,
// alpha and range), points, signs and objects (their model's centroid and box: the box of the
// moved box's corners) move; the variances of x / y and of the normal's a / b are rotated as a
// diagonal (the cross terms are dropped), the others are kept.
Landmark TransformLandmark(const Pose2& a_from_b, const Landmark& landmark);
semantic_map::ObjectModel TransformObjectModel(const Pose2& a_from_b,
                                               const semantic_map::ObjectModel& model);

}  // namespace semnav::slam
