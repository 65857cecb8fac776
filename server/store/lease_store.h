// Session leases: which server replica runs a live session now (docs/server.md, "Replicas").
// A lease is two columns of the session's row (migration 3): its owner and when it expires, in
// Unix milliseconds by the owner's clock. A replica takes the lease of a session it loads, renews
// all of its leases every second, and gives them back when it stops; the lease of a replica that
// died expires and the next replica to load the session takes it. The IngestWriter stores frames
// only of the sessions whose row names it as owner (ingest_writer.h), so a replica that lost a
// lease cannot store frames behind the new owner's back. Thread-safe.
//
// No lease operation waits long for a session row another transaction holds (a replica stalled
// mid-commit, an operator's open transaction): taking a lease waits kTakeLockWait and then
// answers UNAVAILABLE, renewing and the other updates of many rows wait kRowLockWait a row and
// leave a busy row for the next round, so one locked row never stops the renewals that keep a
// replica's other sessions (docs/server.md, "Replicas").
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

// A replica's name in the owner column: the address clients reach it at, '#', and an id of the
// running process, so that a replica restarted at the same address does not take its dead
// predecessor's leases for its own.
std::string LeaseOwner(const std::string& address, const std::string& instance);
// The address part of an owner ("" for a malformed one).
std::string LeaseAddress(const std::string& owner);

inline constexpr std::chrono::milliseconds kTakeLockWait{1000};
inline constexpr std::chrono::milliseconds kRowLockWait{250};

class LeaseStore {
 public:
  explicit LeaseStore(storage::Pool& pool) : pool_(pool) {}

  struct Taken {
    bool ours = false;
    std::string owner;  // the holder when not ours; the one before when taken over
    // Ours now, from another replica whose lease had expired (and an active session taken is
    // interrupted now: no agent streams to it here yet).
    bool taken_over = false;
  };
  // Takes the lease of an open session that no other replica holds, or renews ours, until
  // `expires_ms`. NOT_FOUND for an unknown session; a session that is over is left as it is
  // (ours, nothing to run); UNAVAILABLE when its row stays locked for kTakeLockWait.
  ApiResult<Taken> Take(std::int64_t session_id, const std::string& owner, std::int64_t now_ms,
                        std::int64_t expires_ms);
  // Who holds the session's lease now ("" when no one, or the lease expired).
  ApiResult<std::string> Holder(std::int64_t session_id, std::int64_t now_ms);
  // Renews every lease `owner` holds on an open session: the ids of those sessions, with those
  // whose row another transaction held (renewed next round; still ours meanwhile).
  ApiResult<std::vector<std::int64_t>> Renew(const std::string& owner, std::int64_t expires_ms);
  // Gives one lease back (nothing if it is not ours).
  ApiStatus Release(std::int64_t session_id, const std::string& owner);
  // Gives all of `owner`'s leases back (the replica stops).
  ApiStatus ReleaseAll(const std::string& owner);
  // Active sessions become interrupted: with `owner` "" (a server starting) those that no live
  // replica holds (no owner, or an expired lease); else those `owner` holds (a replica stopping).
  ApiStatus InterruptUnheld(const std::string& owner, std::int64_t now_ms);

 private:
  storage::Pool& pool_;
};

// Unix milliseconds now, by this machine's clock.
std::int64_t NowMs();

}  // namespace emotion::server
