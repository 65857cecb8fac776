// A thin, safe layer over SQLite: a Database that owns one connection, a Statement with typed
// binds, and a Transaction that rolls back unless committed. Errors are values (emotion::Status).
// None of these types is thread-safe: one thread uses a Database and its statements at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "emotion/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace emotion::storage {

class Statement;

class Database {
 public:
  struct Options {
    int busy_timeout_ms = 5000;
    // FULL keeps every commit across a power cut too, at the price of an fsync per commit; NORMAL
    // only across a crash of the process (kill -9) in WAL mode (docs/server.md, durability).
    bool synchronous_full = true;
    // The most the file may grow to, in bytes (PRAGMA max_page_count); writes beyond fail with
    // SQLITE_FULL as on a full disk. 0: no limit but the disk's.
    std::int64_t max_bytes = 0;
  };

  // Opens (creating if needed) the database file and sets WAL, foreign keys and the busy timeout.
  // Fails with kIo and SQLite's message.
  static Result<std::unique_ptr<Database>> Open(const std::string& path, const Options& options);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs SQL text with no parameters and no results (may hold several statements).
  Status Execute(std::string_view sql);
  // Compiles one statement. The statement must not outlive the database.
  Result<Statement> Prepare(std::string_view sql);

  std::int64_t LastInsertRowId() const;
  int Changes() const;
  // A transaction is open on the connection (one that could not be rolled back, or one SQLite
  // has not ended after an error).
  bool InTransaction() const;
  const std::string& path() const { return path_; }

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  Status Error(std::string_view what) const;
  sqlite3* db_;
  std::string path_;
};

// One compiled statement. Bind parameters by 1-based index, Step(), read columns by 0-based index.
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  ~Statement();

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view text);  // TEXT
  Statement& BindBlob(int index, std::string_view bytes);  // BLOB
  Statement& BindNull(int index);
  // Invite mistakes: a bool or a char pointer would convert silently to an integer or text of an
  // unclear lifetime; say what you mean with an explicit std::int64_t or std::string_view.
  Statement& Bind(int index, bool value) = delete;
  Statement& Bind(int index, const char* text) = delete;
  Statement& Bind(int index, int value) { return Bind(index, static_cast<std::int64_t>(value)); }

  // Result of Step(): a row is ready to read, or the statement is done.
  enum class StepResult { kRow, kDone };
  // Runs or advances the statement. The first bind error, if any, is reported here.
  Result<StepResult> Step();
  // Step() expecting no rows (an INSERT, UPDATE, DELETE).
  Status Run();
  // Rewinds the statement and clears bindings for another use.
  void Reset();

  std::int64_t ColumnInt(int column) const;
  double ColumnDouble(int column) const;
  std::string ColumnText(int column) const;
  std::string ColumnBlob(int column) const;
  bool ColumnIsNull(int column) const;

 private:
  friend class Database;
  Statement(sqlite3* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  void NoteBind(int rc);
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  int bind_error_ = 0;
};

// BEGIN IMMEDIATE on construction (so a writer never fails to upgrade a read lock later);
// Commit() makes it permanent; the destructor rolls back a transaction that was not committed.
// Storage errors stay errors: after SQLITE_FULL or an I/O error SQLite may have rolled the
// transaction back itself, and a rollback that fails (the disk gone) is logged and left for the
// next Begin, which rolls back what is still open before it starts; the process never aborts.
class Transaction {
 public:
  static Result<std::unique_ptr<Transaction>> Begin(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  Status Commit();

 private:
  explicit Transaction(Database& db) : db_(db) {}
  Database& db_;
  bool open_ = true;
};

}  // namespace emotion::storage
