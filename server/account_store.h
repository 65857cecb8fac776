// Accounts, their log-in tokens, the growing delay after failed log-ins, and which therapist looks
// after which player. Thread-safe; every call borrows a connection from the pool (password
// hashing, the slow part, holds none). The database is the source of truth for the delay and the
// tokens, so replicas that share it agree (docs/storage.md).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "api_status.h"
#include "credentials.h"
#include "emotion/mutex.h"
#include "model.h"
#include "store_sql.h"

namespace emotion::storage {
class Pool;
class Statement;
}

namespace emotion::server {

class AccountStore {
 public:
  struct Options {
    PasswordLimits password_limits = PasswordLimits::Interactive();
    std::int64_t token_ttl_s = 12 * 3600;
  };
  static ApiResult<std::unique_ptr<AccountStore>> Create(storage::Pool& pool, Options options,
                                                         Clock clock);

  // Names: 1..64 of letters, digits, '.', '_', '-'; passwords 8..256 bytes.
  ApiResult<Account> CreateAccount(const std::string& name, const std::string& password, Role role,
                                   const std::string& display_name);
  struct Login {
    std::string token;
    std::int64_t expires_unix = 0;
    Account account;
  };
  // UNAUTHENTICATED for a wrong name or password (the same message for both); RESOURCE_EXHAUSTED
  // while the growing delay after repeated failures for that name runs, while another check of
  // a password for that name is under way, or when the server checks too many at once.
  ApiResult<Login> LogIn(const std::string& name, const std::string& password)
      ABSL_LOCKS_EXCLUDED(check_mu_);
  ApiResult<Caller> Authenticate(const std::string& token);
  ApiStatus LogOut(const Caller& caller);
  // Also ends every other log-in of the account. A wrong old password counts as a failed log-in
  // of the account's name (the same growing delay).
  ApiStatus ChangePassword(const Caller& caller, const std::string& old_password,
                           const std::string& new_password) ABSL_LOCKS_EXCLUDED(check_mu_);
  ApiResult<Account> GetAccount(std::int64_t id);
  ApiResult<Account> GetAccountByName(const std::string& name);
  // therapist_id set: only that therapist's patients.
  ApiResult<std::vector<Account>> ListAccounts(std::optional<Role> role, const std::string& name,
                                               std::optional<std::int64_t> therapist_id);
  ApiStatus SetAssignment(std::int64_t therapist_id, std::int64_t patient_id, bool assigned);
  ApiResult<bool> IsAssigned(std::int64_t therapist_id, std::int64_t patient_id);
  // The token (by its hash) still logs in `account_id`: not logged out, not expired.
  ApiResult<bool> TokenAlive(const std::string& token_hash, std::int64_t account_id);

 private:
  AccountStore(storage::Pool& pool, Options options, Clock clock, std::string dummy_hash);
  std::int64_t Now() const { return clock_(); }

  // Password checks (LogIn, ChangePassword). One at a time per name: guesses sent in parallel
  // would otherwise all pass the failure delay before the first failure is counted. And a bounded
  // number at once: each takes Argon2id's memory (64 MiB with the interactive limits).
  // Names with an account take the bounded Argon2 slots; names without one a pool of their own
  // that costs no hashing, so a flood of made-up names cannot keep real log-ins out.
  // (Per replica: across replicas the delay is what holds, docs/storage.md.)
  class PasswordCheck;
  ApiStatus BeginPasswordCheck(const std::string& name, bool known)
      ABSL_LOCKS_EXCLUDED(check_mu_);
  void EndPasswordCheck(const std::string& name, bool known) ABSL_LOCKS_EXCLUDED(check_mu_);
  // RESOURCE_EXHAUSTED while the delay after `name`'s failures runs.
  ApiStatus CheckLoginDelay(const std::string& name);
  // Counts a failed password for `name` (`known`: it has an account).
  ApiStatus CountFailure(const std::string& name, bool known);

  storage::Pool& pool_;
  const Options options_;
  const Clock clock_;
  const std::string dummy_hash_;  // verified against for unknown names, so both cost the same
  std::chrono::nanoseconds check_duration_{0};  // what one check takes here
  std::atomic<std::int64_t> unknown_failures_since_prune_{0};

  Mutex check_mu_;
  CondVar check_done_;
  // Names whose password is being checked.
  std::set<std::string> checking_ ABSL_GUARDED_BY(check_mu_);
  int checks_running_ ABSL_GUARDED_BY(check_mu_) = 0;  // Argon2 checks of names with an account
  int unknown_running_ ABSL_GUARDED_BY(check_mu_) = 0;  // answers for names without one
};

// Shared checks of untrusted input.
ApiStatus ValidateAccountName(const std::string& name, const char* what);
ApiStatus ValidatePassword(const std::string& password, const char* what);

}  // namespace emotion::server
