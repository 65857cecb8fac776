// The schema: numbered migrations (migrations/NNNN_name.sql, compiled in) applied in order, each
// in one transaction together with its `PRAGMA user_version` bump.
#pragma once

#include <span>
#include <string_view>

#include "storage/database.h"

namespace emotion::storage {

struct Migration {
  int version = 0;         // NNNN of the file name: 1, 2, ...
  std::string_view name;   // the file name
  std::string_view sql;
};

// The migrations built into the program, in version order.
std::span<const Migration> BuiltinMigrations();

// The database's schema version (PRAGMA user_version; 0 for a new file).
Result<int> SchemaVersion(Database& db);

// Brings the schema up to the last of `migrations` (versions 1..N, in order). A database whose
// version is newer than N is refused with kUnsupported ("made by a newer emotion-server"); a
// failing migration is rolled back and named, and the ones before it stay applied.
Status ApplyMigrations(Database& db, std::span<const Migration> migrations);

}  // namespace emotion::storage
