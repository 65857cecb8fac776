// The schema: numbered migrations per engine (migrations/sqlite/NNNN_name.sql and
// migrations/postgresql/NNNN_name.sql, compiled in) applied in order, all those a database lacks
// in one transaction together with the new version (SQLite: PRAGMA user_version; PostgreSQL:
// schema_version).
// Both engines have the same versions: migration N does the same on each.
#pragma once

#include <span>
#include <string_view>

#include "server/storage/database.h"

namespace emotion::storage {

struct Migration {
  int version = 0;        // NNNN of the file name: 1, 2, ...
  std::string_view name;  // the file name
  std::string_view sql;
};

// The migrations built into the program for `engine`, in version order.
std::span<const Migration> BuiltinMigrations(Engine engine);
// Those of the database's engine.
inline std::span<const Migration> BuiltinMigrations(const Database& db) {
  return BuiltinMigrations(db.engine());
}

// The database's schema version (0 for a new one).
Result<int> SchemaVersion(Database& db);

// Brings the schema up to the last of `migrations` (versions 1..N, in order). A database whose
// version is newer than N is refused with kUnsupported ("made by a newer emotion-server"); a
// failing migration is named and the whole upgrade rolled back: the database stays at the
// version it had, with what it held. Servers that migrate one database at once take turns
// (Database::LockSchema).
Status ApplyMigrations(Database& db, std::span<const Migration> migrations);

}  // namespace emotion::storage
