// A bare relay for the load generator's side-by-side runs (docs/benchmarks.md, "Batched streams"):
// the same protos and the same gRPC callback API as emotion-server, and nothing else. It passes
// each agent frame to the session's watchers and acks every tenth message: no storage, no coach,
// no checks beyond what it needs to route. What the server costs above this is the server's own
// work; what this costs is gRPC's and the kernel's.
//
//   bare_relay --port-file FILE     (listens on 127.0.0.1, any free port, written to FILE)
//
// Accounts.Register and Login accept anyone (the token is the name); Sessions.StartSession gives
// each call a new session id. A watcher that asks for a rate gets one event per ingest message
// (the newest frame of it, as a display at the batch rate); one that does not, an event a frame.
#include <grpcpp/grpcpp.h>

#include <csignal>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/mutex_checks.h"
#include "emotion/v1/sessions.grpc.pb.h"

namespace {

namespace v1 = emotion::v1;

// A watcher's stream: events queue up and go one write at a time. Shared: the ingest side may
// hold it while its stream ends.
class RelayWatcher final : public grpc::ServerWriteReactor<v1::WatchEvent> {
 public:
  explicit RelayWatcher(bool paced) : paced_(paced) {}
  bool paced() const { return paced_; }
  void Keep(std::shared_ptr<RelayWatcher> self) { self_ = std::move(self); }

  void Push(const v1::WatchEvent& event) {
    std::unique_lock lock(mu_);
    if (finished_ || cancelled_) return;
    if (writing_) {
      queued_.push_back(event);
      return;
    }
    writing_ = true;
    current_ = event;
    lock.unlock();
    StartWrite(&current_);
  }
  void OnWriteDone(bool ok) override {
    std::unique_lock lock(mu_);
    if (!ok || cancelled_) {
      writing_ = false;
      FinishLocked(lock);
      return;
    }
    if (queued_.empty()) {
      writing_ = false;
      return;
    }
    current_ = std::move(queued_.front());
    queued_.pop_front();
    lock.unlock();
    StartWrite(&current_);
  }
  void OnCancel() override {
    std::unique_lock lock(mu_);
    cancelled_ = true;
    if (!writing_) FinishLocked(lock);
  }
  void OnDone() override;

 private:
  void FinishLocked(std::unique_lock<std::mutex>& lock) {
    if (finished_) return;
    finished_ = true;
    lock.unlock();
    Finish(grpc::Status::OK);
  }
  const bool paced_;
  std::shared_ptr<RelayWatcher> self_;  // until OnDone
  std::mutex mu_;
  v1::WatchEvent current_;
  std::deque<v1::WatchEvent> queued_;
  bool writing_ = false;
  bool cancelled_ = false;
  bool finished_ = false;
};

// Sessions by id, each with its watchers.
struct Registry {
  std::mutex mu;
  std::int64_t next_session = 1;
  std::map<std::int64_t, std::vector<std::shared_ptr<RelayWatcher>>> watchers;

  void Remove(RelayWatcher* w) {
    std::lock_guard lock(mu);
    for (auto& [id, list] : watchers)
      std::erase_if(list, [w](const auto& p) { return p.get() == w; });
  }
  std::vector<std::shared_ptr<RelayWatcher>> Of(std::int64_t session) {
    std::lock_guard lock(mu);
    return watchers[session];
  }
};
Registry g_registry;

void RelayWatcher::OnDone() {
  g_registry.Remove(this);
  self_.reset();  // the last owner, unless an ingest stream still holds it for a moment
}

class RelayIngest final : public grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply> {
 public:
  RelayIngest() { StartRead(&message_); }

  void OnReadDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status::OK);
      return;
    }
    if (message_.has_hello()) {
      session_ = message_.hello().session_id();
      Reply([](v1::IngestReply& r) { r.mutable_ready()->set_accepts_batches(true); });
    } else if (message_.has_frame() || message_.has_frames()) {
      Relay();
      if (++messages_ % 10 == 0) {
        const std::uint64_t last = last_sequence_;
        Reply([last](v1::IngestReply& r) { r.mutable_ack()->set_durable_sequence(last); });
      }
    }
    StartRead(&message_);
  }
  void OnWriteDone(bool) override {
    std::unique_lock lock(mu_);
    if (queued_.empty()) {
      writing_ = false;
      return;
    }
    current_ = std::move(queued_.front());
    queued_.pop_front();
    lock.unlock();
    StartWrite(&current_);
  }
  void OnDone() override { delete this; }

 private:
  template <typename Fill>
  void Reply(Fill fill) {
    v1::IngestReply reply;
    fill(reply);
    std::unique_lock lock(mu_);
    if (writing_) {
      queued_.push_back(std::move(reply));
      return;
    }
    writing_ = true;
    current_ = std::move(reply);
    lock.unlock();
    StartWrite(&current_);
  }

  void Relay() {
    const auto watchers = g_registry.Of(session_);
    auto each = [&](const v1::PoseFrame& f, bool newest) {
      last_sequence_ = f.sequence();
      if (watchers.empty()) return;
      v1::WatchEvent event;
      event.set_session_time_s(f.sensor_time_s());
      *event.mutable_player() = f;
      for (const auto& w : watchers) {
        if (!w->paced() || newest) w->Push(event);
      }
    };
    if (message_.has_frame()) {
      each(message_.frame(), true);
      return;
    }
    const auto& frames = message_.frames().frames();
    for (int i = 0; i < frames.size(); ++i) each(frames[i], i + 1 == frames.size());
  }

  v1::IngestMessage message_;
  std::int64_t session_ = 0;
  std::uint64_t messages_ = 0;
  std::uint64_t last_sequence_ = 0;
  std::mutex mu_;
  v1::IngestReply current_;
  std::deque<v1::IngestReply> queued_;
  bool writing_ = false;
};

class RelaySessions final : public v1::Sessions::CallbackService {
  grpc::ServerUnaryReactor* StartSession(grpc::CallbackServerContext* ctx,
                                         const v1::StartSessionRequest*,
                                         v1::Session* out) override {
    {
      std::lock_guard lock(g_registry.mu);
      out->set_id(g_registry.next_session++);
    }
    out->set_mode(v1::SESSION_MODE_LIVE);
    auto* reactor = ctx->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }
  grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply>* Ingest(
      grpc::CallbackServerContext*) override {
    return new RelayIngest();
  }
  grpc::ServerWriteReactor<v1::WatchEvent>* Watch(grpc::CallbackServerContext*,
                                                  const v1::WatchRequest* request) override {
    auto w = std::make_shared<RelayWatcher>(request->max_event_rate_hz() > 0);
    w->Keep(w);
    {
      std::lock_guard lock(g_registry.mu);
      g_registry.watchers[request->session_id()].push_back(w);
    }
    v1::WatchEvent first;
    first.mutable_session()->set_id(request->session_id());
    w->Push(first);
    return w.get();
  }
};

class RelayAccounts final : public v1::Accounts::CallbackService {
  grpc::ServerUnaryReactor* Register(grpc::CallbackServerContext* ctx,
                                     const v1::RegisterRequest* req, v1::Account* out) override {
    out->set_name(req->name());
    auto* reactor = ctx->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }
  grpc::ServerUnaryReactor* Login(grpc::CallbackServerContext* ctx, const v1::LoginRequest* req,
                                  v1::LoginResponse* out) override {
    out->set_token(req->name());
    auto* reactor = ctx->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }
};

}  // namespace

int main(int argc, char** argv) {
  // Blocked before gRPC starts its threads, so that only sigwait takes them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // As emotion-server does: otherwise every lock gRPC takes updates Abseil's lock-order graph, a
  // cost the server does not pay and the relay's figures would carry.
  v1::DisableMutexDeadlockDetection();
  std::string port_file;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--port-file") port_file = argv[++i];
  }
  if (port_file.empty()) {
    std::fprintf(stderr, "usage: bare_relay --port-file FILE\n");
    return 2;
  }
  RelaySessions sessions;
  RelayAccounts accounts;
  int port = 0;
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&sessions);
  builder.RegisterService(&accounts);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) return 1;
  {
    std::ofstream out(port_file + ".tmp");
    out << port << "\n";
  }
  std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  int sig = 0;
  sigwait(&set, &sig);
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  return 0;
}
