#include "semnav/api/json_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>

#include "unicode_text.h"

namespace semnav::api {
namespace {

using nlohmann::json;

// Finite numbers pass; NaN/inf become null (JSON has no representation for them).
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json TwistJson(const Twist2& t) { return {{"linear", Num(t.linear)}, {"angular", Num(t.angular)}}; }

}  // namespace

namespace {

Result<double> FiniteNumber(const json& j, const std::string& name, double limit) {
  if (!j.is_number())
    return MakeError(ErrorCode::kInvalidArgument, "field '" + name + "' must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v))
    return MakeError(ErrorCode::kInvalidArgument, "field '" + name + "' must be finite");
  if (std::abs(v) > limit) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "field '" + name + "' is out of range (|value| <= " + Dump(limit) + ")");
  }
  return v;
}

Result<int> IdField(const json& j, const std::string& name) {
  if (!j.is_number_integer())
    return MakeError(ErrorCode::kInvalidArgument, "field '" + name + "' must be an integer");
  if (j.is_number_unsigned()
          ? j.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<int>::max())
          : (j.get<std::int64_t>() < 0 || j.get<std::int64_t>() > std::numeric_limits<int>::max()))
    return MakeError(ErrorCode::kInvalidArgument, "field '" + name + "' is out of range");
  return static_cast<int>(j.get<std::int64_t>());
}

}  // namespace

json ToJson(const Pose2& pose) {
  return {{"x", Num(pose.x)}, {"y", Num(pose.y)}, {"theta", Num(pose.theta)}};
}

json ToJson(const LaserScan& scan) {
  json ranges = json::array();
  auto& arr = ranges.get_ref<json::array_t&>();
  arr.reserve(scan.ranges.size());
  for (float r : scan.ranges) {
    if (std::isfinite(r)) {
      arr.emplace_back(std::round(static_cast<double>(r) * 1000.0) / 1000.0);
    } else {
      arr.emplace_back(nullptr);
    }
  }
  return {{"stamp", Num(scan.stamp)},
          {"mount", ToJson(scan.mount)},
          {"height", Num(scan.height)},
          {"angle_min", Num(scan.angle_min)},
          {"angle_increment", Num(scan.angle_increment)},
          {"range_min", Num(scan.range_min)},
          {"range_max", Num(scan.range_max)},
          {"ranges", std::move(ranges)}};
}

json ToJson(const StateSnapshot& s, bool include_scan) {
  json people = json::array();
  for (const PersonView& p : s.people) {
    people.push_back({{"track_id", p.track_id},
                      {"x", Num(p.x)},
                      {"y", Num(p.y)},
                      {"heading", Num(p.heading)},
                      {"vx", Num(p.vx)},
                      {"vy", Num(p.vy)}});
  }
  json sim = nullptr;
  if (s.sim) {
    json truth = json::array();
    for (const SimPersonTruth& p : s.sim->people) {
      truth.push_back(
          {{"id", p.id},
           {"name", p.name},
           {"is_user", p.is_user},
           {"x", Num(p.x)},
           {"y", Num(p.y)},
           {"theta", Num(p.theta)},
           {"vx", Num(p.vx)},
           {"vy", Num(p.vy)},
           {"holding_door", p.holding_door.empty() ? json(nullptr) : json(p.holding_door)}});
    }
    json doors = json::array();
    for (const SimDoorTruth& d : s.sim->doors)
      doors.push_back(
          {{"name", d.name}, {"angle", Num(d.angle)}, {"held", d.held}, {"closed", d.closed}});
    sim = {{"robot_pose", ToJson(s.sim->robot_pose)},
           {"people", std::move(truth)},
           {"doors", std::move(doors)},
           {"contacts", s.sim->contacts}};
  }
  json camera = nullptr;
  if (s.camera) {
    const CameraView& c = *s.camera;
    camera = {{"x", Num(c.x)},
              {"y", Num(c.y)},
              {"z", Num(c.z)},
              {"yaw", Num(c.yaw)},
              {"hfov", Num(c.hfov)},
              {"range_min", Num(c.range_min)},
              {"range_max", Num(c.range_max)},
              {"pan", Num(c.pan)},
              {"aim_track", c.aim_track ? json(*c.aim_track) : json(nullptr)}};
  }
  json out = {{"sim_time", Num(s.sim_time)},
              {"wall_time", Num(s.wall_time)},
              {"tick", s.tick},
              {"robot",
               {{"pose", ToJson(s.robot_pose)},
                {"velocity", TwistJson(s.robot_velocity)},
                {"backend", s.robot.backend},
                {"commands_executed", s.robot.commands_executed},
                {"pose_source", s.robot.pose_source}}},
              {"command", TwistJson(s.command)},
              {"estop", {{"engaged", s.estop_engaged}}},
              {"teleop_active", s.teleop_active},
              {"safety",
               {{"stopped", s.safety.stopped},
                {"reason", s.safety.reason},
                {"scale", Num(s.safety.scale)},
                {"clearance_m", Num(s.safety.clearance)},
                {"laser_age_s", Num(s.safety.laser_age)},
                {"odometry_age_s", Num(s.safety.odometry_age)}}},
              {"people", std::move(people)},
              {"camera", std::move(camera)}};
  // Only a simulated robot has ground truth: on a real robot the state has no sim block.
  if (s.simulated) out["sim"] = std::move(sim);
  json tasks = json::array();
  for (const auto& t : s.tasks) tasks.push_back(ToJson(t));
  out["tasks"] = std::move(tasks);
  json sessions = json::array();
  for (const auto& r : s.labeling) sessions.push_back(ToJson(r));
  out["labeling"] = std::move(sessions);
  out["simulated"] = s.simulated;
  if (include_scan) out["scan"] = s.front_scan ? ToJson(*s.front_scan) : json(nullptr);
  return out;
}

json ToJson(const OccupancyGrid& grid) {
  json cells = json::array();
  auto& arr = cells.get_ref<json::array_t&>();
  arr.reserve(grid.cells.size());
  for (std::int8_t c : grid.cells) arr.emplace_back(static_cast<int>(c));
  return {{"resolution", Num(grid.resolution)},
          {"origin", {{"x", Num(grid.origin.x())}, {"y", Num(grid.origin.y())}}},
          {"width", grid.width},
          {"height", grid.height},
          {"cells", std::move(cells)}};
}

json ToJson(const Event& e) {
  json out = {{"type", "event"},
              {"seq", e.seq},
              {"sim_time", Num(e.sim_time)},
              {"event", e.type},
              {"message", e.message}};
  if (e.task) {
    out["task"] = {{"id", e.task->id},
                   {"type", e.task->type},
                   {"state", tasks::TaskStateName(e.task->state)},
                   {"reason", e.task->reason}};
    if (e.task->notice) {
      json fields = json::object();
      for (const auto& [k, v] : e.task->notice->fields) fields[k] = v;
      out["task"]["notice"] = {{"kind", e.task->notice->kind}, {"fields", std::move(fields)}};
    }
  }
  if (e.labeling) {
    out["labeling"] = {{"id", e.labeling->id},
                       {"state", labeling::LabelingStateName(e.labeling->state)},
                       {"label", e.labeling->label},
                       {"reason", e.labeling->reason}};
  }
  return out;
}

json ToJson(const labeling::LabelingRecord& r) {
  auto vec3 = [](const Eigen::Vector3d& v) {
    return json::array({Num(v.x()), Num(v.y()), Num(v.z())});
  };
  json candidates = json::array();
  for (const auto& c : r.candidates) {
    json cj = {{"candidate_id", c.candidate_id},
               {"landmark_id", c.landmark_id >= 0 ? json(c.landmark_id) : json(nullptr)},
               {"d_mah", Num(c.d_mah)},
               {"d_mah_uncorrected", Num(c.d_mah_uncorrected)},
               {"inside_hull", c.inside_hull}};
    if (c.has_box) {
      cj["position"] = vec3(c.position);
      cj["box"] = {{"min", vec3(c.min)}, {"max", vec3(c.max)}};
    }
    candidates.push_back(std::move(cj));
  }
  json out = {{"id", r.id},
              {"label", r.label},
              {"kind", r.kind},
              {"state", labeling::LabelingStateName(r.state)},
              {"reason", r.reason},
              {"created", Num(r.created)},
              {"updated", Num(r.updated)},
              {"deadline", Num(r.deadline)},
              {"landmark_id", r.landmark_id ? json(*r.landmark_id) : json(nullptr)},
              {"candidates", std::move(candidates)},
              {"method", r.method},
              {"ray", nullptr}};
  if (r.has_ray)
    out["ray"] = {{"origin", vec3(r.ray_origin)}, {"direction", vec3(r.ray_direction)}};
  return out;
}

namespace {
// A label field (a JSON string, valid UTF-8) in NFC (unicode_text.h); the rest of a label's
// checks are core's (semantic_map::NormalizeLabel).
Result<std::string> LabelText(const json& field) {
  auto nfc = internal::ToNfc(field.get_ref<const std::string&>());
  if (!nfc) return MakeError(ErrorCode::kInvalidArgument, "field 'label' is not valid Unicode");
  return std::move(*nfc);
}
}  // namespace

Result<StartLabeling> LabelingRequestFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "label" && key != "kind")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  StartLabeling r;
  auto label = j.find("label");
  if (label == j.end() || !label->is_string())
    return MakeError(ErrorCode::kInvalidArgument, "field 'label' (a string) is required");
  auto text = LabelText(*label);
  if (!text) return std::unexpected(text.error());
  r.label = std::move(*text);
  if (auto kind = j.find("kind"); kind != j.end()) {
    if (!kind->is_string())
      return MakeError(ErrorCode::kInvalidArgument, "field 'kind' must be a string");
    r.kind = kind->get<std::string>();
    if (r.kind != "plane" && r.kind != "object")
      return MakeError(ErrorCode::kInvalidArgument, "kind must be 'plane' or 'object'");
  }
  return r;
}

Result<int> LandmarkIdFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "landmark_id")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  auto it = j.find("landmark_id");
  if (it == j.end()) return MakeError(ErrorCode::kInvalidArgument, "missing field 'landmark_id'");
  return IdField(*it, "landmark_id");
}

Result<ConfirmLabeling> ConfirmLabelingFromJson(std::uint64_t id, const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "landmark_id" && key != "candidate_id")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  const bool by_landmark = j.contains("landmark_id"), by_candidate = j.contains("candidate_id");
  if (by_landmark == by_candidate)
    return MakeError(ErrorCode::kInvalidArgument,
                     "exactly one of 'landmark_id' (plane sessions) or 'candidate_id' is required");
  const char* name = by_landmark ? "landmark_id" : "candidate_id";
  auto v = IdField(j.at(name), name);
  if (!v) return std::unexpected(v.error());
  return ConfirmLabeling{id, *v, by_landmark};
}

Result<SimUserPoint> SimUserPointFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "target" && key != "duration")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  SimUserPoint r;
  auto t = j.find("target");
  if (t == j.end() || !t->is_array() || t->size() != 3)
    return MakeError(ErrorCode::kInvalidArgument,
                     "field 'target' must be [x, y, z] (m, map frame)");
  for (int i = 0; i < 3; ++i) {
    auto v = FiniteNumber((*t)[i], "target[" + std::to_string(i) + "]", 1e6);
    if (!v) return std::unexpected(v.error());
    r.target[i] = *v;
  }
  if (auto d = j.find("duration"); d != j.end()) {
    auto v = FiniteNumber(*d, "duration", 60.0);
    if (!v) return std::unexpected(v.error());
    if (*v <= 0) return MakeError(ErrorCode::kInvalidArgument, "field 'duration' must be > 0");
    r.duration = *v;
  }
  return r;
}

Result<SimUserWalk> SimUserWalkFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "to") return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  SimUserWalk r;
  auto t = j.find("to");
  if (t == j.end() || !t->is_array() || t->size() != 2)
    return MakeError(ErrorCode::kInvalidArgument, "field 'to' must be [x, y] (m, map frame)");
  for (int i = 0; i < 2; ++i) {
    auto v = FiniteNumber((*t)[i], "to[" + std::to_string(i) + "]", 1e6);
    if (!v) return std::unexpected(v.error());
    r.to[i] = *v;
  }
  return r;
}

Result<SetInitialPose> SetInitialPoseFromJson(const json& j) {
  if (!j.is_object())
    return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object {x, y, theta}");
  for (const auto& [key, value] : j.items()) {
    if (key != "x" && key != "y" && key != "theta")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  SetInitialPose r;
  double* fields[] = {&r.pose.x, &r.pose.y, &r.pose.theta};
  const char* names[] = {"x", "y", "theta"};
  for (int i = 0; i < 3; ++i) {
    auto it = j.find(names[i]);
    if (it == j.end())
      return MakeError(ErrorCode::kInvalidArgument, std::string("missing field '") + names[i] +
                                                        "' (m, m, rad in the map frame)");
    auto v = FiniteNumber(*it, names[i], i < 2 ? 1e6 : 1e3);
    if (!v) return std::unexpected(v.error());
    *fields[i] = *v;
  }
  r.pose.theta = WrapAngle(r.pose.theta);
  return r;
}

Result<SimUserHoldDoor> SimUserHoldDoorFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "door" && key != "duration" && key != "point" && key != "point_duration")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  SimUserHoldDoor r;
  auto d = j.find("door");
  if (d == j.end() || !d->is_string() || d->get_ref<const std::string&>().empty() ||
      d->get_ref<const std::string&>().size() > 64)
    return MakeError(ErrorCode::kInvalidArgument,
                     "field 'door' must be a door's name (1-64 characters), e.g. \"door_211\"");
  r.door = d->get<std::string>();
  if (auto t = j.find("duration"); t != j.end()) {
    auto v = FiniteNumber(*t, "duration", 120.0);
    if (!v) return std::unexpected(v.error());
    if (*v <= 0) return MakeError(ErrorCode::kInvalidArgument, "field 'duration' must be > 0");
    r.duration = *v;
  }
  if (auto t = j.find("point"); t != j.end()) {
    if (!t->is_array() || t->size() != 3)
      return MakeError(ErrorCode::kInvalidArgument,
                       "field 'point' must be [x, y, z] (m, map frame)");
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      auto v = FiniteNumber((*t)[i], "point[" + std::to_string(i) + "]", 1e6);
      if (!v) return std::unexpected(v.error());
      p[i] = *v;
    }
    r.point = p;
  }
  if (auto t = j.find("point_duration"); t != j.end()) {
    auto v = FiniteNumber(*t, "point_duration", 120.0);
    if (!v) return std::unexpected(v.error());
    if (*v < 0)
      return MakeError(ErrorCode::kInvalidArgument, "field 'point_duration' must be >= 0");
    r.point_duration = *v;
  }
  return r;
}

json ToJson(const slam::Landmark& l) {
  auto vec3 = [](const Eigen::Vector3d& v) {
    return json::array({Num(v.x()), Num(v.y()), Num(v.z())});
  };
  json out = {{"id", l.id},
              {"kind", slam::LandmarkKindName(l.kind)},
              {"label", l.label},
              {"first_seen", Num(l.first_seen)},
              {"last_seen", Num(l.last_seen)},
              {"observations", l.observations}};
  json cov = json::array();
  for (Eigen::Index i = 0; i < l.covariance_diag.size(); ++i)
    cov.push_back(Num(l.covariance_diag[i]));
  out["covariance_diag"] = std::move(cov);
  switch (l.kind) {
    case slam::LandmarkKind::kPlane: {
      out["plane"] =
          json::array({Num(l.plane[0]), Num(l.plane[1]), Num(l.plane[2]), Num(l.plane[3])});
      json hull = json::array();
      for (const auto& v : l.hull) hull.push_back(vec3(v));
      out["hull"] = std::move(hull);
      break;
    }
    case slam::LandmarkKind::kLine:
      out["line"] = {{"from", json::array({Num(l.line_from.x()), Num(l.line_from.y())})},
                     {"to", json::array({Num(l.line_to.x()), Num(l.line_to.y())})},
                     {"alpha", Num(l.line_alpha)},
                     {"range", Num(l.line_range)}};
      break;
    case slam::LandmarkKind::kPoint:
      out["point"] = vec3(l.point);
      break;
    case slam::LandmarkKind::kDoorSign:  // paper 3.2: plate centre and decoded text
      out["point"] = vec3(l.point);
      out["text"] = l.text;
      break;
    case slam::LandmarkKind::kObject:  // paper 4.3: the cluster centroid and the ORB model
      out["point"] = vec3(l.point);
      if (l.object) {
        const auto& m = *l.object;
        out["object"] = {{"box", {{"min", vec3(m.min)}, {"max", vec3(m.max)}}},
                         {"descriptor_type", m.descriptor_type},
                         {"keypoints", m.keypoints.size()},
                         {"descriptor_bytes", m.descriptor_cols},
                         {"image_size", json::array({m.image_width, m.image_height})},
                         {"roi", json::array({m.roi.u0, m.roi.v0, m.roi.u1, m.roi.v1})},
                         {"stamp", Num(m.stamp)}};
      }
      break;
  }
  return out;
}

namespace {
json Position(const Eigen::Vector3d& v) {
  return json::array({Num(v.x()), Num(v.y()), Num(v.z())});
}

json LandmarkGeometry(const slam::Landmark& l) {
  switch (l.kind) {
    case slam::LandmarkKind::kPlane: {
      if (l.hull.size() < 3) return nullptr;
      json ring = json::array();
      for (const auto& v : l.hull) ring.push_back(Position(v));
      ring.push_back(Position(l.hull.front()));  // a GeoJSON linear ring is closed
      return {{"type", "Polygon"}, {"coordinates", json::array({std::move(ring)})}};
    }
    case slam::LandmarkKind::kLine:
      return {
          {"type", "LineString"},
          {"coordinates", json::array({json::array({Num(l.line_from.x()), Num(l.line_from.y())}),
                                       json::array({Num(l.line_to.x()), Num(l.line_to.y())})})}};
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kDoorSign:
    case slam::LandmarkKind::kObject:  // the centroid
      return {{"type", "Point"}, {"coordinates", Position(l.point)}};
  }
  return nullptr;
}
}  // namespace

json ToGeoJson(const SemanticMapSnapshot& map, const std::string& world) {
  json features = json::array();
  std::map<std::string, std::vector<const slam::Landmark*>> by_label;
  for (const auto& l : map.landmarks) {
    json props = {{"feature_type", "landmark"},
                  {"landmark_id", l.id},
                  {"kind", slam::LandmarkKindName(l.kind)},
                  {"label", l.label},
                  {"observations", l.observations},
                  {"first_seen", Num(l.first_seen)},
                  {"last_seen", Num(l.last_seen)}};
    if (l.kind == slam::LandmarkKind::kPlane)
      props["plane"] =
          json::array({Num(l.plane[0]), Num(l.plane[1]), Num(l.plane[2]), Num(l.plane[3])});
    if (l.kind == slam::LandmarkKind::kLine)
      props["line"] = {{"alpha", Num(l.line_alpha)}, {"range", Num(l.line_range)}};
    if (l.kind == slam::LandmarkKind::kDoorSign) props["text"] = l.text;
    features.push_back({{"type", "Feature"},
                        {"id", "landmark/" + std::to_string(l.id)},
                        {"geometry", LandmarkGeometry(l)},
                        {"properties", std::move(props)}});
    if (!l.label.empty()) by_label[l.label].push_back(&l);
  }
  for (const auto& [label, members] : by_label) {
    if (members.size() < 2) continue;
    json geometries = json::array(), ids = json::array();
    for (const auto* l : members) {
      ids.push_back(l->id);
      if (json g = LandmarkGeometry(*l); !g.is_null()) geometries.push_back(std::move(g));
    }
    features.push_back(
        {{"type", "Feature"},
         {"id", "region/" + label},
         {"geometry", {{"type", "GeometryCollection"}, {"geometries", std::move(geometries)}}},
         {"properties",
          {{"feature_type", "region"}, {"label", label}, {"landmark_ids", std::move(ids)}}}});
  }
  return {{"type", "FeatureCollection"},
          {"semnav",
           {{"world", world},
            {"frame", "map"},
            {"units", "m"},
            {"axes", "right-handed, z up"},
            {"map_version", map.version}}},
          {"features", std::move(features)}};
}

json ToJson(const tasks::TaskRecord& t) {
  json values = json::object();
  for (const auto& [k, v] : t.feedback.values) values[k] = Num(v);
  json paths = json::object();
  for (const auto& [name, poses] : t.feedback.paths) {
    json arr = json::array();
    for (const Pose2& p : poses) arr.push_back(ToJson(p));
    paths[name] = std::move(arr);
  }
  json strings = json::object();
  for (const auto& [k, v] : t.feedback.strings) strings[k] = v;
  json scored = json::array();
  for (const auto& s : t.feedback.scored_poses) {
    json p = ToJson(s.pose);
    p["score"] = Num(s.score);
    p["valid"] = s.valid;
    scored.push_back(std::move(p));
  }
  return {{"id", t.id},
          {"type", t.type},
          {"state", tasks::TaskStateName(t.state)},
          {"reason", t.reason},
          {"created", Num(t.created)},
          {"updated", Num(t.updated)},
          {"heartbeat", t.heartbeat},
          {"last_heartbeat", t.heartbeat ? Num(t.last_heartbeat) : json(nullptr)},
          {"feedback",
           {{"values", std::move(values)},
            {"text", t.feedback.text},
            {"target_person",
             t.feedback.target_person ? json(*t.feedback.target_person) : json(nullptr)},
            {"paths", std::move(paths)},
            {"strings", std::move(strings)},
            {"scored_poses", std::move(scored)}}}};
}

json ToJson(const HealthInfo& h) {
  json stages = json::array();
  for (const auto& st : h.loop_stages)
    stages.push_back({{"name", st.name},
                      {"p50_ms", Num(st.p50_ms)},
                      {"p99_ms", Num(st.p99_ms)},
                      {"max_ms", Num(st.max_ms)}});
  return {{"status", "ok"},
          {"version", h.version},
          {"uptime_s", Num(h.uptime_s)},
          {"sim_time", Num(h.sim_time)},
          {"loop_rate_hz", Num(h.loop_rate_hz)},
          {"realtime_factor", Num(h.realtime_factor)},
          {"loop_period_nominal_ms", Num(h.loop_period_nominal_ms)},
          {"loop_period_p50_ms", Num(h.loop_period_p50_ms)},
          {"loop_period_p99_ms", Num(h.loop_period_p99_ms)},
          {"loop_period_max_ms", Num(h.loop_period_max_ms)},
          {"loop_work_p50_ms", Num(h.loop_work_p50_ms)},
          {"loop_work_p99_ms", Num(h.loop_work_p99_ms)},
          {"loop_work_max_ms", Num(h.loop_work_max_ms)},
          {"loop_stats_window_s", Num(h.loop_stats_window_s)},
          {"loop_stats_ticks", h.loop_stats_ticks},
          {"loop_scheduling", h.loop_scheduling},
          {"loop_cpu_p50_ms", Num(h.loop_cpu_p50_ms)},
          {"loop_cpu_p99_ms", Num(h.loop_cpu_p99_ms)},
          {"loop_cpu_max_ms", Num(h.loop_cpu_max_ms)},
          {"loop_stages", std::move(stages)},
          {"camera_delivery", h.camera_delivery},
          {"camera_frames_rendered", h.camera_frames_rendered},
          {"camera_frames_dropped", h.camera_frames_dropped},
          {"camera_render_p50_ms", Num(h.camera_render_p50_ms)},
          {"camera_render_p99_ms", Num(h.camera_render_p99_ms)},
          {"camera_render_max_ms", Num(h.camera_render_max_ms)},
          {"camera_frame_age_p50_ms", Num(h.camera_frame_age_p50_ms)},
          {"camera_frame_age_p99_ms", Num(h.camera_frame_age_p99_ms)},
          {"world", h.world},
          {"database", h.database},
          {"database_state",
           {{"state", h.database_state.state},
            {"unavailable_since", h.database_state.unavailable_since
                                      ? json(*h.database_state.unavailable_since)
                                      : json(nullptr)},
            {"queued_writes", h.database_state.queued_writes},
            {"dropped_writes", h.database_state.dropped_writes},
            {"last_error", h.database_state.last_error}}},
          {"robot", ToJson(h.robot)},
          {"map_agreement",
           {{"state", h.map_agreement.state},
            {"fraction", Num(h.map_agreement.fraction)},
            {"reason", h.map_agreement.reason},
            {"writes_held", h.map_agreement.writes_held},
            {"landmarks_held", h.map_agreement.landmarks_held}}}};
}

json ToJson(const RobotHealthInfo& r) {
  json streams = json::array();
  for (const auto& st : r.streams)
    streams.push_back({{"name", st.name},
                       {"source", st.source},
                       {"received", st.received},
                       {"rate_hz", Num(st.rate_hz)},
                       {"age_s", st.age_s < 0 ? json(nullptr) : Num(st.age_s)}});
  return {{"backend", r.view.backend},
          {"link_up", r.link_up},
          {"link", r.link},
          {"commands_executed", r.view.commands_executed},
          {"pose_source", r.view.pose_source},
          {"streams", std::move(streams)},
          {"notes", r.notes},
          {"progress", r.progress ? Num(*r.progress) : json(nullptr)},
          {"clock_origin", r.clock_origin ? Num(*r.clock_origin) : json(nullptr)}};
}

json ErrorJson(std::string_view code, std::string_view message) {
  return {{"error", {{"code", std::string(code)}, {"message", std::string(message)}}}};
}

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

Result<json> ParseJsonBody(std::string_view body) {
  json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded())
    return MakeError(ErrorCode::kInvalidArgument, "request body is not valid JSON");
  return j;
}

Result<CmdVel> CmdVelFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "linear" && key != "angular") {
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
    }
  }
  CmdVel out;
  for (const char* key : {"linear", "angular"}) {
    auto it = j.find(key);
    if (it == j.end())
      return MakeError(ErrorCode::kInvalidArgument, std::string("missing field '") + key + "'");
    // The robot loop clamps to the base's limits; beyond kMaxCmdVel a value is no velocity.
    auto v = FiniteNumber(*it, key, kMaxCmdVel);
    if (!v) return std::unexpected(v.error());
    (key[0] == 'l' ? out.twist.linear : out.twist.angular) = *v;
  }
  return out;
}

Result<TaskRequest> TaskRequestFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  auto type = j.find("type");
  if (type == j.end()) return MakeError(ErrorCode::kInvalidArgument, "missing field 'type'");
  if (!type->is_string())
    return MakeError(ErrorCode::kInvalidArgument, "field 'type' must be a string");
  TaskRequest r;
  r.type = type->get<std::string>();
  std::vector<std::string> allowed = {"type"};
  if (r.type == "follow")
    allowed.insert(allowed.end(), {"person_id", "context_aware", "heartbeat"});
  if (r.type == "go_to")
    allowed.insert(allowed.end(), {"label", "landmark_id", "pose", "heartbeat"});
  for (const auto& [key, value] : j.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "unknown field '" + key + "' for a task of type '" + r.type + "'");
    }
  }
  if (auto id = j.find("person_id"); id != j.end() && !id->is_null()) {
    auto v = IdField(*id, "person_id");
    if (!v) return std::unexpected(v.error());
    r.person_id = *v;
  }
  if (auto ca = j.find("context_aware"); ca != j.end() && !ca->is_null()) {
    if (!ca->is_boolean())
      return MakeError(ErrorCode::kInvalidArgument, "field 'context_aware' must be a boolean");
    r.context_aware = ca->get<bool>();
  }
  if (auto hb = j.find("heartbeat"); hb != j.end() && !hb->is_null()) {
    if (!hb->is_boolean())
      return MakeError(ErrorCode::kInvalidArgument, "field 'heartbeat' must be a boolean");
    r.heartbeat = hb->get<bool>();
  }
  if (r.type != "go_to") return r;
  int targets = 0;
  if (auto label = j.find("label"); label != j.end() && !label->is_null()) {
    if (!label->is_string())
      return MakeError(ErrorCode::kInvalidArgument, "field 'label' must be a string");
    auto text = LabelText(*label);
    if (!text) return std::unexpected(text.error());
    r.label = std::move(*text);
    ++targets;
  }
  if (auto id = j.find("landmark_id"); id != j.end() && !id->is_null()) {
    auto v = IdField(*id, "landmark_id");
    if (!v) return std::unexpected(v.error());
    r.landmark_id = *v;
    ++targets;
  }
  if (auto pose = j.find("pose"); pose != j.end() && !pose->is_null()) {
    if (!pose->is_object())
      return MakeError(ErrorCode::kInvalidArgument,
                       "field 'pose' must be an object {x, y, theta?}");
    for (const auto& [key, value] : pose->items()) {
      if (key != "x" && key != "y" && key != "theta")
        return MakeError(ErrorCode::kInvalidArgument, "unknown field 'pose." + key + "'");
    }
    Pose2 p;
    for (const char* key : {"x", "y"}) {
      auto it = pose->find(key);
      if (it == pose->end())
        return MakeError(ErrorCode::kInvalidArgument,
                         std::string("missing field 'pose.") + key + "'");
      auto v = FiniteNumber(*it, std::string("pose.") + key, 1e6);
      if (!v) return std::unexpected(v.error());
      (key[0] == 'x' ? p.x : p.y) = *v;
    }
    if (auto th = pose->find("theta"); th != pose->end() && !th->is_null()) {
      auto v = FiniteNumber(*th, "pose.theta", 1e3);
      if (!v) return std::unexpected(v.error());
      p.theta = WrapAngle(*v);
      r.pose_has_theta = true;
    }
    r.pose = p;
    ++targets;
  }
  if (targets != 1) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "a go_to task needs exactly one of 'label', 'landmark_id' or 'pose'");
  }
  return r;
}

Result<std::optional<std::string>> LabelFromJson(const json& j) {
  if (!j.is_object()) return MakeError(ErrorCode::kInvalidArgument, "body must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "label")
      return MakeError(ErrorCode::kInvalidArgument, "unknown field '" + key + "'");
  }
  auto it = j.find("label");
  if (it == j.end()) return MakeError(ErrorCode::kInvalidArgument, "missing field 'label'");
  if (it->is_null()) return std::optional<std::string>();
  if (!it->is_string())
    return MakeError(ErrorCode::kInvalidArgument, "field 'label' must be a string or null");
  auto text = LabelText(*it);
  if (!text) return std::unexpected(text.error());
  return std::optional<std::string>(std::move(*text));
}

Result<CmdVel> ParseCmdVel(std::string_view body) {
  auto j = ParseJsonBody(body);
  if (!j) return std::unexpected(j.error());
  return CmdVelFromJson(*j);
}

}  // namespace semnav::api
