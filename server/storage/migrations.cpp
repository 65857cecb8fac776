#include "server/storage/migrations.h"

#include <string>

namespace emotion::storage {

Result<int> SchemaVersion(Database& db) { return db.SchemaVersion(); }

namespace {

Status TooNew(Database& db, int current, int latest) {
  return Status::Unsupported(db.path() + " has schema version " + std::to_string(current) +
                             ", made by a newer emotion-server; this one knows versions up to " +
                             std::to_string(latest) + " (upgrade the server, or use a copy)");
}

// Database::UnlockSchema when it goes out of scope, after the transaction that it outlives.
class SchemaLock {
 public:
  explicit SchemaLock(Database& db) : db_(db) {}
  ~SchemaLock() { db_.UnlockSchema(); }
  SchemaLock(const SchemaLock&) = delete;
  SchemaLock& operator=(const SchemaLock&) = delete;

 private:
  Database& db_;
};

}  // namespace

Status ApplyMigrations(Database& db, std::span<const Migration> migrations) {
  for (std::size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].version != static_cast<int>(i) + 1) {
      return Status::Corrupt("migration " + std::string(migrations[i].name) + " should be number " +
                             std::to_string(i + 1));
    }
  }
  const int latest = static_cast<int>(migrations.size());
  auto current = db.SchemaVersion();
  if (!current.ok()) return current.status().WithContext(db.path());
  if (*current > latest) return TooNew(db, *current, latest);
  if (*current == latest) return Status::Ok();
  // Every pending migration in one transaction: an upgrade that fails at any of them leaves the
  // database as the older server left it, at its old version (docs/operations.md "Upgrade").
  if (Status s = db.LockSchema(); !s.ok()) return s.WithContext("migrations");
  const SchemaLock unlock(db);
  auto txn = Transaction::Begin(db);
  if (!txn.ok()) return txn.status();
  // Another server may have migrated while this one waited for the lock.
  auto now = db.SchemaVersion();
  if (!now.ok()) return now.status().WithContext("migrations");
  if (*now > latest) return TooNew(db, *now, latest);
  if (*now == latest) return Status::Ok();
  for (int v = *now + 1; v <= latest; ++v) {
    const Migration& m = migrations[static_cast<std::size_t>(v - 1)];
    const std::string where = "migration " + std::string(m.name) + " (upgrading from version " +
                              std::to_string(*now) + "; the database is left at that version)";
    if (Status s = db.Execute(m.sql); !s.ok()) return s.WithContext(where);
  }
  if (Status s = db.SetSchemaVersion(latest); !s.ok()) return s.WithContext("migrations");
  if (Status s = (*txn)->Commit(); !s.ok()) return s.WithContext("migrations");
  return Status::Ok();
}

}  // namespace emotion::storage
