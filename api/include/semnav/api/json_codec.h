// JSON encoders/decoders for the API message shapes (see /openapi.yaml). Used by HttpServer and
// reusable by tools (e.g. semnav-eval). Encoders never throw on odd data: non-finite numbers
// become null, laser ranges without a return become null.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "semnav/api/backend.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::api {

// {x, y, theta}
nlohmann::json ToJson(const Pose2& pose);
// {stamp, mount {x,y,theta}, height, angle_min, angle_increment, range_min, range_max,
//  ranges [m rounded to mm, null for no return]}
nlohmann::json ToJson(const LaserScan& scan);
// The GET /api/v1/state body: sim_time, tick, robot {pose, velocity}, command, estop {engaged},
// teleop_active, people, sim (object or null); plus "scan" (object or null) if include_scan.
nlohmann::json ToJson(const StateSnapshot& snapshot, bool include_scan);
// resolution, origin {x, y}, width, height, cells (row-major, row 0 at lowest y).
nlohmann::json ToJson(const OccupancyGrid& grid);
// The stream message {"type":"event", seq, sim_time, event, message}.
nlohmann::json ToJson(const Event& event);
// {id, type, state, reason, created, updated, feedback {values, text, target_person, paths}}.
nlohmann::json ToJson(const tasks::TaskRecord& task);
// {id, kind, label, first_seen, last_seen, observations, covariance_diag, and per kind:
//  plane [a,b,c,d] + hull [[x,y,z]...] | line {from, to, alpha, range} | point [x,y,z]}.
nlohmann::json ToJson(const slam::Landmark& landmark);
// The semantic map as a GeoJSON FeatureCollection (RFC 7946 structure; coordinates are map-frame
// metres [x, y, z], not WGS84: a local frame by prior arrangement, stated in the top-level
// "semnav" member). One Feature per landmark (id "landmark/<id>"; geometry: plane -> Polygon of
// its closed hull, or null without a hull; line -> LineString from -> to; point and door_sign ->
// Point; properties: feature_type "landmark", landmark_id, kind, label, observations,
// first_seen, last_seen, and plane / line {alpha, range} / text), then one Feature per label
// shared by two or more landmarks (id "region/<label>", feature_type "region", label,
// landmark_ids, geometry a GeometryCollection of the members' geometries).
nlohmann::json ToGeoJson(const SemanticMapSnapshot& map, const std::string& world);
// HealthInfo fields plus "status":"ok".
nlohmann::json ToJson(const HealthInfo& health);
nlohmann::json ToJson(const RobotHealthInfo& robot);
// {"error": {"code": code, "message": message}}
nlohmann::json ErrorJson(std::string_view code, std::string_view message);

// Serializes without throwing (invalid UTF-8 is replaced).
std::string Dump(const nlohmann::json& json);

// Parses a request body as JSON (kInvalidArgument with the parser's message on failure).
Result<nlohmann::json> ParseJsonBody(std::string_view body);
// Largest |linear| (m/s) and |angular| (rad/s) a cmd_vel may carry (400 above); the robot loop
// then clamps to the base's real limits.
inline constexpr double kMaxCmdVel = 100.0;
// {"linear": m/s, "angular": rad/s}: both required, finite, |v| <= kMaxCmdVel; no other fields.
Result<CmdVel> CmdVelFromJson(const nlohmann::json& json);
// {"type": "follow", "person_id"?: int} or {"type": "go_to"} with exactly one of "label": string,
// "landmark_id": int, "pose": {"x", "y", "theta"?} (finite, |x|,|y| <= 1e6 m). type required;
// fields of other task types are rejected (other types: only "type"; the robot loop names them).
Result<TaskRequest> TaskRequestFromJson(const nlohmann::json& json);
// A labeling session: id, label, kind, state, reason, created/updated/deadline, landmark_id,
// candidates [{landmark_id, d_mah, d_mah_uncorrected, inside_hull}], method, ray {origin,
// direction} | null.
nlohmann::json ToJson(const labeling::LabelingRecord& record);
// {"label": string, "kind"?: "plane" | "object"}.
Result<StartLabeling> LabelingRequestFromJson(const nlohmann::json& json);
// {"landmark_id": int >= 0}.
Result<int> LandmarkIdFromJson(const nlohmann::json& json);
// POST /labeling/{id}/confirm: {"landmark_id": n} or {"candidate_id": n}, exactly one.
Result<ConfirmLabeling> ConfirmLabelingFromJson(std::uint64_t id, const nlohmann::json& json);
// {"target": [x, y, z], "duration"?: s in (0, 60]} and {"to": [x, y]} (m, map frame, finite).
Result<SimUserPoint> SimUserPointFromJson(const nlohmann::json& json);
// {"door": name, "duration"?: s in (0, 120], "point"?: [x, y, z], "point_duration"?: s in [0, 120]}
Result<SimUserHoldDoor> SimUserHoldDoorFromJson(const nlohmann::json& json);
Result<SimUserWalk> SimUserWalkFromJson(const nlohmann::json& json);
// {x, y, theta}: m, m, rad in the map frame, each required and finite.
Result<SetInitialPose> SetInitialPoseFromJson(const nlohmann::json& json);
// {"label": string | null} (null removes the label). Validation of the text is the backend's.
Result<std::optional<std::string>> LabelFromJson(const nlohmann::json& json);
// ParseJsonBody + CmdVelFromJson.
Result<CmdVel> ParseCmdVel(std::string_view body);

}  // namespace semnav::api
