#include "map_write_gate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace semnav::server {
namespace {

slam::Landmark Point(int id, double x, double y, int observations = 1) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPoint;
  l.point = {x, y, 1.0};
  l.observations = observations;
  return l;
}

struct Store {
  std::vector<std::vector<slam::Landmark>> writes;
  bool fail = false;
  MapWriteGate::SaveFn Fn() {
    return [this](const std::vector<slam::Landmark>& l) -> Status {
      if (fail) return MakeError(ErrorCode::kUnavailable, "database locked");
      writes.push_back(l);
      return OkStatus();
    };
  }
};

TEST(MapWriteGate, OpenWritesAtOnceClosedHoldsTheLatestAndRefusesLabels) {
  Store store;
  MapWriteGate gate(store.Fn());
  EXPECT_TRUE(gate.open());
  EXPECT_TRUE(gate.CheckLabelWrite());
  gate.Save({Point(1, 1, 0)});
  ASSERT_EQ(store.writes.size(), 1u);

  EXPECT_FALSE(gate.Update(false, "41% of 900 beam end points", {}));
  gate.Save({Point(2, 2, 0, 1)});
  gate.Save({Point(2, 2.1, 0, 2), Point(3, 3, 0)});
  EXPECT_EQ(store.writes.size(), 1u);
  EXPECT_EQ(gate.held(), 2u);
  const Status label = gate.CheckLabelWrite();
  ASSERT_FALSE(label);
  EXPECT_EQ(label.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(label.error().message.find("41% of 900 beam end points"), std::string::npos);
  EXPECT_TRUE(gate.Flush());  // closed: nothing written
  EXPECT_EQ(store.writes.size(), 1u);

  EXPECT_TRUE(gate.Update(true, "", {}));  // opened with landmarks held
  EXPECT_FALSE(gate.Update(true, "", {}));
  ASSERT_TRUE(gate.Flush());
  ASSERT_EQ(store.writes.size(), 2u);
  ASSERT_EQ(store.writes[1].size(), 2u);
  EXPECT_EQ(store.writes[1][0].observations, 2);  // the latest of landmark 2
  EXPECT_EQ(gate.held(), 0u);
  EXPECT_TRUE(gate.CheckLabelWrite());
}

TEST(MapWriteGate, ANewerWriteIsNotOverwrittenByTheHeldOne) {
  Store store;
  MapWriteGate gate(store.Fn());
  gate.Update(false, "", {});
  gate.Save({Point(5, 0, 0, 1)});
  gate.Update(true, "", {});
  gate.Save({Point(5, 0, 0, 7)});  // the mapper's next keyframe, before the flush ran
  ASSERT_TRUE(gate.Flush());
  ASSERT_EQ(store.writes.size(), 1u);
  EXPECT_EQ(store.writes[0][0].observations, 7);
}

TEST(MapWriteGate, HeldLandmarksAreWrittenInTheBuildingFrameRestoredOnesNotAfterAPlacement) {
  Store store;
  MapWriteGate gate(store.Fn(), {9});
  gate.Update(false, "", {});
  gate.Save({Point(1, 1, 0), Point(9, 2, 0)});
  // Placed anew: the SLAM frame is turned a quarter turn in the building's.
  const Pose2 building_from_slam{0.5, 0.0, M_PI / 2};
  ASSERT_TRUE(gate.Update(true, "", building_from_slam));
  ASSERT_TRUE(gate.Flush());
  ASSERT_EQ(store.writes.size(), 1u);
  ASSERT_EQ(store.writes[0].size(), 1u);  // the restored landmark 9 is not written again
  EXPECT_NEAR(store.writes[0][0].point.x(), 0.5, 1e-12);
  EXPECT_NEAR(store.writes[0][0].point.y(), 1.0, 1e-12);
}

TEST(MapWriteGate, AFailedFlushKeepsTheLandmarksHeld) {
  Store store;
  MapWriteGate gate(store.Fn());
  gate.Update(false, "", {});
  gate.Save({Point(1, 1, 0)});
  gate.Update(true, "", {});
  store.fail = true;
  EXPECT_FALSE(gate.Flush());
  EXPECT_EQ(gate.held(), 1u);
  store.fail = false;
  // The next keyframe's write takes the held one with it.
  gate.Save({Point(2, 2, 0)});
  EXPECT_EQ(gate.held(), 0u);
  ASSERT_EQ(store.writes.size(), 1u);
  EXPECT_EQ(store.writes[0].size(), 2u);
}

}  // namespace
}  // namespace semnav::server
