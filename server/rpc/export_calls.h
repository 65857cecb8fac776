// The exports running (History.ExportTake and ExportTakeStream): each holds a thread of gRPC's
// pool and a database connection while it runs, so they are bounded for the server and for each
// account, and each ends (its call cancelled) once it makes no progress for a while (a client
// that stopped reading) or once the stream guard finds its log-in or permission gone
// (docs/server.md, "Limits").
#pragma once

#include <grpcpp/server_context.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <thread>

#include "emotion/mutex.h"
#include "server/model/api_status.h"
#include "server/rpc/stream_guard.h"

namespace emotion::server {

class ExportCalls {
 public:
  struct Options {
    std::size_t max_running = 8;
    std::size_t max_per_account = 2;
    // An export whose client took no piece for this long is cancelled.
    std::chrono::milliseconds stall_timeout{30000};
  };
  ExportCalls(Options options, StreamGuard& guard);
  ~ExportCalls();  // stops the watch over stalls
  ExportCalls(const ExportCalls&) = delete;
  ExportCalls& operator=(const ExportCalls&) = delete;

  struct State;
  // One running export, until it goes out of scope.
  class Call {
   public:
    ~Call();
    Call(const Call&) = delete;
    Call& operator=(const Call&) = delete;
    // A piece went out: the stall clock starts again.
    void Progress();
    // Why the call was cancelled (revoked, stalled), or OK.
    ApiStatus why() const;

   private:
    friend class ExportCalls;
    Call(ExportCalls& calls, std::shared_ptr<State> state, std::uint64_t ticket)
        : calls_(calls), state_(std::move(state)), ticket_(ticket) {}
    ExportCalls& calls_;
    std::shared_ptr<State> state_;
    std::uint64_t ticket_;
  };

  // RESOURCE_EXHAUSTED when max_running exports run, when the account runs max_per_account, or
  // when the stream guard counts the account's streams full.
  ApiResult<std::unique_ptr<Call>> Begin(grpc::ServerContext& context, StreamGrant grant)
      ABSL_LOCKS_EXCLUDED(mu_);
  std::size_t running() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  void End(const std::shared_ptr<State>& state, std::uint64_t ticket) ABSL_LOCKS_EXCLUDED(mu_);
  void WatchStalls() ABSL_LOCKS_EXCLUDED(mu_);

  const Options options_;
  StreamGuard& guard_;
  mutable Mutex mu_;
  CondVar stop_;
  std::map<State*, std::shared_ptr<State>> running_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread watcher_;
};

}  // namespace emotion::server
