// SharedLandmarks, two robots on one SQLite file (two connections): the robot's own ids and the
// database's, association of a landmark first stored by the other robot, labels on the row.
#include "shared_landmarks.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

namespace semnav::server {
namespace {

namespace fs = std::filesystem;

slam::Landmark Table(int id, double z, double x0) {
  slam::Landmark l;
  l.id = id;
  l.kind = slam::LandmarkKind::kPlane;
  l.plane = Eigen::Vector4d(0, 0, 1, -z);
  l.hull = {{x0, 0, z}, {x0 + 1, 0, z}, {x0 + 1, 0.8, z}, {x0, 0.8, z}};
  l.observations = 3;
  return l;
}

class SharedLandmarksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("semnav_shared_ids_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    for (auto* store : {&store_a_, &store_b_}) {
      auto s = storage::OpenMapStore((dir_ / "map.db").string());
      ASSERT_TRUE(s) << s.error().message;
      *store = std::move(*s);
    }
    auto a = SharedLandmarks::Create(*store_a_, "office", {});
    auto b = SharedLandmarks::Create(*store_b_, "office", {});
    ASSERT_TRUE(a && b);
    a_ = std::move(*a);
    b_ = std::move(*b);
  }
  void TearDown() override {
    a_.reset();
    b_.reset();
    store_a_.reset();
    store_b_.reset();
    fs::remove_all(dir_);
  }
  std::vector<slam::Landmark> Stored() const { return store_a_->LoadLandmarks("office").value(); }

  fs::path dir_;
  std::unique_ptr<storage::MapStore> store_a_, store_b_;
  std::unique_ptr<SharedLandmarks> a_, b_;
};

TEST_F(SharedLandmarksTest, AnotherRobotsLandmarkIsAdoptedAndANewOneGetsItsOwnRow) {
  // A: a table (its id 0) and a wall-high shelf (its id 1).
  ASSERT_TRUE(a_->Save({Table(0, 0.75, 0.0), Table(1, 1.8, 0.0)}));
  const auto table = a_->SharedId(0), shelf = a_->SharedId(1);
  ASSERT_TRUE(table && shelf);
  EXPECT_NE(*table, *shelf);
  EXPECT_EQ(a_->LocalId(*table), 0);
  // B saw the same table 1 cm higher and under its id 4, and a table A never saw (its id 0).
  ASSERT_TRUE(b_->Save({Table(4, 0.76, 0.1), Table(0, 0.75, 5.0)}));
  EXPECT_EQ(b_->SharedId(4), table);
  ASSERT_TRUE(b_->SharedId(0));
  EXPECT_NE(*b_->SharedId(0), *table);
  EXPECT_NE(*b_->SharedId(0), *shelf);
  EXPECT_EQ(b_->LocalId(*table), 4);
  EXPECT_EQ(Stored().size(), 3u);
  // The row B adopted is handed to its follower (its label is another robot's), once; A's own new
  // rows and B's new one are not.
  EXPECT_TRUE(a_->TakeAdopted().empty());
  EXPECT_EQ(b_->TakeAdopted(), std::vector<int>{*table});
  EXPECT_TRUE(b_->TakeAdopted().empty());
  // A label B sets on its table is on the row, and a later save of A keeps it.
  ASSERT_TRUE(b_->SetLabel(4, "Table"));
  slam::Landmark again = Table(0, 0.75, 0.0);
  again.label = "stale";  // the robot's label overlay never reaches the row through a save
  ASSERT_TRUE(a_->Save({again}));
  for (const auto& l : Stored())
    if (l.id == *table) EXPECT_EQ(l.label, "Table");
  // Nor does it bring back a label another robot removed.
  ASSERT_TRUE(b_->SetLabel(4, std::nullopt));
  ASSERT_TRUE(a_->Save({again}));
  for (const auto& l : Stored())
    if (l.id == *table) EXPECT_EQ(l.label, "");
  // A landmark the robot has not stored has no row to label.
  EXPECT_EQ(b_->SetLabel(9, "Desk").error().code, ErrorCode::kNotFound);
}

TEST_F(SharedLandmarksTest, TwoOfOneRobotsLandmarksNeverShareARow) {
  ASSERT_TRUE(a_->Save({Table(0, 0.75, 0.0)}));
  // B's SLAM kept two landmarks apart that both pass the gates with A's table: one adopts it,
  // the other gets a row of its own.
  ASSERT_TRUE(b_->Save({Table(2, 0.75, 0.0), Table(3, 0.76, 0.2)}));
  ASSERT_TRUE(b_->SharedId(2) && b_->SharedId(3));
  EXPECT_NE(*b_->SharedId(2), *b_->SharedId(3));
  EXPECT_EQ(Stored().size(), 2u);
}

TEST_F(SharedLandmarksTest, RestoredRowsKeepTheirIdsAndADoorSignKeepsItsTextLabel) {
  ASSERT_TRUE(a_->Save({Table(0, 0.75, 0.0)}));
  const int table = *a_->SharedId(0);
  b_->AddRestored(Stored());
  EXPECT_EQ(b_->SharedId(table), table);
  EXPECT_EQ(b_->LocalId(table), table);
  slam::Landmark sign;
  sign.id = 7;
  sign.kind = slam::LandmarkKind::kDoorSign;
  sign.text = sign.label = "214 Robotics Lab";
  sign.point = {2, 3, 1.5};
  ASSERT_TRUE(b_->Save({sign}));  // a door sign's first label is its text
  for (const auto& l : Stored())
    if (l.id == *b_->SharedId(7)) EXPECT_EQ(l.label, "214 Robotics Lab");
  EXPECT_FALSE(SharedLandmarks::Create(*store_a_, "", {}));
}

}  // namespace
}  // namespace semnav::server
