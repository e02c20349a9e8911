#include "semnav/storage/migrations.h"

#include <array>

namespace semnav::storage {
namespace {

// v1: metadata and the metric (occupancy) map of each world.
constexpr const char* kV1 = R"sql(
CREATE TABLE meta (
  key   TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) STRICT;
INSERT INTO meta (key, value) VALUES ('created_at', strftime('%Y-%m-%dT%H:%M:%fZ', 'now'));

CREATE TABLE maps (
  world      TEXT PRIMARY KEY NOT NULL CHECK (length(world) > 0),
  resolution REAL NOT NULL CHECK (resolution > 0),   -- m per cell
  origin_x   REAL NOT NULL,                          -- m, lower-left corner of cell (0,0)
  origin_y   REAL NOT NULL,
  width      INTEGER NOT NULL CHECK (width >= 0),    -- cells
  height     INTEGER NOT NULL CHECK (height >= 0),   -- cells
  cells      BLOB NOT NULL,                          -- int8 row-major, row 0 = lowest y
  updated_at TEXT NOT NULL                           -- ISO-8601 UTC
) STRICT;
)sql";

// v2: landmarks of the semantic map (slam::Landmark), one row per (world, id). Columns of the
// other kinds are NULL (e.g. a line has no plane_*); the CHECKs below require the columns of
// its own kind. Blobs are little-endian float64: hull = x,y,z per vertex, covariance_diag = one
// value per parameter (plane a,b,c,d; line alpha,r; point x,y,z), empty until computed.
// 'door_sign' and 'object' are reserved for later kinds (text = the door sign's reading).
constexpr const char* kV2 = R"sql(
CREATE TABLE landmarks (
  world           TEXT NOT NULL CHECK (length(world) > 0),
  id              INTEGER NOT NULL CHECK (id >= 0),
  kind            TEXT NOT NULL CHECK (kind IN ('plane', 'line', 'point', 'door_sign', 'object')),
  plane_a         REAL,                 -- plane a x + b y + c z + d = 0, unit normal (map frame)
  plane_b         REAL,
  plane_c         REAL,
  plane_d         REAL,                 -- m
  hull            BLOB CHECK (hull IS NULL OR length(hull) % 24 = 0),  -- m, float64 xyz triples
  line_from_x     REAL,                 -- m, observed extent of a wall line
  line_from_y     REAL,
  line_to_x       REAL,
  line_to_y       REAL,
  line_alpha      REAL,                 -- rad, x cos(alpha) + y sin(alpha) = range
  line_range      REAL,                 -- m
  point_x         REAL,                 -- m
  point_y         REAL,
  point_z         REAL,
  covariance_diag BLOB NOT NULL CHECK (length(covariance_diag) % 8 = 0),  -- float64 variances
  label           TEXT NOT NULL DEFAULT '',
  text            TEXT,                 -- door signs: recognized text (later)
  first_seen      REAL NOT NULL,        -- s, measurement stamps
  last_seen       REAL NOT NULL,
  observations    INTEGER NOT NULL CHECK (observations >= 0),
  updated_at      TEXT NOT NULL,        -- ISO-8601 UTC
  PRIMARY KEY (world, id),
  CHECK (kind <> 'plane' OR (plane_a IS NOT NULL AND plane_b IS NOT NULL AND plane_c IS NOT NULL
                             AND plane_d IS NOT NULL AND hull IS NOT NULL)),
  CHECK (kind <> 'line' OR (line_from_x IS NOT NULL AND line_from_y IS NOT NULL
                            AND line_to_x IS NOT NULL AND line_to_y IS NOT NULL
                            AND line_alpha IS NOT NULL AND line_range IS NOT NULL)),
  CHECK (kind <> 'point' OR (point_x IS NOT NULL AND point_y IS NOT NULL AND point_z IS NOT NULL))
) STRICT;
CREATE INDEX landmarks_world_label ON landmarks (world, label);
)sql";

// v3: object models (paper 4.3 "Labeling object models") of the landmarks of kind 'object' (the
// landmark row holds the centroid in point_x/y/z and the label). One row per object landmark,
// removed with it. keypoints: little-endian, 24 bytes each: float32 x, y (px), size (px),
// angle (deg), response, int32 octave. descriptors: descriptor_rows x descriptor_cols bytes,
// row-major (ORB: 32 bytes a row). box: float64 min x, y, z, max x, y, z (m, map frame).
// image_width/height and roi_* in px (roi inclusive), stamp in s. No comments inside the SQL:
// SQLite keeps the CREATE text in sqlite_schema, which must stay on page 1 (a schema spilling
// onto a second page is what DatabaseTest.StartupCheckModes' page overwrites would then hit).
constexpr const char* kV3 = R"sql(
CREATE TABLE object_models (
 world TEXT NOT NULL,
 id INTEGER NOT NULL,
 descriptor_type TEXT NOT NULL CHECK (length(descriptor_type) > 0),
 image_width INTEGER NOT NULL CHECK (image_width > 0),
 image_height INTEGER NOT NULL CHECK (image_height > 0),
 roi_u0 INTEGER NOT NULL,
 roi_v0 INTEGER NOT NULL,
 roi_u1 INTEGER NOT NULL,
 roi_v1 INTEGER NOT NULL,
 descriptor_rows INTEGER NOT NULL CHECK (descriptor_rows >= 0),
 descriptor_cols INTEGER NOT NULL CHECK (descriptor_cols >= 0),
 keypoints BLOB NOT NULL,
 descriptors BLOB NOT NULL,
 box BLOB NOT NULL CHECK (length(box) = 48),
 stamp REAL NOT NULL,
 PRIMARY KEY (world, id),
 FOREIGN KEY (world, id) REFERENCES landmarks (world, id) ON DELETE CASCADE,
 CHECK (length(keypoints) = 24 * descriptor_rows),
 CHECK (length(descriptors) = descriptor_rows * descriptor_cols)
) STRICT;
)sql";

// v4: a row version per landmark: 1 when the row is written first, +1 on every committed
// update (SaveLandmarks' upsert, a label set or cleared), so no update is lost unnoticed.
constexpr const char* kV4 = R"sql(
ALTER TABLE landmarks ADD COLUMN row_version INTEGER NOT NULL DEFAULT 1 CHECK (row_version >= 1);
)sql";

// v5: shared landmark ids. A counter per id range in `meta` hands out the ids of new landmarks
// to every robot on the database (next_map_id: planes, lines, points, door signs, below 1000000;
// next_object_id: objects, from 1000000 up), each id once; they start above the ids already
// stored, which keep theirs. In `meta`, not a table of its own: SQLite's schema text must stay
// on page 1 (see v3).
constexpr const char* kV5 = R"sql(
INSERT INTO meta (key, value)
 SELECT 'next_map_id', CAST(COALESCE(MAX(id) + 1, 0) AS TEXT) FROM landmarks WHERE id < 1000000;
INSERT INTO meta (key, value)
 SELECT 'next_object_id', CAST(MAX(1000000, COALESCE(MAX(id) + 1, 0)) AS TEXT)
 FROM landmarks WHERE id >= 1000000;
)sql";

constexpr const char* kV1Name = "meta and occupancy maps";
constexpr const char* kV2Name = "semantic map landmarks";
constexpr const char* kV3Name = "object models of object landmarks";
constexpr const char* kV4Name = "landmark row versions";
constexpr const char* kV5Name = "shared landmark ids";

constexpr std::array<Migration, 5> kMigrations = {{
    {1, kV1Name, kV1},
    {2, kV2Name, kV2},
    {3, kV3Name, kV3},
    {4, kV4Name, kV4},
    {5, kV5Name, kV5},
}};
static_assert(kMigrations.size() == kSchemaVersion, "kSchemaVersion must match the list");

// PostgreSQL: the same tables, versions and meaning, in PostgreSQL's types (REAL -> DOUBLE
// PRECISION, BLOB -> BYTEA). Timestamps stay ISO-8601 UTC text, as in SQLite.
constexpr const char* kPgV1 = R"sql(
CREATE TABLE meta (
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
INSERT INTO meta (key, value)
  VALUES ('created_at', to_char(clock_timestamp() AT TIME ZONE 'UTC',
                                'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'));
CREATE TABLE maps (
  world      TEXT PRIMARY KEY CHECK (length(world) > 0),
  resolution DOUBLE PRECISION NOT NULL CHECK (resolution > 0),
  origin_x   DOUBLE PRECISION NOT NULL,
  origin_y   DOUBLE PRECISION NOT NULL,
  width      INTEGER NOT NULL CHECK (width >= 0),
  height     INTEGER NOT NULL CHECK (height >= 0),
  cells      BYTEA NOT NULL,
  updated_at TEXT NOT NULL
);
)sql";

constexpr const char* kPgV2 = R"sql(
CREATE TABLE landmarks (
  world           TEXT NOT NULL CHECK (length(world) > 0),
  id              INTEGER NOT NULL CHECK (id >= 0),
  kind            TEXT NOT NULL CHECK (kind IN ('plane', 'line', 'point', 'door_sign', 'object')),
  plane_a         DOUBLE PRECISION,
  plane_b         DOUBLE PRECISION,
  plane_c         DOUBLE PRECISION,
  plane_d         DOUBLE PRECISION,
  hull            BYTEA CHECK (hull IS NULL OR length(hull) % 24 = 0),
  line_from_x     DOUBLE PRECISION,
  line_from_y     DOUBLE PRECISION,
  line_to_x       DOUBLE PRECISION,
  line_to_y       DOUBLE PRECISION,
  line_alpha      DOUBLE PRECISION,
  line_range      DOUBLE PRECISION,
  point_x         DOUBLE PRECISION,
  point_y         DOUBLE PRECISION,
  point_z         DOUBLE PRECISION,
  covariance_diag BYTEA NOT NULL CHECK (length(covariance_diag) % 8 = 0),
  label           TEXT NOT NULL DEFAULT '',
  text            TEXT,
  first_seen      DOUBLE PRECISION NOT NULL,
  last_seen       DOUBLE PRECISION NOT NULL,
  observations    INTEGER NOT NULL CHECK (observations >= 0),
  updated_at      TEXT NOT NULL,
  PRIMARY KEY (world, id),
  CHECK (kind <> 'plane' OR (plane_a IS NOT NULL AND plane_b IS NOT NULL AND plane_c IS NOT NULL
                             AND plane_d IS NOT NULL AND hull IS NOT NULL)),
  CHECK (kind <> 'line' OR (line_from_x IS NOT NULL AND line_from_y IS NOT NULL
                            AND line_to_x IS NOT NULL AND line_to_y IS NOT NULL
                            AND line_alpha IS NOT NULL AND line_range IS NOT NULL)),
  CHECK (kind <> 'point' OR (point_x IS NOT NULL AND point_y IS NOT NULL AND point_z IS NOT NULL))
);
CREATE INDEX landmarks_world_label ON landmarks (world, label);
)sql";

constexpr const char* kPgV3 = R"sql(
CREATE TABLE object_models (
  world           TEXT NOT NULL,
  id              INTEGER NOT NULL,
  descriptor_type TEXT NOT NULL CHECK (length(descriptor_type) > 0),
  image_width     INTEGER NOT NULL CHECK (image_width > 0),
  image_height    INTEGER NOT NULL CHECK (image_height > 0),
  roi_u0          INTEGER NOT NULL,
  roi_v0          INTEGER NOT NULL,
  roi_u1          INTEGER NOT NULL,
  roi_v1          INTEGER NOT NULL,
  descriptor_rows INTEGER NOT NULL CHECK (descriptor_rows >= 0),
  descriptor_cols INTEGER NOT NULL CHECK (descriptor_cols >= 0),
  keypoints       BYTEA NOT NULL,
  descriptors     BYTEA NOT NULL,
  box             BYTEA NOT NULL CHECK (length(box) = 48),
  stamp           DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (world, id),
  FOREIGN KEY (world, id) REFERENCES landmarks (world, id) ON DELETE CASCADE,
  CHECK (length(keypoints) = 24 * descriptor_rows),
  CHECK (length(descriptors) = descriptor_rows * descriptor_cols)
);
)sql";

constexpr const char* kPgV4 = R"sql(
ALTER TABLE landmarks ADD COLUMN row_version BIGINT NOT NULL DEFAULT 1 CHECK (row_version >= 1);
)sql";

constexpr const char* kPgV5 = R"sql(
INSERT INTO meta (key, value)
  SELECT 'next_map_id', CAST(COALESCE(MAX(id) + 1, 0) AS TEXT) FROM landmarks WHERE id < 1000000;
INSERT INTO meta (key, value)
  SELECT 'next_object_id', CAST(GREATEST(1000000, COALESCE(MAX(id) + 1, 0)) AS TEXT)
  FROM landmarks WHERE id >= 1000000;
)sql";

constexpr std::array<Migration, 5> kPostgresMigrations = {{
    {1, kV1Name, kPgV1},
    {2, kV2Name, kPgV2},
    {3, kV3Name, kPgV3},
    {4, kV4Name, kPgV4},
    {5, kV5Name, kPgV5},
}};
static_assert(kPostgresMigrations.size() == kSchemaVersion, "kSchemaVersion must match the list");

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }
std::span<const Migration> PostgresMigrations() { return kPostgresMigrations; }

}  // namespace semnav::storage
