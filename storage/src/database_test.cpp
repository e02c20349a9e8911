#include "semnav/storage/database.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "semnav/storage/migrations.h"
#include "sqlite_util.h"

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

OccupancyGrid MakeGrid(int w, int h, unsigned seed) {
  OccupancyGrid g;
  g.resolution = 0.05;
  g.origin = Eigen::Vector2d(-3.25, 1.125);
  g.width = w;
  g.height = h;
  std::mt19937 rng(seed);
  const std::int8_t values[] = {OccupancyGrid::kFree, OccupancyGrid::kOccupied, OccupancyGrid::kUnknown, 37};
  for (int i = 0; i < w * h; ++i) g.cells.push_back(values[rng() % 4]);
  return g;
}

void ExpectSameGrid(const OccupancyGrid& a, const OccupancyGrid& b) {
  EXPECT_EQ(a.resolution, b.resolution);
  EXPECT_EQ(a.origin.x(), b.origin.x());
  EXPECT_EQ(a.origin.y(), b.origin.y());
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.cells, b.cells);
}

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

TEST_F(DatabaseTest, MapRoundTripIsExact) {
  auto db = Database::Open(Path());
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

TEST_F(DatabaseTest, SaveReplacesExistingMap) {
  auto db = Database::Open(Path());
  ASSERT_TRUE(db);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", MakeGrid(10, 10, 1)));
  const OccupancyGrid g2 = MakeGrid(20, 5, 2);
  ASSERT_TRUE((*db)->SaveOccupancyMap("office", g2));
  auto loaded = (*db)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g2);
}

TEST_F(DatabaseTest, EmptyGridRoundTrips) {
  auto db = Database::Open(Path());
  ASSERT_TRUE(db);
  OccupancyGrid g;
  ASSERT_TRUE((*db)->SaveOccupancyMap("empty", g));
  auto loaded = (*db)->LoadOccupancyMap("empty");
  ASSERT_TRUE(loaded && loaded->has_value()) << (loaded ? "" : loaded.error().message);
  ExpectSameGrid(**loaded, g);
}

TEST_F(DatabaseTest, InvalidGridIsRejectedAndKeepsOldData) {
  auto db = Database::Open(Path());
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

TEST_F(DatabaseTest, TwoConnectionsSeeEachOthersCommits) {
  auto a = Database::Open(Path());
  auto b = Database::Open(Path());
  ASSERT_TRUE(a && b);
  const OccupancyGrid g = MakeGrid(7, 9, 8);
  ASSERT_TRUE((*a)->SaveOccupancyMap("office", g));
  auto loaded = (*b)->LoadOccupancyMap("office");
  ASSERT_TRUE(loaded && loaded->has_value());
  ExpectSameGrid(**loaded, g);
}

}  // namespace
}  // namespace semnav::storage
