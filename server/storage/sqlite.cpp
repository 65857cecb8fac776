// The SQLite engine of storage::Database: one file, WAL, foreign keys, the version in
// PRAGMA user_version.
#include <sqlite3.h>

#include <algorithm>
#include <functional>
#include <map>
#include <string>

#include "server/storage/engines.h"

namespace emotion::storage {
namespace {

// Compiled statements kept for the next Prepare of the same SQL on the connection, as Chromium's
// //sql keeps them: compiling is most of what a short statement costs (docs/benchmarks.md,
// "Statements"). At most kMaxIdle, one per SQL text; finalized with the connection.
class StatementCache {
 public:
  static constexpr std::size_t kMaxIdle = 128;

  StatementCache() = default;
  StatementCache(const StatementCache&) = delete;
  StatementCache& operator=(const StatementCache&) = delete;
  ~StatementCache() { Clear(); }

  // The idle statement of `sql`, now the caller's; nullptr when there is none.
  sqlite3_stmt* Take(std::string_view sql) {
    if (!Cacheable(sql)) return nullptr;
    const auto found = idle_.find(sql);
    if (found == idle_.end()) return nullptr;
    sqlite3_stmt* stmt = found->second;
    idle_.erase(found);
    return stmt;
  }
  // A statement its caller is done with: reset and kept, or finalized when one of its SQL is
  // kept already (two were in use at once) or the cache is full.
  void Give(std::string sql, sqlite3_stmt* stmt) {
    sqlite3_reset(stmt);
    sqlite3_clear_bindings(stmt);
    if (!Cacheable(sql) || idle_.size() >= kMaxIdle ||
        !idle_.emplace(std::move(sql), stmt).second) {
      sqlite3_finalize(stmt);
    }
  }
  void Clear() {
    for (auto& [sql, stmt] : idle_) sqlite3_finalize(stmt);
    idle_.clear();
  }

 private:
  // Not a PRAGMA: some take effect when compiled, not when run.
  static bool Cacheable(std::string_view sql) { return sql.substr(0, 6) != "PRAGMA"; }
  std::map<std::string, sqlite3_stmt*, std::less<>> idle_;
};

class SqliteStatement final : public Statement::Impl {
 public:
  SqliteStatement(sqlite3* db, sqlite3_stmt* stmt, StatementCache& cache, std::string sql)
      : db_(db), stmt_(stmt), cache_(cache), sql_(std::move(sql)) {}
  ~SqliteStatement() override { cache_.Give(std::move(sql_), stmt_); }
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  void BindInt(int index, std::int64_t value) override {
    Note(sqlite3_bind_int64(stmt_, index, value));
  }
  void BindDouble(int index, double value) override {
    Note(sqlite3_bind_double(stmt_, index, value));
  }
  void BindText(int index, std::string_view text) override {
    Note(
        sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  void BindBlob(int index, std::string_view bytes) override {
    // A zero-length blob must still be a blob, not NULL: sqlite3_bind_blob64 with a null
    // pointer would bind NULL.
    static const char kEmpty = 0;
    Note(sqlite3_bind_blob64(stmt_, index, bytes.empty() ? &kEmpty : bytes.data(), bytes.size(),
                             SQLITE_TRANSIENT));
  }
  void BindNull(int index) override { Note(sqlite3_bind_null(stmt_, index)); }

  Result<bool> Step() override {
    if (bind_error_ != 0) {
      return Status::Io(std::string("bind failed: ") + sqlite3_errstr(bind_error_));
    }
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    if ((rc & 0xff) == SQLITE_CONSTRAINT) return Status::FailedPrecondition(sqlite3_errmsg(db_));
    return Status::Io(sqlite3_errmsg(db_));
  }
  void Reset() override {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    bind_error_ = 0;
  }

  std::int64_t ColumnInt(int column) const override { return sqlite3_column_int64(stmt_, column); }
  double ColumnDouble(int column) const override { return sqlite3_column_double(stmt_, column); }
  std::string ColumnText(int column) const override {
    const auto* p = sqlite3_column_text(stmt_, column);
    const int n = sqlite3_column_bytes(stmt_, column);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n)) : "";
  }
  std::string ColumnBlob(int column) const override {
    const void* p = sqlite3_column_blob(stmt_, column);
    const int n = sqlite3_column_bytes(stmt_, column);
    return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : "";
  }
  bool ColumnIsNull(int column) const override {
    return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
  }

 private:
  void Note(int rc) {
    if (rc != SQLITE_OK && bind_error_ == 0) bind_error_ = rc;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  StatementCache& cache_;
  std::string sql_;
  int bind_error_ = 0;
};

class SqliteDatabase final : public Database {
 public:
  SqliteDatabase(sqlite3* db, std::string path) : Database(std::move(path)), db_(db) {}
  ~SqliteDatabase() override {
    cache_.Clear();
    sqlite3_close_v2(db_);
  }

  Engine engine() const override { return Engine::kSqlite; }

  Status Execute(std::string_view sql) override {
    char* message = nullptr;
    const std::string text(sql);
    if (sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      std::string m = message ? message : sqlite3_errmsg(db_);
      sqlite3_free(message);
      return Status::Io(m);
    }
    return Status::Ok();
  }

  Result<Statement> Prepare(std::string_view sql) override {
    if (sqlite3_stmt* kept = cache_.Take(sql)) {
      return Statement(std::make_unique<SqliteStatement>(db_, kept, cache_, std::string(sql)));
    }
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr) !=
        SQLITE_OK) {
      return Status::Io("cannot prepare '" + std::string(sql.substr(0, 60)) +
                        "': " + sqlite3_errmsg(db_));
    }
    return Statement(std::make_unique<SqliteStatement>(db_, stmt, cache_, std::string(sql)));
  }

  bool InTransaction() const override { return sqlite3_get_autocommit(db_) == 0; }
  // The file's lock is waited for as long as the busy timeout says; rows are not locked.
  Status SetLockWait(std::chrono::milliseconds) override { return Status::Ok(); }

  Result<int> SchemaVersion() override {
    auto stmt = Prepare("PRAGMA user_version");
    if (!stmt.ok()) return stmt.status();
    auto step = stmt->Step();
    if (!step.ok()) return step.status();
    return static_cast<int>(stmt->ColumnInt(0));
  }
  Status SetSchemaVersion(int version) override {
    // PRAGMA takes no bound parameters; the number is ours, not input.
    return Execute("PRAGMA user_version = " + std::to_string(version));
  }
  Status LockSchema() override { return Status::Ok(); }  // BEGIN IMMEDIATE holds the write lock
  void UnlockSchema() override {}

  // Applies the connection's settings.
  Status Configure(const Options& options) {
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, options.busy_timeout_ms);
    if (Status s = Execute("PRAGMA journal_mode=WAL"); !s.ok()) return s;
    if (Status s = Execute(options.synchronous_full ? "PRAGMA synchronous=FULL"
                                                    : "PRAGMA synchronous=NORMAL");
        !s.ok()) {
      return s;
    }
    if (Status s = Execute("PRAGMA foreign_keys=ON"); !s.ok()) return s;
    if (options.max_bytes > 0) {
      auto size = Prepare("PRAGMA page_size");
      if (!size.ok()) return size.status();
      auto row = size->Step();
      if (!row.ok() || *row != Statement::StepResult::kRow) return Status::Io("no page size");
      const std::int64_t pages = std::max<std::int64_t>(
          1, options.max_bytes / std::max<std::int64_t>(1, size->ColumnInt(0)));
      if (Status s = Execute("PRAGMA max_page_count=" + std::to_string(pages)); !s.ok()) {
        return s;
      }
    }
    return Status::Ok();
  }

 private:
  Status BeginWrite() override { return Execute("BEGIN IMMEDIATE"); }
  Status CommitWrite() override { return Execute("COMMIT"); }
  Status RollbackWrite() override { return Execute("ROLLBACK"); }
  sqlite3* db_;
  StatementCache cache_;
};

}  // namespace

Result<std::unique_ptr<Database>> OpenSqlite(const std::string& path,
                                             const Database::Options& options) {
  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &raw,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close(raw);
    return Status::Io("cannot open database " + path + ": " + message);
  }
  auto db = std::make_unique<SqliteDatabase>(raw, path);
  if (Status s = db->Configure(options); !s.ok()) return s.WithContext(path);
  return std::unique_ptr<Database>(std::move(db));
}

}  // namespace emotion::storage
