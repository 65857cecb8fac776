#include "server/store/account_store.h"

#include <algorithm>

#include "server/storage/pool.h"
#include "server/store/store_sql.h"

namespace emotion::server {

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
// before it is refused. Names without an account take them too (against a dummy hash).
constexpr int kMaxPasswordChecks = 4;
constexpr auto kPasswordCheckWait = std::chrono::seconds(5);
// Checks running or waiting for one source (an address), and for all sources together; past
// either, a check is refused at once.
constexpr int kMaxChecksPerSource = 8;
constexpr std::size_t kMaxChecksWaiting = 64;
// Failed log-ins remembered for names without an account (each row a few dozen bytes); the
// oldest beyond this are forgotten, a thousand at a time.
constexpr std::int64_t kMaxUnknownNameAttempts = 10000;
constexpr std::int64_t kUnknownAttemptsPruneEvery = 1000;

std::int64_t LoginDelayS(std::int64_t failures) {
  if (failures < kFreeFailures) return 0;
  const std::int64_t shift = std::min<std::int64_t>(failures - kFreeFailures, 20);
  return std::min<std::int64_t>(std::int64_t{1} << shift, kMaxDelayS);
}

constexpr const char* kAccountColumns = "id, name, role, display_name, created_unix";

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

// Steps `st`, a query of one account.
ApiResult<Account> OneAccount(Statement& st, const std::string& what) {
  auto row = HasRow(st);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::NotFound(what + " not found");
  return AccountFromRow(st);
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

ApiResult<std::unique_ptr<AccountStore>> AccountStore::Create(storage::Pool& pool, Options options,
                                                              Clock clock) {
  if (ApiStatus s = InitCrypto(); !s.ok()) return s;
  auto dummy = HashPassword("not a password of anyone", options.password_limits);
  if (!dummy.ok()) return dummy.status();
  return std::unique_ptr<AccountStore>(
      new AccountStore(pool, std::move(options), std::move(clock), std::move(*dummy)));
}

AccountStore::AccountStore(storage::Pool& pool, Options options, Clock clock,
                           std::string dummy_hash)
    : pool_(pool),
      options_(std::move(options)),
      clock_(std::move(clock)),
      dummy_hash_(std::move(dummy_hash)) {}

// Holds a password check's reservation (BeginPasswordCheck) until it goes out of scope.
class AccountStore::PasswordCheck {
 public:
  PasswordCheck(AccountStore& store, std::string name, std::string source)
      : store_(store), name_(std::move(name)), source_(std::move(source)) {}
  ~PasswordCheck() { store_.EndPasswordCheck(name_, source_); }
  PasswordCheck(const PasswordCheck&) = delete;
  PasswordCheck& operator=(const PasswordCheck&) = delete;

 private:
  AccountStore& store_;
  std::string name_;
  std::string source_;
};

ApiResult<Account> AccountStore::CreateAccount(const std::string& name, const std::string& password,
                                               Role role, const std::string& display_name,
                                               const std::string& source) {
  if (ApiStatus s = ValidateAccountName(name, "name"); !s.ok()) return s;
  if (ApiStatus s = ValidatePassword(password, "password"); !s.ok()) return s;
  if (display_name.size() > kMaxDisplayNameBytes) {
    return ApiStatus::InvalidArgument("display name is longer than 128 bytes");
  }
  if (ApiStatus s = NoNul(display_name, "display name"); !s.ok()) return s;
  ApiResult<std::string> hash = std::string();
  {
    // Hashing takes Argon2id's memory too: bounded with the log-ins' checks.
    if (ApiStatus s = BeginPasswordCheck(name, source); !s.ok()) return s;
    const PasswordCheck check(*this, name, source);
    hash = HashPassword(password, options_.password_limits);
  }
  if (!hash.ok()) return hash.status();
  auto db = pool_.Acquire();
  // The name's uniqueness is the database's: two replicas creating the same name at once get
  // one account and one refusal.
  auto insert = db->Prepare(
      "INSERT INTO accounts (name, role, display_name, password_hash, created_unix) "
      "VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (name) DO NOTHING RETURNING id");
  if (!insert.ok()) return Db(insert.status());
  const std::int64_t now = Now();
  insert->Bind(1, std::string_view(name))
      .Bind(2, static_cast<std::int64_t>(role))
      .Bind(3, std::string_view(display_name))
      .Bind(4, std::string_view(*hash))
      .Bind(5, now);
  auto id = InsertReturning(*insert);
  if (!id.ok()) return id.status();
  if (!*id) return ApiStatus::AlreadyExists("an account named '" + name + "' already exists");
  return Account{**id, name, role, display_name, now};
}

ApiStatus AccountStore::BeginPasswordCheck(const std::string& name, const std::string& source) {
  const ApiStatus busy = ApiStatus::ResourceExhausted(
      "the server is checking too many passwords at once; try again in a few seconds");
  MutexLock lock(check_mu_);
  if (checking_.contains(name)) {
    return ApiStatus::ResourceExhausted("a log-in for '" + name +
                                        "' is being checked already; try again in a second");
  }
  if (waiting_.size() >= kMaxChecksWaiting) return busy;
  SourceChecks& mine = sources_[source];
  if (mine.admitted >= kMaxChecksPerSource) {
    return ApiStatus::ResourceExhausted(
        "too many log-ins from this address are being checked at once; try again in a few "
        "seconds");
  }
  ++mine.admitted;
  checking_.insert(name);
  const std::uint64_t ticket = next_ticket_++;
  waiting_.push_back({ticket, source});
  const auto my_turn = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(check_mu_) {
    return checks_running_ < kMaxPasswordChecks && NextInLine(ticket);
  };
  const bool admitted = check_changed_.WaitFor(lock, kPasswordCheckWait, my_turn);
  std::erase_if(waiting_, [&](const Waiter& w) { return w.ticket == ticket; });
  // The map's node is stable, but look it up again rather than trust a reference across a wait.
  SourceChecks& now = sources_[source];
  if (!admitted) {
    checking_.erase(name);
    if (--now.admitted == 0) sources_.erase(source);
    check_changed_.NotifyAll();  // another waiter may be next in line now
    return busy;
  }
  ++checks_running_;
  ++now.running;
  check_changed_.NotifyAll();
  return ApiStatus::Ok();
}

bool AccountStore::NextInLine(std::uint64_t ticket) const {
  // The fewest checks running for its source first; among equals, the one that came first.
  const Waiter* best = nullptr;
  int best_running = 0;
  for (const Waiter& w : waiting_) {
    const auto it = sources_.find(w.source);
    const int running = it == sources_.end() ? 0 : it->second.running;
    if (best == nullptr || running < best_running) {
      best = &w;
      best_running = running;
    }
  }
  return best != nullptr && best->ticket == ticket;
}

void AccountStore::EndPasswordCheck(const std::string& name, const std::string& source) {
  {
    MutexLock lock(check_mu_);
    checking_.erase(name);
    --checks_running_;
    SourceChecks& mine = sources_[source];
    --mine.running;
    if (--mine.admitted == 0) sources_.erase(source);
  }
  check_changed_.NotifyAll();
}

ApiStatus AccountStore::CheckLoginDelay(const std::string& name) {
  auto db = pool_.Acquire();
  auto attempts =
      db->Prepare("SELECT failures, last_failure_unix FROM login_attempts WHERE name = ?1");
  if (!attempts.ok()) return Db(attempts.status());
  attempts->Bind(1, std::string_view(name));
  auto row = HasRow(*attempts);
  if (!row.ok()) return row.status();
  if (*row) {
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

ApiStatus AccountStore::CountFailure(const std::string& name, bool known) {
  auto db = pool_.Acquire();
  // One statement, so failures counted at once on two replicas both count.
  auto fail = db->Prepare(
      "INSERT INTO login_attempts (name, failures, last_failure_unix) VALUES (?1, 1, ?2) "
      "ON CONFLICT (name) DO UPDATE SET failures = login_attempts.failures + 1, "
      "last_failure_unix = ?2");
  if (!fail.ok()) return Db(fail.status());
  fail->Bind(1, std::string_view(name)).Bind(2, Now());
  if (Status s = fail->Run(); !s.ok()) return Db(s);
  // Names without an account are remembered as names with one are (the delay tells nobody which
  // is which), but not without bound: every so often the oldest beyond the limit go.
  if (!known && ++unknown_failures_since_prune_ >= kUnknownAttemptsPruneEvery) {
    unknown_failures_since_prune_ = 0;
    auto prune = db->Prepare(
        "DELETE FROM login_attempts WHERE name NOT IN (SELECT name FROM accounts) "
        "AND name NOT IN (SELECT la.name FROM login_attempts la "
        "WHERE la.name NOT IN (SELECT name FROM accounts) "
        "ORDER BY la.last_failure_unix DESC, la.name LIMIT ?1)");
    if (!prune.ok()) return Db(prune.status());
    prune->Bind(1, kMaxUnknownNameAttempts);
    if (Status s = prune->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

ApiResult<AccountStore::Login> AccountStore::LogIn(const std::string& name,
                                                   const std::string& password,
                                                   const std::string& source) {
  if (name.empty()) return ApiStatus::InvalidArgument("name is empty");
  if (name.size() > kMaxNameBytes || password.size() > kMaxPasswordBytes) {
    return ApiStatus::Unauthenticated("wrong name or password");
  }
  std::string hash;
  std::optional<Account> account;
  {
    auto db = pool_.Acquire();
    auto st = db->Prepare(std::string("SELECT ") + kAccountColumns +
                          ", password_hash FROM accounts WHERE name = ?1");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, std::string_view(name));
    auto row = HasRow(*st);
    if (!row.ok()) return row.status();
    if (*row) {
      auto a = AccountFromRow(*st);
      if (!a.ok()) return a.status();
      account = *a;
      hash = st->ColumnText(5);
    }
  }
  const bool known = account.has_value();
  // The reservation first, then the delay: a failure counted meanwhile is seen.
  if (ApiStatus s = BeginPasswordCheck(name, source); !s.ok()) return s;
  const PasswordCheck check(*this, name, source);
  if (ApiStatus s = CheckLoginDelay(name); !s.ok()) return s;
  // A name without an account is checked against a hash of the same limits, so that its answer
  // takes as long, under load as well (docs/server.md, "Security").
  const bool good = VerifyPassword(known ? hash : dummy_hash_, password) && known;
  if (!good) {
    if (ApiStatus s = CountFailure(name, known); !s.ok()) return s;
    return ApiStatus::Unauthenticated("wrong name or password");
  }
  auto db = pool_.Acquire();
  auto clear = db->Prepare("DELETE FROM login_attempts WHERE name = ?1");
  if (!clear.ok()) return Db(clear.status());
  clear->Bind(1, std::string_view(name));
  if (Status s = clear->Run(); !s.ok()) return Db(s);
  Login login;
  login.token = NewToken();
  const std::int64_t now = Now();
  login.expires_unix = now + options_.token_ttl_s;
  login.account = *account;
  auto insert = db->Prepare(
      "INSERT INTO tokens (hash, account_id, created_unix, expires_unix) VALUES (?1, ?2, ?3, ?4)");
  if (!insert.ok()) return Db(insert.status());
  insert->BindBlob(1, TokenHash(login.token))
      .Bind(2, account->id)
      .Bind(3, now)
      .Bind(4, login.expires_unix);
  if (Status s = insert->Run(); !s.ok()) return Db(s);
  // Expired tokens are of no use to anyone; sweep them while we are here.
  auto sweep = db->Prepare("DELETE FROM tokens WHERE expires_unix <= ?1");
  if (sweep.ok()) {
    sweep->Bind(1, now);
    (void)sweep->Run();
  }
  return login;
}

ApiResult<Caller> AccountStore::Authenticate(const std::string& token) {
  // A token is 43 characters; anything far off that is not one of ours.
  if (token.empty() || token.size() > 128) return ApiStatus::Unauthenticated("invalid token");
  const std::string hash = TokenHash(token);
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT a.id, a.name, a.role, a.display_name, a.created_unix, t.expires_unix "
      "FROM tokens t JOIN accounts a ON a.id = t.account_id WHERE t.hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, hash);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::Unauthenticated("unknown token; log in again");
  if (st->ColumnInt(5) <= Now()) return ApiStatus::Unauthenticated("token expired; log in again");
  auto account = AccountFromRow(*st);
  if (!account.ok()) return account.status();
  return Caller{*account, hash};
}

ApiStatus AccountStore::LogOut(const Caller& caller) {
  auto db = pool_.Acquire();
  auto st = db->Prepare("DELETE FROM tokens WHERE hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, caller.token_hash);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus AccountStore::ChangePassword(const Caller& caller, const std::string& old_password,
                                       const std::string& new_password, const std::string& source) {
  if (ApiStatus s = ValidatePassword(new_password, "new password"); !s.ok()) return s;
  const std::string& name = caller.account.name;
  if (ApiStatus s = BeginPasswordCheck(name, source); !s.ok()) return s;
  const PasswordCheck check(*this, name, source);
  if (ApiStatus s = CheckLoginDelay(name); !s.ok()) return s;
  std::string hash;
  {
    auto db = pool_.Acquire();
    auto st = db->Prepare("SELECT password_hash FROM accounts WHERE id = ?1");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, caller.id());
    auto row = HasRow(*st);
    if (!row.ok()) return row.status();
    if (!*row) return ApiStatus::NotFound("account not found");
    hash = st->ColumnText(0);
  }
  if (old_password.size() > kMaxPasswordBytes || !VerifyPassword(hash, old_password)) {
    if (ApiStatus s = CountFailure(name, /*known=*/true); !s.ok()) return s;
    return ApiStatus::PermissionDenied("the old password is wrong");
  }
  auto new_hash = HashPassword(new_password, options_.password_limits);
  if (!new_hash.ok()) return new_hash.status();
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
  auto update = db->Prepare("UPDATE accounts SET password_hash = ?1 WHERE id = ?2");
  if (!update.ok()) return Db(update.status());
  update->Bind(1, std::string_view(*new_hash)).Bind(2, caller.id());
  if (Status s = update->Run(); !s.ok()) return Db(s);
  auto others = db->Prepare("DELETE FROM tokens WHERE account_id = ?1 AND hash != ?2");
  if (!others.ok()) return Db(others.status());
  others->Bind(1, caller.id()).BindBlob(2, caller.token_hash);
  if (Status s = others->Run(); !s.ok()) return Db(s);
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<Account> AccountStore::GetAccount(std::int64_t id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(std::string("SELECT ") + kAccountColumns + " FROM accounts WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id);
  return OneAccount(*st, "account " + std::to_string(id));
}

ApiResult<Account> AccountStore::GetAccountByName(const std::string& name) {
  auto db = pool_.Acquire();
  auto st =
      db->Prepare(std::string("SELECT ") + kAccountColumns + " FROM accounts WHERE name = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(name));
  return OneAccount(*st, "account '" + name + "'");
}

ApiResult<std::vector<Account>> AccountStore::ListAccounts(
    std::optional<Role> role, const std::string& name, std::optional<std::int64_t> therapist_id) {
  if (ApiStatus s = NoNul(name, "name"); !s.ok()) return s;
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT id, name, role, display_name, created_unix FROM accounts a "
      "WHERE (CAST(?1 AS BIGINT) = 0 OR role = ?1) AND (?2 = '' OR name = ?2) AND "
      "(CAST(?3 AS BIGINT) = 0 OR EXISTS "
      "(SELECT 1 FROM therapist_patients tp WHERE tp.therapist_id = ?3 AND tp.patient_id = a.id)) "
      "ORDER BY name");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, role ? static_cast<std::int64_t>(*role) : std::int64_t{0})
      .Bind(2, std::string_view(name))
      .Bind(3, therapist_id.value_or(0));
  return AllRows<Account>(*st, AccountFromRow);
}

ApiStatus AccountStore::SetAssignment(std::int64_t therapist_id, std::int64_t patient_id,
                                      bool assigned) {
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
  auto db = pool_.Acquire();
  auto st = db->Prepare(assigned ? "INSERT INTO therapist_patients (therapist_id, patient_id) "
                                   "VALUES (?1, ?2) ON CONFLICT DO NOTHING"
                                 : "DELETE FROM therapist_patients WHERE therapist_id = ?1 AND "
                                   "patient_id = ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, therapist_id).Bind(2, patient_id);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<bool> AccountStore::TokenAlive(const std::string& token_hash, std::int64_t account_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare("SELECT account_id, expires_unix FROM tokens WHERE hash = ?1");
  if (!st.ok()) return Db(st.status());
  st->BindBlob(1, token_hash);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  return *row && st->ColumnInt(0) == account_id && st->ColumnInt(1) > Now();
}

ApiResult<bool> AccountStore::IsAssigned(std::int64_t therapist_id, std::int64_t patient_id) {
  auto db = pool_.Acquire();
  auto st =
      db->Prepare("SELECT 1 FROM therapist_patients WHERE therapist_id = ?1 AND patient_id = ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, therapist_id).Bind(2, patient_id);
  return HasRow(*st);
}

}  // namespace emotion::server
