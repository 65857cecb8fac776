#include "server/storage/database.h"

#include <libpq-fe.h>

#include <cstdio>

#include "ops/log.h"
#include "server/storage/engines.h"

namespace emotion::storage {

Engine EngineOf(std::string_view target) {
  if (target.starts_with("postgresql://") || target.starts_with("postgres://")) {
    return Engine::kPostgres;
  }
  // libpq's key=value form: something libpq reads, with known keywords (so a file named
  // "backup=2024.db" stays a file).
  if (target.find('=') == std::string_view::npos) return Engine::kSqlite;
  return PgConninfo(target).ok() ? Engine::kPostgres : Engine::kSqlite;
}

std::string Redacted(std::string_view target) {
  if (EngineOf(target) != Engine::kPostgres) return std::string(target);
  // A string that libpq cannot read is not shown at all, as its error would quote it.
  const PgConninfo parsed(target);
  return parsed.ok() ? parsed.Shown() : "(a PostgreSQL connection string that does not parse)";
}

PgConninfo::PgConninfo(std::string_view text) {
  char* error = nullptr;
  options_ = PQconninfoParse(std::string(text).c_str(), &error);
  PQfreemem(error);
}

std::string PgConninfo::Shown() const {
  std::string user, host, port, dbname;
  for (const PQconninfoOption* o = options_; o != nullptr && o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    const std::string_view key(o->keyword);
    if (key == "user") user = o->val;
    if (key == "host" || (key == "hostaddr" && host.empty())) host = o->val;
    if (key == "port") port = o->val;
    if (key == "dbname") dbname = o->val;
  }
  return "postgresql://" + (user.empty() ? "" : user + "@") + host +
         (port.empty() ? "" : ":" + port) + "/" + dbname;
}

std::vector<std::string> PgConninfo::Secrets() const {
  std::vector<std::string> secrets;
  for (const PQconninfoOption* o = options_; o != nullptr && o->keyword != nullptr; ++o) {
    const std::string_view key(o->keyword);
    if ((key == "password" || key == "sslpassword") && o->val != nullptr && *o->val != '\0') {
      secrets.emplace_back(o->val);
    }
  }
  return secrets;
}

Result<std::unique_ptr<Database>> Database::Open(const std::string& target,
                                                 const Options& options) {
  if (EngineOf(target) == Engine::kPostgres) return OpenPostgres(target, options);
  return OpenSqlite(target, options);
}

Database::~Database() = default;

Result<Statement::StepResult> Statement::Step() {
  auto row = impl_->Step();
  if (!row.ok()) return row.status();
  return *row ? StepResult::kRow : StepResult::kDone;
}

Status Statement::Run() {
  auto r = Step();
  if (!r.ok()) return r.status();
  if (*r == StepResult::kRow) return Status::Io("statement returned a row where none was expected");
  return Status::Ok();
}

Result<std::unique_ptr<Transaction>> Transaction::Begin(Database& db) {
  if (db.InTransaction()) {
    // Left open by a rollback that failed: nothing in it was committed, and nothing may be.
    if (Status s = db.RollbackWrite(); !s.ok()) {
      return s.WithContext(
          "begin transaction: an earlier transaction is still open and cannot be rolled back");
    }
  }
  if (Status s = db.BeginWrite(); !s.ok()) return s.WithContext("begin transaction");
  return std::unique_ptr<Transaction>(new Transaction(db));
}

Transaction::~Transaction() {
  // After a full disk, an I/O error or a lost connection the engine may have rolled back itself.
  if (!open_ || !db_.InTransaction()) return;
  if (Status s = db_.RollbackWrite(); !s.ok()) {
    // The disk or the connection is failing. Nothing of the transaction is committed; the next
    // Begin tries again.
    ops::Log(ops::Severity::kError, "rollback_failed", "rollback failed: " + s.message(),
             {{"database", Redacted(db_.path())}});
  }
}

Status Transaction::Commit() {
  if (!open_) return Status::FailedPrecondition("transaction already finished");
  Status s = db_.CommitWrite();
  if (s.ok()) open_ = false;
  return s.WithContext("commit");
}

}  // namespace emotion::storage
