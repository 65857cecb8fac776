// A thin, safe layer over the two database engines the server runs on: SQLite (a file, the
// embedded default) and PostgreSQL (libpq, for several replicas; docs/storage.md). A Database owns
// one connection, a Statement has typed binds, and a Transaction rolls back unless committed.
// Errors are values (emotion::Status). None of these types is thread-safe: one thread uses a
// Database and its statements at a time (storage::Pool hands connections out).
//
// SQL is written once for both engines: parameters as ?1, ?2, ... (turned into $1, $2, ... for
// PostgreSQL), COALESCE, ON CONFLICT, RETURNING, and the types both know. What differs (the
// schema, the version record, locks, how a transaction begins) sits behind this interface.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "emotion/status.h"

namespace emotion::storage {

class Statement;

enum class Engine { kSqlite, kPostgres };

// A --db value names PostgreSQL when it is a postgresql:// or postgres:// URL or a libpq
// key=value string that libpq reads ("host=... dbname=..."); anything else is an SQLite file.
Engine EngineOf(std::string_view target);
// The target as it may be shown in logs and messages: a PostgreSQL password left out.
std::string Redacted(std::string_view target);

class Database {
 public:
  struct Options {
    // SQLite: how long a writer waits for another connection's lock. PostgreSQL: how long to
    // wait for a connection (connect_timeout, whole seconds, at least 1).
    int busy_timeout_ms = 5000;
    // SQLite: FULL keeps every commit across a power cut too, at the price of an fsync per
    // commit; NORMAL only across a crash of the process (kill -9) in WAL mode (docs/server.md,
    // durability). PostgreSQL commits are as durable as the server is set up to make them.
    bool synchronous_full = true;
    // SQLite: the most the file may grow to, in bytes (PRAGMA max_page_count); writes beyond
    // fail as on a full disk. 0: no limit but the disk's. PostgreSQL: not used.
    std::int64_t max_bytes = 0;
  };

  // Opens the SQLite file (creating it if needed; WAL, foreign keys, the busy timeout) or
  // connects to PostgreSQL. Fails with kIo and the engine's message.
  static Result<std::unique_ptr<Database>> Open(const std::string& target, const Options& options);
  virtual ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  virtual Engine engine() const = 0;
  // Runs SQL text with no parameters and no results (may hold several statements).
  virtual Status Execute(std::string_view sql) = 0;
  // Compiles one statement. The statement must not outlive the database.
  virtual Result<Statement> Prepare(std::string_view sql) = 0;
  // A transaction is open on the connection (one that could not be rolled back, one the engine
  // has not ended after an error, or one in progress).
  virtual bool InTransaction() const = 0;
  // Inside a transaction, until it ends: a statement that would wait longer than `wait` for a
  // row another transaction locks fails with ErrorCode::kBusy instead (PostgreSQL: SET LOCAL
  // lock_timeout). SQLite locks the whole file, and its busy timeout bounds that wait already.
  virtual Status SetLockWait(std::chrono::milliseconds wait) = 0;
  // The file, or the PostgreSQL database without its password: for messages.
  const std::string& path() const { return path_; }

  // The schema version of the database (0 for a new one), and setting it inside a migration's
  // transaction (storage/migrations.h).
  virtual Result<int> SchemaVersion() = 0;
  virtual Status SetSchemaVersion(int version) = 0;
  // Outside a transaction: waits until no other connection migrates the schema, and keeps
  // others waiting until UnlockSchema (PostgreSQL: a session advisory lock, taken before the
  // migration's transaction begins so that the transaction sees what the one before committed;
  // SQLite: nothing, the write lock of BEGIN IMMEDIATE does it).
  virtual Status LockSchema() = 0;
  virtual void UnlockSchema() = 0;

 protected:
  explicit Database(std::string path) : path_(std::move(path)) {}

 private:
  friend class Transaction;
  // Begins a transaction that will write (SQLite: BEGIN IMMEDIATE, so it never fails to upgrade
  // a read lock later).
  virtual Status BeginWrite() = 0;
  // Commits; an error if the engine rolled the transaction back instead, or if it cannot tell.
  virtual Status CommitWrite() = 0;
  // Rolls back what is open (a transaction whose connection went is gone already).
  virtual Status RollbackWrite() = 0;
  std::string path_;
};

// One compiled statement. Bind parameters by 1-based index, Step(), read columns by 0-based index.
// A statement that breaks a constraint (a unique key, a check, a foreign key) fails with
// kFailedPrecondition on both engines; other failures are kIo.
class Statement {
 public:
  // What an engine implements (storage/sqlite.cpp, storage/postgres.cpp).
  class Impl {
   public:
    virtual ~Impl() = default;
    virtual void BindInt(int index, std::int64_t value) = 0;
    virtual void BindDouble(int index, double value) = 0;
    virtual void BindText(int index, std::string_view text) = 0;
    virtual void BindBlob(int index, std::string_view bytes) = 0;
    virtual void BindNull(int index) = 0;
    virtual Result<bool> Step() = 0;  // true: a row is ready
    virtual void Reset() = 0;
    virtual std::int64_t ColumnInt(int column) const = 0;
    virtual double ColumnDouble(int column) const = 0;
    virtual std::string ColumnText(int column) const = 0;
    virtual std::string ColumnBlob(int column) const = 0;
    virtual bool ColumnIsNull(int column) const = 0;
  };

  explicit Statement(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
  Statement(Statement&&) noexcept = default;
  Statement& operator=(Statement&&) noexcept = default;
  ~Statement() = default;

  Statement& Bind(int index, std::int64_t value) {
    impl_->BindInt(index, value);
    return *this;
  }
  Statement& Bind(int index, double value) {
    impl_->BindDouble(index, value);
    return *this;
  }
  Statement& Bind(int index, std::string_view text) {  // TEXT
    impl_->BindText(index, text);
    return *this;
  }
  Statement& BindBlob(int index, std::string_view bytes) {  // BLOB (BYTEA)
    impl_->BindBlob(index, bytes);
    return *this;
  }
  Statement& BindNull(int index) {
    impl_->BindNull(index);
    return *this;
  }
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
  void Reset() { impl_->Reset(); }

  std::int64_t ColumnInt(int column) const { return impl_->ColumnInt(column); }
  double ColumnDouble(int column) const { return impl_->ColumnDouble(column); }
  std::string ColumnText(int column) const { return impl_->ColumnText(column); }
  std::string ColumnBlob(int column) const { return impl_->ColumnBlob(column); }
  bool ColumnIsNull(int column) const { return impl_->ColumnIsNull(column); }

 private:
  std::unique_ptr<Impl> impl_;
};

// Begins a writing transaction on construction; Commit() makes it permanent; the destructor rolls
// back a transaction that was not committed. Storage errors stay errors: after a full disk, an
// I/O error or a lost connection the engine may have rolled the transaction back itself, and a
// rollback that fails is logged and left for the next Begin, which rolls back what is still open
// before it starts; the process never aborts.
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
