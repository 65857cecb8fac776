// The PostgreSQL engine of storage::Database, over libpq: statements prepared once per connection
// (named by their text), parameters as text (bytea as binary), results as text. A connection that
// breaks is reset on its next use and its statements prepared again; what was in flight fails.
#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <unordered_map>
#include <vector>

#include "server/storage/engines.h"

namespace emotion::storage {
namespace {

// SQL written with ?1, ?2, ... (database.h) becomes $1, $2, ...; quoted text is left alone.
// Returns the highest parameter number, or -1 for a bare '?'.
int TranslateParameters(std::string_view sql, std::string* out) {
  out->clear();
  out->reserve(sql.size());
  int highest = 0;
  char quote = 0;
  for (std::size_t i = 0; i < sql.size(); ++i) {
    const char c = sql[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
      out->push_back(c);
      continue;
    }
    if (c == '\'' || c == '"') {
      quote = c;
      out->push_back(c);
      continue;
    }
    if (c != '?') {
      out->push_back(c);
      continue;
    }
    std::size_t j = i + 1;
    int n = 0;
    while (j < sql.size() && sql[j] >= '0' && sql[j] <= '9' && n < 100000) {
      n = n * 10 + (sql[j] - '0');
      ++j;
    }
    if (j == i + 1) return -1;
    highest = std::max(highest, n);
    out->push_back('$');
    out->append(sql.substr(i + 1, j - i - 1));
    i = j - 1;
  }
  return highest;
}

std::string Trimmed(const char* message) {
  std::string m = message ? message : "";
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  if (m.starts_with("ERROR:  ")) m.erase(0, 8);
  return m.empty() ? "unknown PostgreSQL error" : m;
}

// A failed result as a status: a broken constraint (SQLSTATE class 23) is kFailedPrecondition;
// a lock not had within lock_timeout (55P03) or a deadlock (40P01) is kBusy.
Status ResultError(const PGresult* r) {
  std::string message = Trimmed(PQresultErrorMessage(r));
  const char* state = PQresultErrorField(r, PG_DIAG_SQLSTATE);
  if (state != nullptr && state[0] == '2' && state[1] == '3') {
    return Status::FailedPrecondition(std::move(message));
  }
  if (state != nullptr &&
      (std::string_view(state) == "55P03" || std::string_view(state) == "40P01")) {
    return Status::Busy(std::move(message));
  }
  return Status::Io(std::move(message));
}

class PostgresDatabase;

class PostgresStatement final : public Statement::Impl {
 public:
  PostgresStatement(PostgresDatabase& db, std::string sql, int parameters)
      : db_(db),
        sql_(std::move(sql)),
        values_(static_cast<std::size_t>(parameters)),
        bound_(static_cast<std::size_t>(parameters), 0),
        formats_(static_cast<std::size_t>(parameters), 0) {}
  ~PostgresStatement() override { PQclear(result_); }
  PostgresStatement(const PostgresStatement&) = delete;
  PostgresStatement& operator=(const PostgresStatement&) = delete;

  void BindInt(int index, std::int64_t value) override {
    char buffer[24];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);
    Set(index, std::string(buffer, r.ptr), 0);
  }
  void BindDouble(int index, double value) override {
    char buffer[32];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);  // shortest exact
    Set(index, std::string(buffer, r.ptr), 0);
  }
  void BindText(int index, std::string_view text) override {
    // Text parameters travel as C strings, and PostgreSQL text holds no NUL.
    if (text.find('\0') != std::string_view::npos) {
      Note("parameter " + std::to_string(index) + " is text with a NUL byte");
      return;
    }
    Set(index, std::string(text), 0);
  }
  void BindBlob(int index, std::string_view bytes) override { Set(index, std::string(bytes), 1); }
  void BindNull(int index) override {
    if (!InRange(index)) return;
    bound_[static_cast<std::size_t>(index - 1)] = 0;
  }

  Result<bool> Step() override;
  void Reset() override {
    PQclear(result_);
    result_ = nullptr;
    row_ = 0;
    rows_ = 0;
    std::fill(bound_.begin(), bound_.end(), 0);
    error_.clear();
  }

  std::int64_t ColumnInt(int column) const override {
    const char* v = Value(column);
    std::int64_t out = 0;
    if (v != nullptr) {
      const std::string_view text(v);
      // sum() of a BIGINT column is NUMERIC: its text may end in a fraction (".0").
      std::from_chars(text.data(), text.data() + text.size(), out);
    }
    return out;
  }
  double ColumnDouble(int column) const override {
    const char* v = Value(column);
    return v ? std::strtod(v, nullptr) : 0.0;
  }
  std::string ColumnText(int column) const override {
    const char* v = Value(column);
    return v ? std::string(v, static_cast<std::size_t>(PQgetlength(result_, row_, column))) : "";
  }
  std::string ColumnBlob(int column) const override {
    // bytea as text (the connection asks for the hex form, bytea_output). A value libpq cannot
    // decode comes back empty, and the chunk codec's checks then refuse it.
    const char* v = Value(column);
    if (v == nullptr) return "";
    std::size_t n = 0;
    unsigned char* bytes = PQunescapeBytea(reinterpret_cast<const unsigned char*>(v), &n);
    if (bytes == nullptr) return "";
    std::string out(reinterpret_cast<const char*>(bytes), n);
    PQfreemem(bytes);
    return out;
  }
  bool ColumnIsNull(int column) const override { return Value(column) == nullptr; }

 private:
  bool InRange(int index) {
    if (index >= 1 && static_cast<std::size_t>(index) <= values_.size()) return true;
    Note("parameter " + std::to_string(index) + " is not in the statement");
    return false;
  }
  void Set(int index, std::string value, int format) {
    if (!InRange(index)) return;
    const auto i = static_cast<std::size_t>(index - 1);
    values_[i] = std::move(value);
    bound_[i] = 1;
    formats_[i] = format;
  }
  void Note(std::string error) {
    if (error_.empty()) error_ = std::move(error);
  }
  const char* Value(int column) const {
    if (result_ == nullptr || row_ >= rows_ || column >= PQnfields(result_) ||
        PQgetisnull(result_, row_, column) != 0) {
      return nullptr;
    }
    return PQgetvalue(result_, row_, column);
  }

  PostgresDatabase& db_;
  std::string name_;  // of its prepared twin on the connection (Ready)
  std::string sql_;   // translated, to prepare again after a reconnect
  std::uint64_t prepared_generation_ = 0;
  std::vector<std::string> values_;
  std::vector<char> bound_;
  std::vector<int> formats_;
  std::string error_;
  PGresult* result_ = nullptr;
  int row_ = 0;
  int rows_ = 0;
  friend class PostgresDatabase;
};

class PostgresDatabase final : public Database {
 public:
  PostgresDatabase(PGconn* conn, std::string path) : Database(std::move(path)), conn_(conn) {}
  ~PostgresDatabase() override { PQfinish(conn_); }

  Engine engine() const override { return Engine::kPostgres; }

  Status Execute(std::string_view sql) override {
    if (Status s = Connected(); !s.ok()) return s;
    PGresult* r = PQexec(conn_, std::string(sql).c_str());
    const ExecStatusType status = PQresultStatus(r);
    Status out =
        status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK ? Status::Ok() : ResultError(r);
    PQclear(r);
    if (!out.ok()) AfterFailure();
    return out;
  }

  Result<Statement> Prepare(std::string_view sql) override {
    std::string translated;
    const int parameters = TranslateParameters(sql, &translated);
    if (parameters < 0) {
      return Status::Io("cannot prepare '" + std::string(sql.substr(0, 60)) +
                        "': parameters must be numbered (?1, ?2, ...)");
    }
    auto impl = std::make_unique<PostgresStatement>(*this, std::move(translated), parameters);
    if (Status s = Ready(*impl); !s.ok()) return s;
    return Statement(std::move(impl));
  }

  bool InTransaction() const override {
    const PGTransactionStatusType t = PQtransactionStatus(conn_);
    return in_transaction_ || t == PQTRANS_INTRANS || t == PQTRANS_INERROR || t == PQTRANS_ACTIVE;
  }

  Status SetLockWait(std::chrono::milliseconds wait) override {
    if (!InTransaction())
      return Status::FailedPrecondition("a lock wait is set inside a transaction");
    return Execute("SET LOCAL lock_timeout = '" +
                   std::to_string(std::max<std::int64_t>(1, wait.count())) + "ms'");
  }

  Result<int> SchemaVersion() override {
    auto exists = Prepare("SELECT to_regclass('schema_version') IS NOT NULL");
    if (!exists.ok()) return exists.status();
    auto row = exists->Step();
    if (!row.ok()) return row.status();
    if (exists->ColumnText(0) != "t") return 0;
    auto version = Prepare("SELECT COALESCE(max(version), 0) FROM schema_version");
    if (!version.ok()) return version.status();
    row = version->Step();
    if (!row.ok()) return row.status();
    return static_cast<int>(version->ColumnInt(0));
  }
  Status SetSchemaVersion(int version) override {
    if (Status s = Execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
        !s.ok()) {
      return s;
    }
    if (Status s = Execute("DELETE FROM schema_version"); !s.ok()) return s;
    auto insert = Prepare("INSERT INTO schema_version (version) VALUES (?1)");
    if (!insert.ok()) return insert.status();
    insert->Bind(1, version);
    return insert->Run();
  }
  // Servers that start together migrate one after another; the others then find the work done.
  // A session lock, taken before the migration's transaction: a transaction that began before
  // the lock was granted might not see the tables the one before it made (its catalog cache
  // is not refreshed by an advisory lock).
  Status LockSchema() override { return Execute("SELECT pg_advisory_lock(4539743165)"); }
  void UnlockSchema() override { (void)Execute("SELECT pg_advisory_unlock(4539743165)"); }

  // The statement's server-side twin exists on this connection (again, after a reset).
  Status Ready(PostgresStatement& st) {
    if (Status s = Connected(); !s.ok()) return s;
    if (st.prepared_generation_ == generation_ && !st.name_.empty()) return Status::Ok();
    auto found = prepared_.find(st.sql_);
    if (found == prepared_.end()) {
      const std::string name = "s" + std::to_string(prepared_.size() + 1);
      PGresult* r = PQprepare(conn_, name.c_str(), st.sql_.c_str(), 0, nullptr);
      const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
      const std::string error = ok ? "" : Trimmed(PQresultErrorMessage(r));
      PQclear(r);
      if (!ok) return Status::Io("cannot prepare '" + st.sql_.substr(0, 60) + "': " + error);
      found = prepared_.emplace(st.sql_, name).first;
    }
    st.name_ = found->second;
    st.prepared_generation_ = generation_;
    return Status::Ok();
  }

  PGconn* conn() { return conn_; }

  // A connection that broke (the database restarted, an administrator ended it, the network
  // went) is opened again before its next statement. Only between transactions, and only before
  // a statement is sent: a statement that was under way when the connection went fails, as it
  // may or may not have been carried out, and the caller decides. A transaction whose connection
  // went fails to its end (the next Begin starts on a new connection).
  Status Connected() {
    if (PQstatus(conn_) == CONNECTION_OK && PQtransactionStatus(conn_) == PQTRANS_IDLE &&
        !in_transaction_) {
      // A server that closed an idle connection has said so on it (its last words, then the end
      // of the stream): reading what waits, without blocking, finds out. The first read may
      // take only the words; the second then meets the end.
      if (PQconsumeInput(conn_) != 0) (void)PQconsumeInput(conn_);
    }
    if (PQstatus(conn_) == CONNECTION_OK) return Status::Ok();
    if (in_transaction_) {
      return Status::Io("lost the connection to " + path() +
                        " during a transaction; nothing of it was committed");
    }
    PQreset(conn_);
    ++generation_;
    prepared_.clear();
    if (PQstatus(conn_) != CONNECTION_OK) {
      return Status::Io("lost the connection to " + path() + ": " + Trimmed(PQerrorMessage(conn_)));
    }
    return Configure();
  }

  // After a failed statement: a connection that broke meanwhile is seen now, not at its next
  // use (so InTransaction and the next Begin know).
  void AfterFailure() {
    if (PQstatus(conn_) == CONNECTION_OK) (void)PQconsumeInput(conn_);
  }

  // The settings the engine relies on, for each new connection (and again after a reset): bytea
  // in hex, doubles in their shortest exact text, a bound on any one statement, and the
  // durability asked for.
  Status Configure() {
    std::string settings =
        "SET bytea_output = 'hex'; SET extra_float_digits = 1; SET statement_timeout = '60s'";
    if (!synchronous_full_) settings += "; SET synchronous_commit = off";
    PGresult* r = PQexec(conn_, settings.c_str());
    Status out = PQresultStatus(r) == PGRES_COMMAND_OK ? Status::Ok() : ResultError(r);
    PQclear(r);
    return out.WithContext(path());
  }
  void set_synchronous_full(bool full) { synchronous_full_ = full; }

 private:
  Status BeginWrite() override {
    Status s = Execute("BEGIN");
    if (s.ok()) in_transaction_ = true;
    return s;
  }
  Status CommitWrite() override {
    if (!in_transaction_ || PQstatus(conn_) != CONNECTION_OK) {
      in_transaction_ = false;
      return Status::Io("lost the connection to " + path() +
                        " during the transaction; nothing of it was committed");
    }
    if (PQtransactionStatus(conn_) != PQTRANS_INTRANS) {
      (void)RollbackWrite();
      return Status::Io("a statement of the transaction failed; it was rolled back");
    }
    PGresult* r = PQexec(conn_, "COMMIT");
    Status out = Status::Ok();
    if (PQresultStatus(r) != PGRES_COMMAND_OK) {
      // The connection may have gone after the server received the COMMIT.
      out = PQstatus(conn_) == CONNECTION_OK
                ? ResultError(r)
                : Status::Io("lost the connection to " + path() +
                             " while committing: the transaction may or may not be committed");
    } else if (std::string_view(PQcmdStatus(r)) != "COMMIT") {
      out = Status::Io("the transaction was rolled back");
    }
    PQclear(r);
    in_transaction_ = false;
    return out;
  }
  Status RollbackWrite() override {
    const bool gone = PQstatus(conn_) != CONNECTION_OK;
    // The connection went with the transaction: the server has discarded it already.
    Status out = in_transaction_ && gone ? Status::Ok() : Execute("ROLLBACK");
    in_transaction_ = false;
    return out;
  }

  PGconn* conn_;
  bool in_transaction_ = false;  // BeginWrite until CommitWrite or RollbackWrite
  bool synchronous_full_ = true;
  std::uint64_t generation_ = 1;
  std::unordered_map<std::string, std::string> prepared_;  // translated text -> name
};

Result<bool> PostgresStatement::Step() {
  if (!error_.empty()) return Status::Io("bind failed: " + error_);
  if (result_ == nullptr) {
    if (Status s = db_.Ready(*this); !s.ok()) return s;
    std::vector<const char*> values(values_.size(), nullptr);
    std::vector<int> lengths(values_.size(), 0);
    for (std::size_t i = 0; i < values_.size(); ++i) {
      if (bound_[i] == 0) continue;  // NULL, as in SQLite
      values[i] = values_[i].data();
      lengths[i] = static_cast<int>(values_[i].size());
    }
    result_ = PQexecPrepared(db_.conn(), name_.c_str(), static_cast<int>(values_.size()),
                             values.data(), lengths.data(), formats_.data(), 0);
    const ExecStatusType status = PQresultStatus(result_);
    if (status == PGRES_COMMAND_OK) {
      rows_ = 0;
    } else if (status == PGRES_TUPLES_OK) {
      rows_ = PQntuples(result_);
    } else {
      Status error = ResultError(result_);
      PQclear(result_);
      result_ = nullptr;
      db_.AfterFailure();
      return error;
    }
    row_ = 0;
    return rows_ > 0;
  }
  if (row_ < rows_) ++row_;
  return row_ < rows_;
}

}  // namespace

Result<std::unique_ptr<Database>> OpenPostgres(const std::string& conninfo,
                                               const Database::Options& options) {
  // A string libpq cannot read is refused before it connects: its messages would quote the
  // string, password and all.
  const PgConninfo parsed(conninfo);
  if (!parsed.ok()) {
    return Status::InvalidArgument(
        "cannot read the PostgreSQL connection string (a PostgreSQL connection string that does "
        "not parse)");
  }
  const std::vector<std::string> secrets = parsed.Secrets();
  const std::string timeout = std::to_string(std::max(1, options.busy_timeout_ms / 1000));
  // Defaults first: what the connection string says wins over them (expand_dbname). Keepalives
  // and a user timeout, so that a network that silently goes away fails a call in about half a
  // minute instead of the kernel's quarter of an hour.
  const char* keys[] = {"connect_timeout",
                        "fallback_application_name",
                        "keepalives",
                        "keepalives_idle",
                        "keepalives_interval",
                        "keepalives_count",
                        "tcp_user_timeout",
                        "dbname",
                        nullptr};
  const char* values[] = {timeout.c_str(), "emotion-server", "1",    "10", "5", "3",
                          "30000",         conninfo.c_str(), nullptr};
  PGconn* conn = PQconnectdbParams(keys, values, 1);
  if (conn == nullptr) return Status::Io("cannot connect to PostgreSQL: out of memory");
  if (PQstatus(conn) != CONNECTION_OK) {
    std::string message = Trimmed(PQerrorMessage(conn));
    PQfinish(conn);
    for (const std::string& secret : secrets) {
      for (std::size_t at = message.find(secret); at != std::string::npos;
           at = message.find(secret, at)) {
        message.replace(at, secret.size(), "...");
      }
    }
    return Status::Io("cannot connect to PostgreSQL at " + parsed.Shown() + ": " + message);
  }
  PQsetNoticeProcessor(
      conn, [](void*, const char*) {}, nullptr);
  std::string path = std::string("postgresql://") + PQuser(conn) + "@" + PQhost(conn) + ":" +
                     PQport(conn) + "/" + PQdb(conn);
  auto db = std::make_unique<PostgresDatabase>(conn, std::move(path));
  // Without a full sync the commit returns before the WAL is on disk: an emotion-server that
  // dies loses nothing, a PostgreSQL that dies may lose the last moments (docs/storage.md).
  db->set_synchronous_full(options.synchronous_full);
  if (Status s = db->Configure(); !s.ok()) return s;
  return std::unique_ptr<Database>(std::move(db));
}

}  // namespace emotion::storage
