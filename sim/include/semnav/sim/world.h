// The simulated world: static geometry (walls, tables, doors with frames and signs, objects)
// and scripted people, as read from a JSON world file (format: sim/worlds/README.md).
// Map frame: x forward, y left, z up; metres and radians; yaw CCW from +x.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::sim {

// Surface brightness (0..255) used by the camera's grayscale image.
struct Albedo {
  static constexpr int kWall = 200;
  static constexpr int kDoorFrame = 170;
  static constexpr int kDoorLeaf = 120;
  static constexpr int kTableTop = 150;
  static constexpr int kTableLeg = 60;
  static constexpr int kFloor = 90;
  static constexpr int kCan = 35;
  static constexpr int kSign = 245;
  static constexpr int kPersonLegs = 45;
  static constexpr int kPersonTorso = 80;
  static constexpr int kPersonSkin = 185;
};

struct Wall {
  Eigen::Vector2d from{0, 0}, to{0, 0};  // m, centre line end points
  double height = 2.5;                   // m
  double thickness = 0.1;                // m
  int albedo = Albedo::kWall;
};

struct Table {
  std::string name;
  Eigen::Vector2d center{0, 0};    // m
  Eigen::Vector2d size{1.2, 0.8};  // m, length along yaw, width across
  double yaw = 0.0;                // rad
  double height = 0.75;            // m, top surface above the floor
  double top_thickness = 0.04;     // m
  double leg_radius = 0.025;       // m, four cylindrical legs
  double leg_inset = 0.06;         // m, leg centre distance from the top's edges
  int albedo = Albedo::kTableTop;
};

struct DoorSign {
  std::string room;                  // room-number text, e.g. "214"
  std::string name;                  // e.g. "Robotics Lab"
  Eigen::Vector2d position{0, 0};    // m, plate centre on the wall face
  double facing = 0.0;               // rad, outward normal of the plate
  double height = 1.5;               // m, plate centre above the floor
  Eigen::Vector2d size{0.25, 0.15};  // m, plate width x plate height
  double thickness = 0.01;           // m
};

// A swing door in a wall gap: the leaf rotates about the hinge; angles are map-frame yaws of
// the hinge->leaf-tip direction. The frame (two posts and a lintel) surrounds the gap.
struct Door {
  std::string name;
  Eigen::Vector2d hinge{0, 0};  // m
  double width = 0.9;           // m, leaf length = gap width
  double closed_angle = 0.0;    // rad
  double open_angle = 1.5708;   // rad
  double initial_angle = 0.0;   // rad (defaults to open_angle when "initial": "open")
  double height = 2.05;         // m, leaf and frame opening height
  double frame_top = 2.5;       // m, lintel top (usually the wall height)
  double thickness = 0.04;      // m, leaf thickness
  double frame_width = 0.05;    // m, post width along the wall
  double frame_depth = 0.14;    // m, post depth across the wall
  bool spring = false;          // spring hinge: closes unless a person holds it
  std::optional<DoorSign> sign;
};

// A small object, e.g. a can: an upright cylinder standing at z = base.
struct Object {
  std::string name;
  std::string type = "can";
  Eigen::Vector2d center{0, 0};  // m
  double base = 0.0;             // m, bottom height (table height when on_table is given)
  double radius = 0.033;         // m
  double height = 0.122;         // m
  std::string on_table;          // table name or empty
  int albedo = Albedo::kCan;
};

struct ScriptAction {
  enum class Type { kWalk, kWait, kFace, kPoint, kHoldDoor };
  Type type = Type::kWait;
  Eigen::Vector2d to{0, 0};               // walk: target (m)
  double speed = 1.0;                     // walk: m/s
  double duration = 0.0;                  // wait/point/hold_door: s
  std::optional<double> yaw;              // face: absolute yaw (rad), or
  std::optional<Eigen::Vector2d> toward;  // face: look at this point
  Eigen::Vector3d target{0, 0, 0};        // point: 3D target (m)
  std::string door;                       // hold_door: door name
  // hold_door: point at this 3D target (m) while holding, for the first point_duration s (the
  // whole hold when 0) -- "hold the door open and point through it" (paper Fig. 16).
  std::optional<Eigen::Vector3d> point;
  double point_duration = 0.0;            // s
};

struct Person {
  int id = 0;
  std::string name;
  bool is_user = false;
  Pose2 start;
  double height = 1.75;  // m
  bool loop = false;     // restart the script at the end
  std::vector<ScriptAction> script;
  int torso_albedo = Albedo::kPersonTorso;
};

// People that face each other (their common centroid) whenever they are not walking.
struct Group {
  std::string name;
  std::vector<int> members;  // person ids
};

struct RobotSpec {
  Pose2 start;
  double radius = 0.3;  // m, base footprint circle
  double height = 1.5;  // m, obstacles whose bottom is below this block the base
};

struct World {
  std::string name;
  std::vector<Wall> walls;
  std::vector<Table> tables;
  std::vector<Door> doors;
  std::vector<Object> objects;
  std::vector<Person> people;
  std::vector<Group> groups;
  RobotSpec robot;

  const Person* user() const;                         // the person with "user": true
  const Door* FindDoor(std::string_view name) const;  // nullptr if absent
};

// Parses a world file. kInvalidArgument, with a message naming the bad field, on malformed JSON,
// missing/mistyped fields or inconsistent content (e.g. people
// but not exactly one user; a world without people is valid). Never throws.
Result<World> ParseWorld(std::string_view json_text);
// kIo if the file cannot be read, otherwise as ParseWorld.
Result<World> LoadWorldFile(const std::string& path);
// The default office world (sim/worlds/office.json, embedded at build time).
std::string_view DefaultWorldJson();

// How WorldFromOccupancyGrid turns a metric map into a world.
struct GridWorldOptions {
  std::string name = "map";   // the world's name (the site its semantic map is stored under)
  Pose2 robot_start;          // m, m, rad: map frame; must be clear of every wall cell
  double robot_radius = 0.3;  // m, the base footprint circle (RobotSpec::radius)
  double wall_height = 2.5;   // m, every wall cell's height
  // Cells with an occupancy >= this (0..100) are walls; map_server's default occupied_thresh
  // (0.65) as a percentage.
  int occupied_threshold = 65;
  // true: unknown cells (-1) are walls too, so the simulated robot neither drives nor sees into
  // space the map never saw (a gap in a mapped wall stays closed); false: open floor.
  bool unknown_is_wall = true;
  std::size_t max_walls = 200000;  // refuse grids that decompose into more wall boxes than this

  Status Validate() const;  // kInvalidArgument naming the field
};

// A world made of an occupancy grid, e.g. a ROS map_server map: every wall cell (see
// GridWorldOptions) becomes part of an axis-aligned wall box (runs of wall cells along a row,
// stacked over the rows where the same run repeats), covering exactly the wall cells; no tables,
// doors, objects or people; the robot at options.robot_start. kInvalidArgument for an
// inconsistent grid, invalid options, a start off the grid or within robot_radius of a wall
// cell, more than max_walls boxes, or a world larger than the simulator takes.
Result<World> WorldFromOccupancyGrid(const OccupancyGrid& grid, const GridWorldOptions& options);

}  // namespace semnav::sim
