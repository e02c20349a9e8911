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

constexpr std::array<Migration, 1> kMigrations = {{
    {1, "meta and occupancy maps", kV1},
}};
static_assert(kMigrations.size() == kSchemaVersion, "kSchemaVersion must match the list");

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

}  // namespace semnav::storage
