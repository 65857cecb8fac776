// Streams end when what allowed them ends (issue 13): a log-out, a token that expires, a password
// change (which logs out the account's other tokens) or an unassigned therapist. Every Ingest and
// Watch stream registers who opened it; a thread of its own checks every grant against the
// database a few times a second and ends the streams whose grant no longer holds, so an open
// stream never outlives its permission by more than about `interval` plus a query. The database is
// the source of truth, so a change made through another connection (or, later, another replica)
// counts the same.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <thread>

#include "emotion/mutex.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::server {

class Store;

// Who opened a stream, and whose session it is of.
struct StreamGrant {
  std::string token_hash;
  std::int64_t account_id = 0;
  Role role = Role::kPlayer;
  std::int64_t patient_id = 0;
};

class StreamGuard {
 public:
  // Ends one stream with the status given (UNAUTHENTICATED or PERMISSION_DENIED). Called on the
  // guard's thread, without its lock, at most once; it must be safe after the stream has ended.
  using Revoke = std::function<void(const ApiStatus&)>;

  // `max_per_account`: streams one account may hold open at once (agents and watchers).
  StreamGuard(Store& store, std::chrono::milliseconds interval, std::size_t max_per_account);
  ~StreamGuard();  // Stop()
  StreamGuard(const StreamGuard&) = delete;
  StreamGuard& operator=(const StreamGuard&) = delete;

  void Start();
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);  // no more checks; idempotent

  // A stream opens; the ticket removes it when it ends. RESOURCE_EXHAUSTED when the account
  // already holds max_per_account streams.
  ApiResult<std::uint64_t> Add(StreamGrant grant, Revoke revoke) ABSL_LOCKS_EXCLUDED(mu_);
  void Remove(std::uint64_t ticket) ABSL_LOCKS_EXCLUDED(mu_);
  std::size_t size() const ABSL_LOCKS_EXCLUDED(mu_);

  // One round of checks now, on the caller's thread (the thread's loop does the same).
  void CheckNow() ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Entry {
    StreamGrant grant;
    Revoke revoke;
  };
  void Run() ABSL_LOCKS_EXCLUDED(mu_);
  // The reason the grant no longer holds, or OK.
  ApiStatus Check(const StreamGrant& grant, std::map<std::string, bool>& tokens,
                  std::map<std::pair<std::int64_t, std::int64_t>, bool>& assigned)
      ABSL_LOCKS_EXCLUDED(mu_);

  Store& store_;
  const std::chrono::milliseconds interval_;
  const std::size_t max_per_account_;
  mutable Mutex mu_;
  CondVar wake_;
  std::map<std::uint64_t, Entry> entries_ ABSL_GUARDED_BY(mu_);
  std::uint64_t next_ticket_ ABSL_GUARDED_BY(mu_) = 1;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace emotion::server
