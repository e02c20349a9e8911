#include "semnav/sim/world.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace semnav::sim {
namespace {

using nlohmann::json;

// Every number of a world file is within this (m, s, rad, m/s ...): larger ones are typos or
// attacks, and would overflow the grids built from the world (double-to-int casts).
constexpr double kMaxMagnitude = 1e6;

std::string Shown(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// Field readers: each returns an error naming `path.key` when the field is missing (if
// required) or has the wrong type; leaves *out untouched when optional and absent.
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  std::string Field(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  bool Has(const char* key) const { return j_.contains(key); }
  const json& At(const char* key) const { return j_.at(key); }

  Status Number(const char* key, double* out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end()) return Missing(key, required);
    if (!it->is_number()) return Bad(key, "must be a number");
    const double v = it->get<double>();
    if (!std::isfinite(v)) return Bad(key, "must be finite");
    if (std::abs(v) > kMaxMagnitude) return OutOfRange(key, v);
    *out = v;
    return OkStatus();
  }
  Status OutOfRange(std::string_view key, double v) const {
    return Bad(key, "must be within +-" + Shown(kMaxMagnitude) + " (got " + Shown(v) + ")");
  }
  Status Positive(const char* key, double* out, bool required = false) const {
    double v = *out;
    if (auto s = Number(key, &v, required); !s) return s;
    if (!(v > 0)) return Bad(key, "must be > 0");
    *out = v;
    return OkStatus();
  }
  Status Int(const char* key, int* out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end()) return Missing(key, required);
    if (!it->is_number_integer()) return Bad(key, "must be an integer");
    return ToInt(key, *it, out);
  }
  // A JSON integer as an int: out of int's range is an error, never truncated.
  Status ToInt(std::string_view key, const json& n, int* out) const {
    constexpr auto kMin = std::numeric_limits<int>::min(), kMax = std::numeric_limits<int>::max();
    if (n.is_number_unsigned() ? n.get<std::uint64_t>() > static_cast<std::uint64_t>(kMax)
                               : n.get<std::int64_t>() < kMin || n.get<std::int64_t>() > kMax)
      return Bad(key, "must be an integer in " + std::to_string(kMin) + ".." +
                          std::to_string(kMax) + " (got " + n.dump() + ")");
    *out = static_cast<int>(n.get<std::int64_t>());
    return OkStatus();
  }
  Status Bool(const char* key, bool* out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end()) return Missing(key, required);
    if (!it->is_boolean()) return Bad(key, "must be true or false");
    *out = it->get<bool>();
    return OkStatus();
  }
  Status String(const char* key, std::string* out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end()) return Missing(key, required);
    if (!it->is_string()) return Bad(key, "must be a string");
    *out = it->get<std::string>();
    return OkStatus();
  }
  // A fixed-size numeric array [a, b, ...].
  template <int N>
  Status Vec(const char* key, Eigen::Matrix<double, N, 1>* out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end()) return Missing(key, required);
    if (!it->is_array() || it->size() != N)
      return Bad(key, "must be an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      if (!(*it)[i].is_number()) return Bad(key, "must be an array of numbers");
      v[i] = (*it)[i].get<double>();
      if (!std::isfinite(v[i])) return Bad(key, "must hold finite numbers");
      if (std::abs(v[i]) > kMaxMagnitude)
        return Bad(std::string(key) + "[" + std::to_string(i) + "]",
                   "must be within +-" + Shown(kMaxMagnitude) + " (got " + Shown(v[i]) + ")");
    }
    *out = v;
    return OkStatus();
  }
  Status PoseField(const char* key, Pose2* out, bool required = false) const {
    Eigen::Vector3d v(out->x, out->y, out->theta);
    if (auto s = Vec<3>(key, &v, required); !s) return s;
    *out = {v.x(), v.y(), v.z()};
    return OkStatus();
  }
  Status Albedo(const char* key, int* out) const {
    if (auto s = Int(key, out); !s) return s;
    if (*out < 0 || *out > 255) return Bad(key, "must be in 0..255");
    return OkStatus();
  }
  Status Bad(std::string_view key, const std::string& what) const {
    return MakeError(ErrorCode::kInvalidArgument, Field(key) + ": " + what);
  }

 private:
  Status Missing(const char* key, bool required) const {
    if (required) return MakeError(ErrorCode::kInvalidArgument, Field(key) + ": missing");
    return OkStatus();
  }
  const json& j_;
  std::string path_;
};

#define SEMNAV_TRY(expr)                  \
  do {                                    \
    if (auto _s = (expr); !_s) {          \
      return std::unexpected(_s.error()); \
    }                                     \
  } while (0)

// Iterates an optional top-level array of objects.
template <typename F>
Status ForEachObject(const json& root, const char* key, F&& f) {
  auto it = root.find(key);
  if (it == root.end()) return OkStatus();
  if (!it->is_array())
    return MakeError(ErrorCode::kInvalidArgument, std::string(key) + ": must be an array");
  for (size_t i = 0; i < it->size(); ++i) {
    const std::string path = std::string(key) + "[" + std::to_string(i) + "]";
    if (!(*it)[i].is_object())
      return MakeError(ErrorCode::kInvalidArgument, path + ": must be an object");
    if (auto s = f(Reader((*it)[i], path)); !s) return s;
  }
  return OkStatus();
}

Status ParseWall(const Reader& r, World* w) {
  Wall wall;
  SEMNAV_TRY(r.Vec<2>("from", &wall.from, true));
  SEMNAV_TRY(r.Vec<2>("to", &wall.to, true));
  SEMNAV_TRY(r.Positive("height", &wall.height));
  SEMNAV_TRY(r.Positive("thickness", &wall.thickness));
  SEMNAV_TRY(r.Albedo("albedo", &wall.albedo));
  if ((wall.to - wall.from).norm() < 1e-6) return r.Bad("to", "wall has zero length");
  w->walls.push_back(wall);
  return OkStatus();
}

Status ParseTable(const Reader& r, World* w) {
  Table t;
  SEMNAV_TRY(r.String("name", &t.name, true));
  SEMNAV_TRY(r.Vec<2>("center", &t.center, true));
  SEMNAV_TRY(r.Vec<2>("size", &t.size, true));
  SEMNAV_TRY(r.Number("yaw", &t.yaw));
  SEMNAV_TRY(r.Positive("height", &t.height));
  SEMNAV_TRY(r.Positive("top_thickness", &t.top_thickness));
  SEMNAV_TRY(r.Positive("leg_radius", &t.leg_radius));
  SEMNAV_TRY(r.Number("leg_inset", &t.leg_inset));
  SEMNAV_TRY(r.Albedo("albedo", &t.albedo));
  if (!(t.size.x() > 0 && t.size.y() > 0)) return r.Bad("size", "must be > 0");
  if (t.top_thickness >= t.height) return r.Bad("top_thickness", "must be < height");
  if (t.leg_inset < t.leg_radius || 2 * t.leg_inset > std::min(t.size.x(), t.size.y()))
    return r.Bad("leg_inset", "legs must fit under the top");
  w->tables.push_back(t);
  return OkStatus();
}

Status ParseDoor(const Reader& r, World* w) {
  Door d;
  SEMNAV_TRY(r.String("name", &d.name, true));
  SEMNAV_TRY(r.Vec<2>("hinge", &d.hinge, true));
  SEMNAV_TRY(r.Positive("width", &d.width, true));
  SEMNAV_TRY(r.Number("closed_angle", &d.closed_angle, true));
  SEMNAV_TRY(r.Number("open_angle", &d.open_angle, true));
  SEMNAV_TRY(r.Positive("height", &d.height));
  SEMNAV_TRY(r.Positive("frame_top", &d.frame_top));
  SEMNAV_TRY(r.Positive("thickness", &d.thickness));
  SEMNAV_TRY(r.Positive("frame_width", &d.frame_width));
  SEMNAV_TRY(r.Positive("frame_depth", &d.frame_depth));
  SEMNAV_TRY(r.Bool("spring", &d.spring));
  d.initial_angle = d.closed_angle;
  if (r.Has("initial")) {
    const json& init = r.At("initial");
    if (init.is_string() && init.get<std::string>() == "open") {
      d.initial_angle = d.open_angle;
    } else if (init.is_string() && init.get<std::string>() == "closed") {
      d.initial_angle = d.closed_angle;
    } else if (init.is_number()) {
      d.initial_angle = init.get<double>();
      if (!std::isfinite(d.initial_angle)) return r.Bad("initial", "must be finite");
      if (std::abs(d.initial_angle) > kMaxMagnitude)
        return r.OutOfRange("initial", d.initial_angle);
    } else {
      return r.Bad("initial", "must be \"open\", \"closed\" or an angle");
    }
  }
  if (d.frame_top < d.height) return r.Bad("frame_top", "must be >= height");
  if (r.Has("sign")) {
    if (!r.At("sign").is_object()) return r.Bad("sign", "must be an object");
    Reader s(r.At("sign"), r.Field("sign"));
    DoorSign sign;
    SEMNAV_TRY(s.String("room", &sign.room, true));
    SEMNAV_TRY(s.String("name", &sign.name));
    SEMNAV_TRY(s.Vec<2>("position", &sign.position, true));
    SEMNAV_TRY(s.Number("facing", &sign.facing, true));
    SEMNAV_TRY(s.Positive("height", &sign.height));
    SEMNAV_TRY(s.Vec<2>("size", &sign.size));
    SEMNAV_TRY(s.Positive("thickness", &sign.thickness));
    if (!(sign.size.x() > 0 && sign.size.y() > 0)) return s.Bad("size", "must be > 0");
    d.sign = sign;
  }
  w->doors.push_back(d);
  return OkStatus();
}

Status ParseObject(const Reader& r, World* w) {
  Object o;
  SEMNAV_TRY(r.String("name", &o.name, true));
  SEMNAV_TRY(r.String("type", &o.type));
  if (o.type != "can") return r.Bad("type", "unknown object type '" + o.type + "' (known: can)");
  SEMNAV_TRY(r.Vec<2>("center", &o.center, true));
  SEMNAV_TRY(r.Positive("radius", &o.radius));
  SEMNAV_TRY(r.Positive("height", &o.height));
  SEMNAV_TRY(r.Number("base", &o.base));
  SEMNAV_TRY(r.String("on_table", &o.on_table));
  SEMNAV_TRY(r.Albedo("albedo", &o.albedo));
  if (!o.on_table.empty()) {
    const Table* table = nullptr;
    for (const Table& t : w->tables)
      if (t.name == o.on_table) table = &t;
    if (!table) return r.Bad("on_table", "no table named '" + o.on_table + "'");
    o.base = table->height;
  }
  if (o.base < 0) return r.Bad("base", "must be >= 0");
  w->objects.push_back(o);
  return OkStatus();
}

Status ParseAction(const Reader& r, ScriptAction* a) {
  std::string type;
  SEMNAV_TRY(r.String("action", &type, true));
  if (type == "walk") {
    a->type = ScriptAction::Type::kWalk;
    SEMNAV_TRY(r.Vec<2>("to", &a->to, true));
    SEMNAV_TRY(r.Positive("speed", &a->speed));
    if (a->speed > 3.0) return r.Bad("speed", "must be <= 3 m/s");
  } else if (type == "wait") {
    a->type = ScriptAction::Type::kWait;
    SEMNAV_TRY(r.Positive("duration", &a->duration, true));
  } else if (type == "face") {
    a->type = ScriptAction::Type::kFace;
    if (r.Has("yaw")) {
      double yaw = 0;
      SEMNAV_TRY(r.Number("yaw", &yaw));
      a->yaw = yaw;
    } else if (r.Has("toward")) {
      Eigen::Vector2d p;
      SEMNAV_TRY(r.Vec<2>("toward", &p));
      a->toward = p;
    } else {
      return r.Bad("yaw", "face needs \"yaw\" or \"toward\"");
    }
  } else if (type == "point") {
    a->type = ScriptAction::Type::kPoint;
    SEMNAV_TRY(r.Vec<3>("target", &a->target, true));
    SEMNAV_TRY(r.Positive("duration", &a->duration, true));
  } else if (type == "hold_door") {
    a->type = ScriptAction::Type::kHoldDoor;
    SEMNAV_TRY(r.String("door", &a->door, true));
    SEMNAV_TRY(r.Positive("duration", &a->duration, true));
    if (r.Has("point")) {
      Eigen::Vector3d t;
      SEMNAV_TRY(r.Vec<3>("point", &t));
      a->point = t;
      if (r.Has("point_duration")) SEMNAV_TRY(r.Positive("point_duration", &a->point_duration));
    }
  } else {
    return r.Bad("action", "unknown action '" + type + "' (walk, wait, face, point, hold_door)");
  }
  return OkStatus();
}

Status ParsePerson(const Reader& r, World* w) {
  Person p;
  SEMNAV_TRY(r.Int("id", &p.id, true));
  SEMNAV_TRY(r.String("name", &p.name, true));
  SEMNAV_TRY(r.Bool("user", &p.is_user));
  SEMNAV_TRY(r.PoseField("start", &p.start, true));
  SEMNAV_TRY(r.Positive("height", &p.height));
  SEMNAV_TRY(r.Bool("loop", &p.loop));
  SEMNAV_TRY(r.Albedo("albedo", &p.torso_albedo));
  if (p.height < 1.0 || p.height > 2.3) return r.Bad("height", "must be in [1.0, 2.3] m");
  for (const Person& other : w->people)
    if (other.id == p.id) return r.Bad("id", "duplicate person id " + std::to_string(p.id));
  if (r.Has("script")) {
    const json& s = r.At("script");
    if (!s.is_array()) return r.Bad("script", "must be an array");
    for (size_t i = 0; i < s.size(); ++i) {
      const std::string path = r.Field("script") + "[" + std::to_string(i) + "]";
      if (!s[i].is_object())
        return MakeError(ErrorCode::kInvalidArgument, path + ": must be an object");
      ScriptAction a;
      SEMNAV_TRY(ParseAction(Reader(s[i], path), &a));
      if (a.type == ScriptAction::Type::kHoldDoor && !w->FindDoor(a.door))
        return MakeError(ErrorCode::kInvalidArgument,
                         path + ".door: no door named '" + a.door + "'");
      p.script.push_back(a);
    }
  }
  if (p.loop) {
    bool moves = false;
    for (const auto& a : p.script) moves |= a.type != ScriptAction::Type::kFace;
    if (!moves) return r.Bad("loop", "a looping script needs a walk, wait, point or hold_door");
  }
  w->people.push_back(std::move(p));
  return OkStatus();
}

// The world's geometry (walls, tables, doors, objects, people, the robot's start) spans at most
// kMaxWorldExtent per axis: the simulator's occupancy and ray-casting grids cover it at a few cm
// per cell (a 1e6 m world would be 1e15 cells).
constexpr double kMaxWorldExtent = 500.0;  // m (10^4 x 10^4 cells of the 5 cm occupancy grid)

Status CheckExtent(const World& w) {
  Eigen::Vector2d lo = Eigen::Vector2d(w.robot.start.x, w.robot.start.y), hi = lo;
  std::array<std::string, 2> lo_what = {"robot.start", "robot.start"}, hi_what = lo_what;
  const auto add = [&](const Eigen::Vector2d& p, const std::string& what) {
    for (int k = 0; k < 2; ++k) {
      if (p[k] < lo[k]) lo[k] = p[k], lo_what[k] = what;
      if (p[k] > hi[k]) hi[k] = p[k], hi_what[k] = what;
    }
  };
  for (std::size_t i = 0; i < w.walls.size(); ++i) {
    add(w.walls[i].from, "walls[" + std::to_string(i) + "].from");
    add(w.walls[i].to, "walls[" + std::to_string(i) + "].to");
  }
  for (std::size_t i = 0; i < w.tables.size(); ++i)
    add(w.tables[i].center, "tables[" + std::to_string(i) + "].center");
  for (std::size_t i = 0; i < w.doors.size(); ++i)
    add(w.doors[i].hinge, "doors[" + std::to_string(i) + "].hinge");
  for (std::size_t i = 0; i < w.objects.size(); ++i)
    add(w.objects[i].center, "objects[" + std::to_string(i) + "].center");
  for (std::size_t i = 0; i < w.people.size(); ++i)
    add(Eigen::Vector2d(w.people[i].start.x, w.people[i].start.y),
        "people[" + std::to_string(i) + "].start");
  for (int k = 0; k < 2; ++k) {
    if (hi[k] - lo[k] > kMaxWorldExtent)
      return MakeError(ErrorCode::kInvalidArgument,
                       "world: spans " + Shown(hi[k] - lo[k]) + " m in " + (k ? "y" : "x") +
                           " (from " + lo_what[k] + " to " + hi_what[k] + "); at most " +
                           Shown(kMaxWorldExtent) + " m");
  }
  return OkStatus();
}

Result<World> ParseRoot(const json& root) {
  if (!root.is_object())
    return MakeError(ErrorCode::kInvalidArgument, "world: must be a JSON object");
  World w;
  Reader top(root, "");
  SEMNAV_TRY(top.String("name", &w.name, true));
  if (!root.contains("robot")) return MakeError(ErrorCode::kInvalidArgument, "robot: missing");
  if (!root["robot"].is_object())
    return MakeError(ErrorCode::kInvalidArgument, "robot: must be an object");
  Reader robot(root["robot"], "robot");
  SEMNAV_TRY(robot.PoseField("start", &w.robot.start, true));
  SEMNAV_TRY(robot.Positive("radius", &w.robot.radius));
  SEMNAV_TRY(robot.Positive("height", &w.robot.height));
  SEMNAV_TRY(ForEachObject(root, "walls", [&](const Reader& r) { return ParseWall(r, &w); }));
  SEMNAV_TRY(ForEachObject(root, "tables", [&](const Reader& r) { return ParseTable(r, &w); }));
  SEMNAV_TRY(ForEachObject(root, "doors", [&](const Reader& r) { return ParseDoor(r, &w); }));
  SEMNAV_TRY(ForEachObject(root, "objects", [&](const Reader& r) { return ParseObject(r, &w); }));
  SEMNAV_TRY(ForEachObject(root, "people", [&](const Reader& r) { return ParsePerson(r, &w); }));
  SEMNAV_TRY(ForEachObject(root, "groups", [&](const Reader& r) -> Status {
    Group g;
    SEMNAV_TRY(r.String("name", &g.name));
    if (!r.Has("members") || !r.At("members").is_array())
      return r.Bad("members", "must be an array of person ids");
    for (const json& m : r.At("members")) {
      if (!m.is_number_integer()) return r.Bad("members", "must be an array of person ids");
      int id = 0;
      SEMNAV_TRY(r.ToInt("members", m, &id));
      bool found = false;
      for (const Person& p : w.people) found |= p.id == id;
      if (!found) return r.Bad("members", "no person with id " + std::to_string(id));
      g.members.push_back(id);
    }
    if (g.members.size() < 2) return r.Bad("members", "a group needs at least two people");
    w.groups.push_back(std::move(g));
    return OkStatus();
  }));
  std::set<std::string> names;
  for (const Door& d : w.doors)
    if (!names.insert("door:" + d.name).second)
      return MakeError(ErrorCode::kInvalidArgument, "doors: duplicate name '" + d.name + "'");
  for (const Table& t : w.tables)
    if (!names.insert("table:" + t.name).second)
      return MakeError(ErrorCode::kInvalidArgument, "tables: duplicate name '" + t.name + "'");
  SEMNAV_TRY(CheckExtent(w));
  int users = 0;
  for (const Person& p : w.people) users += p.is_user ? 1 : 0;
  if (!w.people.empty() && users != 1)
    return MakeError(ErrorCode::kInvalidArgument,
                     "people: exactly one person must have \"user\": true (found " +
                         std::to_string(users) + ")");
  return w;
}

}  // namespace

const Person* World::user() const {
  for (const Person& p : people)
    if (p.is_user) return &p;
  return nullptr;
}

const Door* World::FindDoor(std::string_view door_name) const {
  for (const Door& d : doors)
    if (d.name == door_name) return &d;
  return nullptr;
}

Result<World> ParseWorld(std::string_view json_text) {
  try {
    json root =
        json::parse(json_text.begin(), json_text.end(), nullptr, /*allow_exceptions=*/false);
    if (root.is_discarded()) return MakeError(ErrorCode::kInvalidArgument, "world: not valid JSON");
    return ParseRoot(root);
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kInvalidArgument, std::string("world: ") + e.what());
  }
}

Result<World> LoadWorldFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIo, "cannot open world file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return MakeError(ErrorCode::kIo, "cannot read world file '" + path + "'");
  return ParseWorld(ss.str());
}

Status GridWorldOptions::Validate() const {
  const auto bad = [](const std::string& m) {
    return MakeError(ErrorCode::kInvalidArgument, "grid world: " + m);
  };
  if (name.empty()) return bad("name must not be empty");
  if (!std::isfinite(robot_start.x) || !std::isfinite(robot_start.y) ||
      !std::isfinite(robot_start.theta))
    return bad("robot_start must be finite");
  if (!(robot_radius > 0 && robot_radius <= 10)) return bad("robot_radius must be in (0, 10] m");
  if (!(wall_height > 0 && wall_height <= 100)) return bad("wall_height must be in (0, 100] m");
  if (occupied_threshold < 1 || occupied_threshold > 100)
    return bad("occupied_threshold must be in 1..100");
  if (max_walls < 1) return bad("max_walls must be >= 1");
  return OkStatus();
}

Result<World> WorldFromOccupancyGrid(const OccupancyGrid& grid, const GridWorldOptions& o) {
  SEMNAV_TRY(o.Validate());
  const auto bad = [](const std::string& m) {
    return MakeError(ErrorCode::kInvalidArgument, "grid world: " + m);
  };
  if (!(std::isfinite(grid.resolution) && grid.resolution > 0) || !grid.origin.allFinite() ||
      grid.width <= 0 || grid.height <= 0 ||
      grid.cells.size() != static_cast<std::size_t>(grid.width) * grid.height)
    return bad("the grid is empty or inconsistent");
  const auto wall = [&](int col, int row) {
    const std::int8_t v = grid.At(col, row);
    return v == OccupancyGrid::kUnknown ? o.unknown_is_wall : v >= o.occupied_threshold;
  };
  World w;
  w.name = o.name;
  w.robot.start = o.robot_start;
  w.robot.radius = o.robot_radius;
  const double res = grid.resolution;
  // A box of wall cells [c0, c1) x [r0, r1) as a wall along x: the centre line at mid height of
  // the box, as thick as the box is tall (walls are exact boxes, no end extension).
  const auto emit = [&](int c0, int c1, int r0, int r1) {
    const double y = grid.origin.y() + 0.5 * (r0 + r1) * res;
    Wall box;
    box.from = {grid.origin.x() + c0 * res, y};
    box.to = {grid.origin.x() + c1 * res, y};
    box.thickness = (r1 - r0) * res;
    box.height = o.wall_height;
    w.walls.push_back(box);
  };
  // Runs of wall cells per row; a run that repeats exactly in the next row extends its box.
  std::map<std::pair<int, int>, int> open;  // (c0, c1) -> first row
  for (int row = 0; row <= grid.height; ++row) {
    std::map<std::pair<int, int>, int> next;
    for (int col = 0; row < grid.height && col < grid.width;) {
      if (!wall(col, row)) {
        ++col;
        continue;
      }
      const int c0 = col;
      while (col < grid.width && wall(col, row)) ++col;
      const auto run = std::make_pair(c0, col);
      const auto it = open.find(run);
      next[run] = it == open.end() ? row : it->second;
    }
    for (const auto& [run, r0] : open)
      if (!next.count(run)) emit(run.first, run.second, r0, row);
    if (w.walls.size() > o.max_walls)
      return bad("the grid makes more than " + std::to_string(o.max_walls) + " wall boxes");
    open = std::move(next);
  }
  // The start: on the grid, on a floor cell, no wall cell within the robot's radius.
  const Eigen::Vector2d start(o.robot_start.x, o.robot_start.y);
  const Eigen::Vector2i cell = grid.CellOf(start);
  if (!grid.InBounds(cell.x(), cell.y()))
    return bad("robot_start (" + Shown(start.x()) + ", " + Shown(start.y()) + ") is off the grid");
  const int reach = static_cast<int>(std::ceil(o.robot_radius / res)) + 1;
  for (int row = std::max(0, cell.y() - reach); row <= std::min(grid.height - 1, cell.y() + reach);
       ++row)
    for (int col = std::max(0, cell.x() - reach); col <= std::min(grid.width - 1, cell.x() + reach);
         ++col) {
      if (!wall(col, row)) continue;
      const Eigen::Vector2d lo = grid.origin + res * Eigen::Vector2d(col, row);
      const Eigen::Vector2d nearest = start.cwiseMax(lo).cwiseMin(lo + Eigen::Vector2d(res, res));
      if ((nearest - start).norm() < o.robot_radius) {
        const Eigen::Vector2d c = grid.CellCenter(col, row);
        return bad("robot_start (" + Shown(start.x()) + ", " + Shown(start.y()) + ") is within " +
                   Shown(o.robot_radius) + " m of the wall cell at (" + Shown(c.x()) + ", " +
                   Shown(c.y()) + ")");
      }
    }
  SEMNAV_TRY(CheckExtent(w));
  return w;
}

}  // namespace semnav::sim
