#include "server/rpc/export_calls.h"

#include <algorithm>
#include <atomic>
#include <string>

namespace emotion::server {

using SteadyClock = std::chrono::steady_clock;

// What the export's handler, the stall watch and the stream guard share. The guard may revoke
// after the call ended: then there is no context any more and nothing to cancel.
struct ExportCalls::State {
  explicit State(grpc::ServerContext* c, std::int64_t account) : context(c), account_id(account) {}
  void Cancel(const ApiStatus& reason) ABSL_LOCKS_EXCLUDED(mu) {
    MutexLock lock(mu);
    if (context == nullptr || !why.ok()) return;
    why = reason;
    context->TryCancel();
  }
  mutable Mutex mu;
  grpc::ServerContext* context ABSL_GUARDED_BY(mu);
  ApiStatus why ABSL_GUARDED_BY(mu);
  const std::int64_t account_id;
  std::atomic<SteadyClock::rep> last_progress{SteadyClock::now().time_since_epoch().count()};
};

ExportCalls::ExportCalls(Options options, StreamGuard& guard)
    : options_(options), guard_(guard), watcher_([this] { WatchStalls(); }) {}

ExportCalls::~ExportCalls() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
  }
  stop_.NotifyAll();
  watcher_.join();
}

ApiResult<std::unique_ptr<ExportCalls::Call>> ExportCalls::Begin(grpc::ServerContext& context,
                                                                 StreamGrant grant) {
  auto state = std::make_shared<State>(&context, grant.account_id);
  {
    MutexLock lock(mu_);
    if (running_.size() >= options_.max_running) {
      return ApiStatus::ResourceExhausted("more than " + std::to_string(options_.max_running) +
                                          " exports are running; try again shortly");
    }
    const auto own = std::count_if(running_.begin(), running_.end(), [&](const auto& r) {
      return r.second->account_id == grant.account_id;
    });
    if (static_cast<std::size_t>(own) >= options_.max_per_account) {
      return ApiStatus::ResourceExhausted("you have " + std::to_string(own) +
                                          " exports running, the most one account may; wait for "
                                          "one to finish");
    }
    running_.emplace(state.get(), state);
  }
  auto ticket = guard_.Add(std::move(grant), [state](const ApiStatus& why) { state->Cancel(why); });
  if (!ticket.ok()) {
    MutexLock lock(mu_);
    running_.erase(state.get());
    return ticket.status();
  }
  return std::unique_ptr<Call>(new Call(*this, std::move(state), *ticket));
}

std::size_t ExportCalls::running() const {
  MutexLock lock(mu_);
  return running_.size();
}

void ExportCalls::End(const std::shared_ptr<State>& state, std::uint64_t ticket) {
  {
    MutexLock lock(state->mu);
    state->context = nullptr;  // the call is over: nothing more to cancel
  }
  guard_.Remove(ticket);
  MutexLock lock(mu_);
  running_.erase(state.get());
}

void ExportCalls::WatchStalls() {
  MutexLock lock(mu_);
  const auto every =
      std::min<SteadyClock::duration>(std::chrono::seconds(1), options_.stall_timeout / 4);
  while (!stopping_) {
    stop_.WaitFor(lock, every, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
    const SteadyClock::rep now = SteadyClock::now().time_since_epoch().count();
    for (const auto& [key, state] : running_) {
      if (now - state->last_progress.load() >
          SteadyClock::duration(options_.stall_timeout).count()) {
        state->Cancel(ApiStatus::Unavailable("the export was ended: its client took nothing for " +
                                             std::to_string(options_.stall_timeout.count() / 1000) +
                                             " s"));
      }
    }
  }
}

ExportCalls::Call::~Call() { calls_.End(state_, ticket_); }

void ExportCalls::Call::Progress() {
  state_->last_progress.store(SteadyClock::now().time_since_epoch().count());
}

ApiStatus ExportCalls::Call::why() const {
  MutexLock lock(state_->mu);
  return state_->why;
}

}  // namespace emotion::server
