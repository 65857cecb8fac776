// This replica's leases on the sessions it runs, when several replicas share one database
// (docs/server.md, "Replicas"; the rows are lease_store.h's). The one place that knows this
// replica's owner name: it takes a session's lease before the session is loaded here, renews
// every lease it holds each `renew` on a thread of its own, gives back the leases of sessions
// this replica no longer uses, and tells the sessions' holder (the hub) which of its sessions
// another replica holds now. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "emotion/mutex.h"
#include "server/metrics/server_metrics.h"
#include "server/model/api_status.h"
#include "server/store/lease_store.h"

namespace emotion::server {

class LeaseKeeper {
 public:
  struct Options {
    std::string owner;                      // LeaseOwner: this replica
    std::chrono::milliseconds ttl{5000};    // how long a lease lasts
    std::chrono::milliseconds renew{1000};  // how often they are renewed
  };
  // What the keeper asks of the sessions' holder, on the keeper's thread, with no lock of the
  // keeper's held but the one around giving leases back (InUse).
  struct Running {
    std::int64_t session_id = 0;
    std::uint64_t load = 0;  // which loading of it (the holder's count), passed back as it is
  };
  class Sessions {
   public:
    virtual ~Sessions() = default;
    // The sessions running here now; each had its lease taken.
    virtual std::vector<Running> RunningNow() = 0;
    // A session of RunningNow(), taken before a renewal, that the renewal no longer holds.
    virtual void NotOurs(const Running& session) = 0;
    // Running here, or being loaded: its lease is kept.
    virtual bool InUse(std::int64_t session_id) = 0;
  };

  // `metrics` (may be null) counts renewals and takeovers; it and `sessions` outlive the keeper.
  LeaseKeeper(LeaseStore& leases, Options options, Sessions& sessions, ServerMetrics* metrics);
  ~LeaseKeeper();  // Stop()
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;

  // Starts renewing. Once.
  void Start();
  // Stops renewing and waits for the thread. Idempotent.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

  const std::string& owner() const { return options_.owner; }
  // Takes the session's lease for this replica (it may have lapsed at another's: a takeover, said
  // in the log), or says who holds it: UNAVAILABLE with `*elsewhere` set to its address.
  ApiStatus Take(std::int64_t session_id, std::string* elsewhere)
      ABSL_LOCKS_EXCLUDED(give_back_mu_);
  // Whether the leases were renewed less than a lease's time before `now`: if not, another
  // replica may take any of them, and this one must not run them (a renewal can hang).
  bool Vouched(std::chrono::steady_clock::time_point now) const;

 private:
  void Run() ABSL_LOCKS_EXCLUDED(mu_, give_back_mu_);
  // One renewal and what follows from it.
  void RenewOnce() ABSL_LOCKS_EXCLUDED(give_back_mu_);

  LeaseStore& leases_;
  const Options options_;
  Sessions& sessions_;
  ServerMetrics* const metrics_;
  // Held while a lease is taken or given back, so that giving back the lease of a session no
  // longer in use cannot undo a Take for a Load that is under way.
  Mutex give_back_mu_;
  Mutex mu_;
  CondVar wake_;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  // Steady clock, ms: when the leases were last renewed (Start counts as one).
  std::atomic<std::int64_t> renewed_ms_{0};
  std::thread thread_;
};

}  // namespace emotion::server
