#include "storage/migrations.h"

#include <string>

namespace emotion::storage {

Result<int> SchemaVersion(Database& db) {
  auto stmt = db.Prepare("PRAGMA user_version");
  if (!stmt.ok()) return stmt.status();
  auto step = stmt->Step();
  if (!step.ok()) return step.status();
  return static_cast<int>(stmt->ColumnInt(0));
}

Status ApplyMigrations(Database& db, std::span<const Migration> migrations) {
  for (std::size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].version != static_cast<int>(i) + 1) {
      return Status::Corrupt("migration " + std::string(migrations[i].name) + " should be number " +
                             std::to_string(i + 1));
    }
  }
  const int latest = static_cast<int>(migrations.size());
  auto current = SchemaVersion(db);
  if (!current.ok()) return current.status().WithContext(db.path());
  if (*current > latest) {
    return Status::Unsupported(db.path() + " has schema version " + std::to_string(*current) +
                               ", made by a newer emotion-server; this one knows versions up to " +
                               std::to_string(latest) + " (upgrade the server, or use a copy)");
  }
  for (int v = *current + 1; v <= latest; ++v) {
    const Migration& m = migrations[static_cast<std::size_t>(v - 1)];
    auto txn = Transaction::Begin(db);
    if (!txn.ok()) return txn.status();
    const std::string where = "migration " + std::string(m.name);
    if (Status s = db.Execute(m.sql); !s.ok()) return s.WithContext(where);
    // PRAGMA takes no bound parameters; the number is ours, not input.
    if (Status s = db.Execute("PRAGMA user_version = " + std::to_string(v)); !s.ok()) {
      return s.WithContext(where);
    }
    if (Status s = (*txn)->Commit(); !s.ok()) return s.WithContext(where);
  }
  return Status::Ok();
}

}  // namespace emotion::storage
