// Accounts, their log-in tokens, the growing delay after failed log-ins, and which therapist looks
// after which player. Thread-safe; every call borrows a connection from the pool (password
// hashing, the slow part, holds none). The database is the source of truth for the delay and the
// tokens, so replicas that share it agree (docs/storage.md).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "emotion/mutex.h"
#include "server/model/api_status.h"
#include "server/model/model.h"
#include "server/store/credentials.h"

namespace emotion::storage {
class Pool;
class Statement;
}  // namespace emotion::storage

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
                                   const std::string& display_name, const std::string& source = "");
  struct Login {
    std::string token;
    std::int64_t expires_unix = 0;
    Account account;
  };
  // UNAUTHENTICATED for a wrong name or password (the same message for both); RESOURCE_EXHAUSTED
  // while the growing delay after repeated failures for that name runs, while another check of
  // a password for that name is under way, when `source` has too many checks waiting, or when the
  // server checks too many at once. `source` is who asks (the caller's address, PeerSource).
  ApiResult<Login> LogIn(const std::string& name, const std::string& password,
                         const std::string& source = "") ABSL_LOCKS_EXCLUDED(check_mu_);
  ApiResult<Caller> Authenticate(const std::string& token);
  ApiStatus LogOut(const Caller& caller);
  // Also ends every other log-in of the account. A wrong old password counts as a failed log-in
  // of the account's name (the same growing delay).
  ApiStatus ChangePassword(const Caller& caller, const std::string& old_password,
                           const std::string& new_password, const std::string& source = "")
      ABSL_LOCKS_EXCLUDED(check_mu_);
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

  // Password checks (LogIn, ChangePassword, and the hashing of CreateAccount). One at a time per
  // name: guesses sent in parallel would otherwise all pass the failure delay before the first
  // failure is counted. A bounded number at once: each takes Argon2id's memory (64 MiB with the
  // interactive limits). Names without an account are checked against a dummy hash through the
  // same slots, so neither the answer's time nor the wait for a slot tells which names exist.
  // Slots go to the waiting source with the fewest checks running (then the longest waiting),
  // and each source may have only a few checks running or waiting: one address flooding with
  // made-up names gets its share and no more (docs/server.md, "Security").
  // (Per replica: across replicas the delay is what holds, docs/storage.md.)
  class PasswordCheck;
  ApiStatus BeginPasswordCheck(const std::string& name, const std::string& source)
      ABSL_LOCKS_EXCLUDED(check_mu_);
  void EndPasswordCheck(const std::string& name, const std::string& source)
      ABSL_LOCKS_EXCLUDED(check_mu_);
  // Whether `ticket` is the waiter the next free slot goes to.
  bool NextInLine(std::uint64_t ticket) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(check_mu_);
  // RESOURCE_EXHAUSTED while the delay after `name`'s failures runs.
  ApiStatus CheckLoginDelay(const std::string& name);
  // Counts a failed password for `name` (`known`: it has an account).
  ApiStatus CountFailure(const std::string& name, bool known);

  storage::Pool& pool_;
  const Options options_;
  const Clock clock_;
  const std::string dummy_hash_;  // verified against for unknown names, so both cost the same
  std::atomic<std::int64_t> unknown_failures_since_prune_{0};

  struct Waiter {
    std::uint64_t ticket;
    std::string source;
  };
  struct SourceChecks {
    int running = 0;
    int admitted = 0;  // running or waiting
  };
  Mutex check_mu_;
  CondVar check_changed_;
  // Names whose password is being checked or waits for its check.
  std::set<std::string> checking_ ABSL_GUARDED_BY(check_mu_);
  int checks_running_ ABSL_GUARDED_BY(check_mu_) = 0;
  std::vector<Waiter> waiting_ ABSL_GUARDED_BY(check_mu_);  // in the order they came
  std::map<std::string, SourceChecks> sources_ ABSL_GUARDED_BY(check_mu_);  // only those with some
  std::uint64_t next_ticket_ ABSL_GUARDED_BY(check_mu_) = 0;
};

// Shared checks of untrusted input.
ApiStatus ValidateAccountName(const std::string& name, const char* what);
ApiStatus ValidatePassword(const std::string& password, const char* what);

}  // namespace emotion::server
