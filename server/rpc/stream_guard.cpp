#include "server/rpc/stream_guard.h"

#include <vector>

#include "server/store/store.h"

namespace emotion::server {

StreamGuard::StreamGuard(Store& store, std::chrono::milliseconds interval,
                         std::size_t max_per_account)
    : store_(store), interval_(interval), max_per_account_(max_per_account) {}

StreamGuard::~StreamGuard() { Stop(); }

void StreamGuard::Start() {
  thread_ = std::thread([this] { Run(); });
}

void StreamGuard::Stop() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
  }
  wake_.NotifyAll();
  if (thread_.joinable()) thread_.join();
}

ApiResult<std::uint64_t> StreamGuard::Add(StreamGrant grant, Revoke revoke) {
  MutexLock lock(mu_);
  std::size_t held = 0;
  for (const auto& [ticket, entry] : entries_) held += entry.grant.account_id == grant.account_id;
  if (held >= max_per_account_) {
    return ApiStatus::ResourceExhausted("this account has " + std::to_string(held) +
                                        " streams open, the most it may; end one first");
  }
  const std::uint64_t ticket = next_ticket_++;
  entries_.emplace(ticket, Entry{std::move(grant), std::move(revoke)});
  return ticket;
}

void StreamGuard::Remove(std::uint64_t ticket) {
  MutexLock lock(mu_);
  entries_.erase(ticket);
}

std::size_t StreamGuard::size() const {
  MutexLock lock(mu_);
  return entries_.size();
}

void StreamGuard::Run() {
  MutexLock lock(mu_);
  while (!stopping_) {
    wake_.WaitFor(lock, interval_, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
    if (stopping_) return;
    lock.Unlock();
    CheckNow();
    lock.Lock();
  }
}

void StreamGuard::CheckNow() {
  std::vector<std::pair<std::uint64_t, StreamGrant>> grants;
  {
    MutexLock lock(mu_);
    for (const auto& [ticket, entry] : entries_) grants.emplace_back(ticket, entry.grant);
  }
  // One query per token and per therapist-patient pair a round, however many streams share it.
  std::map<std::string, bool> tokens;
  std::map<std::pair<std::int64_t, std::int64_t>, bool> assigned;
  std::vector<std::pair<Revoke, ApiStatus>> revoked;
  for (const auto& [ticket, grant] : grants) {
    ApiStatus why = Check(grant, tokens, assigned);
    if (why.ok()) continue;
    MutexLock lock(mu_);
    auto it = entries_.find(ticket);
    if (it == entries_.end()) continue;  // ended meanwhile
    revoked.emplace_back(std::move(it->second.revoke), std::move(why));
    entries_.erase(it);
  }
  for (auto& [revoke, why] : revoked) revoke(why);
}

ApiStatus StreamGuard::Check(const StreamGrant& grant, std::map<std::string, bool>& tokens,
                             std::map<std::pair<std::int64_t, std::int64_t>, bool>& assigned) {
  auto token = tokens.find(grant.token_hash);
  if (token == tokens.end()) {
    auto alive = store_.accounts().TokenAlive(grant.token_hash, grant.account_id);
    // A database that cannot answer now is no reason to cut anyone off: ask again next round.
    if (!alive.ok()) return ApiStatus::Ok();
    token = tokens.emplace(grant.token_hash, *alive).first;
  }
  if (!token->second) {
    return ApiStatus::Unauthenticated(
        "the log-in this stream was opened with has ended (logged out, expired, or the password "
        "changed): log in again");
  }
  if (grant.role != Role::kTherapist || grant.account_id == grant.patient_id)
    return ApiStatus::Ok();
  const auto pair = std::make_pair(grant.account_id, grant.patient_id);
  auto it = assigned.find(pair);
  if (it == assigned.end()) {
    auto is = store_.accounts().IsAssigned(grant.account_id, grant.patient_id);
    if (!is.ok()) return ApiStatus::Ok();
    it = assigned.emplace(pair, *is).first;
  }
  if (!it->second) {
    return ApiStatus::PermissionDenied("you are no longer this patient's therapist");
  }
  return ApiStatus::Ok();
}

}  // namespace emotion::server
