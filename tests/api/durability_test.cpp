// Durability of the live server's SQLite store, against the real semnav-server:
// - a damaged --db file makes the server refuse to start (exit 3) with a message naming the file
//   and the recovery path, and the file is left untouched;
// - a stream of 1,000 label writes and deletes with SIGKILL at >= 20 random moments: after each
//   restart on the same file every write that got a 2xx is there, nothing half-written is, and
//   the integrity checks pass.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "semnav/storage/database.h"
#include "semnav/storage/migrations.h"
#include "server_process.h"
#include "test_client.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using semnav::api::testing::HttpClient;
using semnav::api::testing::HttpResult;
using semnav::testing::kExitTimeout;
using semnav::testing::ServerProcess;
using Clock = std::chrono::steady_clock;

// A fresh temporary directory, removed with the object.
struct TempDir : semnav::testing::TempDir {
  TempDir() : semnav::testing::TempDir("durability") {}
};

// The landmarks a previous run would have stored: `n` points (ids 0..n-1), `planes` planes
// with hulls (ids n..n+planes-1) and `lines` wall lines (the next ids), unlabeled, in world
// "office" (the built-in world).
void SeedLandmarks(const std::string& path, int n, int planes = 0, int lines = 0) {
  auto db = semnav::storage::Database::Open(path);
  ASSERT_TRUE(db) << db.error().message;
  std::vector<semnav::slam::Landmark> lms;
  for (int i = 0; i < n + planes + lines; ++i) {
    semnav::slam::Landmark l;
    l.id = i;
    if (i >= n + planes) {
      l.kind = semnav::slam::LandmarkKind::kLine;
      l.line_from = Eigen::Vector2d(-20.0 - i, 30.0);
      l.line_to = Eigen::Vector2d(-20.0 - i, 34.0);
      l.line_alpha = M_PI;
      l.line_range = 20.0 + i;
    } else if (i < n) {
      l.kind = semnav::slam::LandmarkKind::kPoint;
      l.point = Eigen::Vector3d(1.0 + 0.5 * i, -2.0 + 0.25 * i, 0.8);
      l.covariance_diag = Eigen::Vector3d(1e-4, 1e-4, 1e-4);
    } else {
      l.kind = semnav::slam::LandmarkKind::kPlane;
      l.plane = Eigen::Vector4d(0, 0, 1, -0.75);
      for (int k = 0; k < 40; ++k)
        l.hull.emplace_back(i + std::cos(k * 0.157), std::sin(k * 0.157), 0.75);
    }
    l.first_seen = 1.0;
    l.last_seen = 2.0;
    l.observations = 5;
    lms.push_back(l);
  }
  ASSERT_TRUE((*db)->SaveLandmarks("office", lms));
  ASSERT_TRUE((*db)->Close());
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(DurabilityTest, CorruptDatabaseRefusesToStart) {
  TempDir dir;
  const std::string db = (dir / "robot.db").string();
  SeedLandmarks(db, 50, 200);
  const auto size = fs::file_size(db);
  ASSERT_GT(size, 16u * 4096u);
  {  // Overwrite three pages near the end of the file (table leaves) with random bytes.
    std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
    std::mt19937 rng(9);
    const std::uintmax_t pages = size / 4096;
    for (std::uintmax_t page = pages - 7; page < pages; page += 3) {
      f.seekp(static_cast<std::streamoff>(page * 4096));
      for (int i = 0; i < 4096; ++i) f.put(static_cast<char>(rng()));
    }
  }
  const std::string before = ReadFile(db);
  const auto exit = semnav::testing::RunServerToExit({"--port", "0", "--db", db, "--no-camera"},
                                                     std::chrono::seconds(60));
  ASSERT_TRUE(exit.code.has_value()) << "the server did not exit: " << exit.output;
  EXPECT_EQ(*exit.code, 3) << exit.output;
  const std::string recovered = (dir / "robot-recovered.db").string();
  for (const std::string& part :
       {std::string("refusing to start"), "the database " + db + " is damaged",
        std::string("quick_check"), "sqlite3 " + db + " .dump",
        "sqlite3 " + recovered +
            " 'PRAGMA user_version = " + std::to_string(semnav::storage::kSchemaVersion) + "'",
        "semnav-server --db " + recovered, std::string("fresh database (--db")}) {
    EXPECT_NE(exit.output.find(part), std::string::npos) << "missing '" << part << "' in:\n"
                                                         << exit.output;
  }
  EXPECT_EQ(exit.output.find("listening"), std::string::npos);
  EXPECT_TRUE(ReadFile(db) == before) << "the damaged file was modified";

  // The recovery commands the message prints work (Debian's sqlite3 shell), and the server
  // starts on the recovered file.
  if (std::system("command -v sqlite3 > /dev/null") != 0)
    GTEST_SKIP() << "no sqlite3 shell (scripts/install_deps.sh installs it)";
  std::istringstream lines(exit.output);
  int commands = 0;
  for (std::string line; std::getline(lines, line);) {
    if (!line.starts_with("    sqlite3 ")) continue;
    ASSERT_EQ(std::system((line + " 2>/dev/null").c_str()), 0) << line;
    ++commands;
  }
  EXPECT_EQ(commands, 2);
  auto salvaged = semnav::storage::Database::Open(recovered);
  ASSERT_TRUE(salvaged) << salvaged.error().message;
  EXPECT_EQ((*salvaged)->schema_version(), semnav::storage::kSchemaVersion);
  auto rows = (*salvaged)->LoadLandmarks("office");
  ASSERT_TRUE(rows) << rows.error().message;
  std::cout << "recovered " << rows->size() << " of 250 landmarks from the damaged file\n";
  EXPECT_GT(rows->size(), 0u);  // the undamaged pages' rows are kept
  EXPECT_LT(rows->size(), 250u);
  ASSERT_TRUE((*salvaged)->Close());
  ServerProcess server;
  ASSERT_EQ(server.Start(recovered, {"--no-camera"}), "");
  EXPECT_EQ(server.Terminate(kExitTimeout), std::optional<int>(0));
}

// A write that cannot be stored is a JSON 5xx, not a crash, and changes nothing: another process
// holds the database's write lock past --db-busy-timeout.
TEST(DurabilityTest, LockedDatabaseAnswers503AndChangesNothing) {
  TempDir dir;
  const std::string db = (dir / "locked.db").string();
  SeedLandmarks(db, 3);
  ServerProcess server;
  ASSERT_EQ(server.Start(db, {"--db-busy-timeout", "0.2"}), "");
  HttpClient client("127.0.0.1", server.port());
  const auto patch = [&](const std::string& label) {
    return client.Request("PATCH", "/api/v1/landmarks/0", json{{"label", label}}.dump(),
                          {{"Content-Type", "application/json"}});
  };
  const auto served_label = [&] {
    const json j = json::parse(client.Request("GET", "/api/v1/landmarks/0").body, nullptr, false);
    return j.is_object() ? j.value("label", "?") : "?";
  };
  ASSERT_EQ(patch("Kitchen").status, 200);

  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  for (const HttpResult& r :
       {patch("Pantry"), client.Request("DELETE", "/api/v1/landmarks/0/label")}) {
    EXPECT_EQ(r.status, 503) << r.body;
    const json e = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(e.is_object() && e.contains("error")) << r.body;
    EXPECT_EQ(e["error"]["code"], "unavailable") << r.body;
  }
  EXPECT_EQ(served_label(), "Kitchen");  // the failed writes changed nothing
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);

  ASSERT_EQ(patch("Pantry").status, 200);  // the server keeps serving and writing
  EXPECT_EQ(served_label(), "Pantry");
  EXPECT_EQ(server.Terminate(kExitTimeout), std::optional<int>(0));
  auto file = semnav::storage::Database::Open(db);
  ASSERT_TRUE(file) << file.error().message;
  auto stored = (*file)->LoadLandmarks("office");
  ASSERT_TRUE(stored && !stored->empty());
  EXPECT_EQ(stored->front().label, "Pantry");
}

// A label write in flight when the server was killed: it may or may not have committed.
struct InFlight {
  int id = -1;
  std::string label;  // "" for a delete
};

struct CrashStats {
  int kills_during_request = 0;  // the killed request got no answer
  int kills_after_reply = 0;     // the kill landed after the answer (between requests)
  int acked = 0, acked_sets = 0, acked_deletes = 0;
  int in_flight_committed = 0, in_flight_lost = 0;
  int labels_checked = 0;
  double ack_ms_sum = 0.0;
};

// The labels the server serves for landmarks 0..n-1 (and "" for every other landmark), via GET.
// Returns false (with a gtest failure) on a transport or format error.
bool ServedLabels(HttpClient& client, int n, std::map<int, std::string>* out) {
  const HttpResult r = client.Request("GET", "/api/v1/landmarks");
  EXPECT_TRUE(r.ok && r.status == 200) << r.error << " " << r.status << " " << r.body;
  if (!r.ok || r.status != 200) return false;
  const json j = json::parse(r.body, nullptr, false);
  EXPECT_TRUE(j.is_object() && j["landmarks"].is_array()) << r.body;
  if (!j.is_object() || !j["landmarks"].is_array()) return false;
  out->clear();
  for (const auto& l : j["landmarks"]) {
    const int id = l["id"].get<int>();
    const std::string label = l["label"].get<std::string>();
    if (id >= n) {
      EXPECT_EQ(label, "") << "landmark " << id << " was never labeled by the test";
      continue;
    }
    (*out)[id] = label;
  }
  EXPECT_EQ(static_cast<int>(out->size()), n) << "seeded landmarks missing: " << r.body;
  return static_cast<int>(out->size()) == n;
}

TEST(DurabilityTest, AcknowledgedLabelWritesSurviveSigkill) {
  constexpr int kWrites = 1000, kKills = 25, kLandmarks = 20;
  constexpr double kDeleteFraction = 0.2;
  std::uint64_t seed = 20261216;
  if (const char* s = std::getenv("SEMNAV_CRASH_SEED")) seed = std::strtoull(s, nullptr, 10);
  std::mt19937_64 rng(seed);
  const auto t_start = Clock::now();

  TempDir dir;
  const std::string db = (dir / "crash.db").string();
  SeedLandmarks(db, kLandmarks);

  std::set<int> kill_at;  // the write during which a kill is armed
  while (static_cast<int>(kill_at.size()) < kKills)
    kill_at.insert(std::uniform_int_distribution<int>(5, kWrites - 5)(rng));

  std::map<int, std::string> expected;  // last acknowledged label per landmark ("" = none)
  for (int id = 0; id < kLandmarks; ++id) expected[id] = "";
  CrashStats stats;

  // After a restart: every acknowledged label is served; the in-flight write is either there
  // in full or not at all.
  const auto verify = [&](HttpClient& client, const std::optional<InFlight>& in_flight) {
    std::map<int, std::string> served;
    if (!ServedLabels(client, kLandmarks, &served)) return;
    for (const auto& [id, label] : served) {
      ++stats.labels_checked;
      if (in_flight && in_flight->id == id && label != expected[id]) {
        EXPECT_EQ(label, in_flight->label)
            << "landmark " << id << ": neither the acknowledged label '" << expected[id]
            << "' nor the in-flight one";
        expected[id] = label;
        ++stats.in_flight_committed;
        continue;
      }
      EXPECT_EQ(label, expected[id]) << "landmark " << id << " lost its acknowledged label";
    }
    if (in_flight && served[in_flight->id] != in_flight->label) ++stats.in_flight_lost;
  };

  ServerProcess server;
  ASSERT_EQ(server.Start(db), "");
  auto client = std::make_unique<HttpClient>("127.0.0.1", server.port());
  const std::string chars = "abcdefghijklmnopqrstuvwxyz0123456789-_";
  double mean_ack_us = 5000.0;  // running mean of acknowledged write latency, for kill delays

  for (int i = 0; i < kWrites; ++i) {
    const int id = std::uniform_int_distribution<int>(0, kLandmarks - 1)(rng);
    const bool remove = std::uniform_real_distribution<double>(0, 1)(rng) < kDeleteFraction;
    std::string label;
    if (!remove) {
      label = "w" + std::to_string(i) + "-";
      const int extra = std::uniform_int_distribution<int>(0, 100)(rng);
      for (int k = 0; k < extra; ++k)
        label += chars[std::uniform_int_distribution<std::size_t>(0, chars.size() - 1)(rng)];
    }
    const bool armed = kill_at.count(i) > 0;
    // Half the kills land early in the request (parsing, the label check, the commit), the other
    // half anywhere within 1.5 mean write latencies (also while answering, or just after).
    const double span = std::uniform_real_distribution<double>(0, 1)(rng) < 0.5 ? 0.3 : 1.5;
    const auto delay = std::chrono::microseconds(
        static_cast<long>(std::uniform_real_distribution<double>(0.0, span * mean_ack_us)(rng)));
    std::thread killer;
    if (armed) {
      killer = std::thread([&server, delay] {
        std::this_thread::sleep_for(delay);
        server.Kill();
      });
    }
    const auto t0 = Clock::now();
    const std::string target = "/api/v1/landmarks/" + std::to_string(id);
    const HttpResult r = remove ? client->Request("DELETE", target + "/label", "", {},
                                                  std::chrono::milliseconds(5000))
                                : client->Request("PATCH", target, json{{"label", label}}.dump(),
                                                  {{"Content-Type", "application/json"}},
                                                  std::chrono::milliseconds(5000));
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    if (killer.joinable()) killer.join();

    std::optional<InFlight> in_flight;
    if (r.ok && r.status / 100 == 2) {
      expected[id] = label;
      ++stats.acked;
      ++(remove ? stats.acked_deletes : stats.acked_sets);
      stats.ack_ms_sum += us / 1000.0;
      mean_ack_us += (us - mean_ack_us) / stats.acked;
    } else if (armed) {
      in_flight = InFlight{id, label};
    } else {
      FAIL() << "write " << i << " failed with no kill: " << r.error << " " << r.status << " "
             << r.body;
    }
    if (!armed) continue;
    ++(in_flight ? stats.kills_during_request : stats.kills_after_reply);
    ASSERT_FALSE(server.running());
    // The server's own startup quick_check must pass (exit 3 otherwise).
    ASSERT_EQ(server.Start(db), "")
        << "restart after kill " << stats.kills_during_request + stats.kills_after_reply;
    client = std::make_unique<HttpClient>("127.0.0.1", server.port());
    verify(*client, in_flight);
    if (::testing::Test::HasFailure()) return;
  }
  verify(*client, std::nullopt);
  EXPECT_EQ(server.Terminate(kExitTimeout), std::optional<int>(0));

  // The file itself, as the next process sees it: checks pass, every label is the expected one.
  auto file = semnav::storage::Database::Open(db);
  ASSERT_TRUE(file) << file.error().message;
  EXPECT_EQ((*file)->QuickCheck().value_or("?"), "ok");
  EXPECT_EQ((*file)->IntegrityCheck().value_or("?"), "ok");
  auto stored = (*file)->LoadLandmarks("office");
  ASSERT_TRUE(stored) << stored.error().message;
  int found = 0;
  for (const auto& l : *stored) {
    if (l.id >= kLandmarks) {
      EXPECT_EQ(l.label, "") << l.id;
      continue;
    }
    EXPECT_EQ(l.label, expected[l.id]) << "landmark " << l.id;
    found += l.label == expected[l.id];
  }
  EXPECT_EQ(found, kLandmarks);

  const double seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  const int kills = stats.kills_during_request + stats.kills_after_reply;
  EXPECT_GE(kills, 20);
  EXPECT_EQ(stats.acked + stats.kills_during_request, kWrites);
  std::cout << "crash test: seed " << seed << ", " << kills << " SIGKILLs ("
            << stats.kills_during_request << " during a request, " << stats.kills_after_reply
            << " after its reply), " << kWrites << " writes: " << stats.acked << " acknowledged ("
            << stats.acked_sets << " sets, " << stats.acked_deletes
            << " deletes), in-flight at a kill: " << stats.in_flight_committed << " committed / "
            << stats.in_flight_lost << " not; " << stats.labels_checked
            << " labels checked after restarts, " << found << "/" << kLandmarks
            << " final labels match in the file; mean acknowledged write "
            << (stats.acked ? stats.ack_ms_sum / stats.acked : 0.0) << " ms; " << seconds << " s\n";
  ::testing::Test::RecordProperty("kills", kills);
  ::testing::Test::RecordProperty("acknowledged", stats.acked);
  ::testing::Test::RecordProperty("seconds", static_cast<int>(seconds));
}

// Export / import: the semantic map as GeoJSON, the metric map as a ROS map_server
// PGM + YAML pair; a server restarted on the same --db with --map grid.yaml serves that grid
// and keeps every label. Bad --map files stop the start with a message naming the file.
TEST(DurabilityTest, ExportImportRoundTripKeepsEveryLabel) {
  TempDir dir;
  const std::string db = (dir / "export.db").string();
  SeedLandmarks(db, 4, 2, 1);  // points 0-3, planes 4-5, line 6
  ServerProcess server;
  ASSERT_EQ(server.Start(db), "");
  HttpClient client("127.0.0.1", server.port());
  const std::map<int, std::string> labels = {{0, "Hallway"},
                                             {4, "Hallway"},
                                             {6, "North Wall"},
                                             {1, "Kitchen table"},
                                             {2, "B\xc3\xbcro 214"}};
  for (const auto& [id, label] : labels) {
    const HttpResult r =
        client.Request("PATCH", "/api/v1/landmarks/" + std::to_string(id),
                       json{{"label", label}}.dump(), {{"Content-Type", "application/json"}});
    ASSERT_EQ(r.status, 200) << r.body;
  }

  const HttpResult geo = client.Request("GET", "/api/v1/map/export");
  ASSERT_EQ(geo.status, 200) << geo.body;
  EXPECT_EQ(geo.headers.at("content-type"), "application/geo+json");
  const json fc = json::parse(geo.body, nullptr, false);
  ASSERT_TRUE(fc.is_object()) << geo.body;
  EXPECT_EQ(fc["type"], "FeatureCollection");
  EXPECT_EQ(fc["semnav"]["frame"], "map");
  EXPECT_EQ(fc["semnav"]["units"], "m");
  EXPECT_EQ(fc["semnav"]["world"], "office");
  std::map<std::string, json> by_id;
  for (const auto& f : fc["features"]) {
    EXPECT_EQ(f["type"], "Feature");
    by_id[f["id"].get<std::string>()] = f;
  }
  for (int id = 0; id <= 6; ++id) {
    const std::string key = "landmark/" + std::to_string(id);
    ASSERT_TRUE(by_id.count(key)) << key;
    const json& p = by_id[key]["properties"];
    EXPECT_EQ(p["landmark_id"], id);
    EXPECT_EQ(p["label"], labels.count(id) ? labels.at(id) : "") << key;
    const std::string kind = id < 4 ? "point" : id < 6 ? "plane" : "line";
    EXPECT_EQ(p["kind"], kind);
    const json& g = by_id[key]["geometry"];
    EXPECT_EQ(g["type"], kind == "point"   ? "Point"
                         : kind == "plane" ? "Polygon"
                                           : "LineString")
        << g.dump();
  }
  const json point0 = by_id["landmark/0"]["geometry"]["coordinates"];
  EXPECT_EQ(point0, json::array({1.0, -2.0, 0.8}));
  const json ring = by_id["landmark/4"]["geometry"]["coordinates"][0];
  ASSERT_GE(ring.size(), 4u);
  EXPECT_EQ(ring.front(), ring.back()) << "a GeoJSON ring is closed";
  const json line6 =
      by_id["landmark/6"]["geometry"]["coordinates"];  // the SLAM re-derives the ends
  ASSERT_EQ(line6.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(line6[k][0].get<double>(), -26.0, 1e-9);
    EXPECT_NEAR(line6[k][1].get<double>(), k == 0 ? 30.0 : 34.0, 1e-9);
  }
  ASSERT_TRUE(by_id.count("region/Hallway")) << geo.body.substr(0, 2000);
  const json& region = by_id["region/Hallway"];
  EXPECT_EQ(region["properties"]["feature_type"], "region");
  EXPECT_EQ(region["properties"]["landmark_ids"], json::array({0, 4}));
  EXPECT_EQ(region["geometry"]["type"], "GeometryCollection");
  EXPECT_EQ(region["geometry"]["geometries"].size(), 2u);
  EXPECT_FALSE(by_id.count("region/North Wall")) << "a label on one landmark is not a region";

  for (const char* path : {"/api/v1/map/export", "/api/v1/map/grid.pgm", "/api/v1/map/grid.yaml"}) {
    const HttpResult wrong =
        client.Request("POST", path, "{}", {{"Content-Type", "application/json"}});
    EXPECT_EQ(wrong.status, 405) << path;
    EXPECT_EQ(wrong.headers.count("allow") ? wrong.headers.at("allow") : "", "GET, HEAD") << path;
  }
  const HttpResult grid_json = client.Request("GET", "/api/v1/map");
  ASSERT_EQ(grid_json.status, 200);
  const json original = json::parse(grid_json.body);
  const HttpResult pgm = client.Request("GET", "/api/v1/map/grid.pgm");
  const HttpResult yaml = client.Request("GET", "/api/v1/map/grid.yaml");
  ASSERT_EQ(pgm.status, 200);
  ASSERT_EQ(yaml.status, 200);
  EXPECT_EQ(pgm.headers.at("content-type"), "image/x-portable-graymap");
  const std::string header = "P5\n";
  EXPECT_EQ(pgm.body.substr(0, 3), header);
  const std::string dims = std::to_string(original["width"].get<int>()) + " " +
                           std::to_string(original["height"].get<int>()) + "\n255\n";
  EXPECT_NE(pgm.body.find(dims), std::string::npos);
  for (const std::string line : {"image: grid.pgm", "mode: trinary", "negate: 0",
                                 "occupied_thresh: 0.65", "free_thresh: 0.196"})
    EXPECT_NE(yaml.body.find(line + "\n"), std::string::npos) << line << " in\n" << yaml.body;
  EXPECT_NE(yaml.body.find("origin: ["), std::string::npos);
  std::cout << "export sizes: GeoJSON " << geo.body.size() << " bytes (" << fc["features"].size()
            << " features), grid.pgm " << pgm.body.size() << " bytes (" << original["width"]
            << " x " << original["height"] << "), grid.yaml " << yaml.body.size() << " bytes\n";
  { std::ofstream(dir / "grid.pgm", std::ios::binary) << pgm.body; }
  { std::ofstream(dir / "grid.yaml", std::ios::binary) << yaml.body; }
  ASSERT_EQ(server.Terminate(kExitTimeout), std::optional<int>(0));

  // Re-import: same database, the exported ROS map as the metric map.
  ASSERT_EQ(server.Start(db, {"--map", (dir / "grid.yaml").string()}), "");
  EXPECT_NE(server.output().find("metric map from " + (dir / "grid.yaml").string()),
            std::string::npos)
      << server.output();
  HttpClient again("127.0.0.1", server.port());
  const json imported = json::parse(again.Request("GET", "/api/v1/map").body);
  for (const char* k : {"width", "height", "resolution"}) EXPECT_EQ(imported[k], original[k]) << k;
  EXPECT_EQ(imported["origin"], original["origin"]);
  ASSERT_EQ(imported["cells"].size(), original["cells"].size());
  int mismatched = 0;
  for (std::size_t i = 0; i < original["cells"].size(); ++i) {
    const int c = original["cells"][i].get<int>();
    const int trinary = c < 0 ? -1 : c < 19.6 ? 0 : c > 65 ? 100 : -1;  // the export is trinary
    mismatched += imported["cells"][i].get<int>() != trinary;
  }
  EXPECT_EQ(mismatched, 0);
  const json fc2 = json::parse(again.Request("GET", "/api/v1/map/export").body);
  std::map<int, std::string> after;
  for (const auto& f : fc2["features"])
    if (f["properties"]["feature_type"] == "landmark")
      after[f["properties"]["landmark_id"].get<int>()] =
          f["properties"]["label"].get<std::string>();
  int kept = 0;
  for (const auto& f : fc["features"]) {
    if (f["properties"]["feature_type"] != "landmark") continue;
    const int id = f["properties"]["landmark_id"].get<int>();
    EXPECT_EQ(after[id], f["properties"]["label"].get<std::string>()) << "landmark " << id;
    kept += !f["properties"]["label"].get<std::string>().empty() &&
            after[id] == f["properties"]["label"];
  }
  EXPECT_EQ(kept, static_cast<int>(labels.size()));
  EXPECT_EQ(server.Terminate(kExitTimeout), std::optional<int>(0));

  // Bad map files: exit 2, the message names the file and the fault; the database is not touched.
  {
    std::ofstream(dir / "no_thresh.yaml")
        << "image: grid.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n";
  }
  { std::ofstream(dir / "bad.pgm", std::ios::binary) << "P5 10 10 255\n" << std::string(50, '\0'); }
  {
    std::ofstream(dir / "bad_image.yaml")
        << "image: bad.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
           "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  }
  const std::pair<std::string, std::string> bad[] = {{"no_thresh.yaml", "occupied_thresh"},
                                                     {"bad_image.yaml", "raster"},
                                                     {"missing.yaml", "does not exist"}};
  for (const auto& [file, why] : bad) {
    const std::string path = (dir / file).string();
    const auto exit = semnav::testing::RunServerToExit(
        {"--port", "0", "--db", db, "--no-camera", "--map", path}, std::chrono::seconds(60));
    ASSERT_TRUE(exit.code.has_value()) << exit.output;
    EXPECT_EQ(*exit.code, 2) << exit.output;
    EXPECT_NE(exit.output.find("cannot load --map " + path), std::string::npos) << exit.output;
    EXPECT_NE(exit.output.find(why), std::string::npos) << exit.output;
    EXPECT_EQ(exit.output.find("listening"), std::string::npos) << exit.output;
  }
}

}  // namespace
