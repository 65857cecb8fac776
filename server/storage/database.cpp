#include "storage/database.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstdio>

namespace emotion::storage {

Result<std::unique_ptr<Database>> Database::Open(const std::string& path, const Options& options) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                                 nullptr);
  if (rc != SQLITE_OK) {
    std::string message = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close(raw);
    return Status::Io("cannot open database " + path + ": " + message);
  }
  std::unique_ptr<Database> db(new Database(raw, path));
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, options.busy_timeout_ms);
  if (Status s = db->Execute("PRAGMA journal_mode=WAL"); !s.ok()) return s.WithContext(path);
  if (Status s = db->Execute(options.synchronous_full ? "PRAGMA synchronous=FULL"
                                                      : "PRAGMA synchronous=NORMAL");
      !s.ok()) {
    return s.WithContext(path);
  }
  if (Status s = db->Execute("PRAGMA foreign_keys=ON"); !s.ok()) return s.WithContext(path);
  if (options.max_bytes > 0) {
    auto size = db->Prepare("PRAGMA page_size");
    if (!size.ok()) return size.status().WithContext(path);
    auto row = size->Step();
    if (!row.ok() || *row != Statement::StepResult::kRow) return Status::Io(path + ": no page size");
    const std::int64_t pages = std::max<std::int64_t>(1, options.max_bytes / std::max<std::int64_t>(1, size->ColumnInt(0)));
    if (Status s = db->Execute("PRAGMA max_page_count=" + std::to_string(pages)); !s.ok()) {
      return s.WithContext(path);
    }
  }
  return db;
}

Database::~Database() { sqlite3_close_v2(db_); }

Status Database::Error(std::string_view what) const {
  return Status::Io(std::string(what) + ": " + sqlite3_errmsg(db_));
}

Status Database::Execute(std::string_view sql) {
  char* message = nullptr;
  const std::string text(sql);
  if (sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    std::string m = message ? message : sqlite3_errmsg(db_);
    sqlite3_free(message);
    return Status::Io(m);
  }
  return Status::Ok();
}

Result<Statement> Database::Prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr) !=
      SQLITE_OK) {
    return Error("cannot prepare '" + std::string(sql.substr(0, 60)) + "'");
  }
  return Statement(db_, stmt);
}

std::int64_t Database::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }
bool Database::InTransaction() const { return sqlite3_get_autocommit(db_) == 0; }
int Database::Changes() const { return sqlite3_changes(db_); }

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), bind_error_(other.bind_error_) {
  other.stmt_ = nullptr;
}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    sqlite3_finalize(stmt_);
    db_ = other.db_;
    stmt_ = other.stmt_;
    bind_error_ = other.bind_error_;
    other.stmt_ = nullptr;
  }
  return *this;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

void Statement::NoteBind(int rc) {
  if (rc != SQLITE_OK && bind_error_ == 0) bind_error_ = rc;
}

Statement& Statement::Bind(int index, std::int64_t value) {
  NoteBind(sqlite3_bind_int64(stmt_, index, value));
  return *this;
}

Statement& Statement::Bind(int index, double value) {
  NoteBind(sqlite3_bind_double(stmt_, index, value));
  return *this;
}

Statement& Statement::Bind(int index, std::string_view text) {
  NoteBind(sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT,
                               SQLITE_UTF8));
  return *this;
}

Statement& Statement::BindBlob(int index, std::string_view bytes) {
  // A zero-length blob must still be a blob, not NULL: sqlite3_bind_blob64 with a null pointer
  // would bind NULL.
  static const char kEmpty = 0;
  NoteBind(sqlite3_bind_blob64(stmt_, index, bytes.empty() ? &kEmpty : bytes.data(), bytes.size(),
                               SQLITE_TRANSIENT));
  return *this;
}

Statement& Statement::BindNull(int index) {
  NoteBind(sqlite3_bind_null(stmt_, index));
  return *this;
}

Result<Statement::StepResult> Statement::Step() {
  if (bind_error_ != 0) {
    return Status::Io(std::string("bind failed: ") + sqlite3_errstr(bind_error_));
  }
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return StepResult::kRow;
  if (rc == SQLITE_DONE) return StepResult::kDone;
  return Status::Io(sqlite3_errmsg(db_));
}

Status Statement::Run() {
  auto r = Step();
  if (!r.ok()) return r.status();
  if (*r == StepResult::kRow) return Status::Io("statement returned a row where none was expected");
  return Status::Ok();
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_error_ = 0;
}

std::int64_t Statement::ColumnInt(int column) const { return sqlite3_column_int64(stmt_, column); }
double Statement::ColumnDouble(int column) const { return sqlite3_column_double(stmt_, column); }
bool Statement::ColumnIsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

std::string Statement::ColumnText(int column) const {
  const auto* p = sqlite3_column_text(stmt_, column);
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n)) : "";
}

std::string Statement::ColumnBlob(int column) const {
  const void* p = sqlite3_column_blob(stmt_, column);
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : "";
}

Result<std::unique_ptr<Transaction>> Transaction::Begin(Database& db) {
  if (db.InTransaction()) {
    // Left open by a rollback that failed: nothing in it was committed, and nothing may be.
    if (Status s = db.Execute("ROLLBACK"); !s.ok()) {
      return s.WithContext("begin transaction: an earlier transaction is still open and cannot be rolled back");
    }
  }
  if (Status s = db.Execute("BEGIN IMMEDIATE"); !s.ok()) return s.WithContext("begin transaction");
  return std::unique_ptr<Transaction>(new Transaction(db));
}

Transaction::~Transaction() {
  // After SQLITE_FULL, an I/O error or a lost lock SQLite may have rolled back on its own.
  if (!open_ || !db_.InTransaction()) return;
  if (Status s = db_.Execute("ROLLBACK"); !s.ok()) {
    // The disk is failing. Nothing of the transaction is committed; the next Begin tries again.
    std::fprintf(stderr, "emotion-server: %s: rollback failed: %s\n", db_.path().c_str(),
                 s.message().c_str());
  }
}

Status Transaction::Commit() {
  if (!open_) return Status::FailedPrecondition("transaction already finished");
  Status s = db_.Execute("COMMIT");
  if (s.ok()) open_ = false;
  return s.WithContext("commit");
}

}  // namespace emotion::storage
