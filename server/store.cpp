#include "store.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "storage/database.h"
#include "storage/migrations.h"

namespace emotion::server {

using storage::Database;
using storage::Statement;
using storage::Transaction;

namespace {

constexpr std::size_t kMaxNameBytes = 64;
constexpr std::size_t kMinPasswordBytes = 8;
constexpr std::size_t kMaxPasswordBytes = 256;
constexpr std::size_t kMaxDisplayNameBytes = 128;
// Failed log-ins for one name: the first few are free (typing mistakes), then each further
// attempt must wait 1, 2, 4, ... seconds after the last failure, at most five minutes.
constexpr std::int64_t kFreeFailures = 3;
constexpr std::int64_t kMaxDelayS = 300;
// Password checks (Argon2id, 64 MiB each) running at once, and how long one waits for its turn
// before it is refused. Only names that have an account take these: a flood of made-up names
// cannot keep real log-ins out.
constexpr int kMaxPasswordChecks = 4;
constexpr auto kPasswordCheckWait = std::chrono::seconds(5);
// Log-ins of names without an account answer after as long as a check takes, without hashing
// (that costs nothing but a waiting thread); this many at once, more are refused.
constexpr int kMaxUnknownNameChecks = 32;
// Failed log-ins remembered for names without an account (each row a few dozen bytes); the
// oldest beyond this are forgotten, a thousand at a time.
constexpr std::int64_t kMaxUnknownNameAttempts = 10000;
constexpr std::int64_t kUnknownAttemptsPruneEvery = 1000;

std::int64_t LoginDelayS(std::int64_t failures) {
  if (failures < kFreeFailures) return 0;
  const std::int64_t shift = std::min<std::int64_t>(failures - kFreeFailures, 20);
  return std::min<std::int64_t>(std::int64_t{1} << shift, kMaxDelayS);
}

ApiStatus Db(const Status& s) { return ApiStatus::Internal("database: " + s.message()); }

constexpr const char* kAccountColumns = "id, name, role, display_name, created_unix";
constexpr const char* kSessionColumns =
    "s.id, s.patient_id, s.routine_id, s.mode, s.state, IFNULL(s.started_by, 0), "
    "IFNULL(s.source_session_id, 0), s.started_unix, s.ended_unix, s.durable_sequence, "
    "s.frame_count, s.last_time_s, s.milestones_completed, IFNULL(f.score, 0)";

ApiResult<Account> AccountFromRow(const Statement& st) {
  Account a;
  a.id = st.ColumnInt(0);
  a.name = st.ColumnText(1);
  auto role = RoleFrom(st.ColumnInt(2));
  if (!role) return ApiStatus::Internal("account " + a.name + " has an unknown role");
  a.role = *role;
  a.display_name = st.ColumnText(3);
  a.created_unix = st.ColumnInt(4);
  return a;
}

ApiResult<SessionRecord> SessionFromRow(const Statement& st) {
  SessionRecord s;
  s.id = st.ColumnInt(0);
  s.patient_id = st.ColumnInt(1);
  s.routine_id = st.ColumnText(2);
  auto mode = SessionModeFrom(st.ColumnInt(3));
  auto state = SessionStateFrom(st.ColumnInt(4));
  if (!mode || !state) {
    return ApiStatus::Internal("session " + std::to_string(s.id) + " has an unknown mode or state");
  }
  s.mode = *mode;
  s.state = *state;
  s.started_by = st.ColumnInt(5);
  s.source_session_id = st.ColumnInt(6);
  s.started_unix = st.ColumnInt(7);
  s.ended_unix = st.ColumnInt(8);
  s.durable_sequence = static_cast<std::uint64_t>(st.ColumnInt(9));
  s.frame_count = static_cast<std::uint64_t>(st.ColumnInt(10));
  s.last_time_s = st.ColumnDouble(11);
  s.milestones_completed = static_cast<std::uint32_t>(st.ColumnInt(12));
  s.score = st.ColumnDouble(13);
  return s;
}

// Runs a prepared statement to its end, calling `row` for each row.
template <typename F>
ApiStatus ForEachRow(Statement& st, F&& row) {
  for (;;) {
    auto step = st.Step();
    if (!step.ok()) return Db(step.status());
    if (*step == Statement::StepResult::kDone) return ApiStatus::Ok();
    if (ApiStatus s = row(st); !s.ok()) return s;
  }
}

ApiStatus SeedBuiltinRoutines(Database& db, std::int64_t now) {
  for (const std::string& id : BuiltinRoutineIds()) {
    auto exists = db.Prepare("SELECT 1 FROM routines WHERE id = ?1");
    if (!exists.ok()) return Db(exists.status());
    exists->Bind(1, std::string_view(id));
    auto step = exists->Step();
    if (!step.ok()) return Db(step.status());
    if (*step == Statement::StepResult::kRow) continue;
    auto routine = BuiltinRoutine(id);
    if (!routine.ok()) return ApiStatus::Internal("built-in routine " + id + ": " +
                                                  routine.status().message());
    const Take expert = MakeExpertTake(*routine);
    auto insert = db.Prepare(
        "INSERT INTO routines (id, title, source_text, expert_take, uploaded_by, created_unix) "
        "VALUES (?1, ?2, ?3, ?4, NULL, ?5)");
    if (!insert.ok()) return Db(insert.status());
    insert->Bind(1, std::string_view(id))
        .Bind(2, std::string_view(routine->title))
        .Bind(3, BuiltinRoutineText(id))
        .BindBlob(4, EncodeTake(expert))
        .Bind(5, now);
    if (Status s = insert->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

}  // namespace

ApiStatus ValidateAccountName(const std::string& name, const char* what) {
  if (name.empty()) return ApiStatus::InvalidArgument(std::string(what) + " is empty");
  if (name.size() > kMaxNameBytes) {
    return ApiStatus::InvalidArgument(std::string(what) + " is longer than 64 characters");
  }
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) {
      return ApiStatus::InvalidArgument(std::string(what) +
                                        " may hold only letters, digits, '.', '_' and '-'");
    }
  }
  return ApiStatus::Ok();
}

ApiStatus ValidatePassword(const std::string& password, const char* what) {
  if (password.size() < kMinPasswordBytes) {
    return ApiStatus::InvalidArgument(std::string(what) + " is shorter than 8 bytes");
  }
  if (password.size() > kMaxPasswordBytes) {
    return ApiStatus::InvalidArgument(std::string(what) + " is longer than 256 bytes");
  }
  return ApiStatus::Ok();
}

Store::Store(std::unique_ptr<Database> db, Options options, std::string dummy_hash)
    : db_(std::move(db)), options_(std::move(options)), dummy_hash_(std::move(dummy_hash)) {
  // What one check takes on this machine with these limits: names without an account wait as
  // long (LogIn). Measured on the dummy hash, the median of three.
  std::vector<std::chrono::nanoseconds> times;
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    (void)VerifyPassword(dummy_hash_, "not the password");
    times.push_back(std::chrono::steady_clock::now() - start);
  }
  std::sort(times.begin(), times.end());
  check_duration_ = times[1];
}

Store::~Store() = default;

std::int64_t Store::Now() const {
  if (options_.clock) return options_.clock();
  return std::chrono::duration_cast<std::chrono::seconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

ApiResult<std::unique_ptr<Store>> Store::Open(const Options& options) {
  if (ApiStatus s = InitCrypto(); !s.ok()) return s;
  Database::Options db_options;
  db_options.synchronous_full = options.synchronous_full;
  db_options.max_bytes = options.max_db_bytes;
  auto db = Database::Open(options.path, db_options);
  if (!db.ok()) return ApiStatus::Internal(db.status().message());
  if (Status s = storage::ApplyMigrations(**db, storage::BuiltinMigrations()); !s.ok()) {
    return ApiStatus::FailedPrecondition(s.message());
  }
  auto dummy = HashPassword("not a password of anyone", options.password_limits);
  if (!dummy.ok()) return dummy.status();
  std::unique_ptr<Store> store(new Store(std::move(*db), options, std::move(*dummy)));
  {
    MutexLock lock(store->mu_);  // nobody else has the store yet: only for the analysis
    if (ApiStatus s = SeedBuiltinRoutines(*store->db_, store->Now()); !s.ok()) return s;
  }
  // Whatever was active when the last run ended (a crash, kill -9) is now interrupted.
  if (ApiStatus s = store->InterruptActiveSessions(); !s.ok()) return s;
  return store;
}

// ---------------------------------------------------------------------------------- accounts

ApiResult<Account> Store::OneAccount(Statement& st, const std::string& what) {
  auto step = st.Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) return ApiStatus::NotFound(what + " not found");
  return AccountFromRow(st);
}

// Holds a password check's reservation (Store::BeginPasswordCheck) until it goes out of scope.
class Store::PasswordCheck {
 public:
  PasswordCheck(Store& store, std::string name, bool known)
      : store_(store), name_(std::move(name)), known_(known) {}
  ~PasswordCheck() { store_.EndPasswordCheck(name_, known_); }
  PasswordCheck(const PasswordCheck&) = delete;
  PasswordCheck& operator=(const PasswordCheck&) = delete;

 private:
  Store& store_;
  std::string name_;
  bool known_;
};

ApiResult<Account> Store::CreateAccount(const std::string& name, const std::string& password,
                                        Role role, const std::string& display_name) {
  if (ApiStatus s = ValidateAccountName(name, "name"); !s.ok()) return s;
  if (ApiStatus s = ValidatePassword(password, "password"); !s.ok()) return s;
  if (display_name.size() > kMaxDisplayNameBytes) {
    return ApiStatus::InvalidArgument("display name is longer than 128 bytes");
  }
  ApiResult<std::string> hash = std::string();
  {
    // Hashing takes Argon2id's memory too: bounded with the log-ins' checks.
    if (ApiStatus s = BeginPasswordCheck(name, /*known=*/true); !s.ok()) return s;
    const PasswordCheck check(*this, name, true);
    hash = HashPassword(password, options_.password_limits);
  }
  if (!hash.ok()) return hash.status();
  MutexLock lock(mu_);
  auto exists = db_->Prepare("SELECT 1 FROM accounts WHERE name = ?1");
  if (!exists.ok()) return Db(exists.status());
  exists->Bind(1, std::string_view(name));
  auto step = exists->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kRow) {
    return ApiStatus::AlreadyExists("an account named '" + name + "' already exists");
  }
  auto insert = db_->Prepare(
      "INSERT INTO accounts (name, role, display_name, password_hash, created_unix) "
      "VALUES (?1, ?2, ?3, ?4, ?5)");
  if (!insert.ok()) return Db(insert.status());
  const std::int64_t now = Now();
  insert->Bind(1, std::string_view(name))
      .Bind(2, static_cast<std::int64_t>(role))
      .Bind(3, std::string_view(display_name))
      .Bind(4, std::string_view(*hash))
      .Bind(5, now);
  if (Status s = insert->Run(); !s.ok()) return Db(s);
  return Account{db_->LastInsertRowId(), name, role, display_name, now};
}

ApiStatus Store::BeginPasswordCheck(const std::string& name, bool known) {
  const ApiStatus busy = ApiStatus::ResourceExhausted(
      "the server is checking too many passwords at once; try again in a few seconds");
  MutexLock lock(check_mu_);
  if (checking_.contains(name)) {
    return ApiStatus::ResourceExhausted("a log-in for '" + name +
                                        "' is being checked already; try again in a second");
  }
  if (known) {
    const auto slot_free = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(check_mu_) {
      return checks_running_ < kMaxPasswordChecks;
    };
    if (!check_done_.WaitFor(lock, kPasswordCheckWait, slot_free)) return busy;
    ++checks_running_;
  } else {
    if (unknown_running_ >= kMaxUnknownNameChecks) return busy;
    ++unknown_running_;
  }
  checking_.insert(name);
  return ApiStatus::Ok();
}

void Store::EndPasswordCheck(const std::string& name, bool known) {
  {
    MutexLock lock(check_mu_);
    checking_.erase(name);
    --(known ? checks_running_ : unknown_running_);
  }
  check_done_.NotifyOne();
}

ApiStatus Store::CheckLoginDelay(const std::string& name) {
  auto attempts =
      db_->Prepare("SELECT failures, last_failure_unix FROM login_attempts WHERE name = ?1");
  if (!attempts.ok()) return Db(attempts.status());
  attempts->Bind(1, std::string_view(name));
  auto step = attempts->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kRow) {
    const std::int64_t wait_until = attempts->ColumnInt(1) + LoginDelayS(attempts->ColumnInt(0));
    const std::int64_t now = Now();
    if (now < wait_until) {
      return ApiStatus::ResourceExhausted("too many failed log-ins for '" + name +
                                          "'; try again in " + std::to_string(wait_until - now) +
                                          " s");
    }
  }
  return ApiStatus::Ok();
}

ApiStatus Store::CountFailure(const std::string& name, bool known) {
  auto fail = db_->Prepare(
      "INSERT INTO login_attempts (name, failures, last_failure_unix) VALUES (?1, 1, ?2) "
      "ON CONFLICT (name) DO UPDATE SET failures = failures + 1, last_failure_unix = ?2");
  if (!fail.ok()) return Db(fail.status());
  fail->Bind(1, std::string_view(name)).Bind(2, Now());
  if (Status s = fail->Run(); !s.ok()) return Db(s);
  // Names without an account are remembered as names with one are (the delay tells nobody which
  // is which), but not without bound: every so often the oldest beyond the limit go.
  if (!known && ++unknown_failures_since_prune_ >= kUnknownAttemptsPruneEvery) {
    unknown_failures_since_prune_ = 0;
    auto prune = db_->Prepare(
        "DELETE FROM login_attempts WHERE name IN (SELECT name FROM login_attempts "
        "WHERE name NOT IN (SELECT name FROM accounts) "
        "ORDER BY last_failure_unix DESC, name LIMIT -1 OFFSET ?1)");
    if (!prune.ok()) return Db(prune.status());
    prune->Bind(1, kMaxUnknownNameAttempts);
    if (Status s = prune->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

ApiResult<Store::Login> Store::LogIn(const std::string& name, const std::string& password) {
  if (name.empty()) return ApiStatus::InvalidArgument("name is empty");
  if (name.size() > kMaxNameBytes || password.size() > kMaxPasswordBytes) {
    return ApiStatus::Unauthenticated("wrong name or password");
  }
  std::string hash;
  std::optional<Account> account;
  {
    MutexLock lock(mu_);
    auto st = db_->Prepare(std::string("SELECT ") + kAccountColumns +
                           ", password_hash FROM accounts WHERE name = ?1");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, std::string_view(name));
    auto row = st->Step();
    if (!row.ok()) return Db(row.status());
    if (*row == Statement::StepResult::kRow) {
      auto a = AccountFromRow(*st);
      if (!a.ok()) return a.status();
      account = *a;
      hash = st->ColumnText(5);
    }
  }
  const bool known = account.has_value();
  // The reservation first, then the delay: a failure counted meanwhile is seen.
  if (ApiStatus s = BeginPasswordCheck(name, known); !s.ok()) return s;
  const PasswordCheck check(*this, name, known);
  {
    MutexLock lock(mu_);
    if (ApiStatus s = CheckLoginDelay(name); !s.ok()) return s;
  }
  bool good = false;
  if (known) {
    good = VerifyPassword(hash, password);
  } else {
    // As long as a real check, so that the answer's time does not tell the name is unknown.
    std::this_thread::sleep_for(check_duration_);
  }
  MutexLock lock(mu_);
  if (!good) {
    if (ApiStatus s = CountFailure(name, known); !s.ok()) return s;
    return ApiStatus::Unauthenticated("wrong name or password");
  }
  auto clear = db_->Prepare("DELETE FROM login_attempts WHERE name = ?1");
  if (!clear.ok()) return Db(clear.status());
  clear->Bind(1, std::string_view(name));
  if (Status s = clear->Run(); !s.ok()) return Db(s);
  Login login;
  login.token = NewToken();
  const std::int64_t now = Now();
  login.expires_unix = now + options_.token_ttl_s;
  login.account = *account;
  auto insert = db_->Prepare(
      "INSERT INTO tokens (hash, account_id, created_unix, expires_unix) VALUES (?1, ?2, ?3, ?4)");
  if (!insert.ok()) return Db(insert.status());
  insert->BindBlob(1, TokenHash(login.token))
      .Bind(2, account->id)
      .Bind(3, now)
      .Bind(4, login.expires_unix);
  if (Status s = insert->Run(); !s.ok()) return Db(s);
  // Expired tokens are of no use to anyone; sweep them while we are here.
  auto sweep = db_->Prepare("DELETE FROM tokens WHERE expires_unix <= ?1");
  if (sweep.ok()) {
    sweep->Bind(1, now);
    (void)sweep->Run();
  }
  return login;
}

ApiResult<Caller> Store::Authenticate(const std::string& token) {
  // A token is 43 characters; anything far off that is not one of ours.
  if (token.empty() || token.size() > 128) return ApiStatus::Unauthenticated("invalid token");
  const std::string hash = TokenHash(token);
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT a.id, a.name, a.role, a.display_name, a.created_unix, t.expires_unix "
      "FROM tokens t JOIN accounts a ON a.id = t.account_id WHERE t.hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, hash);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) {
    return ApiStatus::Unauthenticated("unknown token; log in again");
  }
  if (st->ColumnInt(5) <= Now()) return ApiStatus::Unauthenticated("token expired; log in again");
  auto account = AccountFromRow(*st);
  if (!account.ok()) return account.status();
  return Caller{*account, hash};
}

ApiStatus Store::LogOut(const Caller& caller) {
  MutexLock lock(mu_);
  auto st = db_->Prepare("DELETE FROM tokens WHERE hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, caller.token_hash);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus Store::ChangePassword(const Caller& caller, const std::string& old_password,
                                const std::string& new_password) {
  if (ApiStatus s = ValidatePassword(new_password, "new password"); !s.ok()) return s;
  const std::string& name = caller.account.name;
  if (ApiStatus s = BeginPasswordCheck(name, /*known=*/true); !s.ok()) return s;
  const PasswordCheck check(*this, name, true);
  std::string hash;
  {
    MutexLock lock(mu_);
    if (ApiStatus s = CheckLoginDelay(name); !s.ok()) return s;
    auto st = db_->Prepare("SELECT password_hash FROM accounts WHERE id = ?1");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, caller.id());
    auto step = st->Step();
    if (!step.ok()) return Db(step.status());
    if (*step == Statement::StepResult::kDone) return ApiStatus::NotFound("account not found");
    hash = st->ColumnText(0);
  }
  if (old_password.size() > kMaxPasswordBytes || !VerifyPassword(hash, old_password)) {
    MutexLock lock(mu_);
    if (ApiStatus s = CountFailure(name, /*known=*/true); !s.ok()) return s;
    return ApiStatus::PermissionDenied("the old password is wrong");
  }
  auto new_hash = HashPassword(new_password, options_.password_limits);
  if (!new_hash.ok()) return new_hash.status();
  MutexLock lock(mu_);
  auto txn = Transaction::Begin(*db_);
  if (!txn.ok()) return Db(txn.status());
  auto update = db_->Prepare("UPDATE accounts SET password_hash = ?1 WHERE id = ?2");
  if (!update.ok()) return Db(update.status());
  update->Bind(1, std::string_view(*new_hash)).Bind(2, caller.id());
  if (Status s = update->Run(); !s.ok()) return Db(s);
  auto others = db_->Prepare("DELETE FROM tokens WHERE account_id = ?1 AND hash != ?2");
  if (!others.ok()) return Db(others.status());
  others->Bind(1, caller.id()).BindBlob(2, caller.token_hash);
  if (Status s = others->Run(); !s.ok()) return Db(s);
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<Account> Store::GetAccount(std::int64_t id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(std::string("SELECT ") + kAccountColumns + " FROM accounts WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id);
  return OneAccount(*st, "account " + std::to_string(id));
}

ApiResult<Account> Store::GetAccountByName(const std::string& name) {
  MutexLock lock(mu_);
  auto st =
      db_->Prepare(std::string("SELECT ") + kAccountColumns + " FROM accounts WHERE name = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(name));
  return OneAccount(*st, "account '" + name + "'");
}

ApiResult<std::vector<Account>> Store::ListAccounts(std::optional<Role> role,
                                                    const std::string& name,
                                                    std::optional<std::int64_t> therapist_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT id, name, role, display_name, created_unix FROM accounts a "
      "WHERE (?1 = 0 OR role = ?1) AND (?2 = '' OR name = ?2) AND (?3 = 0 OR EXISTS "
      "(SELECT 1 FROM therapist_patients tp WHERE tp.therapist_id = ?3 AND tp.patient_id = a.id)) "
      "ORDER BY name");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, role ? static_cast<std::int64_t>(*role) : std::int64_t{0})
      .Bind(2, std::string_view(name))
      .Bind(3, therapist_id.value_or(0));
  std::vector<Account> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    auto a = AccountFromRow(row);
    if (!a.ok()) return a.status();
    out.push_back(*a);
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

ApiStatus Store::SetAssignment(std::int64_t therapist_id, std::int64_t patient_id, bool assigned) {
  auto therapist = GetAccount(therapist_id);
  if (!therapist.ok()) return therapist.status();
  if (therapist->role != Role::kTherapist) {
    return ApiStatus::InvalidArgument("account " + therapist->name + " is not a therapist");
  }
  auto patient = GetAccount(patient_id);
  if (!patient.ok()) return patient.status();
  if (patient->role != Role::kPlayer) {
    return ApiStatus::InvalidArgument("account " + patient->name + " is not a player");
  }
  MutexLock lock(mu_);
  auto st = db_->Prepare(assigned ? "INSERT OR IGNORE INTO therapist_patients (therapist_id, "
                                    "patient_id) VALUES (?1, ?2)"
                                  : "DELETE FROM therapist_patients WHERE therapist_id = ?1 AND "
                                    "patient_id = ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, therapist_id).Bind(2, patient_id);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<bool> Store::TokenAlive(const std::string& token_hash, std::int64_t account_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare("SELECT account_id, expires_unix FROM tokens WHERE hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, token_hash);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  return *step == Statement::StepResult::kRow && st->ColumnInt(0) == account_id &&
         st->ColumnInt(1) > Now();
}

ApiResult<bool> Store::IsAssigned(std::int64_t therapist_id, std::int64_t patient_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT 1 FROM therapist_patients WHERE therapist_id = ?1 AND patient_id = ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, therapist_id).Bind(2, patient_id);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  return *step == Statement::StepResult::kRow;
}

// ---------------------------------------------------------------------------------- routines

ApiResult<std::vector<RoutineRecord>> Store::ListRoutines(std::optional<std::int64_t> patient_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT id, title FROM routines r WHERE ?1 = 0 OR EXISTS (SELECT 1 FROM "
      "routine_assignments ra WHERE ra.routine_id = r.id AND ra.patient_id = ?1) ORDER BY id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id.value_or(0));
  std::vector<RoutineRecord> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    out.push_back({row.ColumnText(0), row.ColumnText(1), "", ""});
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

ApiResult<RoutineRecord> Store::GetRoutine(const std::string& id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare("SELECT id, title, source_text, expert_take FROM routines WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(id));
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) {
    return ApiStatus::NotFound("routine '" + id + "' not found");
  }
  return RoutineRecord{st->ColumnText(0), st->ColumnText(1), st->ColumnText(2), st->ColumnBlob(3)};
}

ApiStatus Store::AddRoutine(const RoutineRecord& routine, std::optional<std::int64_t> uploaded_by) {
  MutexLock lock(mu_);
  auto exists = db_->Prepare("SELECT 1 FROM routines WHERE id = ?1");
  if (!exists.ok()) return Db(exists.status());
  exists->Bind(1, std::string_view(routine.id));
  auto step = exists->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kRow) {
    return ApiStatus::AlreadyExists("a routine with id '" + routine.id +
                                    "' exists already; give the new one another id");
  }
  auto st = db_->Prepare(
      "INSERT INTO routines (id, title, source_text, expert_take, uploaded_by, created_unix) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(routine.id))
      .Bind(2, std::string_view(routine.title))
      .Bind(3, std::string_view(routine.source_text))
      .BindBlob(4, routine.expert_take)
      .Bind(6, Now());
  if (uploaded_by) {
    st->Bind(5, *uploaded_by);
  } else {
    st->BindNull(5);
  }
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus Store::AssignRoutine(std::int64_t patient_id, const std::string& routine_id,
                               std::int64_t assigned_by) {
  auto patient = GetAccount(patient_id);
  if (!patient.ok()) return patient.status();
  if (patient->role != Role::kPlayer) {
    return ApiStatus::InvalidArgument("account " + patient->name + " is not a player");
  }
  auto routine = GetRoutine(routine_id);
  if (!routine.ok()) return routine.status();
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "INSERT OR IGNORE INTO routine_assignments (patient_id, routine_id, assigned_by) "
      "VALUES (?1, ?2, ?3)");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, std::string_view(routine_id)).Bind(3, assigned_by);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

// ---------------------------------------------------------------------------------- sessions

ApiResult<SessionRecord> Store::CreateSession(std::int64_t patient_id,
                                              const std::string& routine_id, SessionMode mode,
                                              std::int64_t started_by,
                                              std::int64_t source_session_id) {
  std::int64_t id = 0;
  {
    MutexLock lock(mu_);
    auto st = db_->Prepare(
        "INSERT INTO sessions (patient_id, routine_id, mode, state, started_by, "
        "source_session_id, started_unix) VALUES (?1, ?2, ?3, 1, ?4, ?5, ?6)");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, patient_id)
        .Bind(2, std::string_view(routine_id))
        .Bind(3, static_cast<std::int64_t>(mode))
        .Bind(4, started_by)
        .Bind(6, Now());
    if (source_session_id != 0) {
      st->Bind(5, source_session_id);
    } else {
      st->BindNull(5);
    }
    if (Status s = st->Run(); !s.ok()) return Db(s);
    id = db_->LastInsertRowId();
  }
  return GetSession(id);
}

ApiResult<SessionRecord> Store::GetSession(std::int64_t id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(std::string("SELECT ") + kSessionColumns +
                         " FROM sessions s LEFT JOIN feedback f ON f.session_id = s.id "
                         "WHERE s.id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) {
    return ApiStatus::NotFound("session " + std::to_string(id) + " not found");
  }
  return SessionFromRow(*st);
}

ApiResult<SessionRecord> Store::CurrentSession(std::int64_t patient_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(std::string("SELECT ") + kSessionColumns +
                         " FROM sessions s LEFT JOIN feedback f ON f.session_id = s.id "
                         "WHERE s.patient_id = ?1 AND s.state IN (1, 2) "
                         "ORDER BY s.id DESC LIMIT 1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) {
    return ApiStatus::NotFound("no active or interrupted session for patient " +
                               std::to_string(patient_id));
  }
  return SessionFromRow(*st);
}

ApiResult<Store::PatientUsage> Store::UsageOf(std::int64_t patient_id, std::int64_t since_unix) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT count(*) FILTER (WHERE started_unix >= ?2), coalesce(sum(frame_count), 0) "
      "FROM sessions WHERE patient_id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, since_unix);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  PatientUsage usage;
  usage.sessions_since = st->ColumnInt(0);
  usage.stored_frames = st->ColumnInt(1);
  return usage;
}

ApiResult<std::vector<SessionRecord>> Store::ListSessions(std::int64_t patient_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(std::string("SELECT ") + kSessionColumns +
                         " FROM sessions s LEFT JOIN feedback f ON f.session_id = s.id "
                         "WHERE s.patient_id = ?1 ORDER BY s.id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id);
  std::vector<SessionRecord> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    auto r = SessionFromRow(row);
    if (!r.ok()) return r.status();
    out.push_back(*r);
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

ApiStatus Store::SetSessionState(std::int64_t id, SessionState state) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "UPDATE sessions SET state = ?2, ended_unix = CASE WHEN ?2 IN (3, 4) THEN ?3 ELSE 0 END "
      "WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id).Bind(2, static_cast<std::int64_t>(state)).Bind(3, Now());
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus Store::InterruptActiveSessions() {
  MutexLock lock(mu_);
  if (Status s = db_->Execute("UPDATE sessions SET state = 2 WHERE state = 1"); !s.ok()) {
    return Db(s);
  }
  return ApiStatus::Ok();
}

ApiStatus Store::FinishSession(std::int64_t id, const FeedbackRecord& f) {
  MutexLock lock(mu_);
  auto txn = Transaction::Begin(*db_);
  if (!txn.ok()) return Db(txn.status());
  auto insert = db_->Prepare(
      "INSERT OR REPLACE INTO feedback (session_id, json, table_text, score, pose_score, "
      "timing_score, smoothness_score, created_unix) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  if (!insert.ok()) return Db(insert.status());
  const std::int64_t now = Now();
  insert->Bind(1, id)
      .Bind(2, std::string_view(f.json))
      .Bind(3, std::string_view(f.table))
      .Bind(4, f.score)
      .Bind(5, f.pose_score)
      .Bind(6, f.timing_score)
      .Bind(7, f.smoothness_score)
      .Bind(8, now);
  if (Status s = insert->Run(); !s.ok()) return Db(s);
  auto update = db_->Prepare("UPDATE sessions SET state = 3, ended_unix = ?2 WHERE id = ?1");
  if (!update.ok()) return Db(update.status());
  update->Bind(1, id).Bind(2, now);
  if (Status s = update->Run(); !s.ok()) return Db(s);
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<FeedbackRecord> Store::GetFeedback(std::int64_t session_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT json, table_text, score, pose_score, timing_score, smoothness_score FROM feedback "
      "WHERE session_id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id);
  auto step = st->Step();
  if (!step.ok()) return Db(step.status());
  if (*step == Statement::StepResult::kDone) {
    return ApiStatus::NotFound("session " + std::to_string(session_id) +
                               " has no feedback (it is not finished)");
  }
  return FeedbackRecord{st->ColumnText(0),   st->ColumnText(1),   st->ColumnDouble(2),
                        st->ColumnDouble(3), st->ColumnDouble(4), st->ColumnDouble(5)};
}

ApiResult<std::vector<ProgressRecord>> Store::Progress(std::int64_t patient_id,
                                                       const std::string& routine_id) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT s.id, s.started_unix, s.routine_id, f.score, f.pose_score, f.timing_score, "
      "f.smoothness_score FROM sessions s JOIN feedback f ON f.session_id = s.id "
      "WHERE s.patient_id = ?1 AND (?2 = '' OR s.routine_id = ?2) ORDER BY s.started_unix, s.id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, std::string_view(routine_id));
  std::vector<ProgressRecord> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    ProgressRecord p;
    p.session_id = row.ColumnInt(0);
    p.started_unix = row.ColumnInt(1);
    p.routine_id = row.ColumnText(2);
    p.feedback.score = row.ColumnDouble(3);
    p.feedback.pose_score = row.ColumnDouble(4);
    p.feedback.timing_score = row.ColumnDouble(5);
    p.feedback.smoothness_score = row.ColumnDouble(6);
    out.push_back(std::move(p));
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

ApiResult<std::vector<StoredFrame>> Store::ReadTake(std::int64_t session_id,
                                                    std::uint64_t after_sequence,
                                                    std::size_t max_frames) {
  MutexLock lock(mu_);
  auto st = db_->Prepare(
      "SELECT first_sequence, frame_count, sequences, block FROM take_chunks "
      "WHERE session_id = ?1 AND last_sequence > ?2 ORDER BY first_sequence");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id).Bind(2, static_cast<std::int64_t>(after_sequence));
  std::vector<StoredFrame> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    if (max_frames != 0 && out.size() >= max_frames) return ApiStatus::Ok();
    const std::string where = "session " + std::to_string(session_id) + " chunk at sequence " +
                              std::to_string(row.ColumnInt(0));
    auto frames = DecodeFrameBlock(row.ColumnBlob(3));
    if (!frames.ok()) return ApiStatus::Internal(where + ": " + frames.status().message());
    const std::string sequences = row.ColumnBlob(2);
    if (sequences.size() != frames->size() * 8) {
      return ApiStatus::Internal(where + ": sequence list does not match the frames");
    }
    for (std::size_t i = 0; i < frames->size(); ++i) {
      std::uint64_t seq = 0;
      for (int b = 7; b >= 0; --b) {
        seq = (seq << 8) | static_cast<unsigned char>(sequences[i * 8 + static_cast<std::size_t>(b)]);
      }
      if (seq <= after_sequence) continue;
      if (max_frames != 0 && out.size() >= max_frames) break;
      out.push_back({seq, (*frames)[i]});
    }
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

}  // namespace emotion::server
