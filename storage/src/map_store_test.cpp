// The storage tests every backend must pass, run against SQLite (a file in a temporary folder)
// and PostgreSQL (a throw-away server started by the test, testing/pg_test_server.h; skipped
// with a message when PostgreSQL's server programs are not installed).
#include "semnav/storage/map_store.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <limits>
#include <set>
#include <thread>

#include "pg_database.h"
#include "pg_test_server.h"
#include "semnav/core/mapping/hull.h"
#include "semnav/core/slam/shared_map.h"
#include "semnav/storage/migrations.h"
#include "store_test_support.h"

namespace semnav::storage {
namespace {

namespace fs = std::filesystem;

class MapStoreTest : public ::testing::TestWithParam<Backend> {
 protected:
  static void TearDownTestSuite() {
    if (pg_ != nullptr) EXPECT_TRUE(pg_->Stop());
    delete pg_;
    pg_ = nullptr;
  }

  void SetUp() override {
    const std::string name = "t" + std::to_string(::getpid()) + "_" +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name();
    if (GetParam() == Backend::kSqlite) {
      dir_ = fs::temp_directory_path() / ("semnav_store_test_" + std::to_string(::getpid()));
      fs::remove_all(dir_);
      location_ = (dir_ / "semnav.db").string();
      return;
    }
    if (pg_ == nullptr && pg_skip_.empty()) {
      auto server = testing::PgTestServer::Start();
      if (server) {
        pg_ = server->release();
      } else if (server.error().code == ErrorCode::kNotFound) {
        pg_skip_ = server.error().message;
      } else {
        FAIL() << "cannot start PostgreSQL: " << server.error().message;
      }
    }
    if (pg_ == nullptr) GTEST_SKIP() << pg_skip_;
    std::string db_name;
    for (char c : name)
      db_name += std::isalnum(static_cast<unsigned char>(c)) ? std::tolower(c) : '_';
    auto url = pg_->CreateDatabase(db_name.substr(0, 60));
    ASSERT_TRUE(url) << url.error().message;
    location_ = *url;
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  Result<std::unique_ptr<MapStore>> Open(const DatabaseOptions& o = {}) const {
    return OpenMapStore(location_, o);
  }

  // The number of rows of `table`, read past the store (-1 on failure).
  long CountRows(const std::string& table) const {
    const std::string sql = "SELECT count(*) FROM " + table;
    if (GetParam() == Backend::kSqlite) {
      sqlite3* raw = nullptr;
      long n = -1;
      sqlite3_stmt* st = nullptr;
      if (sqlite3_open(location_.c_str(), &raw) == SQLITE_OK &&
          sqlite3_prepare_v2(raw, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
          sqlite3_step(st) == SQLITE_ROW)
        n = sqlite3_column_int64(st, 0);
      sqlite3_finalize(st);
      sqlite3_close(raw);
      return n;
    }
    PGconn* c = PQconnectdb(location_.c_str());
    PGresult* r = PQexec(c, sql.c_str());
    const long n = PQresultStatus(r) == PGRES_TUPLES_OK ? std::atol(PQgetvalue(r, 0, 0)) : -1;
    PQclear(r);
    PQfinish(c);
    return n;
  }

  // Runs `sql` on the PostgreSQL database past the store; false (and a test failure) on error.
  bool RawPostgres(const std::string& sql) const {
    PGconn* c = PQconnectdb(location_.c_str());
    PGresult* r = PQexec(c, sql.c_str());
    const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK || PQresultStatus(r) == PGRES_TUPLES_OK;
    EXPECT_TRUE(ok) << PQresultErrorMessage(r);
    PQclear(r);
    PQfinish(c);
    return ok;
  }

  static testing::PgTestServer* pg_;
  static std::string pg_skip_;
  fs::path dir_;
  std::string location_;
};

testing::PgTestServer* MapStoreTest::pg_ = nullptr;
std::string MapStoreTest::pg_skip_;

INSTANTIATE_TEST_SUITE_P(Backends, MapStoreTest,
                         ::testing::Values(Backend::kSqlite, Backend::kPostgres),
                         [](const ::testing::TestParamInfo<Backend>& info) {
                           return info.param == Backend::kSqlite ? "Sqlite" : "Postgres";
                         });

TEST(DatabaseLocationTest, SchemeSelectsTheBackendAndUnknownSchemesAreRefused) {
  for (const char* path : {"data/semnav.db", "/var/lib/semnav/robot.db", ":memory:",
                           "file:robot.db?mode=rwc", "dir:with/a-colon.db", "./postgresql:x"}) {
    auto where = ParseDatabaseLocation(path);
    ASSERT_TRUE(where) << path;
    EXPECT_EQ(where->backend, Backend::kSqlite) << path;
    EXPECT_EQ(where->target, path);
  }
  for (const char* url :
       {"postgresql://host/db", "postgres://u:p@10.0.0.2:5433/fleet", "PostgreSQL://host/db"}) {
    auto where = ParseDatabaseLocation(url);
    ASSERT_TRUE(where) << url;
    EXPECT_EQ(where->backend, Backend::kPostgres) << url;
  }
  for (const char* bad : {"mysql://host/db", "sqlite://robot.db", "http://host/db", "pg://h/d"}) {
    auto where = ParseDatabaseLocation(bad);
    ASSERT_FALSE(where) << bad;
    EXPECT_EQ(where.error().code, ErrorCode::kInvalidArgument);
    const std::string scheme = std::string(bad).substr(0, std::string(bad).find("://") + 3);
    EXPECT_NE(where.error().message.find("'" + scheme + "'"), std::string::npos)
        << where.error().message;
    EXPECT_NE(where.error().message.find("postgresql://"), std::string::npos);
  }
  EXPECT_FALSE(ParseDatabaseLocation(""));
  auto open = OpenMapStore("mysql://host/db");
  ASSERT_FALSE(open);
  EXPECT_EQ(open.error().code, ErrorCode::kInvalidArgument);
}

TEST(DatabaseLocationTest, DescriptionLeavesOutThePassword) {
  const std::string shown = DescribeDatabaseLocation("postgresql://robot:s3cret@db.lan:5433/fleet");
  EXPECT_EQ(shown.find("s3cret"), std::string::npos) << shown;
  EXPECT_EQ(shown, "postgresql://robot@db.lan:5433/fleet");
  EXPECT_EQ(DescribeDatabaseLocation("data/semnav.db"), "data/semnav.db");
}

TEST(DatabaseLocationTest, UnreachablePostgresIsUnavailable) {
  DatabaseOptions o;
  o.connect_timeout = 2.0;
  auto db = OpenMapStore("postgresql://postgres@127.0.0.1:1/none", o);  // nothing listens on 1
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kUnavailable) << db.error().message;
  EXPECT_NE(db.error().message.find("127.0.0.1"), std::string::npos) << db.error().message;
}

TEST(DatabaseOptionsTest, ValidatesThePostgresSettings) {
  DatabaseOptions o;
  o.connect_timeout = 1.0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.max_retries = -1;
  EXPECT_FALSE(o.Validate());
  o.max_retries = 101;
  EXPECT_FALSE(o.Validate());
}

TEST_P(MapStoreTest, SchemaIsCurrentAndReopeningKeepsItsBirth) {
  std::string created;
  {
    auto db = Open();
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ((*db)->backend(), GetParam());
    EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
    auto c = (*db)->GetMeta("created_at");
    ASSERT_TRUE(c && c->has_value());
    created = **c;
    EXPECT_EQ(created.size(), 24u) << created;  // YYYY-MM-DDTHH:MM:SS.mmmZ
    auto v = (*db)->GetMeta("semnav_version");
    ASSERT_TRUE(v && v->has_value());
    EXPECT_FALSE((*db)->GetMeta("no such key")->has_value());
  }
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
  EXPECT_EQ(*(*db)->GetMeta("created_at").value(), created);
}

TEST_P(MapStoreTest, ReopenKeepsMapLandmarksAndLabels) {
  const OccupancyGrid g = MakeGrid(64, 48, 4);
  const std::vector<slam::Landmark> in = {MakePlane(1), MakeLine(2), MakePoint(3),
                                          MakeObject(1000000)};
  {
    auto db = Open();
    ASSERT_TRUE(db) << db.error().message;
    ASSERT_TRUE((*db)->SaveOccupancyMap("office", g));
    ASSERT_TRUE((*db)->SaveLandmarks("office", in));
    ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "table"));
    EXPECT_TRUE((*db)->Close());
  }
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g);
  auto expected = in;
  expected[0].label = "table";
  ExpectSameLandmarks(Load(**db, "office"), expected);
}

// Every committed update adds one to the landmark's row version; a refused write adds nothing.
TEST_P(MapStoreTest, RowVersionCountsEveryCommittedUpdate) {
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  const auto version = [&](int id) { return (*db)->LandmarkRowVersion("office", id).value(); };
  EXPECT_FALSE(version(1).has_value());
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1), MakeLine(2)}));
  EXPECT_EQ(version(1), 1);
  EXPECT_EQ(version(2), 1);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1)}));
  EXPECT_EQ(version(1), 2);
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "table"));
  EXPECT_EQ(version(1), 3);
  ASSERT_TRUE((*db)->ClearLandmarkLabel("office", 1));
  EXPECT_EQ(version(1), 4);
  slam::Landmark bad = MakePoint(3);
  bad.observations = -1;
  EXPECT_FALSE((*db)->SaveLandmarks("office", {MakePlane(1), bad}));
  EXPECT_FALSE((*db)->SetLandmarkLabel("office", 1, "\x01"));
  EXPECT_EQ(version(1), 4);
  EXPECT_EQ(version(2), 1);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {}, {2}));
  EXPECT_FALSE(version(2).has_value());
  EXPECT_FALSE((*db)->LandmarkRowVersion("lab", 1).value().has_value());
}

// Two connections (two robots) update one landmark at once: one labels it again and again, the
// other saves its re-observed geometry (an empty label: the SLAM does not know labels). Every
// write commits, none overwrites the other's part: the last label and the last geometry are both
// there, and the row version counts every write of both.
TEST_P(MapStoreTest, ConcurrentUpdatesOfOneLandmarkFromTwoConnectionsLoseNeither) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a && b) << (a ? b.error().message : a.error().message);
  const auto first = (*a)->SaveLandmarks("office", {MakePlane(1)});
  ASSERT_TRUE(first) << first.error().message;
  constexpr int kWrites = 40;
  std::atomic<int> failed{0};
  std::string first_error;
  std::mutex error_mu;
  const auto fail = [&](const Error& e) {
    ++failed;
    std::lock_guard lock(error_mu);
    if (first_error.empty()) first_error = e.message;
  };
  std::thread labeler([&] {
    for (int i = 0; i < kWrites; ++i) {
      if (auto s = (*a)->SetLandmarkLabel("office", 1, "table " + std::to_string(i)); !s)
        fail(s.error());
    }
  });
  std::thread mapper([&] {
    for (int i = 0; i < kWrites; ++i) {
      slam::Landmark l = MakePlane(1);
      l.observations = 100 + i;
      l.last_seen = 1000.0 + i;
      if (auto s = (*b)->SaveLandmarks("office", {l}); !s) fail(s.error());
    }
  });
  labeler.join();
  mapper.join();
  EXPECT_EQ(failed.load(), 0) << first_error;
  for (MapStore* reader : {a->get(), b->get()}) {
    auto loaded = Load(*reader, "office");
    ASSERT_EQ(loaded.size(), 1u);
    EXPECT_EQ(loaded[0].label, "table " + std::to_string(kWrites - 1));
    EXPECT_EQ(loaded[0].observations, 100 + kWrites - 1);
    EXPECT_EQ(loaded[0].last_seen, 1000.0 + kWrites - 1);
    EXPECT_EQ(reader->LandmarkRowVersion("office", 1).value(), 1 + 2 * kWrites);
  }
}

// Shared landmark ids: two connections adding landmarks at once (AddLandmarks, nothing matched)
// never get one id twice, each id is in its kind's range, above the ids rows already hold (here
// ones saved with ids of their own), and every landmark is stored under its id.
TEST_P(MapStoreTest, ConcurrentlyAddedLandmarksNeverShareAnId) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a && b) << (a ? b.error().message : a.error().message);
  ASSERT_TRUE(
      (*a)->SaveLandmarks("office", {MakePlane(7), MakeObject(kFirstObjectLandmarkId + 2)}));
  constexpr int kAdds = 40;
  std::vector<int> ids[2], objects[2];
  std::string errors[2];
  const auto add = [&](MapStore* store, int k) {
    for (int i = 0; i < kAdds; ++i) {
      const bool object = i % 4 == 0;
      auto id = store->AddLandmarks("office", {object ? MakeObject(5) : MakePlane(5)}, nullptr);
      if (!id || id->size() != 1) {
        errors[k] = id ? "not one id" : id.error().message;
        return;
      }
      (object ? objects[k] : ids[k]).push_back(id->front());
    }
  };
  std::thread ta(add, a->get(), 0), tb(add, b->get(), 1);
  ta.join();
  tb.join();
  ASSERT_EQ(errors[0] + errors[1], "");
  std::set<int> all;
  for (int k = 0; k < 2; ++k) {
    for (int id : ids[k]) {
      EXPECT_GT(id, 7);
      EXPECT_LT(id, kFirstObjectLandmarkId);
      all.insert(id);
    }
    for (int id : objects[k]) {
      EXPECT_GT(id, kFirstObjectLandmarkId + 2);
      all.insert(id);
    }
  }
  EXPECT_EQ(all.size(), 2u * kAdds) << "an id was handed out twice";
  const auto stored = Load(**a, "office");
  EXPECT_EQ(stored.size(), 2u + 2u * kAdds);
  for (const auto& l : stored)
    EXPECT_TRUE(l.id == 7 || l.id == kFirstObjectLandmarkId + 2 || all.count(l.id)) << l.id;
}

// Two robots seeing one table for the first time at once: each adds it with the shared-frame
// association as matcher, and the world's write lock makes the second find the first's row, so
// the table is stored once and both get its id. Repeated for tables in 12 places.
TEST_P(MapStoreTest, OneLandmarkAddedByTwoRobotsAtOnceIsStoredOnce) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a && b) << (a ? b.error().message : a.error().message);
  const auto table = [](double x, double dz) {
    slam::Landmark l;
    l.id = 0;
    l.kind = slam::LandmarkKind::kPlane;
    l.plane = Eigen::Vector4d(0, 0, 1, -(0.75 + dz));
    l.hull = {{x, 0, 0.75 + dz}, {x + 1, 0, 0.75 + dz}, {x + 1, 0.8, 0.75 + dz}};
    return l;
  };
  const MapStore::LandmarkMatcher match = [](const slam::Landmark& mine,
                                             const std::vector<slam::Landmark>& stored) {
    return slam::AssociateStoredLandmark(mine, stored, slam::SlamOptions{});
  };
  constexpr int kTables = 12;
  int got[2][kTables];
  std::string errors[2];
  std::atomic<int> ready{0};
  const auto add = [&](MapStore* store, int robot) {
    for (int t = 0; t < kTables; ++t) {
      ++ready;  // both threads at the same table before either adds it
      while (ready.load() < 2 * (t + 1)) std::this_thread::yield();
      auto ids = store->AddLandmarks("office", {table(3.0 * t, 0.01 * robot)}, match);
      if (!ids) {
        errors[robot] = ids.error().message;
        got[robot][t] = -1;
        continue;
      }
      got[robot][t] = ids->front();
    }
  };
  std::thread ta(add, a->get(), 0), tb(add, b->get(), 1);
  ta.join();
  tb.join();
  ASSERT_EQ(errors[0] + errors[1], "");
  for (int t = 0; t < kTables; ++t) EXPECT_EQ(got[0][t], got[1][t]) << "table " << t;
  EXPECT_EQ(Load(**a, "office").size(), static_cast<std::size_t>(kTables));
}

// AddLandmarks merges a matched landmark into its row (the row keeps its id and label); each
// stored landmark is matched once per batch, the next one gets a new id.
TEST_P(MapStoreTest, AddLandmarksMergesAMatchOncePerStoredLandmark) {
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(7)}));
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 7, "Table"));
  const auto first = [](const slam::Landmark&, const std::vector<slam::Landmark>& stored) {
    return stored.empty() ? -1 : 0;
  };
  auto ids = (*db)->AddLandmarks("office", {MakePlane(1), MakePlane(2)}, first);
  ASSERT_TRUE(ids) << ids.error().message;
  ASSERT_EQ(ids->size(), 2u);
  EXPECT_EQ((*ids)[0], 7);
  EXPECT_GT((*ids)[1], 7);
  const auto loaded = Load(**db, "office");
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0].id, 7);
  EXPECT_EQ(loaded[0].label, "Table");
  EXPECT_EQ((*db)->LandmarkRowVersion("office", 7).value(), 3);
  slam::Landmark bad = MakePoint(3);
  bad.observations = -1;
  EXPECT_FALSE((*db)->AddLandmarks("office", {bad}, first));
  EXPECT_EQ(Load(**db, "office").size(), 2u);
}

// Two robots merging their estimates of one plane at once (MergeLandmarks): every merge commits,
// the stored hull holds every vertex either robot contributed, the stored label stays (a robot's
// own label does not replace it), and the row version counts every merge.
TEST_P(MapStoreTest, ConcurrentMergesOfOneLandmarkLoseNeitherHull) {
  DatabaseOptions o;
  o.max_retries = 100;  // the two writers race on every merge
  auto a = Open(o);
  auto b = Open(o);
  ASSERT_TRUE(a && b) << (a ? b.error().message : a.error().message);
  const auto plane_piece = [](double angle) {  // a thin triangle reaching out at `angle`, z = 0.8
    slam::Landmark l;
    l.id = 3;
    l.kind = slam::LandmarkKind::kPlane;
    l.plane = Eigen::Vector4d(0, 0, 1, -0.8);
    const Eigen::Vector3d tip(std::cos(angle), std::sin(angle), 0.8);
    const Eigen::Vector3d side(-0.01 * std::sin(angle), 0.01 * std::cos(angle), 0.0);
    l.hull = {{0, 0, 0.8}, tip, tip + side};
    l.observations = 1;
    return l;
  };
  ASSERT_TRUE((*a)->MergeLandmarks("office", {plane_piece(0.0)}));
  ASSERT_TRUE((*a)->SetLandmarkLabel("office", 3, "Table"));
  constexpr int kWrites = 30;
  std::string errors[2];
  std::vector<Eigen::Vector3d> tips;
  const auto angle = [](int robot, int i) { return 0.1 + robot * M_PI + 3.0 * i / kWrites; };
  for (int robot = 0; robot < 2; ++robot)
    for (int i = 0; i < kWrites; ++i) tips.push_back(plane_piece(angle(robot, i)).hull[1]);
  const auto merge = [&](MapStore* store, int robot) {
    for (int i = 0; i < kWrites; ++i) {
      slam::Landmark l = plane_piece(angle(robot, i));
      l.label = "robot " + std::to_string(robot);
      if (auto s = store->MergeLandmarks("office", {l}); !s) {
        errors[robot] = s.error().message;
        return;
      }
    }
  };
  std::thread ta(merge, a->get(), 0), tb(merge, b->get(), 1);
  ta.join();
  tb.join();
  ASSERT_EQ(errors[0] + errors[1], "");
  const auto loaded = Load(**a, "office");
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(loaded[0].label, "Table");
  std::vector<Eigen::Vector2d> hull;
  for (const auto& v : loaded[0].hull) hull.push_back(v.head<2>());
  for (const auto& tip : tips) {
    EXPECT_LT(mapping::ConvexPolygonDistance2D({tip.head<2>()}, hull), 1e-9)
        << "a contributed vertex is outside the stored hull: " << tip.transpose();
  }
  EXPECT_EQ((*a)->LandmarkRowVersion("office", 3).value(), 2 + 2 * kWrites);
}

// MergeLandmarks checks its batch as SaveLandmarks does and writes nothing on a bad one.
TEST_P(MapStoreTest, InvalidMergeBatchChangesNothing) {
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  ASSERT_TRUE((*db)->MergeLandmarks("office", {MakePlane(1)}));
  slam::Landmark bad = MakePoint(2);
  bad.observations = -1;
  const auto st = (*db)->MergeLandmarks("office", {MakePlane(1), bad});
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
  EXPECT_FALSE((*db)->MergeLandmarks("", {MakePlane(1)}));
  EXPECT_EQ((*db)->LandmarkRowVersion("office", 1).value(), 1);
  EXPECT_EQ(Load(**db, "office").size(), 1u);
}

// Two connections write the same two landmarks in opposite orders, each batch one transaction.
// PostgreSQL then detects deadlocks between them and aborts one side; that transaction is run
// again, so every batch commits whole and none is lost.
TEST_P(MapStoreTest, ConcurrentBatchesInOppositeOrdersAllCommit) {
  DatabaseOptions o;
  o.max_retries = 100;
  auto a = Open(o);
  auto b = Open(o);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE((*a)->SaveLandmarks("office", {MakePlane(1), MakePlane(2)}));
  constexpr int kBatches = 20;
  std::atomic<int> failed{0};
  const auto writer = [&](MapStore* db, std::vector<int> order, int base) {
    for (int i = 0; i < kBatches; ++i) {
      std::vector<slam::Landmark> batch;
      for (int id : order) {
        batch.push_back(MakePlane(id));
        batch.back().observations = base + i;
      }
      if (!db->SaveLandmarks("office", batch)) ++failed;
    }
  };
  std::thread ta(writer, a->get(), std::vector<int>{1, 2}, 0);
  std::thread tb(writer, b->get(), std::vector<int>{2, 1}, 1000);
  ta.join();
  tb.join();
  EXPECT_EQ(failed.load(), 0);
  auto loaded = Load(**a, "office");
  ASSERT_EQ(loaded.size(), 2u);
  // Both rows were last written by the same batch (each batch is atomic).
  EXPECT_EQ(loaded[0].observations, loaded[1].observations);
  for (int id : {1, 2}) EXPECT_EQ((*a)->LandmarkRowVersion("office", id).value(), 1 + 2 * kBatches);
}

// A change committed through one connection (robot A) reaches another connection's feed
// (robot B), which then reads the new label; a rolled-back write notifies nobody. SQLite has no
// feed: only one process writes its file.
TEST_P(MapStoreTest, CommittedChangesReachTheOtherConnectionsFeed) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a && b);
  auto feed = (*b)->WatchLandmarks();
  ASSERT_TRUE(feed) << feed.error().message;
  if (GetParam() == Backend::kSqlite) {
    EXPECT_EQ(*feed, nullptr);
    return;
  }
  ASSERT_NE(*feed, nullptr);
  ASSERT_TRUE((*a)->SaveLandmarks("joe's office", {MakePlane(7), MakeLine(8)}));
  ASSERT_TRUE((*a)->SetLandmarkLabel("joe's office", 7, "Table"));
  // A batch failing in the database after its first row was written and notified.
  ASSERT_TRUE(RawPostgres(
      "CREATE FUNCTION fail_99() RETURNS trigger LANGUAGE plpgsql AS $$ BEGIN "
      "IF NEW.id = 99 THEN RAISE EXCEPTION 'injected failure'; END IF; RETURN NEW; END $$; "
      "CREATE TRIGGER fail_99 BEFORE INSERT ON landmarks FOR EACH ROW EXECUTE FUNCTION fail_99()"));
  const auto failed = (*a)->SaveLandmarks("joe's office", {MakePoint(10), MakePoint(99)});
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().message.find("injected failure"), std::string::npos)
      << failed.error().message;
  ASSERT_TRUE((*a)->SaveLandmarks("joe's office", {}, {8}));
  // Commit order: the batch (7, 8), the label (7), the removal (8). Each Wait is bounded; the
  // count of waits bounds the test, not the clock.
  std::vector<LandmarkChange> seen;
  for (int i = 0; i < 30 && seen.size() < 4; ++i) {
    auto got = (*feed)->Wait(1.0);
    ASSERT_TRUE(got) << got.error().message;
    seen.insert(seen.end(), got->begin(), got->end());
  }
  ASSERT_EQ(seen.size(), 4u);
  const std::vector<int> ids = {seen[0].id, seen[1].id, seen[2].id, seen[3].id};
  EXPECT_EQ(ids, (std::vector<int>{7, 8, 7, 8}));
  for (const auto& c : seen) EXPECT_EQ(c.world, "joe's office");
  auto more = (*feed)->Wait(0.2);
  ASSERT_TRUE(more);
  EXPECT_TRUE(more->empty());  // the rolled-back batch (10, 99) sent nothing
  auto loaded = Load(**b, "joe's office");
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(loaded[0].label, "Table");
  EXPECT_FALSE((*feed)->Wait(-1.0));
}

// PostgreSQL's migrations are versioned like SQLite's: a failing migration leaves the database
// at the previous version with nothing of it applied, and a newer database is refused.
TEST_P(MapStoreTest, PostgresMigrationFailureAndNewerSchema) {
  if (GetParam() != Backend::kPostgres) GTEST_SKIP() << "SQLite's are tested in database_test";
  std::vector<Migration> broken(PostgresMigrations().begin(), PostgresMigrations().end());
  broken.push_back({kSchemaVersion + 1, "broken", "CREATE TABLE half (x INTEGER); SELECT 1/0;"});
  auto db = PgDatabase::OpenWithMigrations(location_, {}, broken);
  ASSERT_FALSE(db);
  EXPECT_NE(db.error().message.find("migration " + std::to_string(kSchemaVersion + 1)),
            std::string::npos)
      << db.error().message;
  EXPECT_EQ(CountRows("half"), -1);  // rolled back with its version bump
  auto current = Open();
  ASSERT_TRUE(current) << current.error().message;
  EXPECT_EQ((*current)->schema_version(), kSchemaVersion);
  (*current)->Close();
  broken.back().sql = "CREATE TABLE later (x INTEGER);";
  auto newer = PgDatabase::OpenWithMigrations(location_, {}, broken);
  ASSERT_TRUE(newer) << newer.error().message;
  EXPECT_EQ((*newer)->schema_version(), kSchemaVersion + 1);
  (*newer)->Close();
  auto refused = Open();
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::kFailedPrecondition) << refused.error().message;
}

TEST_P(MapStoreTest, MapRoundTripIsExact) {
  auto db = Open();
  ASSERT_TRUE(db);
  auto none = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_value());
  EXPECT_FALSE((*db)->MapUpdatedAt("office")->has_value());

  const OccupancyGrid g = MakeGrid(123, 77, 1);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", g));
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded) << loaded.error().message;
  ASSERT_TRUE(loaded->has_value());
  ExpectSameGrid(**loaded, g);
  EXPECT_TRUE((*db)->MapUpdatedAt("office")->has_value());
  // Other worlds are independent.
  EXPECT_FALSE((*db)->LoadOccupancyMap("lab")->has_value());
}

TEST_P(MapStoreTest, SaveReplacesExistingMap) {
  auto db = Open();
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", MakeGrid(10, 10, 1)));
  const OccupancyGrid g2 = MakeGrid(20, 5, 2);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", g2));
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g2);
}

TEST_P(MapStoreTest, EmptyGridRoundTrips) {
  auto db = Open();
  ASSERT_TRUE(db);
  OccupancyGrid g;
  ASSERT_TRUE((*db)->SaveOccupancyMap("empty", g));
  auto loaded = (*db)->LoadOccupancyMap("empty");
  ASSERT_TRUE(loaded && loaded->has_value()) << (loaded ? "" : loaded.error().message);
  ExpectSameGrid(**loaded, g);
}

TEST_P(MapStoreTest, InvalidGridIsRejectedAndKeepsOldData) {
  auto db = Open();
  ASSERT_TRUE(db);
  const OccupancyGrid good = MakeGrid(8, 4, 3);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", good));

  OccupancyGrid bad = good;
  bad.cells.pop_back();
  EXPECT_EQ((*db)->SaveOccupancyMap("office", bad).error().code, ErrorCode::kInvalidArgument);
  bad = good;
  bad.resolution = 0.0;
  EXPECT_EQ((*db)->SaveOccupancyMap("office", bad).error().code, ErrorCode::kInvalidArgument);
  bad = good;
  bad.origin.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ((*db)->SaveOccupancyMap("office", bad).error().code, ErrorCode::kInvalidArgument);
  bad = good;
  bad.width = -8;
  bad.height = -4;
  EXPECT_EQ((*db)->SaveOccupancyMap("office", bad).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ((*db)->SaveOccupancyMap("", good).error().code, ErrorCode::kInvalidArgument);

  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, good);
}

TEST_P(MapStoreTest, TwoConnectionsSeeEachOthersCommits) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a && b);
  const OccupancyGrid g = MakeGrid(7, 9, 8);
  ASSERT_TRUE((*a)->SaveOccupancyMap("office", g));
  auto loaded = (*b)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g);
}

TEST_P(MapStoreTest, LandmarkRoundTripIsExact) {
  auto db = Open();
  ASSERT_TRUE(db);
  EXPECT_TRUE(Load(**db, "office").empty());
  // Saved out of id order; loaded ordered by id.
  const std::vector<slam::Landmark> in = {MakePoint(7), MakePlane(2), MakeLine(5)};
  ASSERT_TRUE((*db)->SaveLandmarks("office", in));
  const auto out = Load(**db, "office");
  ExpectSameLandmarks(out, {in[1], in[2], in[0]});
  ASSERT_EQ(out.size(), 3u);
  EXPECT_TRUE(std::signbit(out[0].hull[1].z()));           // -0.0 survives
  EXPECT_EQ(out[0].hull[1].y(), 4.9406564584124654e-324);  // denormal survives
  // A plane with an empty hull, and other worlds are independent.
  slam::Landmark bare = MakePlane(0);
  bare.hull.clear();
  bare.covariance_diag.resize(0);
  ASSERT_TRUE((*db)->SaveLandmarks("lab", {bare}));
  ExpectSameLandmarks(Load(**db, "lab"), {bare});
  EXPECT_EQ(Load(**db, "office").size(), 3u);
  EXPECT_EQ((*db)->LoadLandmarks("").error().code, ErrorCode::kInvalidArgument);
}

TEST_P(MapStoreTest, LandmarkUpsertUpdatesAndRemoves) {
  auto db = Open();
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1), MakeLine(2), MakePoint(3)}));
  ASSERT_TRUE((*db)->SaveLandmarks("lab", {MakePlane(1)}));

  slam::Landmark grown = MakePlane(1);
  grown.hull.push_back({9.0, 9.5, 0.7});
  grown.plane[3] = -4.25;
  grown.covariance_diag *= 0.5;
  grown.last_seen = 200.0;
  grown.observations = 40;
  slam::Landmark moved = MakeLine(2);
  moved.line_to = Eigen::Vector2d(8.0, -8.0);
  // Update 1 and 2, add 4, remove 3 and a never-stored id.
  ASSERT_TRUE((*db)->SaveLandmarks("office", {grown, moved, MakePoint(4)}, {3, 1000}));
  ExpectSameLandmarks(Load(**db, "office"), {grown, moved, MakePoint(4)});
  // Removal only.
  ASSERT_TRUE((*db)->SaveLandmarks("office", {}, {2, 4}));
  ExpectSameLandmarks(Load(**db, "office"), {grown});
  // The other world's landmark 1 is untouched.
  ExpectSameLandmarks(Load(**db, "lab"), {MakePlane(1)});
  // A landmark may change kind; the old kind's columns are cleared.
  slam::Landmark now_point = MakePoint(1);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {now_point}));
  ExpectSameLandmarks(Load(**db, "office"), {now_point});
}

// A read of given ids: those stored, ordered by id, with their object models; other worlds'
// landmarks of the same id are not included.
TEST_P(MapStoreTest, LoadLandmarksByIdReadsOnlyThoseStored) {
  auto db = Open();
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1), MakeLine(2), MakeObject(3)}));
  ASSERT_TRUE((*db)->SaveLandmarks("lab", {MakePoint(4)}));
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "Table"));
  auto some = (*db)->LoadLandmarksById("office", {3, 1, 4, 99, 1});
  ASSERT_TRUE(some) << some.error().message;
  slam::Landmark labeled = MakePlane(1);
  labeled.label = "Table";
  ExpectSameLandmarks(*some, {labeled, MakeObject(3)});
  auto none = (*db)->LoadLandmarksById("office", {});
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->empty());
  EXPECT_FALSE((*db)->LoadLandmarksById("", {1}));
}

TEST_P(MapStoreTest, InvalidLandmarkBatchChangesNothing) {
  auto db = Open();
  ASSERT_TRUE(db);
  const std::vector<slam::Landmark> initial = {MakePlane(1), MakeLine(2)};
  ASSERT_TRUE((*db)->SaveLandmarks("office", initial));

  slam::Landmark update = MakePlane(1);
  update.observations = 99;
  const auto expect_rejected = [&](const slam::Landmark& bad, const char* what) {
    SCOPED_TRACE(what);
    auto s = (*db)->SaveLandmarks("office", {update, MakePoint(3), bad}, {2});
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument) << s.error().message;
    ExpectSameLandmarks(Load(**db, "office"), initial);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  slam::Landmark b = MakePlane(4);
  b.plane[2] = nan;
  expect_rejected(b, "nan plane");
  b = MakePlane(4);
  b.hull[1].x() = inf;
  expect_rejected(b, "inf hull vertex");
  b = MakePlane(4);
  b.covariance_diag = Eigen::Vector3d(1, 1, 1);
  expect_rejected(b, "plane covariance of size 3");
  b = MakeLine(4);
  b.covariance_diag[1] = nan;
  expect_rejected(b, "nan covariance");
  b = MakeLine(4);
  b.line_alpha = inf;
  expect_rejected(b, "inf line");
  b = MakeLine(4);
  b.hull = {{0, 0, 0}};
  expect_rejected(b, "line with a hull");
  b = MakePoint(4);
  b.point.z() = nan;
  expect_rejected(b, "nan point");
  b = MakePoint(4);
  b.last_seen = nan;
  expect_rejected(b, "nan stamp");
  b = MakePoint(4);
  b.observations = -1;
  expect_rejected(b, "negative observations");
  b = MakePoint(-4);
  expect_rejected(b, "negative id");
  b = MakePoint(3);
  expect_rejected(b, "duplicate id in the batch");
  b = MakePoint(2);
  expect_rejected(b, "id both saved and removed");
  b = MakePoint(4);
  b.label = " padded ";
  expect_rejected(b, "untrimmed label");
  b = MakePoint(4);
  b.label = "bad \xff utf8";
  expect_rejected(b, "invalid utf-8 label");
  b = MakePlane(4);
  b.hull.assign(100001, Eigen::Vector3d(1, 2, 3));
  expect_rejected(b, "huge hull");

  EXPECT_EQ((*db)->SaveLandmarks("", {MakePoint(4)}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ((*db)->SaveLandmarks("office", {}, {-1}).error().code, ErrorCode::kInvalidArgument);
  ExpectSameLandmarks(Load(**db, "office"), initial);
}

TEST_P(MapStoreTest, LandmarkLabels) {
  auto db = Open();
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1), MakePoint(2)}));

  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "  \tkitchen table \n"));
  EXPECT_EQ(Load(**db, "office")[0].label, "kitchen table");
  const std::string utf8 =
      "B\xc3\xbcro \xe2\x80\x94 \xe4\xbc\x9a\xe8\xad\xb0\xe5\xae\xa4 \xf0\x9f\x9a\xaa";
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 2, utf8));
  EXPECT_EQ(Load(**db, "office")[1].label, utf8);
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 2, std::string(128, 'x')));
  EXPECT_EQ(Load(**db, "office")[1].label, std::string(128, 'x'));

  EXPECT_EQ((*db)->SetLandmarkLabel("office", 3, "desk").error().code, ErrorCode::kNotFound);
  EXPECT_EQ((*db)->SetLandmarkLabel("lab", 1, "desk").error().code, ErrorCode::kNotFound);
  for (const std::string& bad :
       {std::string(""), std::string(" \t\n "), std::string(129, 'x'), std::string("\xff"),
        std::string("\xc0\xaf"), std::string("a\xe2\x80"), std::string("\xed\xa0\x80"),
        std::string("tab\there"), std::string("nul\0x", 5)}) {
    EXPECT_EQ((*db)->SetLandmarkLabel("office", 1, bad).error().code, ErrorCode::kInvalidArgument)
        << bad;
  }
  EXPECT_EQ((*db)->SetLandmarkLabel("", 1, "desk").error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(Load(**db, "office")[0].label, "kitchen table");

  // Removing a label: the landmark stays, unlabeled; unknown ids are kNotFound.
  ASSERT_TRUE((*db)->ClearLandmarkLabel("office", 2));
  EXPECT_EQ(Load(**db, "office")[1].label, "");
  EXPECT_EQ(Load(**db, "office").size(), 2u);
  EXPECT_TRUE((*db)->ClearLandmarkLabel("office", 2));  // already unlabeled: fine
  EXPECT_EQ((*db)->ClearLandmarkLabel("office", 3).error().code, ErrorCode::kNotFound);
  EXPECT_EQ((*db)->ClearLandmarkLabel("", 1).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(Load(**db, "office")[0].label, "kitchen table");

  // A SLAM save (empty label) keeps the user's label; a non-empty label replaces it.
  slam::Landmark again = MakePlane(1);
  again.observations = 50;
  ASSERT_TRUE((*db)->SaveLandmarks("office", {again}));
  auto loaded = Load(**db, "office");
  EXPECT_EQ(loaded[0].label, "kitchen table");
  EXPECT_EQ(loaded[0].observations, 50);
  again.label = "dining table";
  ASSERT_TRUE((*db)->SaveLandmarks("office", {again}));
  EXPECT_EQ(Load(**db, "office")[0].label, "dining table");
}

TEST_P(MapStoreTest, DoorSignRoundTripKeepsPointTextAndLabel) {
  auto db = Open();
  ASSERT_TRUE(db);
  slam::Landmark l = MakePoint(4);
  l.kind = slam::LandmarkKind::kDoorSign;
  l.text = "214 Robotics Lab";
  l.label = "214 Robotics Lab";
  l.covariance_diag = Eigen::Vector3d(1e-4, 2e-4, 3e-4);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {l}));
  auto out = Load(**db, "office");
  ASSERT_EQ(out.size(), 1u);
  ExpectSameLandmark(out[0], l);
  EXPECT_EQ(out[0].text, "214 Robotics Lab");
  // A user label does not change the text; a text on another kind is refused.
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 4, "Lab"));
  out = Load(**db, "office");
  EXPECT_EQ(out[0].label, "Lab");
  EXPECT_EQ(out[0].text, "214 Robotics Lab");
  slam::Landmark p = MakePoint(5);
  p.text = "x";
  EXPECT_EQ((*db)->SaveLandmarks("office", {p}).error().code, ErrorCode::kInvalidArgument);
}

TEST_P(MapStoreTest, ClosedStoreLandmarkCallsFail) {
  auto db = Open();
  ASSERT_TRUE(db);
  (*db)->Close();
  EXPECT_EQ((*db)->SaveLandmarks("office", {MakePlane(1)}).error().code,
            ErrorCode::kFailedPrecondition);
  EXPECT_EQ((*db)->LoadLandmarks("office").error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ((*db)->SetLandmarkLabel("office", 1, "x").error().code, ErrorCode::kFailedPrecondition);
}

TEST_P(MapStoreTest, ObjectLandmarkRoundTripsWithItsModelAndIsRemovedWithIt) {
  auto db = Open();
  ASSERT_TRUE(db) << db.error().message;
  const slam::Landmark obj = MakeObject(1000000);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1), obj}));
  auto loaded = (*db)->LoadLandmarks("office");
  ASSERT_TRUE(loaded) << loaded.error().message;
  ASSERT_EQ(loaded->size(), 2u);
  const slam::Landmark& l = (*loaded)[1];
  EXPECT_EQ(l.kind, slam::LandmarkKind::kObject);
  EXPECT_EQ(l.id, 1000000);
  EXPECT_EQ(l.label, "Can");
  EXPECT_EQ(l.point, obj.point);
  ASSERT_NE(l.object, nullptr);
  EXPECT_EQ((*loaded)[0].object, nullptr);
  const auto& a = *l.object;
  const auto& b = *obj.object;
  EXPECT_EQ(a.descriptors, b.descriptors);
  EXPECT_EQ(a.descriptor_rows, b.descriptor_rows);
  EXPECT_EQ(a.descriptor_cols, b.descriptor_cols);
  EXPECT_EQ(a.image_width, 640);
  EXPECT_EQ(a.image_height, 480);
  EXPECT_EQ(a.roi.u0, b.roi.u0);
  EXPECT_EQ(a.roi.v1, b.roi.v1);
  EXPECT_EQ(a.min, b.min);
  EXPECT_EQ(a.max, b.max);
  EXPECT_EQ(a.centroid, obj.point);
  EXPECT_EQ(a.stamp, b.stamp);
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  for (size_t k = 0; k < a.keypoints.size(); ++k) {
    EXPECT_EQ(a.keypoints[k].x, b.keypoints[k].x);
    EXPECT_EQ(a.keypoints[k].y, b.keypoints[k].y);
    EXPECT_EQ(a.keypoints[k].size, b.keypoints[k].size);
    EXPECT_EQ(a.keypoints[k].angle, b.keypoints[k].angle);
    EXPECT_EQ(a.keypoints[k].response, b.keypoints[k].response);
    EXPECT_EQ(a.keypoints[k].octave, b.keypoints[k].octave);
  }
  // Labels change like any landmark's.
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1000000, "Coke Can"));
  EXPECT_EQ(Load(**db, "office")[1].label, "Coke Can");
  // Removing the landmark removes its model (ON DELETE CASCADE).
  ASSERT_TRUE((*db)->SaveLandmarks("office", {}, {1000000}));
  EXPECT_EQ(Load(**db, "office").size(), 1u);
  (*db)->Close();
  EXPECT_EQ(CountRows("object_models"), 0);
}

TEST_P(MapStoreTest, InvalidObjectLandmarksAreRejectedBeforeWriting) {
  auto db = Open();
  ASSERT_TRUE(db);
  slam::Landmark no_model = MakeObject(5);
  no_model.object.reset();
  EXPECT_EQ((*db)->SaveLandmarks("office", {MakePlane(1), no_model}).error().code,
            ErrorCode::kInvalidArgument);
  slam::Landmark bad = MakeObject(5);
  auto m = std::make_shared<semantic_map::ObjectModel>(*bad.object);
  m->descriptors.pop_back();
  bad.object = m;
  EXPECT_EQ((*db)->SaveLandmarks("office", {bad}).error().code, ErrorCode::kInvalidArgument);
  slam::Landmark plane_with_model = MakePlane(2);
  plane_with_model.object = MakeObject(2).object;
  EXPECT_EQ((*db)->SaveLandmarks("office", {plane_with_model}).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_TRUE(Load(**db, "office").empty());  // nothing written
}

}  // namespace
}  // namespace semnav::storage
