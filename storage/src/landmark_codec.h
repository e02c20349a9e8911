// What both backends share (internal): the checks of a write before it reaches a database, the
// SQL of each statement, the byte encodings of the blob columns, and the decoding of a stored
// row back into a map or a landmark (re-validated: kCorrupt when inconsistent). The SQL is
// written with ?N parameters and {now} for the current UTC time; Dialect() turns it into each
// backend's. A row is read through a backend adapter with
//   std::optional<double> Real(int)             a REAL / INTEGER value, nullopt when NULL
//   std::optional<std::int64_t> Int(int)        an INTEGER value, nullopt when NULL
//   std::optional<std::string_view> Bytes(int)  a BLOB / BYTEA value, nullopt when NULL
//   std::optional<std::string_view> Text(int)   a TEXT value, nullopt when NULL
// (nullopt also when the column holds another type), and a statement's parameters are set
// through a binder with Text, Blob, Double, Int64 (chainable).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "semnav/core/slam/semantic_slam.h"
#include "semnav/core/slam/shared_map.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"
#include "semnav/storage/map_store.h"

namespace semnav::storage::internal {

// ---- Checks of a write (kInvalidArgument, before anything is written) ----
Status ValidateGrid(const std::string& world_name, const OccupancyGrid& g);
// A world name, valid landmarks, ids >= 0 and none twice across both lists.
Status ValidateBatch(const std::string& world, const std::vector<slam::Landmark>& landmarks,
                     const std::vector<int>& removed);

// ---- SQL ----
// `sql` for `backend`: ?N -> $N for PostgreSQL, {now} -> the backend's ISO-8601 UTC clock.
std::string Dialect(std::string_view sql, Backend backend);
// The statements; columns and parameters are numbered as the binders and decoders below expect.
extern const char* const kSaveMapSql;         // ?1 world, ?2..?7 the grid (BindMap)
extern const char* const kLoadMapSql;         // ?1 world -> DecodeMapRow's columns
extern const char* const kMapTimeSql;         // ?1 world -> updated_at
extern const char* const kUpsertLandmarkSql;  // BindLandmark's ?1..?23
// The same upsert, changing an existing row only while its row_version is ?24 (0: no row yet).
extern const char* const kMergeLandmarkSql;
extern const char* const kDeleteLandmarkSql;  // ?1 world, ?2 id
extern const char* const kLoadLandmarksSql;   // ?1 world -> DecodeLandmarkRow's columns
extern const char* const kLoadLandmarkSql;    // ?1 world, ?2 id -> the same columns
// ?1 world, ?2 id -> DecodeLandmarkRow's columns, then row_version (column 22)
extern const char* const kLoadLandmarkVersionedSql;
extern const char* const kSaveObjectModelSql;  // BindObjectModel's ?1..?15
extern const char* const kLoadObjectModelSql;  // ?1 world, ?2 id -> DecodeObjectModelRow's
extern const char* const kLabelSql;            // ?1 world, ?2 id, ?3 label ('' = none)
extern const char* const kRowVersionSql;       // ?1 world, ?2 id -> row_version
// ?1 the id range's counter (IdRangeOf) -> the id handed out (schema v5's `meta` counters)
extern const char* const kAllocateIdSql;
// The `meta` key of the counter of the id range of a landmark of `kind`.
const char* IdRangeOf(slam::LandmarkKind kind);
// The id kAllocateIdSql handed out for `kind`: kCorrupt when there was none (no counter),
// kFailedPrecondition when it lies outside its range (used up).
Result<int> CheckAllocatedId(slam::LandmarkKind kind, std::optional<std::int64_t> id);
extern const char* const kGetMetaSql;      // ?1 key -> value
extern const char* const kRecordBuildSql;  // ?1 the build's version

// AddLandmarks after its read of the world's `stored` landmarks, for either backend: for each of
// `landmarks` in turn, the id of the stored landmark `match` picks (removed from `stored`: one
// match per stored landmark and batch), else a new id from `allocate(kind)`; the landmark is
// written under it by `merge(landmark)`. The ids, in order.
template <class Allocate, class Merge>
Result<std::vector<int>> AddEach(const std::vector<slam::Landmark>& landmarks,
                                 std::vector<slam::Landmark>& stored,
                                 const MapStore::LandmarkMatcher& match, Allocate&& allocate,
                                 Merge&& merge) {
  std::vector<int> ids;
  for (const auto& l : landmarks) {
    const int k = match ? match(l, stored) : -1;
    Result<int> id = 0;
    if (k >= 0 && k < static_cast<int>(stored.size())) {
      id = stored[static_cast<std::size_t>(k)].id;
      stored.erase(stored.begin() + k);
    } else {
      id = allocate(l.kind);
    }
    if (!id) return std::unexpected(id.error());
    slam::Landmark keyed = l;
    keyed.id = *id;
    if (auto s = merge(keyed); !s) return std::unexpected(s.error());
    ids.push_back(*id);
  }
  return ids;
}

// ---- Blob encodings (little-endian, independent of the host's byte order) ----
int ParamCount(slam::LandmarkKind kind);  // plane 4, line 2, point / door sign / object 3
std::optional<slam::LandmarkKind> KindFromName(std::string_view name);
void AppendDouble(std::string& out, double v);
// float64 values of a blob; nullopt if absent, its length is not a multiple of 8 * group, or
// a value is not finite.
std::optional<std::vector<double>> DecodeDoubles(std::optional<std::string_view> bytes,
                                                 std::size_t group);
// 24 bytes a keypoint: float32 x, y, size, angle, response, int32 octave.
std::string EncodeKeypoints(const std::vector<semantic_map::ObjectKeypoint>& keypoints);
std::optional<std::vector<semantic_map::ObjectKeypoint>> DecodeKeypoints(std::string_view bytes);

// ---- Binding ----
template <class B>
void BindMap(B& b, const std::string& world, const OccupancyGrid& g) {
  b.Text(1, world).Double(2, g.resolution).Double(3, g.origin.x()).Double(4, g.origin.y());
  b.Int64(5, g.width).Int64(6, g.height);
  b.Blob(7, std::string_view(reinterpret_cast<const char*>(g.cells.data()), g.cells.size()));
}

// The landmarks row of `l`; every kind-foreign parameter stays unbound (NULL). `hull` and
// `cov` are scratch buffers that must outlive the statement's execution.
template <class B>
void BindLandmark(B& b, const std::string& world, const slam::Landmark& l, std::string& hull,
                  std::string& cov) {
  b.Text(1, world).Int64(2, l.id).Text(3, slam::LandmarkKindName(l.kind));
  switch (l.kind) {
    case slam::LandmarkKind::kPlane:
      for (int k = 0; k < 4; ++k) b.Double(4 + k, l.plane[k]);
      hull.clear();
      for (const auto& v : l.hull) {
        for (int k = 0; k < 3; ++k) AppendDouble(hull, v[k]);
      }
      b.Blob(8, hull);
      break;
    case slam::LandmarkKind::kLine:
      b.Double(9, l.line_from.x()).Double(10, l.line_from.y());
      b.Double(11, l.line_to.x()).Double(12, l.line_to.y());
      b.Double(13, l.line_alpha).Double(14, l.line_range);
      break;
    case slam::LandmarkKind::kPoint:
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      break;
    case slam::LandmarkKind::kDoorSign:  // a point, and the decoded text
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      b.Text(23, l.text);
      break;
    case slam::LandmarkKind::kObject:  // the centroid; the model goes to object_models
      for (int k = 0; k < 3; ++k) b.Double(15 + k, l.point[k]);
      break;
  }
  cov.clear();
  for (Eigen::Index k = 0; k < l.covariance_diag.size(); ++k)
    AppendDouble(cov, l.covariance_diag[k]);
  b.Blob(18, cov).Text(19, l.label).Double(20, l.first_seen).Double(21, l.last_seen);
  b.Int64(22, l.observations);
}

// The object_models row of landmark `id`; `kp` and `box` are scratch buffers as above.
template <class B>
void BindObjectModel(B& b, const std::string& world, int id, const semantic_map::ObjectModel& m,
                     std::string& kp, std::string& box) {
  kp = EncodeKeypoints(m.keypoints);
  box.clear();
  for (int k = 0; k < 3; ++k) AppendDouble(box, m.min[k]);
  for (int k = 0; k < 3; ++k) AppendDouble(box, m.max[k]);
  const std::string_view descriptors(reinterpret_cast<const char*>(m.descriptors.data()),
                                     m.descriptors.size());
  b.Text(1, world).Int64(2, id).Text(3, m.descriptor_type);
  b.Int64(4, m.image_width).Int64(5, m.image_height);
  b.Int64(6, m.roi.u0).Int64(7, m.roi.v0).Int64(8, m.roi.u1).Int64(9, m.roi.v1);
  b.Int64(10, m.descriptor_rows).Int64(11, m.descriptor_cols);
  b.Blob(12, kp).Blob(13, descriptors).Blob(14, box).Double(15, m.stamp);
}

// ---- Decoding ----
template <class Row>
std::optional<double> FiniteReal(const Row& r, int i) {
  auto v = r.Real(i);
  if (!v || !std::isfinite(*v)) return std::nullopt;
  return v;
}
template <class Row>
std::optional<int> IntInRange(const Row& r, int i, std::int64_t lo, std::int64_t hi) {
  auto v = r.Int(i);
  if (!v || *v < lo || *v > hi) return std::nullopt;
  return static_cast<int>(*v);
}
// Reads `n` consecutive finite REAL columns starting at `first`; false if one is missing.
template <class Row>
bool FiniteReals(const Row& r, int first, int n, double* dst) {
  for (int k = 0; k < n; ++k) {
    auto v = FiniteReal(r, first + k);
    if (!v) return false;
    dst[k] = *v;
  }
  return true;
}

// A maps row (kLoadMapSql's columns); kCorrupt if it is inconsistent.
template <class Row>
Result<OccupancyGrid> DecodeMapRow(const Row& r, const std::string& world_name) {
  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "stored map '" + world_name + "' is corrupt: " + why);
  };
  OccupancyGrid g;
  const auto res = r.Real(0), ox = r.Real(1), oy = r.Real(2);
  g.resolution = res.value_or(0.0);
  if (!(std::isfinite(g.resolution) && g.resolution > 0.0)) return corrupt("bad resolution");
  if (!ox || !oy || !std::isfinite(*ox) || !std::isfinite(*oy)) return corrupt("bad origin");
  g.origin = Eigen::Vector2d(*ox, *oy);
  const auto w = IntInRange(r, 3, 0, 1 << 20), h = IntInRange(r, 4, 0, 1 << 20);
  if (!w || !h) return corrupt("bad size");
  const auto cells = r.Bytes(5);
  if (!cells) return corrupt("cells is not a blob");
  const auto expected = static_cast<std::size_t>(*w) * static_cast<std::size_t>(*h);
  if (cells->size() != expected) {
    return corrupt("blob has " + std::to_string(cells->size()) +
                   " bytes, expected width*height = " + std::to_string(expected));
  }
  g.width = *w;
  g.height = *h;
  g.cells.assign(cells->begin(), cells->end());
  return g;
}

// The columns of `l.kind` of a landmarks row (kLoadLandmarksSql's) into `l`; what is corrupt
// about them, if anything.
template <class Row>
std::optional<std::string> DecodeKindColumns(const Row& r, slam::Landmark& l) {
  switch (l.kind) {
    case slam::LandmarkKind::kPlane: {
      if (!FiniteReals(r, 2, 4, l.plane.data())) return "missing or non-finite plane";
      auto hull = DecodeDoubles(r.Bytes(6), 3);
      if (!hull) return "hull blob is not a whole number of finite xyz float64 triples";
      l.hull.resize(hull->size() / 3);
      for (std::size_t k = 0; k < l.hull.size(); ++k) {
        l.hull[k] = Eigen::Vector3d((*hull)[3 * k], (*hull)[3 * k + 1], (*hull)[3 * k + 2]);
      }
      break;
    }
    case slam::LandmarkKind::kLine: {
      double v[6];
      if (!FiniteReals(r, 7, 6, v)) return "missing or non-finite line";
      l.line_from = Eigen::Vector2d(v[0], v[1]);
      l.line_to = Eigen::Vector2d(v[2], v[3]);
      l.line_alpha = v[4];
      l.line_range = v[5];
      break;
    }
    case slam::LandmarkKind::kPoint:
    case slam::LandmarkKind::kObject:  // the centroid; the loader reads the model
      if (!FiniteReals(r, 13, 3, l.point.data())) return "missing or non-finite point";
      break;
    case slam::LandmarkKind::kDoorSign: {
      if (!FiniteReals(r, 13, 3, l.point.data())) return "missing or non-finite door-sign point";
      if (auto text = r.Text(21)) l.text.assign(text->begin(), text->end());
      break;
    }
  }
  return std::nullopt;
}

// One landmarks row (without the object model); kCorrupt if it is inconsistent.
template <class Row>
Result<slam::Landmark> DecodeLandmarkRow(const Row& r, const std::string& world) {
  const auto raw_id = r.Int(0);
  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "stored landmark " + std::to_string(raw_id.value_or(0)) +
                                              " of '" + world + "' is corrupt: " + why);
  };
  const auto id = IntInRange(r, 0, 0, std::numeric_limits<int>::max());
  if (!id) return corrupt("bad id");
  slam::Landmark l;
  l.id = *id;
  const std::string kind_name(r.Text(1).value_or(""));
  const auto kind = KindFromName(kind_name);
  if (!kind) return corrupt("unknown kind '" + kind_name + "'");
  l.kind = *kind;
  if (auto why = DecodeKindColumns(r, l)) return corrupt(*why);
  auto cov = DecodeDoubles(r.Bytes(16), 1);
  if (!cov) return corrupt("covariance_diag blob is not a whole number of finite float64 values");
  const int dim = ParamCount(l.kind);
  if (!cov->empty() && static_cast<int>(cov->size()) != dim) {
    return corrupt("covariance_diag has " + std::to_string(cov->size()) +
                   " values, expected 0 or " + std::to_string(dim));
  }
  l.covariance_diag =
      Eigen::Map<const Eigen::VectorXd>(cov->data(), static_cast<Eigen::Index>(cov->size()));
  l.label = std::string(r.Text(17).value_or(""));
  auto first = FiniteReal(r, 18);
  auto last = FiniteReal(r, 19);
  if (!first || !last) return corrupt("missing or non-finite first_seen/last_seen");
  l.first_seen = *first;
  l.last_seen = *last;
  const auto obs = IntInRange(r, 20, 0, std::numeric_limits<int>::max());
  if (!obs) return corrupt("bad observations");
  l.observations = *obs;
  return l;
}

// MergeLandmarks' read: the landmarks row of kLoadLandmarkVersionedSql (its row_version in column
// 22) merged with `incoming` (slam::MergeStoredLandmark), and that row version; kCorrupt if the
// row is inconsistent.
template <class Row>
Result<std::pair<slam::Landmark, std::int64_t>> MergeWithStoredRow(const Row& r,
                                                                   const std::string& world,
                                                                   const slam::Landmark& incoming);

// An object_models row (kLoadObjectModelSql's columns) into `l.object`; kCorrupt if it is
// inconsistent.
template <class Row>
Status DecodeObjectModelRow(const Row& r, const std::string& world, slam::Landmark& l) {
  const auto corrupt = [&](const std::string& why) {
    return MakeError(ErrorCode::kCorrupt, "object model of landmark " + std::to_string(l.id) +
                                              " of '" + world + "' is corrupt: " + why);
  };
  constexpr std::int64_t kIntMin = std::numeric_limits<int>::min();
  constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();
  auto m = std::make_shared<semantic_map::ObjectModel>();
  m->descriptor_type = std::string(r.Text(0).value_or(""));
  int ints[8];
  for (int k = 0; k < 8; ++k) {
    auto v = IntInRange(r, 1 + k, kIntMin, kIntMax);
    if (!v) return corrupt("missing integer column");
    ints[k] = *v;
  }
  m->image_width = ints[0];
  m->image_height = ints[1];
  m->roi = {ints[2], ints[3], ints[4], ints[5]};
  m->descriptor_rows = ints[6];
  m->descriptor_cols = ints[7];
  auto keypoints = DecodeKeypoints(r.Bytes(9).value_or(""));
  if (!keypoints) return corrupt("keypoint blob length");
  m->keypoints = std::move(*keypoints);
  const auto d = r.Bytes(10).value_or("");
  m->descriptors.assign(d.begin(), d.end());
  auto box = DecodeDoubles(r.Bytes(11), 6);
  if (!box || box->size() != 6) return corrupt("box blob");
  m->min = Eigen::Vector3d((*box)[0], (*box)[1], (*box)[2]);
  m->max = Eigen::Vector3d((*box)[3], (*box)[4], (*box)[5]);
  auto stamp = FiniteReal(r, 12);
  if (!stamp) return corrupt("stamp");
  m->stamp = *stamp;
  m->centroid = l.point;
  m->label = l.label;
  if (auto v = m->Validate(); !v) return corrupt(v.error().message);
  l.object = std::move(m);
  return OkStatus();
}

template <class Row>
Result<std::pair<slam::Landmark, std::int64_t>> MergeWithStoredRow(const Row& r,
                                                                   const std::string& world,
                                                                   const slam::Landmark& incoming) {
  auto stored = DecodeLandmarkRow(r, world);
  if (!stored) return std::unexpected(stored.error());
  const auto version = r.Int(22);
  if (!version) {
    return MakeError(ErrorCode::kCorrupt, "stored landmark " + std::to_string(incoming.id) +
                                              " of '" + world + "': row_version is not an integer");
  }
  return std::pair(slam::MergeStoredLandmark(*stored, incoming), *version);
}

}  // namespace semnav::storage::internal
