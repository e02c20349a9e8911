// The schema as an ordered list of forward migrations. Migration i (1-based) takes a database
// from user_version i-1 to i. Released migrations are never edited: a schema change is a new
// entry appended at the end, and kSchemaVersion follows the list's length.
#pragma once

#include <span>

namespace semnav::storage {

struct Migration {
  int version;          // user_version after this migration
  const char* name;     // short description
  const char* sql;      // one or more statements, run inside one transaction
};

// All migrations, ordered by version, versions 1..kSchemaVersion without gaps: SQLite's
// (PRAGMA user_version) and PostgreSQL's (table schema_version), the same versions with the same
// names and meaning in each backend's SQL.
std::span<const Migration> Migrations();
std::span<const Migration> PostgresMigrations();

inline constexpr int kSchemaVersion = 5;

}  // namespace semnav::storage
