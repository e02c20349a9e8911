#include "semnav/storage/map_store.h"

#include <cctype>
#include <cmath>

#include "outbox_store.h"
#include "pg_database.h"
#include "semnav/storage/database.h"

namespace semnav::storage {

Status DatabaseOptions::Validate() const {
  if (!std::isfinite(busy_timeout) || busy_timeout < 0.0 || busy_timeout > 3600.0) {
    return MakeError(ErrorCode::kInvalidArgument, "busy_timeout must be in [0, 3600] s");
  }
  if (!std::isfinite(connect_timeout) || connect_timeout < 2.0 || connect_timeout > 3600.0) {
    return MakeError(ErrorCode::kInvalidArgument, "connect_timeout must be in [2, 3600] s");
  }
  if (max_retries < 0 || max_retries > 100) {
    return MakeError(ErrorCode::kInvalidArgument, "max_retries must be in [0, 100]");
  }
  if (!outbox_path.empty()) {
    if (auto s = OutboxOptions{outbox_path, outbox_retry_interval}.Validate(); !s) return s;
  }
  return OkStatus();
}

Result<DatabaseLocation> ParseDatabaseLocation(const std::string& value) {
  if (value.empty()) return MakeError(ErrorCode::kInvalidArgument, "the database is empty");
  // SCHEME "://" with an RFC 3986 scheme: letter *( letter / digit / "+" / "-" / "." ).
  const auto sep = value.find("://");
  const bool url = sep != std::string::npos && sep > 0 &&
                   std::isalpha(static_cast<unsigned char>(value[0])) &&
                   value.find_first_not_of(
                       "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                       "0123456789+-.") >= sep;
  if (!url) return DatabaseLocation{Backend::kSqlite, value};
  std::string scheme = value.substr(0, sep);
  for (char& c : scheme) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (scheme == "postgresql" || scheme == "postgres")
    return DatabaseLocation{Backend::kPostgres, value};
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown database scheme '" + value.substr(0, sep) +
                       "://': semnav stores its map in an SQLite file (a path, e.g. "
                       "data/semnav.db) or in PostgreSQL "
                       "(postgresql://[user[:password]@]host[:port]/dbname)");
}

Result<std::unique_ptr<MapStore>> OpenMapStore(const std::string& location,
                                               const DatabaseOptions& options) {
  auto where = ParseDatabaseLocation(location);
  if (!where) return std::unexpected(where.error());
  if (where->backend == Backend::kPostgres) {
    auto db = PgDatabase::Open(where->target, options);
    if (!db) return std::unexpected(db.error());
    if (options.outbox_path.empty()) return std::unique_ptr<MapStore>(std::move(*db));
    auto queued =
        OutboxStore::Open(std::move(*db), {options.outbox_path, options.outbox_retry_interval});
    if (!queued) return std::unexpected(queued.error());
    return std::unique_ptr<MapStore>(std::move(*queued));
  }
  auto db = Database::Open(where->target, options);
  if (!db) return std::unexpected(db.error());
  return std::unique_ptr<MapStore>(std::move(*db));
}

std::string DescribeDatabaseLocation(const std::string& location) {
  auto where = ParseDatabaseLocation(location);
  if (where && where->backend == Backend::kPostgres) return RedactPostgresUri(where->target);
  return location;
}

}  // namespace semnav::storage
