// The server's records in SQLite, for the request paths: accounts and tokens, assignments,
// routines, sessions, feedback and stored takes. Thread-safe: one connection behind a mutex
// (password hashing, the slow part, runs outside it). Take frames are written by the IngestWriter
// on its own connection (ingest_writer.h); this class only reads them.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "api_status.h"
#include "credentials.h"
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
    bool synchronous_full = false;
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
                                   const std::string& display_name);
  struct Login {
    std::string token;
    std::int64_t expires_unix = 0;
    Account account;
  };
  // UNAUTHENTICATED for a wrong name or password (the same message for both); RESOURCE_EXHAUSTED
  // while the growing delay after repeated failures for that name runs, while another check of
  // a password for that name is under way, or when the server checks too many at once.
  ApiResult<Login> LogIn(const std::string& name, const std::string& password);
  ApiResult<Caller> Authenticate(const std::string& token);
  ApiStatus LogOut(const Caller& caller);
  // Also ends every other log-in of the account. A wrong old password counts as a failed log-in
  // of the account's name (the same growing delay).
  ApiStatus ChangePassword(const Caller& caller, const std::string& old_password,
                           const std::string& new_password);
  ApiResult<Account> GetAccount(std::int64_t id);
  ApiResult<Account> GetAccountByName(const std::string& name);
  // therapist_id set: only that therapist's patients.
  ApiResult<std::vector<Account>> ListAccounts(std::optional<Role> role,
                                               const std::string& name,
                                               std::optional<std::int64_t> therapist_id);
  ApiStatus SetAssignment(std::int64_t therapist_id, std::int64_t patient_id, bool assigned);
  ApiResult<bool> IsAssigned(std::int64_t therapist_id, std::int64_t patient_id);

  // Routines.
  ApiResult<std::vector<RoutineRecord>> ListRoutines(std::optional<std::int64_t> patient_id);
  ApiResult<RoutineRecord> GetRoutine(const std::string& id);
  ApiStatus AddRoutine(const RoutineRecord& routine, std::optional<std::int64_t> uploaded_by);
  ApiStatus AssignRoutine(std::int64_t patient_id, const std::string& routine_id,
                          std::int64_t assigned_by);

  // Sessions.
  ApiResult<SessionRecord> CreateSession(std::int64_t patient_id, const std::string& routine_id,
                                         SessionMode mode, std::int64_t started_by,
                                         std::int64_t source_session_id);
  ApiResult<SessionRecord> GetSession(std::int64_t id);
  // The patient's newest session that is active or interrupted.
  ApiResult<SessionRecord> CurrentSession(std::int64_t patient_id);
  ApiResult<std::vector<SessionRecord>> ListSessions(std::int64_t patient_id);
  ApiStatus SetSessionState(std::int64_t id, SessionState state);
  // Every active session becomes interrupted (at start, and when the server stops).
  ApiStatus InterruptActiveSessions();
  // Stores the feedback and marks the session finished, in one transaction.
  ApiStatus FinishSession(std::int64_t id, const FeedbackRecord& feedback);
  ApiResult<FeedbackRecord> GetFeedback(std::int64_t session_id);
  ApiResult<std::vector<ProgressRecord>> Progress(std::int64_t patient_id,
                                                  const std::string& routine_id);
  // Frames with sequence > after_sequence, at most max_frames (0: all), in sequence order.
  ApiResult<std::vector<StoredFrame>> ReadTake(std::int64_t session_id,
                                               std::uint64_t after_sequence,
                                               std::size_t max_frames);

 private:
  Store(std::unique_ptr<storage::Database> db, Options options, std::string dummy_hash);
  ApiResult<Account> OneAccount(storage::Statement& stmt, const std::string& what);
  std::mutex mu_;
  std::unique_ptr<storage::Database> db_;
  Options options_;
  std::string dummy_hash_;  // verified against for unknown names, so both cost the same time

  // Password checks (LogIn, ChangePassword). One at a time per name: guesses sent in parallel
  // would otherwise all pass the failure delay before the first failure is counted. And a bounded
  // number at once: each takes Argon2id's memory (64 MiB with the interactive limits).
  class PasswordCheck;
  ApiStatus BeginPasswordCheck(const std::string& name);
  void EndPasswordCheck(const std::string& name);
  // RESOURCE_EXHAUSTED while the delay after `name`'s failures runs. mu_ held.
  ApiStatus CheckLoginDelay(const std::string& name);
  // Counts a failed password for `name`. mu_ held.
  ApiStatus CountFailure(const std::string& name);
  std::mutex check_mu_;
  std::condition_variable check_done_;
  std::set<std::string> checking_;  // names whose password is being checked
  int checks_running_ = 0;
};

// Shared checks of untrusted input.
ApiStatus ValidateAccountName(const std::string& name, const char* what);
ApiStatus ValidatePassword(const std::string& password, const char* what);

}  // namespace emotion::server
