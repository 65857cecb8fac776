// The server's records in SQLite, for the request paths: accounts and tokens, assignments,
// routines, sessions, feedback and stored takes. Thread-safe: one connection behind a mutex
// (password hashing, the slow part, runs outside it). Take frames are written by the IngestWriter
// on its own connection (ingest_writer.h); this class only reads them.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "api_status.h"
#include "credentials.h"
#include "emotion/mutex.h"
#include "emotion/take.h"
#include "model.h"

namespace emotion::storage {
class Database;
class Statement;
}

namespace emotion::server {

// A frame of a stored take with the agent's sequence number.
struct StoredFrame {
  std::uint64_t sequence = 0;
  Frame frame;
};

struct RoutineRecord {
  std::string id;
  std::string title;
  std::string source_text;  // empty in lists
  std::string expert_take;  // binary take file; empty in lists
};

struct FeedbackRecord {
  std::string json;
  std::string table;
  double score = 0, pose_score = 0, timing_score = 0, smoothness_score = 0;
};

struct ProgressRecord {
  std::int64_t session_id = 0;
  std::int64_t started_unix = 0;
  std::string routine_id;
  FeedbackRecord feedback;  // json and table left empty
};

class Store {
 public:
  struct Options {
    std::string path;
    bool synchronous_full = true;  // storage::Database::Options
    std::int64_t max_db_bytes = 0;
    PasswordLimits password_limits = PasswordLimits::Interactive();
    std::int64_t token_ttl_s = 12 * 3600;
    std::function<std::int64_t()> clock;  // Unix seconds; empty: the system clock
  };

  // Opens the file, applies the migrations, puts in the built-in routines that are missing and
  // marks sessions left active by a previous run as interrupted.
  static ApiResult<std::unique_ptr<Store>> Open(const Options& options);
  ~Store();

  std::int64_t Now() const;

  // Accounts. Names: 1..64 of letters, digits, '.', '_', '-'; passwords 8..256 bytes.
  ApiResult<Account> CreateAccount(const std::string& name, const std::string& password, Role role,
                                   const std::string& display_name) ABSL_LOCKS_EXCLUDED(mu_);
  struct Login {
    std::string token;
    std::int64_t expires_unix = 0;
    Account account;
  };
  // UNAUTHENTICATED for a wrong name or password (the same message for both); RESOURCE_EXHAUSTED
  // while the growing delay after repeated failures for that name runs, while another check of
  // a password for that name is under way, or when the server checks too many at once.
  ApiResult<Login> LogIn(const std::string& name, const std::string& password)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<Caller> Authenticate(const std::string& token) ABSL_LOCKS_EXCLUDED(mu_);
  ApiStatus LogOut(const Caller& caller) ABSL_LOCKS_EXCLUDED(mu_);
  // Also ends every other log-in of the account. A wrong old password counts as a failed log-in
  // of the account's name (the same growing delay).
  ApiStatus ChangePassword(const Caller& caller, const std::string& old_password,
                           const std::string& new_password) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<Account> GetAccount(std::int64_t id) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<Account> GetAccountByName(const std::string& name) ABSL_LOCKS_EXCLUDED(mu_);
  // therapist_id set: only that therapist's patients.
  ApiResult<std::vector<Account>> ListAccounts(std::optional<Role> role,
                                               const std::string& name,
                                               std::optional<std::int64_t> therapist_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiStatus SetAssignment(std::int64_t therapist_id, std::int64_t patient_id, bool assigned)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<bool> IsAssigned(std::int64_t therapist_id, std::int64_t patient_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  // The token (by its hash) still logs in `account_id`: not logged out, not expired.
  ApiResult<bool> TokenAlive(const std::string& token_hash, std::int64_t account_id)
      ABSL_LOCKS_EXCLUDED(mu_);

  // Routines.
  ApiResult<std::vector<RoutineRecord>> ListRoutines(std::optional<std::int64_t> patient_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<RoutineRecord> GetRoutine(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  ApiStatus AddRoutine(const RoutineRecord& routine, std::optional<std::int64_t> uploaded_by)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiStatus AssignRoutine(std::int64_t patient_id, const std::string& routine_id,
                          std::int64_t assigned_by) ABSL_LOCKS_EXCLUDED(mu_);

  // Sessions.
  ApiResult<SessionRecord> CreateSession(std::int64_t patient_id, const std::string& routine_id,
                                         SessionMode mode, std::int64_t started_by,
                                         std::int64_t source_session_id) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<SessionRecord> GetSession(std::int64_t id) ABSL_LOCKS_EXCLUDED(mu_);
  // The patient's newest session that is active or interrupted.
  ApiResult<SessionRecord> CurrentSession(std::int64_t patient_id) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<std::vector<SessionRecord>> ListSessions(std::int64_t patient_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  // What a patient holds in storage, for the quotas (SessionsService): sessions started at or
  // after `since_unix`, and frames stored over all sessions.
  struct PatientUsage {
    std::int64_t sessions_since = 0;
    std::int64_t stored_frames = 0;
  };
  ApiResult<PatientUsage> UsageOf(std::int64_t patient_id, std::int64_t since_unix)
      ABSL_LOCKS_EXCLUDED(mu_);
  ApiStatus SetSessionState(std::int64_t id, SessionState state) ABSL_LOCKS_EXCLUDED(mu_);
  // Every active session becomes interrupted (at start, and when the server stops).
  ApiStatus InterruptActiveSessions() ABSL_LOCKS_EXCLUDED(mu_);
  // Stores the feedback and marks the session finished, in one transaction.
  ApiStatus FinishSession(std::int64_t id, const FeedbackRecord& feedback) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<FeedbackRecord> GetFeedback(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);
  ApiResult<std::vector<ProgressRecord>> Progress(std::int64_t patient_id,
                                                  const std::string& routine_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Frames with sequence > after_sequence, at most max_frames (0: all), in sequence order.
  ApiResult<std::vector<StoredFrame>> ReadTake(std::int64_t session_id,
                                               std::uint64_t after_sequence,
                                               std::size_t max_frames) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  Store(std::unique_ptr<storage::Database> db, Options options, std::string dummy_hash);
  // Steps `stmt`, a statement of db_.
  ApiResult<Account> OneAccount(storage::Statement& stmt, const std::string& what)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  Mutex mu_;
  std::unique_ptr<storage::Database> db_ ABSL_PT_GUARDED_BY(mu_);
  Options options_;
  std::string dummy_hash_;  // verified against for unknown names, so both cost the same time

  // Password checks (LogIn, ChangePassword). One at a time per name: guesses sent in parallel
  // would otherwise all pass the failure delay before the first failure is counted. And a bounded
  // number at once: each takes Argon2id's memory (64 MiB with the interactive limits).
  // Names with an account take the bounded Argon2 slots; names without one a pool of their own
  // that costs no hashing, so a flood of made-up names cannot keep real log-ins out.
  class PasswordCheck;
  ApiStatus BeginPasswordCheck(const std::string& name, bool known)
      ABSL_LOCKS_EXCLUDED(check_mu_);
  void EndPasswordCheck(const std::string& name, bool known) ABSL_LOCKS_EXCLUDED(check_mu_);
  // RESOURCE_EXHAUSTED while the delay after `name`'s failures runs.
  ApiStatus CheckLoginDelay(const std::string& name) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Counts a failed password for `name` (`known`: it has an account).
  ApiStatus CountFailure(const std::string& name, bool known) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  Mutex check_mu_;
  CondVar check_done_;
  // Names whose password is being checked.
  std::set<std::string> checking_ ABSL_GUARDED_BY(check_mu_);
  int checks_running_ ABSL_GUARDED_BY(check_mu_) = 0;  // Argon2 checks of names with an account
  int unknown_running_ ABSL_GUARDED_BY(check_mu_) = 0;  // answers for names without one
  std::chrono::nanoseconds check_duration_{0};  // what one check takes here
  std::int64_t unknown_failures_since_prune_ ABSL_GUARDED_BY(mu_) = 0;
};

// Shared checks of untrusted input.
ApiStatus ValidateAccountName(const std::string& name, const char* what);
ApiStatus ValidatePassword(const std::string& password, const char* what);

}  // namespace emotion::server
