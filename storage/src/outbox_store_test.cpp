// The durable outbox of a PostgreSQL store (outbox_store.h) on a real PostgreSQL server that the
// test stops and starts again with pg_ctl (testing/pg_test_server.h; skipped with a message when
// PostgreSQL's server programs are not installed): writes while the database is away are
// acknowledged and queued, replayed in order when it is back, survive the store being closed
// (a killed server), and show in reads and health meanwhile.
#include "outbox_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <thread>

#include "pg_test_server.h"
#include "semnav/storage/map_store.h"
#include "store_test_support.h"

namespace semnav::storage {
namespace {

namespace fs = std::filesystem;

class OutboxStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto server = testing::PgTestServer::Start();
    if (!server && server.error().code == ErrorCode::kNotFound)
      GTEST_SKIP() << server.error().message;
    ASSERT_TRUE(server) << server.error().message;
    pg_ = std::move(*server);
    auto url = pg_->CreateDatabase("fleet");
    ASSERT_TRUE(url) << url.error().message;
    url_ = *url;
    dir_ = fs::temp_directory_path() / ("semnav_outbox_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    outbox_ = (dir_ / "robot.outbox.db").string();
  }
  void TearDown() override {
    if (pg_ != nullptr) EXPECT_TRUE(pg_->Stop());
    fs::remove_all(dir_);
  }

  // A store on the test database with the outbox; `retry` s between replay passes (600: only
  // the test's ReplayNow replays).
  std::unique_ptr<MapStore> OpenQueued(double retry) {
    DatabaseOptions o;
    o.outbox_path = outbox_;
    o.outbox_retry_interval = retry;
    auto s = OpenMapStore(url_, o);
    EXPECT_TRUE(s) << s.error().message;
    return s ? std::move(*s) : nullptr;
  }
  // The labels PostgreSQL holds, read by a store of its own (no outbox).
  std::map<int, std::string> StoredLabels() {
    auto s = OpenMapStore(url_);
    EXPECT_TRUE(s) << s.error().message;
    std::map<int, std::string> out;
    if (!s) return out;
    auto all = (*s)->LoadLandmarks("office");
    EXPECT_TRUE(all) << all.error().message;
    if (all)
      for (const auto& l : *all) out[l.id] = l.label;
    return out;
  }
  // Polls `done` every 50 ms, at most `polls` times (a generous ceiling, not a speed bound).
  static bool PollUntil(const std::function<bool()>& done, int polls = 1200) {
    for (int i = 0; i < polls; ++i) {
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return done();
  }

  std::unique_ptr<testing::PgTestServer> pg_;
  std::string url_;
  fs::path dir_;
  std::string outbox_;
};

TEST_F(OutboxStoreTest, WritesWhileAwayAreQueuedThenReplayedInOrder) {
  auto store = OpenQueued(600.0);
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(1), MakePlane(2), MakePlane(3)}));
  EXPECT_TRUE(store->Health().connected);
  EXPECT_EQ(store->Health().queued_writes, 0);

  ASSERT_TRUE(pg_->Pause());
  // Acknowledged though the database is away.
  ASSERT_TRUE(store->SetLandmarkLabel("office", 1, "Table"));
  StoreHealth away = store->Health();
  EXPECT_FALSE(away.connected);
  EXPECT_TRUE(away.unavailable_since.has_value());
  EXPECT_EQ(away.queued_writes, 1);
  EXPECT_FALSE(away.last_error.empty());
  ASSERT_TRUE(store->SetLandmarkLabel("office", 2, " Door "));  // trimmed as the database would
  ASSERT_TRUE(store->SetLandmarkLabel("office", 3, "Lab"));
  ASSERT_TRUE(store->ClearLandmarkLabel("office", 3));  // cleared after set: stays cleared
  ASSERT_TRUE(store->ClearLandmarkLabel("office", 2));
  ASSERT_TRUE(store->SetLandmarkLabel("office", 2, "Door"));  // set after cleared: stays set
  // A new landmark and two geometry saves of one landmark (the latest is kept, one entry).
  slam::Landmark moved = MakePlane(1);
  moved.plane[3] = 7.5;
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(4)}));
  ASSERT_TRUE(store->SetLandmarkLabel("office", 4, "Shelf"));
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(1)}));
  ASSERT_TRUE(store->SaveLandmarks("office", {moved}));
  // A landmark made while away, labeled, then moved: its save keeps its place before the label.
  slam::Landmark moved4 = MakePlane(4);
  moved4.plane[3] = 9.25;
  ASSERT_TRUE(store->SaveLandmarks("office", {moved4}));
  EXPECT_EQ(store->Health().queued_writes, 9);
  // The checks still answer before anything is queued.
  EXPECT_EQ(store->SetLandmarkLabel("office", 1, "\x01").error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(store->Health().queued_writes, 9);

  ASSERT_TRUE(pg_->Resume());
  // Its own change feed leaves its writes out; another store's shows them in commit order.
  auto other = OpenMapStore(url_);
  ASSERT_TRUE(other) << other.error().message;
  auto feed = (*other)->WatchLandmarks();
  ASSERT_TRUE(feed && *feed != nullptr);
  auto own_feed = store->WatchLandmarks();
  ASSERT_TRUE(own_feed) << own_feed.error().message;
  auto left = static_cast<OutboxStore*>(store.get())->ReplayNow();
  ASSERT_TRUE(left) << left.error().message;
  EXPECT_EQ(*left, 0);
  const StoreHealth back = store->Health();
  EXPECT_TRUE(back.connected);
  EXPECT_FALSE(back.unavailable_since.has_value());
  EXPECT_EQ(back.queued_writes, 0);
  EXPECT_EQ(back.dropped_writes, 0);
  std::vector<int> ids;
  for (int i = 0; i < 30 && ids.size() < 9; ++i) {
    auto got = (*feed)->Wait(1.0);
    ASSERT_TRUE(got) << got.error().message;
    for (const auto& c : *got) ids.push_back(c.id);
  }
  EXPECT_EQ(ids, (std::vector<int>{1, 2, 3, 3, 2, 2, 4, 4, 1}));
  auto mine = (*own_feed)->Wait(0.2);
  ASSERT_TRUE(mine) << mine.error().message;
  EXPECT_TRUE(mine->empty()) << mine->size() << " of its own writes";

  EXPECT_EQ(StoredLabels(),
            (std::map<int, std::string>{{1, "Table"}, {2, "Door"}, {3, ""}, {4, "Shelf"}}));
  auto one = (*other)->LoadLandmarksById("office", {1});
  ASSERT_TRUE(one && one->size() == 1u);
  EXPECT_EQ((*one)[0].plane[3], 7.5);  // the latest geometry
  auto four = (*other)->LoadLandmarksById("office", {4});
  ASSERT_TRUE(four && four->size() == 1u);
  EXPECT_EQ((*four)[0].plane[3], 9.25);
  // Writes go straight to the database again.
  ASSERT_TRUE(store->SetLandmarkLabel("office", 3, "Lab"));
  EXPECT_EQ(store->Health().queued_writes, 0);
  EXPECT_EQ(StoredLabels()[3], "Lab");
}

// The replay thread drains the outbox by itself once the database is back.
TEST_F(OutboxStoreTest, ReplayThreadDrainsWhenTheDatabaseReturns) {
  auto store = OpenQueued(0.05);
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(1)}));
  ASSERT_TRUE(pg_->Pause());
  ASSERT_TRUE(store->SetLandmarkLabel("office", 1, "Table"));
  EXPECT_EQ(store->Health().queued_writes, 1);
  ASSERT_TRUE(pg_->Resume());
  EXPECT_TRUE(PollUntil([&] { return store->Health().queued_writes == 0; }))
      << store->Health().last_error;
  EXPECT_TRUE(store->Health().connected);
  EXPECT_EQ(StoredLabels()[1], "Table");
}

// A store closed while writes are queued (the server killed or stopped while the database is
// away) keeps them in the file; the next open replays them before anything else.
TEST_F(OutboxStoreTest, QueuedWritesSurviveTheStoreAndReplayAtTheNextOpen) {
  {
    auto store = OpenQueued(600.0);
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(1), MakePlane(2)}));
    // One server per outbox file.
    DatabaseOptions o;
    o.outbox_path = outbox_;
    auto second = OpenMapStore(url_, o);
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find("in use by another server"), std::string::npos)
        << second.error().message;
    ASSERT_TRUE(pg_->Pause());
    ASSERT_TRUE(store->SetLandmarkLabel("office", 1, "Table"));
    ASSERT_TRUE(store->SetLandmarkLabel("office", 2, "Door"));
    ASSERT_TRUE(store->SetLandmarkLabel("office", 7, "Gone"));  // no such landmark
    EXPECT_TRUE(store->Close());
  }
  ASSERT_TRUE(pg_->Resume());
  EXPECT_EQ(StoredLabels(), (std::map<int, std::string>{{1, ""}, {2, ""}}));
  auto store = OpenQueued(600.0);
  ASSERT_NE(store, nullptr);
  const StoreHealth h = store->Health();
  EXPECT_EQ(h.queued_writes, 0);
  EXPECT_EQ(h.dropped_writes, 1);  // the label of a landmark the database lacks
  EXPECT_NE(h.last_error.find("landmark 7"), std::string::npos) << h.last_error;
  EXPECT_EQ(StoredLabels(), (std::map<int, std::string>{{1, "Table"}, {2, "Door"}}));
}

// Reads see the queued writes on top of the database's rows (the follower's reload after a
// reconnection must not undo them).
TEST_F(OutboxStoreTest, ReadsApplyTheQueuedWrites) {
  auto store = OpenQueued(600.0);
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(1), MakePlane(2), MakePlane(3)}));
  ASSERT_TRUE(store->SetLandmarkLabel("office", 3, "Lab"));
  ASSERT_TRUE(pg_->Pause());
  ASSERT_TRUE(store->SetLandmarkLabel("office", 1, "Table"));
  ASSERT_TRUE(store->ClearLandmarkLabel("office", 3));
  ASSERT_TRUE(store->SaveLandmarks("office", {MakePlane(5)}, {2}));
  EXPECT_FALSE(store->LoadLandmarks("office"));  // the database is away: no rows to overlay
  ASSERT_TRUE(pg_->Resume());
  auto all = store->LoadLandmarks("office");  // before the replay
  ASSERT_TRUE(all) << all.error().message;
  std::map<int, std::string> labels;
  for (const auto& l : *all) labels[l.id] = l.label;
  EXPECT_EQ(labels, (std::map<int, std::string>{{1, "Table"}, {3, ""}, {5, ""}}));
  auto some = store->LoadLandmarksById("office", {1, 2});
  ASSERT_TRUE(some) << some.error().message;
  ASSERT_EQ(some->size(), 1u);
  EXPECT_EQ((*some)[0].label, "Table");
  EXPECT_EQ(StoredLabels(), (std::map<int, std::string>{{1, ""}, {2, ""}, {3, "Lab"}}));
}

TEST(OutboxOptionsTest, Validation) {
  EXPECT_TRUE((OutboxOptions{"x.db", 1.0}.Validate()));
  EXPECT_FALSE((OutboxOptions{"", 1.0}.Validate()));
  EXPECT_FALSE((OutboxOptions{"x.db", 0.01}.Validate()));
  EXPECT_FALSE((OutboxOptions{"x.db", 601.0}.Validate()));
  DatabaseOptions o;
  o.outbox_path = "x.db";
  o.outbox_retry_interval = std::nan("");
  EXPECT_FALSE(o.Validate());
}

}  // namespace
}  // namespace semnav::storage
