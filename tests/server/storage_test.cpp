// The SQLite layer and the migrations, on real files in a temporary folder. Tagged [sqlite]: they
// check the SQLite engine's own settings (WAL, PRAGMA user_version); postgres_test.cpp checks the
// PostgreSQL engine's.
#include <catch2/catch.hpp>

#include "server/server.h"
#include "server/storage/database.h"
#include "server/storage/migrations.h"
#include "temp_dir.h"
#include "test_database.h"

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

TEST_CASE("storage: migrations on a fresh file then again on the migrated one", "[sqlite]") {
  TempDir dir;
  auto db = Open(dir.file("a.db"));
  REQUIRE(ApplyMigrations(*db, BuiltinMigrations(Engine::kSqlite)).ok());
  const int latest = static_cast<int>(BuiltinMigrations(Engine::kSqlite).size());
  CHECK(*SchemaVersion(*db) == latest);
  CHECK(Count(*db,
              "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN "
              "('accounts', 'tokens', 'therapist_patients', 'routines', "
              "'routine_assignments', 'sessions', 'take_chunks', 'feedback', "
              "'login_attempts', 'session_gates')") == 10);
  REQUIRE(db->Execute("INSERT INTO accounts (name, role, password_hash, created_unix) "
                      "VALUES ('kept', 1, 'x', 0)")
              .ok());
  REQUIRE(ApplyMigrations(*db, BuiltinMigrations(Engine::kSqlite)).ok());
  CHECK(*SchemaVersion(*db) == latest);
  CHECK(Count(*db, "SELECT count(*) FROM accounts WHERE name = 'kept'") == 1);
  CHECK(Count(*db, "PRAGMA foreign_keys") == 1);
  auto mode = db->Prepare("PRAGMA journal_mode");
  REQUIRE(mode.ok());
  REQUIRE(mode->Step().ok());
  CHECK(mode->ColumnText(0) == "wal");
}

TEST_CASE("storage: a database from a newer server is refused with a clear message", "[sqlite]") {
  TempDir dir;
  auto db = Open(dir.file("new.db"));
  REQUIRE(db->Execute("PRAGMA user_version = 99").ok());
  const Status s = ApplyMigrations(*db, BuiltinMigrations(Engine::kSqlite));
  CHECK(s.code() == ErrorCode::kUnsupported);
  CHECK(s.message().find("newer emotion-server") != std::string::npos);
  db.reset();
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = dir.file("new.db");
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  auto started = server::Server::Start(options);
  REQUIRE_FALSE(started.ok());
  CHECK(started.status().message().find("schema version 99") != std::string::npos);
}

TEST_CASE("storage: a failing migration is named and the whole upgrade rolled back", "[sqlite]") {
  TempDir dir;
  auto db = Open(dir.file("b.db"));
  const Migration migrations[] = {
      {1, "0001_first.sql", "CREATE TABLE first (x INTEGER);"},
      {2, "0002_broken.sql", "CREATE TABLE second (y INTEGER); INSERT INTO nowhere VALUES (1);"},
  };
  const Status s = ApplyMigrations(*db, migrations);
  CHECK(s.code() == ErrorCode::kIo);
  CHECK(s.message().find("0002_broken.sql") != std::string::npos);
  // The whole upgrade is undone, the migration before the broken one too.
  CHECK(*SchemaVersion(*db) == 0);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE name = 'first'") == 0);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE name = 'second'") == 0);
  // Once mended, both are applied.
  const Migration mended[] = {migrations[0],
                              {2, "0002_mended.sql", "CREATE TABLE second (y INTEGER);"}};
  REQUIRE(ApplyMigrations(*db, mended).ok());
  CHECK(*SchemaVersion(*db) == 2);
  CHECK(Count(*db, "SELECT count(*) FROM sqlite_master WHERE name IN ('first', 'second')") == 2);
}

TEST_CASE(
    "storage: a statement prepared again is reset and unbound, and two of one text at once are two",
    "[sqlite]") {
  TempDir dir;
  auto db = Open(dir.file("kept.db"));
  REQUIRE(db->Execute("CREATE TABLE t (i INTEGER)").ok());
  constexpr std::string_view kInsert = "INSERT INTO t (i) VALUES (?1)";
  {
    auto insert = db->Prepare(kInsert);
    REQUIRE(insert.ok());
    insert->Bind(1, 7);
    REQUIRE(insert->Run().ok());
  }
  {
    // The kept statement comes back without the 7 bound to it: it inserts NULL.
    auto again = db->Prepare(kInsert);
    REQUIRE(again.ok());
    REQUIRE(again->Run().ok());
  }
  CHECK(Count(*db, "SELECT count(*) FROM t WHERE i = 7") == 1);
  CHECK(Count(*db, "SELECT count(*) FROM t WHERE i IS NULL") == 1);
  constexpr std::string_view kSelect = "SELECT i FROM t ORDER BY i IS NULL, i";
  {
    auto half = db->Prepare(kSelect);
    REQUIRE(half.ok());
    REQUIRE(*half->Step() == Statement::StepResult::kRow);  // left on its first row
    // A second of the same text while the first is in use: its own cursor.
    auto other = db->Prepare(kSelect);
    REQUIRE(other.ok());
    REQUIRE(*other->Step() == Statement::StepResult::kRow);
    CHECK(other->ColumnInt(0) == 7);
    REQUIRE(*half->Step() == Statement::StepResult::kRow);
    CHECK(half->ColumnIsNull(0));
  }
  // Dropped in the middle, it starts from the first row again.
  auto fresh = db->Prepare(kSelect);
  REQUIRE(fresh.ok());
  REQUIRE(*fresh->Step() == Statement::StepResult::kRow);
  CHECK(fresh->ColumnInt(0) == 7);
  // A kept statement sees a column added after it was compiled.
  {
    auto before = db->Prepare("SELECT * FROM t WHERE i = 7");
    REQUIRE(before.ok());
    REQUIRE(*before->Step() == Statement::StepResult::kRow);
  }
  REQUIRE(db->Execute("ALTER TABLE t ADD COLUMN j INTEGER DEFAULT 5").ok());
  auto star = db->Prepare("SELECT * FROM t WHERE i = 7");
  REQUIRE(star.ok());
  REQUIRE(*star->Step() == Statement::StepResult::kRow);
  CHECK(star->ColumnInt(1) == 5);
}

TEST_CASE("storage: a transaction rolls back unless committed and binds are typed", "[sqlite]") {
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
    st->Bind(1, std::int64_t{1} << 40)
        .Bind(2, 0.25)
        .Bind(3, std::string_view("text"))
        .BindBlob(4, bytes);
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

TEST_CASE("storage: --db names the engine, and a PostgreSQL password never reaches a log") {
  CHECK(EngineOf("var/emotion.db") == Engine::kSqlite);
  CHECK(EngineOf("backup=2024.db") == Engine::kSqlite);  // no libpq keyword
  CHECK(EngineOf("postgresql://emotion@db/emotion") == Engine::kPostgres);
  CHECK(EngineOf("postgres://db/emotion") == Engine::kPostgres);
  CHECK(EngineOf("host=db dbname=emotion") == Engine::kPostgres);
  CHECK(EngineOf(" dbname = emotion") == Engine::kPostgres);
  CHECK(Redacted("var/emotion.db") == "var/emotion.db");
  CHECK(Redacted("postgresql://emotion:s3cret@db:5432/emotion") ==
        "postgresql://emotion@db:5432/emotion");
  const char* with_passwords[] = {
      "postgresql://db/emotion?sslmode=require&password=s3cret",
      "host=db password=s3cret dbname=emotion",
      "user=nopassword host=db password=s3cret",
      "dbname=mypassword_db host=db password=s3cret",
      "host=db sslpassword=s3cret password=s3cret",
      "postgresql://db/e?sslpassword=s3cret&password=s3cret",
      "host=db password = 'se cr\\'et s3cret' dbname=emotion",
      "postgresql://emotion:s3cr%zzet@db/emotion",  // does not parse: libpq would quote it
      "postgresql://emotion:s3cret@[::1/db",
  };
  for (const char* target : with_passwords) {
    INFO(target);
    CHECK(Redacted(target).find("s3cr") == std::string::npos);
  }
  // Nor does the error of a connection that cannot be made (refused at once, or not read).
  const char* unreachable[] = {
      "postgresql://nobody:s3cret@127.0.0.1:1/none",
      "host=127.0.0.1 port=1 password='s3cret'",
      "postgresql://emotion:s3cr%zzet@db/emotion",
      "postgresql://emotion:s3cret@[::1/db",
  };
  for (const char* target : unreachable) {
    INFO(target);
    auto db = Database::Open(target, {});
    REQUIRE_FALSE(db.ok());
    CHECK(db.status().message().find("s3cr") == std::string::npos);
  }
  CHECK(Redacted("host=db port=5433 user=emotion password=x dbname=e") ==
        "postgresql://emotion@db:5433/e");
}

TEST_CASE("storage: migration 2 leaves one open session per patient, the newest, and keeps it so") {
  TempDir dir;
  const emotion::testing::TestDatabase database(dir);
  auto opened = Database::Open(database.target(), {});
  REQUIRE(opened.ok());
  Database& db = **opened;
  const auto all = BuiltinMigrations(db);
  REQUIRE(all.size() >= 2);
  REQUIRE(ApplyMigrations(db, all.first(1)).message() == "");
  // Version 1 let a race leave two open sessions for one patient (and the other patient's one).
  REQUIRE(db.Execute("INSERT INTO accounts (name, role, password_hash, created_unix) VALUES "
                     "('p', 1, 'x', 0), ('q', 1, 'x', 0); "
                     "INSERT INTO routines (id, title, source_text, expert_take, created_unix) "
                     "VALUES ('r', 'r', '', '', 0); "
                     "INSERT INTO sessions (patient_id, routine_id, mode, state, started_unix) "
                     "SELECT a.id, 'r', 3, s.state, 0 FROM accounts a, "
                     "(SELECT 2 AS state UNION ALL SELECT 1 UNION ALL SELECT 3) s "
                     "WHERE a.name = 'p' ORDER BY s.state DESC; "
                     "INSERT INTO sessions (patient_id, routine_id, mode, state, started_unix) "
                     "SELECT id, 'r', 3, 1, 0 FROM accounts WHERE name = 'q';")
              .ok());
  REQUIRE(ApplyMigrations(db, all).message() == "");
  auto st = db.Prepare(
      "SELECT a.name, s.state FROM sessions s JOIN accounts a "
      "ON a.id = s.patient_id ORDER BY s.id");
  REQUIRE(st.ok());
  std::vector<std::string> rows;
  while (*st->Step() == Statement::StepResult::kRow) {
    rows.push_back(st->ColumnText(0) + std::to_string(st->ColumnInt(1)));
  }
  // p's finished session is left alone, its older open one ended, its newest kept open.
  CHECK(rows == std::vector<std::string>{"p3", "p4", "p1", "q1"});
  const Status second_open = db.Execute(
      "INSERT INTO sessions (patient_id, routine_id, mode, state, started_unix) "
      "SELECT id, 'r', 3, 1, 0 FROM accounts WHERE name = 'p'");
  CHECK_FALSE(second_open.ok());
}

}  // namespace
}  // namespace emotion::storage
