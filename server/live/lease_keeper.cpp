#include "server/live/lease_keeper.h"

#include <set>

#include "ops/log.h"

namespace emotion::server {
namespace {

std::int64_t SteadyMs(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
}

}  // namespace

LeaseKeeper::LeaseKeeper(LeaseStore& leases, Options options, Sessions& sessions,
                         ServerMetrics* metrics)
    : leases_(leases), options_(std::move(options)), sessions_(sessions), metrics_(metrics) {}

LeaseKeeper::~LeaseKeeper() { Stop(); }

void LeaseKeeper::Start() {
  renewed_ms_ = SteadyMs(std::chrono::steady_clock::now());
  thread_ = std::thread([this] { Run(); });
}

void LeaseKeeper::Stop() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
  }
  wake_.NotifyAll();
  if (thread_.joinable()) thread_.join();
}

bool LeaseKeeper::Vouched(std::chrono::steady_clock::time_point now) const {
  return SteadyMs(now) - renewed_ms_.load() <= options_.ttl.count();
}

ApiStatus LeaseKeeper::Take(std::int64_t session_id, std::string* elsewhere) {
  MutexLock lock(give_back_mu_);
  const std::int64_t now = NowMs();
  auto taken = leases_.Take(session_id, options_.owner, now, now + options_.ttl.count());
  if (!taken.ok()) return taken.status();
  if (taken->ours) {
    if (taken->taken_over) {
      if (metrics_) metrics_->Takeover();
      ops::Log(
          ops::Severity::kNotice, "lease_taken_over",
          "took session " + std::to_string(session_id) + " over from " + LeaseAddress(taken->owner),
          {{"session", std::to_string(session_id)}, {"replica", LeaseAddress(taken->owner)}});
    }
    return ApiStatus::Ok();
  }
  const std::string address = LeaseAddress(taken->owner);
  if (elsewhere) *elsewhere = address;
  return ApiStatus::Unavailable("session " + std::to_string(session_id) + " runs on replica " +
                                (address.empty() ? std::string("another replica") : address) +
                                " now: connect there");
}

void LeaseKeeper::Run() {
  for (;;) {
    {
      MutexLock lock(mu_);
      wake_.WaitFor(lock, options_.renew,
                    [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
      if (stopping_) return;
    }
    RenewOnce();
  }
}

void LeaseKeeper::RenewOnce() {
  // Before the renewal: all of these had their lease taken.
  const std::vector<Running> running = sessions_.RunningNow();
  const auto now = std::chrono::steady_clock::now();
  auto held = leases_.Renew(options_.owner, NowMs() + options_.ttl.count());
  if (metrics_) metrics_->LeaseRenewal(held.ok());
  if (!held.ok()) {
    // Once that lasts longer than a lease, Vouched says so and the hub drops every session.
    ops::Log(ops::Severity::kError, "lease_renew_failed",
             "renewing the session leases failed: " + held.status().message(),
             {{"replica", options_.owner}});
    return;
  }
  renewed_ms_ = SteadyMs(now);
  const std::set<std::int64_t> ours(held->begin(), held->end());
  for (const Running& r : running) {
    if (!ours.contains(r.session_id)) sessions_.NotOurs(r);
  }
  // The leases of sessions this replica forgot (nothing used them any more) go back.
  MutexLock lock(give_back_mu_);
  for (std::int64_t id : ours) {
    if (sessions_.InUse(id)) continue;
    if (ApiStatus s = leases_.Release(id, options_.owner); !s.ok()) break;  // the next round
  }
}

}  // namespace emotion::server
