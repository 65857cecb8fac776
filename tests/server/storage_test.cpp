// The SQLite layer and the migrations, on real files in a temporary folder.
#include <catch2/catch.hpp>

#include "server.h"
#include "storage/database.h"
#include "storage/migrations.h"
#include "temp_dir.h"

namespace emotion::storage {
namespace {

using emotion::testing::TempDir;

std::unique_ptr<Database> Open(const std::string& path) {
  auto db = Database::Open(path, {});
  REQUIRE(db.ok());
  return std::move(*db);
}

std::int64_t Count(Database& db, const std::string& sql) {
  auto st = db.Prepare(sql);
  REQUIRE(st.ok());
  auto step = st->Step();
  REQUIRE(step.ok());
  return st->ColumnInt(0);
}

TEST_CASE("storage: migrations on a fresh file then again on the migrated one") {
  TempDir dir;
  auto db = Open(dir.file("a.db"));
  REQUIRE(ApplyMigrations(*db, BuiltinMigrations()).ok());
  const int latest = static_cast<int>(BuiltinMigrations().size());
  CHECK(*SchemaVersion(*db) == latest);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN "
                   "('accounts', 'tokens', 'therapist_patients', 'routines', "
                   "'routine_assignments', 'sessions', 'take_chunks', 'feedback', "
                   "'login_attempts')") == 9);
  REQUIRE(db->Execute("INSERT INTO accounts (name, role, password_hash, created_unix) "
                      "VALUES ('kept', 1, 'x', 0)")
              .ok());
  REQUIRE(ApplyMigrations(*db, BuiltinMigrations()).ok());
  CHECK(*SchemaVersion(*db) == latest);
  CHECK(Count(*db, "SELECT count(*) FROM accounts WHERE name = 'kept'") == 1);
  CHECK(Count(*db, "PRAGMA foreign_keys") == 1);
  auto mode = db->Prepare("PRAGMA journal_mode");
  REQUIRE(mode.ok());
  REQUIRE(mode->Step().ok());
  CHECK(mode->ColumnText(0) == "wal");
}

TEST_CASE("storage: a database from a newer server is refused with a clear message") {
  TempDir dir;
  auto db = Open(dir.file("new.db"));
  REQUIRE(db->Execute("PRAGMA user_version = 99").ok());
  const Status s = ApplyMigrations(*db, BuiltinMigrations());
  CHECK(s.code() == ErrorCode::kUnsupported);
  CHECK(s.message().find("newer emotion-server") != std::string::npos);
  db.reset();
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = dir.file("new.db");
  options.password_limits = server::PasswordLimits::Minimum();
  auto started = server::Server::Start(options);
  REQUIRE_FALSE(started.ok());
  CHECK(started.status().message().find("schema version 99") != std::string::npos);
}

TEST_CASE("storage: a failing migration is rolled back and named") {
  TempDir dir;
  auto db = Open(dir.file("b.db"));
  const Migration migrations[] = {
      {1, "0001_first.sql", "CREATE TABLE first (x INTEGER);"},
      {2, "0002_broken.sql", "CREATE TABLE second (y INTEGER); INSERT INTO nowhere VALUES (1);"},
  };
  const Status s = ApplyMigrations(*db, migrations);
  CHECK(s.code() == ErrorCode::kIo);
  CHECK(s.message().find("0002_broken.sql") != std::string::npos);
  CHECK(*SchemaVersion(*db) == 1);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE name = 'first'") == 1);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE name = 'second'") == 0);
}

TEST_CASE("storage: a transaction rolls back unless committed and binds are typed") {
  TempDir dir;
  auto db = Open(dir.file("c.db"));
  REQUIRE(db->Execute("CREATE TABLE t (i INTEGER, d REAL, s TEXT, b BLOB)").ok());
  {
    auto txn = Transaction::Begin(*db);
    REQUIRE(txn.ok());
    REQUIRE(db->Execute("INSERT INTO t (i) VALUES (1)").ok());
  }
  CHECK(Count(*db, "SELECT count(*) FROM t") == 0);
  {
    auto txn = Transaction::Begin(*db);
    REQUIRE(txn.ok());
    auto st = db->Prepare("INSERT INTO t VALUES (?1, ?2, ?3, ?4)");
    REQUIRE(st.ok());
    const std::string bytes("a\0b", 3);
    st->Bind(1, std::int64_t{1} << 40).Bind(2, 0.25).Bind(3, std::string_view("text")).BindBlob(4, bytes);
    REQUIRE(st->Run().ok());
    st->Reset();
    st->Bind(1, 2).Bind(2, 0.5).BindNull(3).BindBlob(4, "");
    REQUIRE(st->Run().ok());
    REQUIRE((*txn)->Commit().ok());
  }
  auto st = db->Prepare("SELECT i, d, s, b, typeof(b) FROM t ORDER BY i DESC");
  REQUIRE(st.ok());
  REQUIRE(*st->Step() == Statement::StepResult::kRow);
  CHECK(st->ColumnInt(0) == (std::int64_t{1} << 40));
  CHECK(st->ColumnDouble(1) == 0.25);
  CHECK(st->ColumnText(2) == "text");
  CHECK(st->ColumnBlob(3) == std::string("a\0b", 3));
  REQUIRE(*st->Step() == Statement::StepResult::kRow);
  CHECK(st->ColumnIsNull(2));
  CHECK(st->ColumnText(4) == "blob");  // an empty blob stays a blob, not NULL
  CHECK(*st->Step() == Statement::StepResult::kDone);
  // An error names what failed.
  auto bad = db->Prepare("SELECT * FROM missing");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.status().message().find("missing") != std::string::npos);
}

}  // namespace
}  // namespace emotion::storage
