#include "landmark_codec.h"

#include <algorithm>
#include <bit>

#include "semnav/core/semantic_map/label.h"

namespace semnav::storage::internal {
namespace {

constexpr std::size_t kMaxHullVertices = 100000;
constexpr std::size_t kKeypointBytes = 24;  // float32 x, y, size, angle, response; int32 octave

double ReadDouble(const unsigned char* p) {
  std::uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return std::bit_cast<double>(bits);
}
void AppendU32(std::string& out, std::uint32_t bits) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}
std::uint32_t ReadU32(const unsigned char* p) {
  std::uint32_t bits = 0;
  for (int i = 0; i < 4; ++i) bits |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return bits;
}

Status ValidateLandmark(const slam::Landmark& l) {
  const auto bad = [&](const std::string& why) {
    return MakeError(ErrorCode::kInvalidArgument, "landmark " + std::to_string(l.id) + ": " + why);
  };
  if (l.id < 0) return bad("id must be >= 0");
  const int dim = ParamCount(l.kind);
  if (dim < 0) return bad("unknown kind");
  switch (l.kind) {
    case slam::LandmarkKind::kPlane:
      if (!l.plane.allFinite()) return bad("plane is not finite");
      if (l.hull.size() > kMaxHullVertices) return bad("hull has too many vertices");
      for (const auto& v : l.hull) {
        if (!v.allFinite()) return bad("hull vertex is not finite");
      }
      break;
    case slam::LandmarkKind::kLine:
      if (!l.line_from.allFinite() || !l.line_to.allFinite() || !std::isfinite(l.line_alpha) ||
          !std::isfinite(l.line_range)) {
        return bad("line is not finite");
      }
      break;
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kDoorSign:
      if (!l.point.allFinite()) return bad("point is not finite");
      break;
    case slam::LandmarkKind::kObject:
      if (!l.point.allFinite()) return bad("point is not finite");
      if (!l.object) return bad("an object landmark needs its object model");
      if (auto s = l.object->Validate(); !s) return bad(s.error().message);
      break;
  }
  if (l.kind != slam::LandmarkKind::kObject && l.object) return bad("only objects have a model");
  if (l.kind != slam::LandmarkKind::kPlane && !l.hull.empty())
    return bad("only planes have a hull");
  if (l.kind != slam::LandmarkKind::kDoorSign && !l.text.empty())
    return bad("only door signs have a text");
  if (!semantic_map::IsValidUtf8(l.text)) return bad("text is not valid UTF-8");
  if (l.covariance_diag.size() != 0 && l.covariance_diag.size() != dim) {
    return bad("covariance_diag has " + std::to_string(l.covariance_diag.size()) +
               " entries, expected 0 or " + std::to_string(dim));
  }
  if (!l.covariance_diag.allFinite()) return bad("covariance_diag is not finite");
  if (!std::isfinite(l.first_seen) || !std::isfinite(l.last_seen))
    return bad("stamps are not finite");
  if (l.observations < 0) return bad("observations must be >= 0");
  if (!l.label.empty()) {
    auto norm = semantic_map::NormalizeLabel(l.label);
    if (!norm) return bad(norm.error().message);
    if (*norm != l.label) return bad("label has leading or trailing whitespace");
  }
  return OkStatus();
}

}  // namespace

Status ValidateGrid(const std::string& world_name, const OccupancyGrid& g) {
  if (world_name.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  if (!(std::isfinite(g.resolution) && g.resolution > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "map resolution must be finite and > 0");
  }
  if (!std::isfinite(g.origin.x()) || !std::isfinite(g.origin.y())) {
    return MakeError(ErrorCode::kInvalidArgument, "map origin must be finite");
  }
  if (g.width < 0 || g.height < 0) {
    return MakeError(ErrorCode::kInvalidArgument, "map width and height must be >= 0");
  }
  const auto expected = static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height);
  if (g.cells.size() != expected) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "map has " + std::to_string(g.cells.size()) +
                         " cells, expected width*height = " + std::to_string(expected));
  }
  return OkStatus();
}

Status ValidateBatch(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                     const std::vector<int>& removed) {
  if (world.empty()) return MakeError(ErrorCode::kInvalidArgument, "world name is empty");
  std::vector<int> ids;
  ids.reserve(landmarks.size() + removed.size());
  for (const auto& l : landmarks) {
    if (auto s = ValidateLandmark(l); !s) return s;
    ids.push_back(l.id);
  }
  for (int id : removed) {
    if (id < 0)
      return MakeError(ErrorCode::kInvalidArgument, "removed id " + std::to_string(id) + " is < 0");
    ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  if (auto it = std::adjacent_find(ids.begin(), ids.end()); it != ids.end()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "landmark id " + std::to_string(*it) + " appears more than once in the batch");
  }
  return OkStatus();
}

std::string Dialect(std::string_view sql, Backend backend) {
  constexpr std::string_view kNow = "{now}";
  const std::string_view now = backend == Backend::kSqlite
                                   ? "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')"
                                   : "to_char(clock_timestamp() AT TIME ZONE 'UTC', "
                                     "'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')";
  std::string out;
  for (std::size_t i = 0; i < sql.size();) {
    if (sql.compare(i, kNow.size(), kNow) == 0) {
      out += now;
      i += kNow.size();
    } else {
      out += sql[i] == '?' && backend == Backend::kPostgres ? '$' : sql[i];
      ++i;
    }
  }
  return out;
}

const char* const kSaveMapSql =
    "INSERT INTO maps (world, resolution, origin_x, origin_y, width, height, cells, updated_at) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, {now}) "
    "ON CONFLICT(world) DO UPDATE SET resolution = excluded.resolution, "
    "origin_x = excluded.origin_x, origin_y = excluded.origin_y, width = excluded.width, "
    "height = excluded.height, cells = excluded.cells, updated_at = excluded.updated_at";
const char* const kLoadMapSql =
    "SELECT resolution, origin_x, origin_y, width, height, cells FROM maps WHERE world = ?1";
const char* const kMapTimeSql = "SELECT updated_at FROM maps WHERE world = ?1";
// The upsert of BindLandmark's ?1..?23; MergeLandmarks adds its row-version condition.
#define SEMNAV_UPSERT_LANDMARK_SQL                                                            \
  "INSERT INTO landmarks (world, id, kind, plane_a, plane_b, plane_c, plane_d, hull, "        \
  "line_from_x, line_from_y, line_to_x, line_to_y, line_alpha, line_range, "                  \
  "point_x, point_y, point_z, covariance_diag, label, first_seen, last_seen, observations, "  \
  "updated_at, text) "                                                                        \
  "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, " \
  "?19, ?20, ?21, ?22, {now}, ?23) "                                                          \
  "ON CONFLICT(world, id) DO UPDATE SET kind = excluded.kind, "                               \
  "plane_a = excluded.plane_a, plane_b = excluded.plane_b, plane_c = excluded.plane_c, "      \
  "plane_d = excluded.plane_d, hull = excluded.hull, "                                        \
  "line_from_x = excluded.line_from_x, line_from_y = excluded.line_from_y, "                  \
  "line_to_x = excluded.line_to_x, line_to_y = excluded.line_to_y, "                          \
  "line_alpha = excluded.line_alpha, line_range = excluded.line_range, "                      \
  "point_x = excluded.point_x, point_y = excluded.point_y, point_z = excluded.point_z, "      \
  "covariance_diag = excluded.covariance_diag, "                                              \
  "label = CASE WHEN excluded.label <> '' THEN excluded.label ELSE landmarks.label END, "     \
  "first_seen = excluded.first_seen, last_seen = excluded.last_seen, "                        \
  "observations = excluded.observations, updated_at = excluded.updated_at, "                  \
  "text = excluded.text, row_version = landmarks.row_version + 1"
const char* const kUpsertLandmarkSql = SEMNAV_UPSERT_LANDMARK_SQL;
const char* const kMergeLandmarkSql =
    SEMNAV_UPSERT_LANDMARK_SQL " WHERE landmarks.row_version = ?24";
#undef SEMNAV_UPSERT_LANDMARK_SQL
const char* const kDeleteLandmarkSql = "DELETE FROM landmarks WHERE world = ?1 AND id = ?2";
// DecodeLandmarkRow's columns.
#define SEMNAV_LANDMARK_COLUMNS                                                                \
  "SELECT id, kind, plane_a, plane_b, plane_c, plane_d, hull, line_from_x, line_from_y, "      \
  "line_to_x, line_to_y, line_alpha, line_range, point_x, point_y, point_z, covariance_diag, " \
  "label, first_seen, last_seen, observations, text"
const char* const kLoadLandmarksSql =
    SEMNAV_LANDMARK_COLUMNS " FROM landmarks WHERE world = ?1 ORDER BY id";
const char* const kLoadLandmarkSql =
    SEMNAV_LANDMARK_COLUMNS " FROM landmarks WHERE world = ?1 AND id = ?2";
const char* const kLoadLandmarkVersionedSql =
    SEMNAV_LANDMARK_COLUMNS ", row_version FROM landmarks WHERE world = ?1 AND id = ?2";
#undef SEMNAV_LANDMARK_COLUMNS
const char* const kSaveObjectModelSql =
    "INSERT INTO object_models (world, id, descriptor_type, image_width, image_height, roi_u0, "
    "roi_v0, roi_u1, roi_v1, descriptor_rows, descriptor_cols, keypoints, descriptors, box, "
    "stamp) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15) "
    "ON CONFLICT(world, id) DO UPDATE SET descriptor_type = excluded.descriptor_type, "
    "image_width = excluded.image_width, image_height = excluded.image_height, "
    "roi_u0 = excluded.roi_u0, roi_v0 = excluded.roi_v0, roi_u1 = excluded.roi_u1, "
    "roi_v1 = excluded.roi_v1, descriptor_rows = excluded.descriptor_rows, "
    "descriptor_cols = excluded.descriptor_cols, keypoints = excluded.keypoints, "
    "descriptors = excluded.descriptors, box = excluded.box, stamp = excluded.stamp";
const char* const kLoadObjectModelSql =
    "SELECT descriptor_type, image_width, image_height, roi_u0, roi_v0, roi_u1, roi_v1, "
    "descriptor_rows, descriptor_cols, keypoints, descriptors, box, stamp FROM object_models "
    "WHERE world = ?1 AND id = ?2";
const char* const kLabelSql =
    "UPDATE landmarks SET label = ?3, updated_at = {now}, row_version = row_version + 1 "
    "WHERE world = ?1 AND id = ?2";
const char* const kRowVersionSql = "SELECT row_version FROM landmarks WHERE world = ?1 AND id = ?2";
// The counter ?1 (a `meta` key) moves past the largest id of its range a row holds (a row saved
// with an id of its own), then hands out the next one.
const char* const kAllocateIdSql =
    "UPDATE meta SET value = CAST(1 + (SELECT CASE WHEN m > CAST(meta.value AS INTEGER) THEN m "
    "ELSE CAST(meta.value AS INTEGER) END FROM (SELECT COALESCE(MAX(id) + 1, 0) AS m "
    "FROM landmarks WHERE (id >= 1000000) = (?1 = 'next_object_id')) AS stored) AS TEXT) "
    "WHERE key = ?1 RETURNING CAST(value AS INTEGER) - 1";
const char* const kGetMetaSql = "SELECT value FROM meta WHERE key = ?1";
const char* const kRecordBuildSql =
    "INSERT INTO meta (key, value) VALUES ('semnav_version', ?1) "
    "ON CONFLICT(key) DO UPDATE SET value = excluded.value";

const char* IdRangeOf(slam::LandmarkKind kind) {
  return kind == slam::LandmarkKind::kObject ? "next_object_id" : "next_map_id";
}

Result<int> CheckAllocatedId(slam::LandmarkKind kind, std::optional<std::int64_t> id) {
  if (!id)
    return MakeError(ErrorCode::kCorrupt, "meta holds no counter for this kind's landmark ids");
  const bool object = kind == slam::LandmarkKind::kObject;
  const std::int64_t lo = object ? kFirstObjectLandmarkId : 0;
  const std::int64_t hi = object ? std::numeric_limits<int>::max() : kFirstObjectLandmarkId - 1;
  if (*id < lo || *id > hi) {
    return MakeError(ErrorCode::kFailedPrecondition, std::string(object ? "object" : "map") +
                                                         " landmark ids are used up (next " +
                                                         std::to_string(*id) + ")");
  }
  return static_cast<int>(*id);
}

int ParamCount(slam::LandmarkKind kind) {
  switch (kind) {
    case slam::LandmarkKind::kPlane:
      return 4;
    case slam::LandmarkKind::kLine:
      return 2;
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kDoorSign:
    case slam::LandmarkKind::kObject:
      return 3;
  }
  return -1;
}

std::optional<slam::LandmarkKind> KindFromName(std::string_view name) {
  for (auto k : {slam::LandmarkKind::kPlane, slam::LandmarkKind::kLine, slam::LandmarkKind::kPoint,
                 slam::LandmarkKind::kDoorSign, slam::LandmarkKind::kObject}) {
    if (name == slam::LandmarkKindName(k)) return k;
  }
  return std::nullopt;
}

void AppendDouble(std::string& out, double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}

std::optional<std::vector<double>> DecodeDoubles(std::optional<std::string_view> bytes,
                                                 std::size_t group) {
  if (!bytes || bytes->size() % (8 * group) != 0) return std::nullopt;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes->data());
  std::vector<double> out(bytes->size() / 8);
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k] = ReadDouble(p + 8 * k);
    if (!std::isfinite(out[k])) return std::nullopt;
  }
  return out;
}

std::string EncodeKeypoints(const std::vector<semantic_map::ObjectKeypoint>& keypoints) {
  std::string kp;
  kp.reserve(keypoints.size() * kKeypointBytes);
  for (const auto& k : keypoints) {
    for (float f : {k.x, k.y, k.size, k.angle, k.response})
      AppendU32(kp, std::bit_cast<std::uint32_t>(f));
    AppendU32(kp, static_cast<std::uint32_t>(k.octave));
  }
  return kp;
}

std::optional<std::vector<semantic_map::ObjectKeypoint>> DecodeKeypoints(std::string_view bytes) {
  if (bytes.size() % kKeypointBytes != 0) return std::nullopt;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  std::vector<semantic_map::ObjectKeypoint> out;
  out.reserve(bytes.size() / kKeypointBytes);
  for (std::size_t off = 0; off < bytes.size(); off += kKeypointBytes) {
    semantic_map::ObjectKeypoint k;
    float* f[] = {&k.x, &k.y, &k.size, &k.angle, &k.response};
    for (int i = 0; i < 5; ++i) *f[i] = std::bit_cast<float>(ReadU32(p + off + 4 * i));
    k.octave = static_cast<std::int32_t>(ReadU32(p + off + 20));
    out.push_back(k);
  }
  return out;
}

}  // namespace semnav::storage::internal
