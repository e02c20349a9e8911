// semnav-server: one process that runs the robot loop (simulated office by default) and serves
// the REST + WebSocket API and the web viewer on one port. See README.md and --help.
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <expected>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "robot_loop.h"
#include "semnav/api/http_server.h"
#include "semnav/mapio/ros_map.h"
#include "semnav/robot/ros/live_robot.h"
#include "semnav/robot/ros/replay_robot.h"
#include "semnav/robot/sim_robot.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"
#include "semnav/storage/map_store.h"
#include "semnav/storage/migrations.h"
#include "shared_landmarks.h"
#include "shared_map_follower.h"

namespace {

constexpr const char* kHelp =
    R"(semnav-server: semantic-map robot server (simulated office by default)

Usage: semnav-server [options]

Options:
  --robot BACKEND         the robot: sim (default: the built-in simulator), ros (a live ROS 1
                          robot: a node in the server, the master from ROS_MASTER_URI; it
                          subscribes the robot's scans, odometry, cloud and skeleton TF,
                          publishes geometry_msgs/Twist commands and, for RViz, the semantic
                          map, people, paths, grid and map -> odom) or replay (a recorded ROS 1
                          bag, --bag; commands are computed, never executed)
  --bag FILE.bag          with --robot replay: the bag to play, on a clock of its own from 0 at
                          its first message (header stamps; config/ros_robot.yaml names the
                          topics)
  --rate X                with --robot replay: bag seconds per wall second (the same as
                          --realtime-factor; default 1, 0 = as fast as possible)
  --loop                  with --robot replay: play the bag again and again (the clock runs on)
  --ros-config FILE       with --robot ros or replay: topics, frame ids and sensor mounts, and for
                          ros the stamps and what is published (YAML; default the source tree's
                          config/ros_robot.yaml, which documents every field; e.g.
                          config/ros_replay_leg_tracker_outdoor.yaml)
  --site NAME             with --robot ros: the name the robot's map is stored under in the
                          database (default "ros"; the simulator's is its world's name)
  --world FILE            world file (JSON, see sim/worlds/README.md); default: the built-in office
  --host ADDR             address to listen on (default 127.0.0.1)
  --port N                TCP port for HTTP and WebSocket; 0 picks a free port and prints it
                          (default 8080)
  --db FILE | URL         where the semantic map is stored: a path is an SQLite file (one
                          robot; default ./data/semnav.db, created if missing), a
                          postgresql://[user[:password]@]host[:port]/dbname URL a PostgreSQL
                          database several robots share (its schema is created or migrated at
                          start). Any other SCHEME://... is refused.
  --db-outbox FILE        with a postgresql:// --db: the durable outbox, an SQLite file where
                          label and landmark writes the database cannot take (it is away) are
                          queued (fsynced before the 2xx) and replayed in order once it is
                          back; a server starting replays what it finds there first. One server
                          per file (default: semnav.outbox.db beside the --token-file, else
                          ./data/semnav.outbox.db)
  --db-busy-timeout S     how long a database write waits for a lock held by another process
                          before it fails with 503 and changes nothing (default 1 s; keep it
                          below the 2 s API command timeout)
  --map FILE.yaml         ROS map_server map (YAML + PGM image) to use as the metric map for
                          planning instead of the world's occupancy (e.g. one exported from
                          GET /api/v1/map/grid.yaml and grid.pgm); stored in the database
  --simulate-map X,Y,YAW  with --map and the simulator: simulate that map instead of a world:
                          its occupied and unknown cells are walls (2.5 m), no people, the
                          robot starting at X,Y (m) heading YAW (rad) in the map frame
  --initial-pose X,Y,THETA
                          the robot's pose at start in the map frame (--map's, or the world's):
                          its odometry and SLAM frame is placed there, so its pose, landmarks
                          and goals are in the building's frame, shared by robots started on
                          the same --map (default: the odometry's own frame). With --map, its
                          front laser's scans are checked against the map, and nothing is
                          written to the database while they disagree (health map_agreement;
                          POST /api/v1/initial_pose places the robot anew). The simulated
                          robot's true start stays the world's (or --simulate-map's)
  --realtime-factor X     simulation speed in sim seconds per wall second (default 1.0;
                          0 = as fast as possible); --world, --realtime-factor, --sim-mapping-lag,
                          --seed and --camera-frames are the simulator's, refused with --robot ros
  --sim-mapping-lag S     mapping lockstep: the simulation waits while the mapper is still
                          busy with a camera frame older than S sim seconds, so a slow machine
                          slows the simulated world instead of mapping less of it (default 0 =
                          off; a real robot's loop never waits)
  --seed N                simulator random seed (default 1)
  --web-root DIR          directory with the web client (default: the source tree's web_client/)
  --no-camera             do not render the RGB-D camera (saves CPU when nothing uses it; with
                          --robot ros: do not subscribe the cloud, no semantic mapping)
  --camera-frames MODE    where camera frames are rendered and how they reach the robot loop:
                          auto (default: when-ready, or next-tick when unpaced or with
                          --sim-mapping-lag), when-ready (a camera-driver thread renders, the
                          loop takes finished frames and never waits), next-tick (driver
                          thread, the loop waits for each frame at the tick after it was taken:
                          deterministic), inline (the loop's simulator step renders)
  --detector-params FILE  trained laser people-detector parameters
                          (default: the source tree's config/people_detectors.txt)
  --pointing-stats FILE   pointing-gesture error statistics (paper Table 2) for labeling
                          (default: the source tree's config/pointing_stats.txt; its
                          hand_frame record selects the estimator's hand frame)
  --token-file FILE       API token file (default: the --db path + ".token"; needed with a
                          postgresql:// --db). With a --host
                          other than 127.0.0.1, ::1 or localhost the API needs the token: it is
                          generated at the first start, stored with mode 0600 and printed once
                          if stdout is a terminal (else only the file's path is printed). A
                          token file that is empty, blank, shorter than 16 characters or
                          readable by others makes the server refuse to start (exit code 2)
  --require-token         need the token on loopback too
  --open-reads            with a token: GET requests of the REST API need none
  --allow-origin URL      a browser origin (scheme://host[:port]) besides the server's own that
                          may open the stream and send commands; repeatable
  --max-connections N     concurrent connections (default 128, at most 64 per client address;
                          over the limit only POST /api/v1/estop is served, within 2 s)
  --loop-priority N       run the paced robot loop with real-time scheduling (SCHED_FIFO
                          priority 1..99, as robot control loops run) so API traffic, mapping
                          and rendering cannot preempt a tick; needs CAP_SYS_NICE (health
                          loop_scheduling says whether it took); default 0 = normal scheduling
  --io-nice N             niceness the API io threads add (0..19, default 0): under CPU
                          contention the robot loop then wins over serving clients
  -h, --help              show this help and exit

The server prints "semnav-server listening on http://HOST:PORT/" once it serves, and stops
cleanly on SIGINT or SIGTERM. Exit codes: 0 stopped cleanly, 2 bad flags or a start failure
(including an unusable token file),
3 the --db file is damaged (PRAGMA quick_check failed; the message says how to recover).
)";

struct Flags {
  std::string robot = "sim";
  std::optional<std::string> bag;         // --robot replay
  bool loop_bag = false;                  // --loop
  std::optional<std::string> ros_config;  // --ros-config
  bool rate = false;                      // --rate given
  std::string site = "ros";               // --robot ros: the map's site in the database
  std::vector<std::string> given;         // the flags on the command line, in order
  std::optional<std::string> world;
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string db = "data/semnav.db";
  std::optional<std::string> db_outbox;  // --db-outbox; OutboxPath() gives the default
  std::optional<std::string> map;
  std::optional<semnav::Pose2> simulate_map;  // --simulate-map: the robot's start on the map
  std::optional<semnav::Pose2> initial_pose;  // --initial-pose: the robot's belief at start
  // s; below the API's 2 s command timeout, so a locked database answers "nothing changed"
  // rather than a timeout whose outcome is unknown.
  double db_busy_timeout = 1.0;
  double realtime_factor = 1.0;
  double sim_mapping_lag = 0.0;
  std::uint64_t seed = 1;
  std::string web_root = SEMNAV_WEB_ROOT;
  bool camera = true;
  std::string camera_frames = "auto";
  std::string detector_params = SEMNAV_CONFIG_DIR "/people_detectors.txt";
  std::string pointing_stats = SEMNAV_CONFIG_DIR "/pointing_stats.txt";
  std::optional<std::string> token_file;
  bool require_token = false;
  bool open_reads = false;
  std::vector<std::string> allowed_origins;
  int max_connections = 128;
  int io_nice = 0;
  int loop_priority = 0;
};

int Fail(const std::string& message) {
  std::cerr << "semnav-server: " << message << "\n";
  return 2;
}

// The schema version recorded in an SQLite file's header (bytes 60..63, big-endian), or this
// build's version when the header is unreadable: `.dump` does not carry PRAGMA user_version.
int HeaderUserVersion(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char h[64] = {};
  if (!in.read(h, sizeof h) || std::string_view(h, 16) != std::string_view("SQLite format 3\0", 16))
    return semnav::storage::kSchemaVersion;
  const auto b = [&](int i) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(h[i]));
  };
  const std::uint32_t v = b(60) << 24 | b(61) << 16 | b(62) << 8 | b(63);
  return v >= 1 && v <= static_cast<std::uint32_t>(semnav::storage::kSchemaVersion)
             ? static_cast<int>(v)
             : semnav::storage::kSchemaVersion;
}

// A damaged database is never opened for writing: say which file, why, and how to recover. The
// commands work with Debian's sqlite3 shell (whose .recover lacks the dbpage table): .dump
// writes every row it can still read and ends with ROLLBACK on errors, which the sed turns into
// COMMIT so the readable rows are kept (tested by DurabilityTest.CorruptDatabaseRefusesToStart).
int RefuseCorruptDatabase(const std::string& path, const semnav::Error& error) {
  const std::filesystem::path p(path);
  const std::string recovered =
      (p.parent_path() / (p.stem().string() + "-recovered" + p.extension().string())).string();
  std::cerr << "semnav-server: refusing to start: the database " << path
            << " is damaged: " << error.message << "\n"
            << "  Nothing was written to it. Copy the readable rows into a new file and start on "
               "that:\n"
            << "    sqlite3 " << path
            << " .dump | sed 's/^ROLLBACK; -- due to errors$/COMMIT;/' | sqlite3 " << recovered
            << "\n"
            << "    sqlite3 " << recovered << " 'PRAGMA user_version = " << HeaderUserVersion(path)
            << "'\n"
            << "    semnav-server --db " << recovered << "\n"
            << "  or start with a fresh database (--db NEW.db; its labels are then lost). See "
               "storage/README.md, \"Recovering a damaged file\".\n";
  return 3;
}

template <class T>
bool ParseNumber(std::string_view s, T* out) {
  if constexpr (std::is_floating_point_v<T>) {
    try {
      size_t pos = 0;
      const double v = std::stod(std::string(s), &pos);
      if (pos != s.size() || !std::isfinite(v)) return false;
      *out = static_cast<T>(v);
      return true;
    } catch (...) {
      return false;
    }
  } else {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
  }
}

// How a flag stores its value in Flags: nullopt when stored, else why the value is bad.
using FlagSetter = std::function<std::optional<std::string>(std::string_view, Flags*)>;

// A text value, for std::string and std::optional<std::string> fields.
template <class T>
FlagSetter Text(T Flags::*field) {
  return [field](std::string_view v, Flags* f) -> std::optional<std::string> {
    f->*field = std::string(v);
    return std::nullopt;
  };
}

// A number in [lo, hi]; `bad` otherwise.
template <class T>
FlagSetter Number(T Flags::*field, T lo, T hi, std::string bad) {
  return [=](std::string_view v, Flags* f) -> std::optional<std::string> {
    if (!ParseNumber(v, &(f->*field)) || f->*field < lo || f->*field > hi) return bad;
    return std::nullopt;
  };
}

// A pose X,Y,THETA (m, m, rad); `bad` otherwise.
FlagSetter PoseFlag(std::optional<semnav::Pose2> Flags::*field, std::string bad) {
  return [=](std::string_view v, Flags* f) -> std::optional<std::string> {
    semnav::Pose2 pose;
    double* xyz[3] = {&pose.x, &pose.y, &pose.theta};
    for (int k = 0; k < 3; ++k) {
      const auto comma = k < 2 ? v.find(',') : std::string_view::npos;
      if ((k < 2 && comma == std::string_view::npos) || !ParseNumber(v.substr(0, comma), xyz[k]))
        return bad;
      v = k < 2 ? v.substr(comma + 1) : std::string_view();
    }
    f->*field = pose;
    return std::nullopt;
  };
}

// The flags that take a value, in --help order.
const std::vector<std::pair<std::string_view, FlagSetter>>& ValueFlags() {
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  constexpr double kMaxDouble = std::numeric_limits<double>::max();
  static const std::vector<std::pair<std::string_view, FlagSetter>> flags = {
      {"--robot",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->robot = std::string(v);
         if (f->robot != "sim" && f->robot != "ros" && f->robot != "replay")
           return "--robot must be sim, ros or replay";
         return std::nullopt;
       }},
      {"--site",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->site = std::string(v);
         if (f->site.empty()) return "--site must not be empty";
         return std::nullopt;
       }},
      {"--bag", Text(&Flags::bag)},
      {"--rate",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->rate = true;
         if (!ParseNumber(v, &f->realtime_factor) || f->realtime_factor < 0)
           return "--rate must be a number >= 0";
         return std::nullopt;
       }},
      {"--ros-config", Text(&Flags::ros_config)},
      {"--world", Text(&Flags::world)},
      {"--host", Text(&Flags::host)},
      {"--port", Number(&Flags::port, 0, 65535, "--port must be an integer in 0..65535")},
      {"--db",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->db = std::string(v);
         if (auto where = semnav::storage::ParseDatabaseLocation(f->db); !where)
           return "--db " + where.error().message;
         return std::nullopt;
       }},
      {"--db-outbox", Text(&Flags::db_outbox)},
      {"--db-busy-timeout", Number(&Flags::db_busy_timeout, 0.0, 3600.0,
                                   "--db-busy-timeout must be a number of seconds in [0, 3600]")},
      {"--map", Text(&Flags::map)},
      {"--simulate-map",
       PoseFlag(&Flags::simulate_map, "--simulate-map must be X,Y,YAW (m, m, rad)")},
      {"--initial-pose",
       PoseFlag(&Flags::initial_pose, "--initial-pose must be X,Y,THETA (m, m, rad)")},
      {"--realtime-factor",
       Number(&Flags::realtime_factor, 0.0, kMaxDouble, "--realtime-factor must be a number >= 0")},
      {"--sim-mapping-lag", Number(&Flags::sim_mapping_lag, 0.0, 60.0,
                                   "--sim-mapping-lag must be a number of seconds in [0, 60]")},
      {"--seed", Number(&Flags::seed, std::uint64_t{0}, std::numeric_limits<std::uint64_t>::max(),
                        "--seed must be a non-negative integer")},
      {"--web-root", Text(&Flags::web_root)},
      {"--detector-params", Text(&Flags::detector_params)},
      {"--pointing-stats", Text(&Flags::pointing_stats)},
      {"--token-file", Text(&Flags::token_file)},
      {"--allow-origin",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->allowed_origins.emplace_back(v);
         return std::nullopt;
       }},
      {"--max-connections",
       Number(&Flags::max_connections, 1, kMaxInt, "--max-connections must be a positive integer")},
      {"--camera-frames",
       [](std::string_view v, Flags* f) -> std::optional<std::string> {
         f->camera_frames = std::string(v);
         if (f->camera_frames != "auto" && f->camera_frames != "when-ready" &&
             f->camera_frames != "next-tick" && f->camera_frames != "inline")
           return "--camera-frames must be auto, when-ready, next-tick or inline";
         return std::nullopt;
       }},
      {"--loop-priority",
       Number(&Flags::loop_priority, 0, 99, "--loop-priority must be an integer in 0..99")},
      {"--io-nice", Number(&Flags::io_nice, 0, 19, "--io-nice must be an integer in 0..19")},
  };
  return flags;
}

// The flags without a value: true if `a` is one (and set).
bool SetSwitch(std::string_view a, Flags* f) {
  if (a == "--no-camera") {
    f->camera = false;
  } else if (a == "--require-token") {
    f->require_token = true;
  } else if (a == "--open-reads") {
    f->open_reads = true;
  } else if (a == "--loop") {
    f->loop_bag = true;
  } else {
    return false;
  }
  return true;
}

// --robot ros runs on the robot's clock and sensors: the simulator's flags are refused, and
// --site is its own. An error naming the first such flag given.
std::optional<std::string> CheckLiveRobotFlags(const Flags& f) {
  static const std::vector<std::string_view> sim_only = {
      "--world", "--realtime-factor", "--sim-mapping-lag", "--seed", "--camera-frames"};
  for (const std::string& g : f.given) {
    if (f.robot == "ros" && std::find(sim_only.begin(), sim_only.end(), g) != sim_only.end())
      return g +
             " is a simulator flag: --robot ros runs on the robot's own clock and sensors "
             "(see --help)";
    if (f.robot != "ros" && g == "--site")
      return "--site names a live robot's site (--robot ros); the simulator's is its world's "
             "name, a replay's its bag's";
  }
  return std::nullopt;
}

// Returns an exit code if the program should exit now.
std::optional<int> ParseFlags(int argc, char** argv, Flags* f) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kHelp;
      return 0;
    }
    f->given.emplace_back(a);
    if (SetSwitch(a, f)) continue;
    const auto& flags = ValueFlags();
    const auto flag = std::find_if(flags.begin(), flags.end(),
                                   [&](const auto& entry) { return entry.first == a; });
    if (flag == flags.end()) return Fail("unknown option '" + std::string(a) + "' (see --help)");
    if (i + 1 >= argc) return Fail(std::string(a) + " needs a value (see --help)");
    if (auto bad = flag->second(argv[++i], f)) return Fail(*bad);
  }
  if (f->robot == "replay") {
    if (!f->bag) return Fail("--robot replay needs --bag FILE.bag (see --help)");
    if (f->world) return Fail("--world is the simulator's; --robot replay plays --bag");
  } else if (f->bag || f->loop_bag || f->rate) {
    return Fail("--bag, --rate and --loop need --robot replay (see --help)");
  } else if (f->robot == "sim" && f->ros_config) {
    return Fail("--ros-config needs --robot ros or --robot replay (see --help)");
  }
  if (f->simulate_map) {
    if (f->robot != "sim") return Fail("--simulate-map is the simulator's (--robot sim)");
    if (!f->map) return Fail("--simulate-map needs --map FILE.yaml, the map it simulates");
    if (f->world) return Fail("--simulate-map and --world both give the simulated world");
  }
  if (auto bad = CheckLiveRobotFlags(*f)) return Fail(*bad);
  return std::nullopt;
}

// Shortest token a token file may hold (a generated one has 64 hex digits).
constexpr std::size_t kMinTokenLength = 16;

// The API token of `path`: read if the file exists (it must be private to its owner), else
// generated and written with mode 0600 (`*created` = true; the caller prints it once).
semnav::Result<std::string> LoadOrCreateToken(const std::string& path, bool* created) {
  using semnav::ErrorCode;
  using semnav::MakeError;
  *created = false;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if ((st.st_mode & 077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%03o", static_cast<unsigned>(st.st_mode & 0777));
      return MakeError(ErrorCode::kFailedPrecondition, "token file " + path +
                                                           " is accessible by others (mode " +
                                                           mode + "); run chmod 600 " + path);
    }
    std::ifstream in(path);
    std::string token;
    if (!in) return MakeError(ErrorCode::kUnavailable, "cannot read token file " + path);
    std::getline(in, token);  // an empty file leaves `token` empty
    const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v'; };
    while (!token.empty() && blank(token.back())) token.pop_back();
    while (!token.empty() && blank(token.front())) token.erase(token.begin());
    // An empty token would switch authentication off without a word: refuse it.
    if (token.empty())
      return MakeError(ErrorCode::kFailedPrecondition,
                       "token file " + path +
                           " is empty or blank: refusing to start without an API token (delete "
                           "the file to have a new token generated, or write one into it)");
    if (token.size() < kMinTokenLength || std::any_of(token.begin(), token.end(), [](char c) {
          return static_cast<unsigned char>(c) <= ' ' || c == 0x7f;
        }))
      return MakeError(ErrorCode::kFailedPrecondition,
                       "token file " + path + " holds no usable token (need at least " +
                           std::to_string(kMinTokenLength) +
                           " printable characters without spaces on its first line)");
    return token;
  }
  if (errno != ENOENT)
    return MakeError(ErrorCode::kUnavailable,
                     "cannot stat token file " + path + ": " + std::strerror(errno));
  const std::string token = semnav::api::GenerateApiToken();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    return MakeError(ErrorCode::kUnavailable,
                     "cannot create token file " + path + ": " + std::strerror(errno));
  const std::string line = token + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) &&
                       ::fsync(fd) == 0;
  ::close(fd);
  if (!written) {
    ::unlink(path.c_str());
    return MakeError(ErrorCode::kUnavailable, "cannot write token file " + path);
  }
  *created = true;
  return token;
}

// Blocks SIGINT and SIGTERM in every thread (the main thread waits for them with sigwait) and
// ignores SIGPIPE; returns the set to wait for.
sigset_t BlockStopSignals() {
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return stop_signals;
}

// The failures of the start-up steps below: the message main prints before exiting with 2.
template <class T>
using OrMessage = std::expected<T, std::string>;

// The world to simulate: --simulate-map's map (`map`, loaded from --map), the --world file or
// the built-in office.
semnav::Result<semnav::sim::World> SimulatedWorld(const Flags& flags,
                                                  const semnav::OccupancyGrid* map) {
  using namespace semnav;
  if (flags.simulate_map && map) {
    sim::GridWorldOptions o;
    o.name = std::filesystem::path(*flags.map).stem().string();
    o.robot_start = *flags.simulate_map;
    return sim::WorldFromOccupancyGrid(*map, o);
  }
  return flags.world ? sim::LoadWorldFile(*flags.world) : sim::ParseWorld(sim::DefaultWorldJson());
}

// The simulated robot in the world of SimulatedWorld; `*world_name` is the world's name.
OrMessage<std::unique_ptr<semnav::sim::Simulator>> MakeSimulator(const Flags& flags,
                                                                 const semnav::OccupancyGrid* map,
                                                                 std::string* world_name) {
  using namespace semnav;
  auto world = SimulatedWorld(flags, map);
  if (!world) return std::unexpected("cannot load world: " + world.error().message);
  *world_name = world->name;

  sim::SimulatorOptions sim_options;
  sim_options.seed = flags.seed;
  sim_options.enable_camera = flags.camera;
  // Camera frames rendered by the robot loop's camera-driver thread, off the control path.
  sim_options.camera_exposures = flags.camera_frames != "inline";
  // Simulated users point with errors of their own (drawn per user), not the estimator's model.
  sim_options.per_user_pointing = true;
  if (auto s = sim_options.Validate(); !s) return std::unexpected(s.error().message);
  auto simulator = sim::Simulator::Create(std::move(*world), sim_options);
  if (!simulator)
    return std::unexpected("cannot start the simulator: " + simulator.error().message);
  return std::move(*simulator);
}

// The recorded robot of --bag: the site its map is stored under is "replay " + the bag's name.
OrMessage<std::unique_ptr<semnav::robot::Robot>> MakeReplay(const Flags& flags,
                                                            std::string* world_name) {
  using namespace semnav;
  robot::ReplayOptions options;
  options.bag = *flags.bag;
  options.loop = flags.loop_bag;
  if (flags.ros_config) {
    auto config = robot::LoadRosRobotConfig(*flags.ros_config);
    if (!config) return std::unexpected("cannot load --ros-config: " + config.error().message);
    options.config = std::move(*config);
  }
  options.period = options.config.loop_period;
  auto replay = robot::MakeReplayRobot(options);
  if (!replay) return std::unexpected("cannot replay: " + replay.error().message);
  *world_name = "replay " + std::filesystem::path(options.bag).stem().string();
  std::cout << "semnav-server: replaying " << options.bag << (options.loop ? " (looping)" : "")
            << std::endl;
  return std::move(*replay);
}

// The robot --robot names; `*world_name` names the site its map is stored under.
// --robot ros: the live robot of --ros-config (without the cloud under --no-camera); its map
// is stored under --site.
OrMessage<std::unique_ptr<semnav::robot::Robot>> MakeLiveRobot(const Flags& flags,
                                                               std::string* world_name) {
  using namespace semnav;
  const std::string path = flags.ros_config.value_or(SEMNAV_CONFIG_DIR "/ros_robot.yaml");
  auto options = robot::LoadLiveRobotOptions(path);
  if (!options) return std::unexpected("cannot load --ros-config: " + options.error().message);
  if (!flags.camera) options->config.camera.cloud_topic = options->config.camera.info_topic = "";
  auto live = robot::MakeLiveRobot(*options);
  if (!live) return std::unexpected("cannot start the ROS node: " + live.error().message);
  *world_name = flags.site;
  std::cout << "semnav-server: ROS node /" << options->live.node_name << ", master "
            << std::getenv("ROS_MASTER_URI") << " (" << path << ")" << std::endl;
  return std::move(*live);
}

OrMessage<std::unique_ptr<semnav::robot::Robot>> MakeRobot(const Flags& flags,
                                                           const semnav::OccupancyGrid* map,
                                                           std::string* world_name) {
  if (flags.robot == "replay") return MakeReplay(flags, world_name);
  if (flags.robot == "ros") return MakeLiveRobot(flags, world_name);
  auto simulator = MakeSimulator(flags, map, world_name);
  if (!simulator) return std::unexpected(simulator.error());
  return std::make_unique<semnav::robot::SimRobot>(std::move(*simulator));
}

OrMessage<semnav::server::RobotLoopOptions> LoopOptions(const Flags& flags,
                                                        const std::string& world_name) {
  semnav::server::RobotLoopOptions loop_options;
  loop_options.realtime_factor = flags.realtime_factor;
  loop_options.sim_mapping_max_lag = flags.sim_mapping_lag;
  loop_options.realtime_priority = flags.loop_priority;
  if (flags.camera_frames == "when-ready")
    loop_options.camera_delivery = semnav::server::FrameDelivery::kWhenReady;
  else if (flags.camera_frames == "next-tick")
    loop_options.camera_delivery = semnav::server::FrameDelivery::kNextTick;
  loop_options.world_name = world_name;
  loop_options.database_path = semnav::storage::DescribeDatabaseLocation(flags.db);
  loop_options.initial_pose = flags.initial_pose;
  // A building's map (--map): the robot's scans are checked against it before it writes.
  loop_options.check_scan_agreement = flags.map.has_value();
  if (auto s = loop_options.Validate(); !s) return std::unexpected(s.error().message);
  return loop_options;
}

// Semantic mapping (it needs the camera; null without): the landmarks stored for this world come
// back, and landmark changes are stored as they happen, keyed by the ids robots sharing the
// database share (`*shared`, created here; it must outlive the worker), through `*gate`
// (map_write_gate.h: held while the robot's scans disagree with --map).
OrMessage<std::unique_ptr<semnav::server::MappingWorker>> MakeMapper(
    const Flags& flags, semnav::storage::MapStore* database, const std::string& world_name,
    std::unique_ptr<semnav::server::SharedLandmarks>* shared,
    std::shared_ptr<semnav::server::MapWriteGate>* gate) {
  using namespace semnav;
  if (!flags.camera) return nullptr;
  static_assert(server::MappingWorker::kFirstObjectId == storage::kFirstObjectLandmarkId,
                "the worker's object ids and the database's object range start together");
  const server::MappingWorkerOptions options;
  auto ids = server::SharedLandmarks::Create(*database, world_name, {options.slam, {}});
  if (!ids) return std::unexpected("cannot map the shared landmarks: " + ids.error().message);
  *shared = std::move(*ids);
  server::SharedLandmarks* registry = shared->get();
  // The map of a previous run of this world comes back (the same map frame: the robot's start,
  // or the building's with --initial-pose).
  auto stored = database->LoadLandmarks(world_name);
  if (!stored) return std::unexpected("cannot load the stored map: " + stored.error().message);
  if (!stored->empty())
    std::cout << "semnav-server: restored " << stored->size() << " landmarks from "
              << database->description() << std::endl;
  registry->AddRestored(*stored);
  std::set<int> restored;
  for (const auto& l : *stored) restored.insert(l.id);
  *gate = std::make_shared<server::MapWriteGate>(
      [registry](const std::vector<slam::Landmark>& changed) { return registry->Save(changed); },
      std::move(restored));
  auto worker = server::MappingWorker::Create(
      options,
      [g = *gate](const std::vector<slam::Landmark>& changed, double) { g->Save(changed); },
      *stored,
      [registry, g = *gate](int id, const std::optional<std::string>& label) -> Status {
        if (auto s = g->CheckLabelWrite(); !s) return s;
        return registry->SetLabel(id, label);
      },
      [registry, g = *gate](const slam::Landmark& object) -> Status {
        if (auto s = g->CheckLabelWrite(); !s) return s;
        return registry->SaveObject(object);
      });
  if (!worker) return std::unexpected("cannot start semantic mapping: " + worker.error().message);
  return std::move(*worker);
}

// Interactive labeling with the --pointing-stats statistics.
std::optional<std::string> EnableLabeling(const Flags& flags, semnav::server::RobotLoop* loop) {
  using namespace semnav;
  auto table = gesture::LoadPointingStats(flags.pointing_stats);
  if (!table) return "cannot load pointing statistics: " + table.error().message;
  // The hand frame the statistics were measured in (config/pointing_stats.txt: gravity, the
  // default; the paper's Table 2 file: sensor_z).
  gesture::PointingEstimatorOptions estimator_options;
  if (table->hand_frame) estimator_options.hand_frame = *table->hand_frame;
  auto estimator = gesture::PointingEstimator::Create(std::move(*table), estimator_options);
  if (!estimator) return "bad pointing statistics: " + estimator.error().message;
  loop->EnableLabeling(std::make_shared<const gesture::PointingEstimator>(std::move(*estimator)));
  return std::nullopt;
}

// The durable outbox of a PostgreSQL --db: --db-outbox, else beside the token file.
std::string OutboxPath(const Flags& flags) {
  if (flags.db_outbox) return *flags.db_outbox;
  const std::filesystem::path beside =
      flags.token_file ? std::filesystem::path(*flags.token_file).parent_path() : "data";
  return (beside / "semnav.outbox.db").string();
}

// The HTTP server's options; `*token_note` is what to print about the API token, if one is needed.
OrMessage<semnav::api::ServerOptions> HttpOptions(const Flags& flags, std::string* token_note) {
  using namespace semnav;
  api::ServerOptions http_options;
  http_options.host = flags.host;
  http_options.port = static_cast<std::uint16_t>(flags.port);
  http_options.web_root = flags.web_root;
  http_options.open_reads = flags.open_reads;
  http_options.allowed_origins = flags.allowed_origins;
  http_options.max_connections = flags.max_connections;
  http_options.io_nice = flags.io_nice;
  if (flags.require_token || !api::IsLoopbackHost(flags.host)) {
    const bool url = semnav::storage::ParseDatabaseLocation(flags.db)
                         .value_or(semnav::storage::DatabaseLocation{})
                         .backend != semnav::storage::Backend::kSqlite;
    if (url && !flags.token_file)
      return std::unexpected(
          "the API needs a token here and --db is a database server: give --token-file FILE "
          "(the default, the --db path + \".token\", is for an SQLite file)");
    const std::string token_file = flags.token_file.value_or(flags.db + ".token");
    bool created = false;
    auto token = LoadOrCreateToken(token_file, &created);
    if (!token) return std::unexpected(token.error().message);
    http_options.api_token = *token;
    // The token goes to a terminal only: a non-tty stdout (journald, container logs, a pipe)
    // is read by more people than the token file's owner.
    if (!created)
      *token_note = "semnav-server: API token required (stored in " + token_file + ")";
    else if (::isatty(STDOUT_FILENO) == 1)
      *token_note = "semnav-server: API token (shown once; stored in " + token_file +
                    ", mode 0600): " + *token;
    else
      *token_note = "semnav-server: API token generated and stored in " + token_file +
                    " (mode 0600); not printed because stdout is not a terminal (read it with: "
                    "cat " +
                    token_file + ")";
  }
  if (auto s = http_options.Validate(); !s) return std::unexpected(s.error().message);
  return http_options;
}

// Runs the loop and serves the API until SIGINT or SIGTERM, then stops both and closes the
// database. The exit code.
int ServeUntilStopped(semnav::server::RobotLoop& loop, const semnav::api::ServerOptions& options,
                      const std::string& token_note, const Flags& flags,
                      const std::string& world_name, semnav::storage::MapStore& db,
                      semnav::server::SharedMapFollower* follower, const sigset_t& stop_signals) {
  using namespace semnav;
  loop.Start();
  auto http = api::HttpServer::Start(loop, options);
  if (!http) {
    loop.Stop();
    return Fail("cannot serve on " + flags.host + ":" + std::to_string(flags.port) + ": " +
                http.error().message);
  }
  std::cout << "semnav-server listening on http://" << flags.host << ":" << (*http)->port() << "/"
            << std::endl;
  std::cout << "semnav-server: viewer at http://" << flags.host << ":" << (*http)->port()
            << "/  (world '" << world_name << "', database " << db.description()
            << ", Ctrl-C stops)" << std::endl;
  if (!token_note.empty()) std::cout << token_note << std::endl;

  int sig = 0;
  sigwait(&stop_signals, &sig);
  std::cout << "semnav-server: stopping (" << (sig == SIGINT ? "SIGINT" : "SIGTERM") << ")"
            << std::endl;
  (*http)->Stop();
  if (follower != nullptr) follower->Stop();
  loop.Stop();
  if (auto s = db.Close(); !s) {
    std::cerr << "semnav-server: closing the database: " << s.error().message
              << (db.backend() == storage::Backend::kSqlite
                      ? " (committed data is kept in the -wal file)\n"
                      : "\n");
  }
  std::cout << "semnav-server: stopped, database closed" << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace semnav;
  Flags flags;
  if (auto code = ParseFlags(argc, argv, &flags)) return *code;
  const sigset_t stop_signals = BlockStopSignals();

  std::optional<OccupancyGrid> imported_map;
  if (flags.map) {
    auto grid = mapio::LoadRosMap(*flags.map);
    if (!grid) return Fail("cannot load --map " + *flags.map + ": " + grid.error().message);
    imported_map = std::move(*grid);
  }

  std::string world_name;
  auto robot = MakeRobot(flags, imported_map ? &*imported_map : nullptr, &world_name);
  if (!robot) return Fail(robot.error());

  storage::DatabaseOptions db_options;
  db_options.busy_timeout = flags.db_busy_timeout;
  if (storage::ParseDatabaseLocation(flags.db).value_or(storage::DatabaseLocation{}).backend ==
      storage::Backend::kPostgres)
    db_options.outbox_path = OutboxPath(flags);
  auto db = storage::OpenMapStore(flags.db, db_options);
  const auto where = storage::ParseDatabaseLocation(flags.db);  // checked by ParseFlags
  if (!db && db.error().code == ErrorCode::kCorrupt && where &&
      where->backend == storage::Backend::kSqlite)
    return RefuseCorruptDatabase(flags.db, db.error());
  if (!db)
    return Fail("cannot open database '" + storage::DescribeDatabaseLocation(flags.db) +
                "': " + db.error().message);

  auto loop_options = LoopOptions(flags, world_name);
  if (!loop_options) return Fail(loop_options.error());
  loop_options->database_health = [store = db->get()] {
    const storage::StoreHealth s = store->Health();
    return api::DatabaseHealthInfo{s.connected ? "connected" : "unavailable", s.unavailable_since,
                                   s.queued_writes, s.dropped_writes, s.last_error};
  };
  auto people = server::PeoplePipeline::Load(flags.detector_params);
  if (!people) return Fail("cannot load people detectors: " + people.error().message);
  std::unique_ptr<server::SharedLandmarks> shared;  // outlives the loop (its worker's sinks)
  std::shared_ptr<server::MapWriteGate> write_gate;
  auto mapper = MakeMapper(flags, db->get(), world_name, &shared, &write_gate);
  if (!mapper) return Fail(mapper.error());
  const bool mapping = *mapper != nullptr;
  server::MappingWorker* worker = mapper->get();  // owned by the loop from here on
  server::RobotLoop loop(std::move(*robot), std::move(*people), std::move(*mapper), *loop_options);
  if (write_gate) loop.SetMapWriteGate(write_gate);
  // Interactive labeling needs the semantic map (camera) and the pointing statistics.
  if (mapping) {
    if (auto bad = EnableLabeling(flags, &loop)) return Fail(*bad);
  }

  // --map: a ROS map replaces the world's occupancy as the metric map (loaded and validated
  // before the database is opened).
  if (imported_map) {
    const int w = imported_map->width, h = imported_map->height;
    const double res = imported_map->resolution;
    if (auto s = loop.SetMetricMap(std::move(*imported_map)); !s)
      return Fail("cannot use --map " + *flags.map + ": " + s.error().message);
    std::cout << "semnav-server: metric map from " << *flags.map << " (" << w << " x " << h
              << " cells, " << res << " m/cell)" << std::endl;
  }
  // The metric map handed to planning is kept with the semantic map (a real robot may have none).
  if (const auto grid = loop.Map()) {
    if (auto s = (*db)->SaveOccupancyMap(world_name, *grid); !s)
      return Fail("cannot store the occupancy map: " + s.error().message);
  } else {
    std::cout << "semnav-server: no metric map (the robot provides none; --map FILE.yaml gives "
                 "one): go_to is unavailable"
              << std::endl;
  }

  // On a shared database (PostgreSQL), the labels other robots write show on this one's map.
  std::unique_ptr<server::SharedMapFollower> follower;
  if (worker != nullptr) {
    auto f = server::SharedMapFollower::Start(**db, world_name, *worker, *shared);
    if (!f) return Fail("cannot follow the shared map: " + f.error().message);
    follower = std::move(*f);
  }

  std::string token_note;
  auto http_options = HttpOptions(flags, &token_note);
  if (!http_options) return Fail(http_options.error());
  return ServeUntilStopped(loop, *http_options, token_note, flags, world_name, **db, follower.get(),
                           stop_signals);
}
