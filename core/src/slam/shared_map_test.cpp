#include "semnav/core/slam/shared_map.h"

#include <gtest/gtest.h>

#include "semnav/core/mapping/hull.h"

namespace semnav::slam {
namespace {

// A horizontal rectangle at height z, [x0, x1] x [y0, y1].
Landmark Table(int id, double z, double x0, double x1, double y0, double y1) {
  Landmark l;
  l.id = id;
  l.kind = LandmarkKind::kPlane;
  l.plane = Eigen::Vector4d(0, 0, 1, -z);
  l.hull = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  l.observations = 5;
  return l;
}

// A wall line seen from its left side, from (x0, y) to (x1, y) (normal -y: alpha = -pi/2, r = -y).
Landmark Wall(int id, double y, double x0, double x1) {
  Landmark l;
  l.id = id;
  l.kind = LandmarkKind::kLine;
  l.line_from = {x0, y};
  l.line_to = {x1, y};
  l.line_alpha = -M_PI / 2;
  l.line_range = -y;
  return l;
}

Landmark Sign(int id, const std::string& text, Eigen::Vector3d p) {
  Landmark l;
  l.id = id;
  l.kind = LandmarkKind::kDoorSign;
  l.text = text;
  l.label = text;
  l.point = p;
  return l;
}

const SlamOptions kGates;

TEST(SharedMapAssociation, SameTableFromAnotherRobotMatchesNotTheFloorBelow) {
  const std::vector<Landmark> stored = {Table(0, 0.0, -5, 5, -5, 5),          // the floor
                                        Table(1, 0.75, 1.0, 2.0, 1.0, 1.8),   // the table
                                        Table(2, 0.75, 4.0, 5.0, 1.0, 1.8)};  // a table 2 m away
  // Robot B's estimate of the table: 2 cm higher, shifted 5 cm, half of it seen.
  const Landmark mine = Table(7, 0.77, 1.05, 1.5, 1.05, 1.85);
  EXPECT_EQ(AssociateStoredLandmark(mine, stored, kGates), 1);
  // The table top alone (without the stored table) is not the floor: 0.75 m apart in offset.
  EXPECT_EQ(AssociateStoredLandmark(mine, {stored[0], stored[2]}, kGates), -1);
  // A coplanar table in another place is not this one (hulls 2 m apart, margin 0.3 m).
  EXPECT_EQ(AssociateStoredLandmark(Table(8, 0.75, 7.0, 8.0, 1.0, 1.8), stored, kGates), -1);
}

TEST(SharedMapAssociation, PlaneGatesAreTheSlamOnes) {
  const std::vector<Landmark> stored = {Table(1, 0.75, 1.0, 2.0, 1.0, 1.8)};
  Landmark tilted = Table(7, 0.75, 1.0, 2.0, 1.0, 1.8);
  tilted.plane.head<3>() = Eigen::Vector3d(std::sin(0.6), 0, std::cos(0.6));  // > 0.5 rad
  EXPECT_EQ(AssociateStoredLandmark(tilted, stored, kGates), -1);
  SlamOptions loose = kGates;
  loose.max_normal_angle = 0.7;
  loose.plane_normal_sigma = 1.0;  // the chi-square gate no longer rejects 0.6 rad
  EXPECT_EQ(AssociateStoredLandmark(tilted, stored, loose), 0);
  // Hulls 0.5 m apart in the plane: outside hull_margin 0.3 m, inside 0.6 m.
  const Landmark beside = Table(9, 0.75, 2.5, 3.0, 1.0, 1.8);
  EXPECT_EQ(AssociateStoredLandmark(beside, stored, kGates), -1);
  SlamOptions wide = kGates;
  wide.hull_margin = 0.6;
  EXPECT_EQ(AssociateStoredLandmark(beside, stored, wide), 0);
  // The chi-square gate: 20 cm off in height is rejected with the default frame sigma (5 cm)...
  const Landmark high = Table(10, 0.95, 1.0, 2.0, 1.0, 1.8);
  EXPECT_EQ(AssociateStoredLandmark(high, stored, kGates), -1);
  // ...and accepted when the frames may disagree by 0.1 m.
  SharedAssociationOptions frames;
  frames.frame_sigma_xy = 0.1;
  EXPECT_EQ(AssociateStoredLandmark(high, stored, kGates, frames), 0);
}

TEST(SharedMapAssociation, NearestOfSeveralCandidatesWins) {
  const std::vector<Landmark> stored = {Table(3, 0.80, 1.0, 2.0, 1.0, 1.8),
                                        Table(4, 0.75, 1.0, 2.0, 1.0, 1.8)};
  EXPECT_EQ(AssociateStoredLandmark(Table(7, 0.76, 1.0, 2.0, 1.0, 1.8), stored, kGates), 1);
  EXPECT_EQ(AssociateStoredLandmark(Table(7, 0.79, 1.0, 2.0, 1.0, 1.8), stored, kGates), 0);
}

TEST(SharedMapAssociation, KindsMustAgreeAndObjectsStayApart) {
  Landmark point;
  point.kind = LandmarkKind::kPoint;
  point.point = {1.5, 1.4, 0.75};
  EXPECT_EQ(AssociateStoredLandmark(point, {Table(1, 0.75, 1.0, 2.0, 1.0, 1.8)}, kGates), -1);
  EXPECT_EQ(AssociateStoredLandmark(point, {point}, kGates), 0);
  Landmark object = point;
  object.kind = LandmarkKind::kObject;
  EXPECT_EQ(AssociateStoredLandmark(object, {object}, kGates), -1);
  EXPECT_EQ(AssociateStoredLandmark(point, {}, kGates), -1);
}

TEST(SharedMapAssociation, WallLinesMatchOnTheSameFaceAndOverlap) {
  const std::vector<Landmark> stored = {Wall(1, 3.0, 0.0, 4.0)};
  EXPECT_EQ(AssociateStoredLandmark(Wall(7, 3.02, 3.0, 6.0), stored, kGates), 0);
  Landmark other_face = Wall(8, 3.02, 3.0, 6.0);
  std::swap(other_face.line_from, other_face.line_to);
  EXPECT_EQ(AssociateStoredLandmark(other_face, stored, kGates), -1);
  EXPECT_EQ(AssociateStoredLandmark(Wall(9, 3.0, 5.0, 8.0), stored, kGates), -1);   // 1 m gap
  EXPECT_EQ(AssociateStoredLandmark(Wall(10, 3.3, 0.0, 4.0), stored, kGates), -1);  // 0.3 m off
}

TEST(SharedMapAssociation, DoorSignsByTextAndDistance) {
  const std::vector<Landmark> stored = {Sign(1, "214 Robotics Lab", {2, 3, 1.5}),
                                        Sign(2, "215 Office", {2.3, 3, 1.5})};
  EXPECT_EQ(AssociateStoredLandmark(Sign(7, "214 Robotics Lab", {2.2, 3, 1.5}), stored, kGates), 0);
  EXPECT_EQ(AssociateStoredLandmark(Sign(7, "215 Office", {2.1, 3, 1.5}), stored, kGates), 1);
  EXPECT_EQ(AssociateStoredLandmark(Sign(7, "214 Robotics Lab", {4, 3, 1.5}), stored, kGates), -1);
  EXPECT_EQ(AssociateStoredLandmark(Sign(7, "301 Kitchen", {2, 3, 1.5}), stored, kGates), -1);
}

TEST(SharedMapAssociation, OptionsAreValidated) {
  EXPECT_TRUE(SharedAssociationOptions{}.Validate());
  SharedAssociationOptions o;
  o.frame_sigma_xy = -1;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.max_sign_distance = 0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.max_point_distance = NAN;
  EXPECT_FALSE(o.Validate());
}

TEST(SharedMapMerge, HullsOfBothRobotsAreKeptAndTheStoredLabelStays) {
  Landmark stored = Table(3, 0.75, 1.0, 1.5, 1.0, 1.8);  // robot A saw the left half
  stored.label = "Table";
  stored.first_seen = 10;
  stored.last_seen = 20;
  stored.observations = 9;
  Landmark incoming = Table(7, 0.76, 1.4, 2.0, 1.0, 1.8);  // robot B the right half
  incoming.first_seen = 15;
  incoming.last_seen = 30;
  incoming.observations = 4;
  const Landmark m = MergeStoredLandmark(stored, incoming);
  EXPECT_EQ(m.id, 3);
  EXPECT_EQ(m.label, "Table");
  EXPECT_EQ(m.plane, incoming.plane);
  EXPECT_NEAR(mapping::HullArea(m.hull), 1.0 * 0.8, 1e-9);  // [1, 2] x [1, 1.8]
  EXPECT_DOUBLE_EQ(m.first_seen, 10);
  EXPECT_DOUBLE_EQ(m.last_seen, 30);
  EXPECT_EQ(m.observations, 9);
  for (const auto& v : m.hull) EXPECT_NEAR(v.z(), 0.76, 1e-12);  // on the incoming plane
  // An unlabeled stored landmark takes the incoming label.
  stored.label.clear();
  incoming.label = "Desk";
  EXPECT_EQ(MergeStoredLandmark(stored, incoming).label, "Desk");
}

TEST(SharedMapMerge, LineExtentSpansBothSegments) {
  const Landmark m = MergeStoredLandmark(Wall(1, 3.0, 0.0, 4.0), Wall(7, 3.02, 3.0, 6.0));
  EXPECT_EQ(m.id, 1);
  EXPECT_NEAR(m.line_from.x(), 0.0, 1e-9);
  EXPECT_NEAR(m.line_to.x(), 6.0, 1e-9);
  EXPECT_NEAR(m.line_from.y(), 3.02, 1e-9);  // on the incoming line
  EXPECT_NEAR(m.line_to.y(), 3.02, 1e-9);
}

TEST(SharedMapMerge, DoorSignKeepsItsTextAndPointsTakeTheNewestEstimate) {
  Landmark incoming = Sign(7, "", {2.1, 3, 1.5});
  const Landmark m = MergeStoredLandmark(Sign(1, "214 Robotics Lab", {2, 3, 1.5}), incoming);
  EXPECT_EQ(m.text, "214 Robotics Lab");
  EXPECT_EQ(m.label, "214 Robotics Lab");
  EXPECT_EQ(m.point, incoming.point);
}

}  // namespace
}  // namespace semnav::slam
