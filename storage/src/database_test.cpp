#include "semnav/storage/database.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "semnav/storage/migrations.h"
#include "sqlite_util.h"
#include "store_test_support.h"

namespace semnav::storage {
namespace {

namespace fs = std::filesystem;

class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("semnav_storage_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name = "semnav.db") const { return (dir_ / name).string(); }

  // Raw SQL against a closed database file, bypassing the Database class.
  static void RawExec(const std::string& path, const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "");
    sqlite3_free(err);
    sqlite3_close(db);
  }

  fs::path dir_;
};

TEST(DatabaseOptionsTest, Validate) {
  EXPECT_TRUE(DatabaseOptions{}.Validate());
  DatabaseOptions o;
  o.busy_timeout = -1.0;
  EXPECT_FALSE(o.Validate());
  o.busy_timeout = std::nan("");
  EXPECT_FALSE(o.Validate());
}

TEST_F(DatabaseTest, CreatesFileAndParentDirectories) {
  const std::string path = (dir_ / "a" / "b" / "robot.db").string();
  auto db = Database::Open(path);
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_TRUE(fs::exists(path));
  EXPECT_EQ((*db)->path(), path);
  EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
  auto created = (*db)->GetMeta("created_at");
  ASSERT_TRUE(created);
  ASSERT_TRUE(created->has_value());
  EXPECT_FALSE((*created)->empty());
  auto version = (*db)->GetMeta("semnav_version");
  ASSERT_TRUE(version && version->has_value());
}

TEST_F(DatabaseTest, MissingFileWithoutCreateIsNotFound) {
  DatabaseOptions o;
  o.create_if_missing = false;
  auto db = Database::Open(Path(), o);
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(fs::exists(Path()));
}

TEST_F(DatabaseTest, BadArgumentsAreErrors) {
  EXPECT_EQ(Database::Open("").error().code, ErrorCode::kInvalidArgument);
  DatabaseOptions o;
  o.busy_timeout = -5;
  EXPECT_EQ(Database::Open(Path(), o).error().code, ErrorCode::kInvalidArgument);
  fs::create_directories(dir_ / "adir");
  auto db = Database::Open((dir_ / "adir").string());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kIo);
}

TEST_F(DatabaseTest, UnwritableLocationIsIo) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "file") << "x";
  // The parent "directory" is a regular file: creating it must fail cleanly.
  auto db = Database::Open((dir_ / "file" / "robot.db").string());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kIo);
}

TEST_F(DatabaseTest, WalModeIsOn) {
  auto db = Database::Open(Path());
  ASSERT_TRUE(db);
  auto mode = (*db)->JournalMode();
  ASSERT_TRUE(mode);
  EXPECT_EQ(*mode, "wal");
  auto ok = (*db)->IntegrityCheck();
  ASSERT_TRUE(ok);
  EXPECT_EQ(*ok, "ok");
}

TEST_F(DatabaseTest, ReopenKeepsData) {
  const OccupancyGrid g = MakeGrid(64, 48, 4);
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    ASSERT_TRUE((*db)->SaveOccupancyMap("office", g));
  }  // destructor checkpoints and closes
  EXPECT_FALSE(fs::exists(Path() + "-wal") && fs::file_size(Path() + "-wal") > 0);
  DatabaseOptions o;
  o.create_if_missing = false;
  auto db = Database::Open(Path(), o);
  ASSERT_TRUE(db) << db.error().message;
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g);
}

TEST_F(DatabaseTest, ClosedDatabaseReturnsErrors) {
  auto db = Database::Open(Path());
  ASSERT_TRUE(db);
  (*db)->Close();
  (*db)->Close();  // idempotent
  EXPECT_FALSE((*db)->is_open());
  EXPECT_EQ((*db)->SaveOccupancyMap("x", MakeGrid(2, 2, 0)).error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ((*db)->LoadOccupancyMap("x").error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ((*db)->IntegrityCheck().error().code, ErrorCode::kFailedPrecondition);
}

TEST_F(DatabaseTest, MigrationsFromEmptyDatabaseAndIdempotentReopen) {
  // A pre-existing, valid but empty SQLite file (user_version 0).
  fs::create_directories(dir_);
  RawExec(Path(), "PRAGMA user_version = 0;");
  std::string created_at;
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
    created_at = **(*db)->GetMeta("created_at");
  }
  for (int i = 0; i < 3; ++i) {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
    // Migrations did not run again: created_at is unchanged.
    EXPECT_EQ(**(*db)->GetMeta("created_at"), created_at);
  }
}

TEST(MigrationsTest, ListIsContiguous) {
  const auto ms = Migrations();
  ASSERT_EQ(static_cast<int>(ms.size()), kSchemaVersion);
  for (size_t i = 0; i < ms.size(); ++i) {
    EXPECT_EQ(ms[i].version, static_cast<int>(i) + 1);
    EXPECT_NE(ms[i].sql, nullptr);
  }
}

TEST_F(DatabaseTest, FailingMigrationRollsBackToPreviousVersion) {
  sqlite3* db = nullptr;
  fs::create_directories(dir_);
  ASSERT_EQ(sqlite3_open(Path().c_str(), &db), SQLITE_OK);
  const Migration ms[] = {
      {1, "ok", "CREATE TABLE a (x INTEGER);"},
      {2, "broken", "CREATE TABLE b (y INTEGER); THIS IS NOT SQL;"},
  };
  auto v = internal::ApplyMigrations(db, ms);
  ASSERT_FALSE(v);
  auto now = internal::UserVersion(db);
  ASSERT_TRUE(now);
  EXPECT_EQ(*now, 1);
  // Table b from the failed migration must not exist; table a must.
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT name FROM sqlite_master WHERE type='table' ORDER BY name", -1, &st, nullptr), SQLITE_OK);
  std::vector<std::string> names;
  while (sqlite3_step(st) == SQLITE_ROW) names.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  sqlite3_finalize(st);
  EXPECT_EQ(names, std::vector<std::string>{"a"});
  // Fixing the migration and re-running continues from version 1.
  const Migration fixed[] = {ms[0], {2, "fixed", "CREATE TABLE b (y INTEGER);"}};
  auto v2 = internal::ApplyMigrations(db, fixed);
  ASSERT_TRUE(v2) << v2.error().message;
  EXPECT_EQ(*v2, 2);
  sqlite3_close(db);
}

TEST_F(DatabaseTest, NewerSchemaIsRefusedAndUntouched) {
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    ASSERT_TRUE((*db)->SaveOccupancyMap("office", MakeGrid(5, 5, 5)));
  }
  RawExec(Path(), "PRAGMA user_version = " + std::to_string(kSchemaVersion + 1) + ";");
  auto db = Database::Open(Path());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(db.error().message.find("newer"), std::string::npos) << db.error().message;
  // The data is still there once the version is put back.
  RawExec(Path(), "PRAGMA user_version = " + std::to_string(kSchemaVersion) + ";");
  auto again = Database::Open(Path());
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_TRUE((*again)->LoadOccupancyMap("office")->has_value());
}

TEST_F(DatabaseTest, GarbageFileIsCorruptAndNotOverwritten) {
  fs::create_directories(dir_);
  std::string garbage(8192, '\0');
  std::mt19937 rng(42);
  for (char& c : garbage) c = static_cast<char>(rng());
  { std::ofstream(Path(), std::ios::binary) << garbage; }
  auto db = Database::Open(Path());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kCorrupt) << db.error().message;
  std::ifstream in(Path(), std::ios::binary);
  std::string after((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(after, garbage);
}

TEST_F(DatabaseTest, ShortTextFileIsCorrupt) {
  fs::create_directories(dir_);
  { std::ofstream(Path()) << "this is not a database\n"; }
  auto db = Database::Open(Path());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kCorrupt) << db.error().message;
}

TEST_F(DatabaseTest, DamagedPagesFailIntegrityCheck) {
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    for (int i = 0; i < 20; ++i) {
      std::string name = std::to_string(i);
      name.insert(name.begin(), 'w');  // (not "w" + ...: GCC 12 -Wrestrict false positive)
      ASSERT_TRUE((*db)->SaveOccupancyMap(name, MakeGrid(40, 40, i)));
    }
  }
  // Scribble over the second half of the file, keeping the header (page 1) intact.
  const auto size = fs::file_size(Path());
  ASSERT_GT(size, 8192u);
  {
    std::fstream f(Path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(4096);
    std::mt19937 rng(7);
    for (std::uintmax_t i = 4096; i < size; ++i) f.put(static_cast<char>(rng()));
  }
  auto db = Database::Open(Path());
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kCorrupt) << db.error().message;
}

TEST_F(DatabaseTest, BlobSizeMismatchIsCorrupt) {
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    ASSERT_TRUE((*db)->SaveOccupancyMap("office", MakeGrid(10, 10, 6)));
  }
  RawExec(Path(), "UPDATE maps SET width = 11 WHERE world = 'office';");
  auto db = Database::Open(Path());
  ASSERT_TRUE(db) << db.error().message;
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_FALSE(loaded);
  EXPECT_EQ(loaded.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(loaded.error().message.find("expected width*height"), std::string::npos);
}

TEST_F(DatabaseTest, LandmarkBatchFailingInSqliteRollsBack) {
  const std::vector<slam::Landmark> initial = {MakePlane(1), MakeLine(2)};
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    ASSERT_TRUE((*db)->SaveLandmarks("office", initial));
  }
  // A trigger makes the third row of the batch fail after the first rows were written.
  RawExec(Path(),
          "CREATE TRIGGER fail_99 BEFORE INSERT ON landmarks WHEN NEW.id = 99 "
          "BEGIN SELECT RAISE(ABORT, 'injected failure'); END;");
  auto db = Database::Open(Path());
  ASSERT_TRUE(db) << db.error().message;
  slam::Landmark update = MakePlane(1);
  update.observations = 1234;
  auto s = (*db)->SaveLandmarks("office", {update, MakePoint(5), MakePoint(99)}, {2});
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("injected failure"), std::string::npos) << s.error().message;
  ExpectSameLandmarks(Load(**db, "office"), initial);
  // The connection is usable afterwards (no transaction left open).
  ASSERT_TRUE((*db)->SaveLandmarks("office", {update}, {2}));
  ExpectSameLandmarks(Load(**db, "office"), {update});
}

// Label writes take the write lock up front (BEGIN IMMEDIATE): while another connection holds
// it past the busy timeout the write is kUnavailable and changes nothing; once the lock is
// released the same write succeeds and a reader sees it.
TEST_F(DatabaseTest, LabelWriteWaitsForTheWriteLockThenFailsCleanly) {
  DatabaseOptions fast;
  fast.busy_timeout = 0.05;
  auto db = Database::Open(Path(), fast);
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1)}));
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "kitchen"));

  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(Path().c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  auto busy = (*db)->SetLandmarkLabel("office", 1, "pantry");
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, ErrorCode::kUnavailable) << busy.error().message;
  EXPECT_EQ((*db)->ClearLandmarkLabel("office", 1).error().code, ErrorCode::kUnavailable);
  EXPECT_EQ((*db)->SaveOccupancyMap("office", MakeGrid(3, 3, 1)).error().code,
            ErrorCode::kUnavailable);
  EXPECT_EQ(Load(**db, "office")[0].label, "kitchen");  // reads are not blocked (WAL)
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);

  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "pantry"));
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(other, "SELECT label FROM landmarks WHERE id = 1", -1, &st, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "pantry");
  sqlite3_finalize(st);
  sqlite3_close(other);
  // The failed writes left no transaction open on the connection.
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "larder"));
  EXPECT_EQ((*db)->QuickCheck().value_or("?"), "ok");
  EXPECT_EQ((*db)->IntegrityCheck().value_or("?"), "ok");
  EXPECT_TRUE((*db)->Close());
}

// Both startup checks refuse a file whose table pages were overwritten, naming the file and the
// check; kNone opens it (for salvage tools).
TEST_F(DatabaseTest, StartupCheckModes) {
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    std::vector<slam::Landmark> many;
    for (int i = 0; i < 200; ++i) many.push_back(MakePlane(i));
    ASSERT_TRUE((*db)->SaveLandmarks("office", many));
  }
  const auto size = fs::file_size(Path());
  ASSERT_GT(size, 4u * 4096u);
  {
    std::fstream f(Path(), std::ios::in | std::ios::out | std::ios::binary);
    std::mt19937 rng(3);
    for (std::uintmax_t page = 2; page * 4096 < size; page += 2) {
      f.seekp(static_cast<std::streamoff>(page * 4096 + 100));
      for (int i = 0; i < 512; ++i) f.put(static_cast<char>(rng()));
    }
  }
  for (StartupCheck check : {StartupCheck::kQuick, StartupCheck::kFull}) {
    DatabaseOptions o;
    o.startup_check = check;
    auto db = Database::Open(Path(), o);
    ASSERT_FALSE(db);
    EXPECT_EQ(db.error().code, ErrorCode::kCorrupt) << db.error().message;
    EXPECT_NE(db.error().message.find(Path()), std::string::npos) << db.error().message;
    EXPECT_NE(
        db.error().message.find(check == StartupCheck::kQuick ? "quick_check" : "integrity_check"),
        std::string::npos)
        << db.error().message;
  }
  DatabaseOptions none;
  none.startup_check = StartupCheck::kNone;
  auto db = Database::Open(Path(), none);
  ASSERT_TRUE(db) << db.error().message;
  auto quick = (*db)->QuickCheck();
  ASSERT_TRUE(quick);
  EXPECT_NE(*quick, "ok");
}

TEST_F(DatabaseTest, ReopenKeepsLandmarks) {
  const std::vector<slam::Landmark> in = {MakePlane(1), MakeLine(2), MakePoint(3)};
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
    ASSERT_TRUE((*db)->SaveLandmarks("office", in));
    ASSERT_TRUE((*db)->SetLandmarkLabel("office", 1, "table"));
  }
  DatabaseOptions o;
  o.create_if_missing = false;
  auto db = Database::Open(Path(), o);
  ASSERT_TRUE(db) << db.error().message;
  auto expected = in;
  expected[0].label = "table";
  ExpectSameLandmarks(Load(**db, "office"), expected);
  EXPECT_EQ(*(*db)->IntegrityCheck(), "ok");
}

TEST_F(DatabaseTest, MigratesVersion1FileToLandmarks) {
  // A file written by a v1 build: exactly migration 1, plus a stored map.
  fs::create_directories(dir_);
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(Path().c_str(), &raw), SQLITE_OK);
    auto v = internal::ApplyMigrations(raw, Migrations().first(1));
    ASSERT_TRUE(v) << v.error().message;
    EXPECT_EQ(*v, 1);
    sqlite3_close(raw);
  }
  RawExec(Path(),
          "INSERT INTO maps VALUES ('office', 0.05, -3.25, 1.125, 2, 2, X'0064FF25', "
          "'2024-01-01T00:00:00.000Z');");
  std::string created_at;
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(Path().c_str(), &raw), SQLITE_OK);
    EXPECT_EQ(*internal::UserVersion(raw), 1);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT value FROM meta WHERE key = 'created_at'", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    created_at = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_close(raw);
  }

  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
    EXPECT_EQ(**(*db)->GetMeta("created_at"), created_at);  // v1 did not run again
    auto map = (*db)->LoadOccupancyMap("office");
    ASSERT_TRUE(map && map->has_value());
    EXPECT_EQ((*map)->cells, (std::vector<std::int8_t>{0, 100, -1, 37}));
    EXPECT_EQ(**(*db)->MapUpdatedAt("office"), "2024-01-01T00:00:00.000Z");
    EXPECT_TRUE(Load(**db, "office").empty());
    ASSERT_TRUE((*db)->SaveLandmarks("office", {MakePlane(1)}));
    ExpectSameLandmarks(Load(**db, "office"), {MakePlane(1)});
  }
  // The table and its index exist and are STRICT.
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(Path().c_str(), &raw), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(raw,
                               "SELECT type, name FROM sqlite_master WHERE tbl_name = 'landmarks' "
                               "AND name NOT LIKE 'sqlite_autoindex%' ORDER BY name",
                               -1, &st, nullptr),
            SQLITE_OK);
  std::vector<std::string> names;
  while (sqlite3_step(st) == SQLITE_ROW) {
    names.push_back(std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) + " " +
                    reinterpret_cast<const char*>(sqlite3_column_text(st, 1)));
  }
  sqlite3_finalize(st);
  EXPECT_EQ(names, (std::vector<std::string>{"table landmarks", "index landmarks_world_label"}));
  ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT strict FROM pragma_table_list WHERE name = 'landmarks'", -1, &st, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(st, 0), 1);
  sqlite3_finalize(st);
  EXPECT_EQ(*internal::UserVersion(raw), kSchemaVersion);
  sqlite3_close(raw);
}

TEST_F(DatabaseTest, SchemaRejectsBadLandmarkRows) {
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(Path().c_str(), &raw), SQLITE_OK);
  const std::string cols =
      "INSERT INTO landmarks (world, id, kind, plane_a, plane_b, plane_c, plane_d, hull, covariance_diag, "
      "first_seen, last_seen, observations, updated_at) VALUES ";
  const auto rc = [&](const std::string& values) {
    return sqlite3_exec(raw, (cols + values).c_str(), nullptr, nullptr, nullptr);
  };
  EXPECT_EQ(rc("('w', 1, 'plane', 0, 0, 1, 0, X'', X'', 0, 0, 1, 't')"), SQLITE_OK);
  EXPECT_NE(rc("('w', 2, 'wall', 0, 0, 1, 0, X'', X'', 0, 0, 1, 't')"), SQLITE_OK);     // kind
  EXPECT_NE(rc("('w', 3, 'plane', 0, 0, 1, 0, X'01', X'', 0, 0, 1, 't')"), SQLITE_OK);  // hull length
  EXPECT_NE(rc("('w', 4, 'plane', 0, 0, 1, 0, X'', X'0102', 0, 0, 1, 't')"), SQLITE_OK);  // cov length
  EXPECT_NE(rc("('w', 5, 'plane', 0, NULL, 1, 0, X'', X'', 0, 0, 1, 't')"), SQLITE_OK);  // plane col
  EXPECT_NE(rc("('w', 6, 'line', 0, 0, 1, 0, NULL, X'', 0, 0, 1, 't')"), SQLITE_OK);     // line cols
  EXPECT_NE(rc("('w', 7, 'plane', 'x', 0, 1, 0, X'', X'', 0, 0, 1, 't')"), SQLITE_OK);   // STRICT
  EXPECT_NE(rc("('w', 1, 'plane', 0, 0, 1, 0, X'', X'', 0, 0, 1, 't')"), SQLITE_OK);     // primary key
  sqlite3_close(raw);
}

TEST_F(DatabaseTest, CorruptLandmarkRowsAreCorrupt) {
  const std::vector<slam::Landmark> initial = {MakePlane(1), MakeLine(2)};
  const auto reset = [&] {
    RawExec(Path(), "DELETE FROM landmarks;");
    auto db = Database::Open(Path());
    ASSERT_TRUE(db) << db.error().message;
    ASSERT_TRUE((*db)->SaveLandmarks("office", initial));
  };
  // Damage that passes the schema's CHECKs: LoadLandmarks re-validates every row.
  const auto expect_load = [&](const std::string& sql, ErrorCode code, const char* what) {
    SCOPED_TRACE(what);
    reset();
    RawExec(Path(), sql);
    auto db = Database::Open(Path());
    ASSERT_TRUE(db) << db.error().message;
    auto r = (*db)->LoadLandmarks("office");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, code) << r.error().message;
  };
  {
    auto db = Database::Open(Path());
    ASSERT_TRUE(db);
  }
  const std::string nan = "000000000000F87F", inf = "000000000000F07F", zero = "0000000000000000";
  expect_load("UPDATE landmarks SET hull = X'" + zero + zero + zero + zero + nan + zero + "' WHERE id = 1;",
              ErrorCode::kCorrupt, "nan in hull");
  expect_load("UPDATE landmarks SET covariance_diag = X'" + zero + inf + "' WHERE id = 2;", ErrorCode::kCorrupt,
              "inf covariance");
  expect_load("UPDATE landmarks SET covariance_diag = X'" + zero + zero + zero + "' WHERE id = 2;",
              ErrorCode::kCorrupt, "covariance count");
  expect_load("UPDATE landmarks SET line_alpha = 9e999 WHERE id = 2;", ErrorCode::kCorrupt, "inf line");
  expect_load("UPDATE landmarks SET first_seen = -9e999 WHERE id = 1;", ErrorCode::kCorrupt, "inf stamp");
  // An object needs its centroid and its model row (no CHECK covers them: the loader does).
  expect_load(
      "INSERT INTO landmarks (world, id, kind, covariance_diag, first_seen, last_seen, "
      "observations, "
      "updated_at) VALUES ('office', 9, 'object', X'', 0, 0, 1, 't');",
      ErrorCode::kCorrupt, "object without point");
  expect_load(
      "INSERT INTO landmarks (world, id, kind, point_x, point_y, point_z, covariance_diag, "
      "first_seen, last_seen, observations, updated_at) VALUES ('office', 9, 'object', 1, 2, 0.8, "
      "X'', 0, 0, 1, 't');",
      ErrorCode::kCorrupt, "object without model");
  // A door sign needs its point (no CHECK covers it: the loader does).
  expect_load(
      "INSERT INTO landmarks (world, id, kind, covariance_diag, first_seen, last_seen, "
      "observations, "
      "updated_at, text) VALUES ('office', 9, 'door_sign', X'', 0, 0, 1, 't', '3.14');",
      ErrorCode::kCorrupt, "door sign without point");

  // Damage that breaks a CHECK (bad blob length, missing column of the kind) is caught by the
  // integrity check at Open: the file is refused as kCorrupt before any row is handed out.
  const auto expect_open = [&](const std::string& sql, const char* what) {
    SCOPED_TRACE(what);
    reset();
    RawExec(Path(), "PRAGMA ignore_check_constraints = ON; " + sql);
    auto db = Database::Open(Path());
    ASSERT_FALSE(db);
    EXPECT_EQ(db.error().code, ErrorCode::kCorrupt) << db.error().message;
    RawExec(Path(), "PRAGMA ignore_check_constraints = ON; DELETE FROM landmarks;");
  };
  expect_open("UPDATE landmarks SET hull = X'0102030405' WHERE id = 1;", "hull length");
  expect_open("UPDATE landmarks SET covariance_diag = X'01' WHERE id = 2;", "covariance length");
  expect_open("UPDATE landmarks SET line_alpha = NULL WHERE id = 2;", "missing line column");
  expect_open("UPDATE landmarks SET hull = NULL WHERE id = 1;", "plane without hull");

  // Repaired, the file opens and loads again.
  reset();
  auto db = Database::Open(Path());
  ASSERT_TRUE(db);
  ExpectSameLandmarks(Load(**db, "office"), initial);
}

// A file written by a build of schema `version` (>= 2), holding landmark 4 of 'office', a
// point labeled "Lamp".
void WriteFileWithLamp(const std::string& path, int version) {
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    auto v = internal::ApplyMigrations(raw, Migrations().first(version));
    sqlite3_close(raw);
    ASSERT_TRUE(v) << v.error().message;
    ASSERT_EQ(*v, version);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  const int rc = sqlite3_exec(
      raw,
      "INSERT INTO landmarks (world, id, kind, point_x, point_y, point_z, covariance_diag, label, "
      "first_seen, last_seen, observations, updated_at) VALUES ('office', 4, 'point', 1, 2, 3, "
      "X'', 'Lamp', 0, 1, 2, 't');",
      nullptr, nullptr, nullptr);
  sqlite3_close(raw);
  ASSERT_EQ(rc, SQLITE_OK);
}

TEST_F(DatabaseTest, MigratesVersion2FileKeepingItsLandmarks) {
  fs::create_directories(dir_);
  WriteFileWithLamp(Path(), 2);
  auto db = Database::Open(Path());
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
  auto before = Load(**db, "office");
  ASSERT_EQ(before.size(), 1u);
  EXPECT_EQ(before[0].label, "Lamp");
  ASSERT_TRUE((*db)->SaveLandmarks("office", {MakeObject(1000000)}));
  auto after = Load(**db, "office");
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].label, "Lamp");
  ASSERT_NE(after[1].object, nullptr);
  EXPECT_EQ(after[1].object->keypoints.size(), 40u);
}

// v4 adds the landmarks' row versions in place: a v3 file's rows start at 1 and keep their
// labels, and the next update counts from there.
TEST_F(DatabaseTest, MigratesVersion3FileAddingRowVersions) {
  fs::create_directories(dir_);
  WriteFileWithLamp(Path(), 3);
  auto db = Database::Open(Path());
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
  EXPECT_EQ((*db)->LandmarkRowVersion("office", 4).value(), 1);
  EXPECT_EQ(Load(**db, "office").at(0).label, "Lamp");
  ASSERT_TRUE((*db)->SetLandmarkLabel("office", 4, "Floor lamp"));
  EXPECT_EQ((*db)->LandmarkRowVersion("office", 4).value(), 2);
  EXPECT_EQ((*db)->QuickCheck().value_or("?"), "ok");
}

// v5 adds the shared landmark ids: a v4 file's landmarks keep their ids, and the first ids handed
// out lie above them (the map range) and at the start of the object range.
TEST_F(DatabaseTest, MigratesVersion4FileKeepingLandmarkIds) {
  fs::create_directories(dir_);
  WriteFileWithLamp(Path(), 4);
  auto db = Database::Open(Path());
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ((*db)->schema_version(), kSchemaVersion);
  const auto loaded = Load(**db, "office");
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(loaded[0].id, 4);
  EXPECT_EQ(loaded[0].label, "Lamp");
  auto ids = (*db)->AddLandmarks("office", {MakePlane(0), MakeObject(1), MakePlane(2)}, nullptr);
  ASSERT_TRUE(ids) << ids.error().message;
  EXPECT_EQ(*ids, (std::vector<int>{5, kFirstObjectLandmarkId, 6}));
  EXPECT_EQ((*db)->QuickCheck().value_or("?"), "ok");
}

}  // namespace
}  // namespace semnav::storage
