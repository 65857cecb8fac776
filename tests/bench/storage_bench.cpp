// SQLite statements: a store's query through storage::Database, whose statements are kept
// compiled between uses (server/storage/sqlite.cpp), against compiling it for every use, as each
// Prepare did before (docs/benchmarks.md, "Statements"). Both look one account up by name in a
// file of 1000 accounts and one INSERT a token row, as a log-in does.
#include <benchmark/benchmark.h>
#include <sqlite3.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "server/storage/database.h"

namespace {

using emotion::storage::Database;

constexpr const char* kLookup = "SELECT id, role, password_hash FROM accounts WHERE name = ?1";

std::string MadeFile() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() /
                           ("emotion-storage-bench-" + std::to_string(::getpid()) + ".db"))
                              .string();
    std::filesystem::remove(p);
    auto db = Database::Open(p, {});
    if (!db.ok()) std::abort();
    (void)(*db)->Execute(
        "CREATE TABLE accounts (id INTEGER PRIMARY KEY, name TEXT UNIQUE NOT NULL, role INTEGER, "
        "password_hash TEXT)");
    (void)(*db)->Execute("BEGIN");
    for (int i = 0; i < 1000; ++i) {
      auto insert =
          (*db)->Prepare("INSERT INTO accounts (name, role, password_hash) VALUES (?1, 1, 'x')");
      insert->Bind(1, std::string_view("player-" + std::to_string(i)));
      (void)insert->Run();
    }
    (void)(*db)->Execute("COMMIT");
    std::atexit([] { std::filesystem::remove(path); });
    return p;
  }();
  return path;
}

void BM_LookupKeptCompiled(benchmark::State& state) {
  auto db = Database::Open(MadeFile(), {});
  if (!db.ok()) return state.SkipWithError(db.status().message().c_str());
  int i = 0;
  for (auto _ : state) {
    auto st = (*db)->Prepare(kLookup);
    st->Bind(1, std::string_view("player-" + std::to_string(i++ % 1000)));
    auto row = st->Step();
    benchmark::DoNotOptimize(st->ColumnInt(0));
    if (!row.ok() || *row != emotion::storage::Statement::StepResult::kRow)
      return state.SkipWithError("no row");
  }
}
BENCHMARK(BM_LookupKeptCompiled);

void BM_LookupCompiledEachTime(benchmark::State& state) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(MadeFile().c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    return state.SkipWithError("cannot open");
  }
  int i = 0;
  for (auto _ : state) {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, kLookup, -1, &st, nullptr);
    const std::string name = "player-" + std::to_string(i++ % 1000);
    sqlite3_bind_text64(st, 1, name.data(), name.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
    if (sqlite3_step(st) != SQLITE_ROW) state.SkipWithError("no row");
    benchmark::DoNotOptimize(sqlite3_column_int64(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
}
BENCHMARK(BM_LookupCompiledEachTime);

}  // namespace

BENCHMARK_MAIN();
