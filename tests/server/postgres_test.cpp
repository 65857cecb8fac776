// The PostgreSQL engine's own ways (server/storage/postgres.cpp), against the real PostgreSQL of
// the run's cluster (tests/support/postgres.sh): the schema and its version, values that must come
// back exactly, transactions, and connections that the database drops. Tagged [postgres]: they run
// only in the run against PostgreSQL ("server-pg: ..."); the rest of the server's tests run there
// too, unchanged.
#include <catch2/catch.hpp>
#include <chrono>
#include <limits>
#include <thread>
#include <vector>

#include "emotion/routine.h"
#include "server/server.h"
#include "server/storage/database.h"
#include "server/storage/migrations.h"
#include "server/store/store.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "test_database.h"

namespace emotion::testing {
namespace {

using storage::Database;
using storage::Engine;
using storage::Statement;

std::unique_ptr<Database> Open(const TestDatabase& db) {
  REQUIRE(db.engine() == Engine::kPostgres);
  auto opened = Database::Open(db.target(), {});
  REQUIRE(opened.status().message() == "");
  REQUIRE((*opened)->engine() == Engine::kPostgres);
  return std::move(*opened);
}

std::int64_t Count(Database& db, const std::string& sql) {
  auto st = db.Prepare(sql);
  REQUIRE(st.status().message() == "");
  REQUIRE(*st->Step() == Statement::StepResult::kRow);
  return st->ColumnInt(0);
}

TEST_CASE("postgres: the migrations make the schema once, record its version, keep the data",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  CHECK(*storage::SchemaVersion(*db) == 0);
  const auto migrations = storage::BuiltinMigrations(Engine::kPostgres);
  REQUIRE(migrations.size() == storage::BuiltinMigrations(Engine::kSqlite).size());
  REQUIRE(storage::ApplyMigrations(*db, migrations).message() == "");
  CHECK(*storage::SchemaVersion(*db) == static_cast<int>(migrations.size()));
  CHECK(Count(*db,
              "SELECT count(*) FROM information_schema.tables WHERE table_schema = 'public' "
              "AND table_name IN ('accounts', 'tokens', 'therapist_patients', 'routines', "
              "'routine_assignments', 'sessions', 'take_chunks', 'feedback', "
              "'login_attempts', 'schema_version', 'session_gates')") == 11);
  REQUIRE(db->Execute("INSERT INTO accounts (name, role, password_hash, created_unix) "
                      "VALUES ('kept', 1, 'x', 0)")
              .ok());
  REQUIRE(storage::ApplyMigrations(*db, migrations).ok());
  CHECK(Count(*db, "SELECT count(*) FROM accounts WHERE name = 'kept'") == 1);
  CHECK(Count(*db, "SELECT count(*) FROM schema_version") == 1);
}

TEST_CASE("postgres: a database from a newer server is refused with a clear message",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  {
    auto db = Open(database);
    REQUIRE(storage::ApplyMigrations(*db, storage::BuiltinMigrations(*db)).ok());
    REQUIRE(db->Execute("UPDATE schema_version SET version = 99").ok());
  }
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = database.target();
  auto started = server::Server::Start(options);
  REQUIRE_FALSE(started.ok());
  CHECK(started.status().message().find("schema version 99, made by a newer emotion-server") !=
        std::string::npos);
  CHECK(started.status().message().find("postgresql://") != std::string::npos);
}

TEST_CASE("postgres: a failing migration is named and the whole upgrade rolled back",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  const storage::Migration migrations[] = {
      {1, "0001_a.sql", "CREATE TABLE a (x BIGINT);"},
      {2, "0002_bad.sql", "CREATE TABLE b (x BIGINT); INSERT INTO nowhere VALUES (1);"},
  };
  const Status s = storage::ApplyMigrations(*db, migrations);
  CHECK(s.message().find("migration 0002_bad.sql") != std::string::npos);
  CHECK(s.message().find("nowhere") != std::string::npos);
  CHECK(*storage::SchemaVersion(*db) == 0);
  CHECK(Count(*db, "SELECT count(*) FROM information_schema.tables WHERE table_name = 'b'") == 0);
  CHECK(Count(*db, "SELECT count(*) FROM information_schema.tables WHERE table_name = 'a'") == 0);
}

TEST_CASE("postgres: binds and columns keep every value exactly, and bad ones are refused",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  REQUIRE(db->Execute("CREATE TABLE v (i BIGINT, d DOUBLE PRECISION, t TEXT, b BYTEA)").ok());
  std::string all_bytes;
  for (int c = 0; c < 256; ++c) all_bytes.push_back(static_cast<char>(c));
  const std::int64_t ints[] = {std::numeric_limits<std::int64_t>::min(), -1, 0,
                               std::numeric_limits<std::int64_t>::max()};
  const double doubles[] = {0.1, -1e-300, 1.0 / 3.0, 6.02214076e23};
  for (int k = 0; k < 4; ++k) {
    auto insert = db->Prepare("INSERT INTO v (i, d, t, b) VALUES (?1, ?2, ?3, ?4)");
    REQUIRE(insert.ok());
    insert->Bind(1, ints[k]).Bind(2, doubles[k]).Bind(3, std::string_view("é'\"?1 $1"));
    if (k == 3) {
      insert->BindNull(4);
    } else {
      insert->BindBlob(4, k == 0 ? all_bytes : std::string());
    }
    REQUIRE(insert->Run().message() == "");
  }
  auto st = db->Prepare("SELECT i, d, t, b FROM v ORDER BY i");
  REQUIRE(st.ok());
  for (int k = 0; k < 4; ++k) {
    REQUIRE(*st->Step() == Statement::StepResult::kRow);
    CHECK(st->ColumnInt(0) == ints[k]);
    CHECK(st->ColumnDouble(1) == doubles[k]);  // exactly: the shortest text that round-trips
    CHECK(st->ColumnText(2) == "é'\"?1 $1");
    CHECK(st->ColumnIsNull(3) == (k == 3));
    if (k < 3) CHECK(st->ColumnBlob(3) == (k == 0 ? all_bytes : std::string()));
  }
  CHECK(*st->Step() == Statement::StepResult::kDone);

  auto nul = db->Prepare("INSERT INTO v (t) VALUES (?1)");
  REQUIRE(nul.ok());
  nul->Bind(1, std::string_view("a\0b", 3));
  CHECK(nul->Run().message().find("parameter 1 is text with a NUL byte") != std::string::npos);
  CHECK(db->Prepare("SELECT ? FROM v").status().message().find("must be numbered") !=
        std::string::npos);
  auto out_of_range = db->Prepare("SELECT ?1");
  REQUIRE(out_of_range.ok());
  out_of_range->Bind(2, std::int64_t{1});
  CHECK(out_of_range->Step().status().message().find("parameter 2 is not in the statement") !=
        std::string::npos);
  CHECK(Count(*db, "SELECT count(*) FROM v") == 4);
}

TEST_CASE("postgres: a transaction rolls back unless committed, and a failed one never commits",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  REQUIRE(db->Execute("CREATE TABLE t (x BIGINT PRIMARY KEY)").ok());
  {
    auto txn = storage::Transaction::Begin(*db);
    REQUIRE(txn.ok());
    REQUIRE(db->Execute("INSERT INTO t VALUES (1)").ok());
    CHECK(db->InTransaction());
  }
  CHECK_FALSE(db->InTransaction());
  CHECK(Count(*db, "SELECT count(*) FROM t") == 0);
  {
    auto txn = storage::Transaction::Begin(*db);
    REQUIRE(txn.ok());
    REQUIRE(db->Execute("INSERT INTO t VALUES (2)").ok());
    CHECK_FALSE(db->Execute("INSERT INTO t VALUES (2)").ok());  // a duplicate key
    const Status committed = (*txn)->Commit();
    CHECK(committed.message().find("rolled back") != std::string::npos);
  }
  CHECK_FALSE(db->InTransaction());
  CHECK(Count(*db, "SELECT count(*) FROM t") == 0);
}

TEST_CASE("postgres: a connection the database drops is opened again on its next use",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  auto other = Open(database);
  auto pid = db->Prepare("SELECT pg_backend_pid()");
  REQUIRE(pid.ok());
  REQUIRE(*pid->Step() == Statement::StepResult::kRow);
  const std::int64_t backend = pid->ColumnInt(0);
  pid->Reset();
  REQUIRE(Count(*other, "SELECT count(*) FROM pg_stat_activity WHERE pid = " +
                            std::to_string(backend)) == 1);
  // Waits until that backend is gone, as after a restart of the database.
  REQUIRE(
      other->Execute("SELECT pg_terminate_backend(" + std::to_string(backend) + ", 10000)").ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // its socket closes after
  // The next use finds the connection closed, connects again, and prepares the statement made
  // before again on the new connection.
  auto again = pid->Step();
  REQUIRE(again.status().message() == "");
  REQUIRE(*again == Statement::StepResult::kRow);
  CHECK(pid->ColumnInt(0) != backend);
}

TEST_CASE("postgres: a transaction whose connection is dropped fails to its end, nothing committed",
          "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  auto db = Open(database);
  auto other = Open(database);
  REQUIRE(db->Execute("CREATE TABLE t (x BIGINT)").ok());
  const std::int64_t backend = Count(*db, "SELECT pg_backend_pid()");
  {
    auto txn = storage::Transaction::Begin(*db);
    REQUIRE(txn.ok());
    REQUIRE(db->Execute("INSERT INTO t VALUES (1)").ok());
    REQUIRE(
        other->Execute("SELECT pg_terminate_backend(" + std::to_string(backend) + ", 10000)").ok());
    CHECK_FALSE(db->Execute("INSERT INTO t VALUES (2)").ok());
    // Not on a new connection, outside the transaction, as if nothing had happened.
    const Status third = db->Execute("INSERT INTO t VALUES (3)");
    CHECK(third.message().find("during a transaction; nothing of it was committed") !=
          std::string::npos);
    CHECK(db->InTransaction());
    const Status committed = (*txn)->Commit();
    CHECK(committed.message().find("nothing of it was committed") != std::string::npos);
  }
  CHECK_FALSE(db->InTransaction());
  // The next use opens the connection again.
  CHECK(Count(*db, "SELECT count(*) FROM t") == 0);
  CHECK(Count(*db, "SELECT pg_backend_pid()") != backend);
}

TEST_CASE(
    "postgres: the server carries on when the database drops its connections, "
    "storing every frame once",
    "[postgres]") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  const v1::Session session = server.StartSession(token, v1::SESSION_MODE_CALIBRATE);
  auto stub = server.sessions();
  TestAgent agent(*stub, token, session.id());
  REQUIRE(agent.ready());
  for (std::uint64_t seq = 1; seq <= 300; ++seq)
    REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * seq)));
  REQUIRE(agent.WaitForAck(300, std::chrono::seconds(10)));
  // Every connection of the server at once: the writer's and the request paths'.
  auto db = Database::Open(server.db_path(), {});
  REQUIRE(db.ok());
  REQUIRE(Count(**db,
                "SELECT count(*) FROM (SELECT pg_terminate_backend(pid, 10000) FROM "
                "pg_stat_activity WHERE datname = current_database() "
                "AND pid <> pg_backend_pid()) AS killed") >= 2);
  for (std::uint64_t seq = 301; seq <= 600; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * seq)));
  }
  REQUIRE(agent.WaitForAck(600, std::chrono::seconds(20)));
  const v1::Session stored = server.GetSession(token, session.id());
  CHECK(stored.durable_sequence() == 600);
  CHECK(stored.frame_count() == 600);
  const auto sequences = server.StoredSequences(token, session.id());
  REQUIRE(sequences.size() == 600);
  for (std::size_t i = 0; i < sequences.size(); ++i) REQUIRE(sequences[i] == i + 1);
}

TEST_CASE("postgres: servers that start together on a new database migrate it once", "[postgres]") {
  TempDir dir;
  TestDatabase database(dir);
  constexpr int kServers = 4;
  std::vector<std::string> errors(kServers);
  std::vector<std::thread> starting;
  for (int i = 0; i < kServers; ++i) {
    starting.emplace_back([&, i] {
      server::Store::Options options;
      options.path = database.target();
      options.accounts.password_limits = server::PasswordLimits::Minimum();
      options.connections = 1;
      auto store = server::Store::Open(options);
      errors[static_cast<std::size_t>(i)] = store.status().message();
    });
  }
  for (auto& t : starting) t.join();
  for (const std::string& e : errors) CHECK(e == "");
  auto db = Open(database);
  CHECK(*storage::SchemaVersion(*db) ==
        static_cast<int>(storage::BuiltinMigrations(Engine::kPostgres).size()));
  CHECK(Count(*db, "SELECT count(*) FROM routines WHERE uploaded_by IS NULL") ==
        static_cast<std::int64_t>(BuiltinRoutineIds().size()));
}

}  // namespace
}  // namespace emotion::testing
