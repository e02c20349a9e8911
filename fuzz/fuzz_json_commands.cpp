// fuzz_json_commands: bytes -> ParseJsonBody -> every JSON command decoder of the API
// (api/src/json_codec.cpp). Each must return a value or an error and never throw; what it
// accepts must satisfy the documented ranges (finite, within the stated bounds).
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "semnav/api/json_codec.h"

namespace {

bool FiniteWithin(double v, double limit) { return std::isfinite(v) && std::abs(v) <= limit; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semnav::api;
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  // The one-call form the teleop WebSocket path uses.
  if (auto v = ParseCmdVel(body)) {
    FUZZ_CHECK(std::isfinite(v->twist.linear) && std::isfinite(v->twist.angular), "cmd_vel");
  }
  auto json = ParseJsonBody(body);
  if (!json) {
    FUZZ_CHECK(json.error().code == semnav::ErrorCode::kInvalidArgument, json.error().message);
    return 0;
  }
  const nlohmann::json& j = *json;
  if (auto v = CmdVelFromJson(j)) {
    FUZZ_CHECK(FiniteWithin(v->twist.linear, 100.0) && FiniteWithin(v->twist.angular, 100.0),
               "cmd_vel out of range accepted");
  }
  if (auto v = TaskRequestFromJson(j)) {
    if (v->person_id) FUZZ_CHECK(*v->person_id >= 0, "person_id");
    if (v->landmark_id) FUZZ_CHECK(*v->landmark_id >= 0, "landmark_id");
    if (v->pose) {
      FUZZ_CHECK(FiniteWithin(v->pose->x, 1e6) && FiniteWithin(v->pose->y, 1e6) &&
                     FiniteWithin(v->pose->theta, std::numbers::pi + 1e-9),
                 "go_to pose");
    }
    if (v->type == "go_to") {
      FUZZ_CHECK(
          int{v->label.has_value()} + int{v->landmark_id.has_value()} + int{v->pose.has_value()} ==
              1,
          "go_to needs exactly one target");
    }
  }
  if (auto v = LabelingRequestFromJson(j)) {
    FUZZ_CHECK(v->kind == "plane" || v->kind == "object", v->kind);
  }
  if (auto v = LandmarkIdFromJson(j)) FUZZ_CHECK(*v >= 0, "landmark_id");
  if (auto v = ConfirmLabelingFromJson(7, j)) {
    FUZZ_CHECK(v->id == 7 && v->candidate_id >= 0, "confirm");
  }
  if (auto v = SimUserPointFromJson(j)) {
    FUZZ_CHECK(v->target.allFinite() && v->target.cwiseAbs().maxCoeff() <= 1e6, "point target");
    FUZZ_CHECK(std::isfinite(v->duration) && v->duration > 0 && v->duration <= 60, "duration");
  }
  if (auto v = SimUserHoldDoorFromJson(j)) {
    FUZZ_CHECK(!v->door.empty() && v->door.size() <= 64, "door name");
    FUZZ_CHECK(std::isfinite(v->duration) && v->duration > 0 && v->duration <= 120, "duration");
    FUZZ_CHECK(
        std::isfinite(v->point_duration) && v->point_duration >= 0 && v->point_duration <= 120,
        "point_duration");
    FUZZ_CHECK(!v->point || (v->point->allFinite() && v->point->cwiseAbs().maxCoeff() <= 1e6),
               "hold point");
  }
  if (auto v = SimUserWalkFromJson(j)) {
    FUZZ_CHECK(v->to.allFinite() && v->to.cwiseAbs().maxCoeff() <= 1e6, "walk target");
  }
  if (auto v = SetInitialPoseFromJson(j)) {
    FUZZ_CHECK(std::isfinite(v->pose.x) && std::isfinite(v->pose.y) && std::abs(v->pose.x) <= 1e6 &&
                   std::abs(v->pose.y) <= 1e6 && std::abs(v->pose.theta) <= std::numbers::pi + 1e-9,
               "initial pose");
  }
  (void)LabelFromJson(j);
  // Encoding an error that quotes the input never throws either (invalid UTF-8 is replaced).
  (void)Dump(ErrorJson("invalid_argument", body));
  return 0;
}
