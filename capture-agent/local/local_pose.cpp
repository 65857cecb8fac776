#include "capture-agent/local/local_pose.h"

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cmath>
#include <map>

#include "emotion/client/local_pose.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "emotion/v1/codec.h"
#include "emotion/v1/metadata.h"

namespace emotion::agent {
namespace v1 = emotion::v1;
using Clock = std::chrono::steady_clock;

void PoseTap::Publish(std::uint64_t sequence, const Frame& frame) {
  {
    MutexLock lock(mu_);
    if (closed_ || (newest_ && sequence <= newest_->sequence)) return;
    newest_ = SequencedFrame{sequence, frame};
  }
  changed_.NotifyAll();
}

std::optional<SequencedFrame> PoseTap::WaitNewer(std::uint64_t after, Clock::time_point deadline) {
  MutexLock lock(mu_);
  const bool ready = changed_.WaitUntil(lock, deadline, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return closed_ || (newest_ && newest_->sequence > after);
  });
  if (!ready || closed_) return std::nullopt;
  return newest_;
}

void PoseTap::Close() {
  {
    MutexLock lock(mu_);
    closed_ = true;
  }
  changed_.NotifyAll();
}

bool PoseTap::closed() const {
  MutexLock lock(mu_);
  return closed_;
}

bool PoseTap::SleepUntil(Clock::time_point deadline) {
  MutexLock lock(mu_);
  changed_.WaitUntil(lock, deadline, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return closed_; });
  return !closed_;
}

namespace {

constexpr double kMaxRateHz = 1000;
// How often a waiting stream looks whether it was cancelled or the server stops.
constexpr auto kPoll = std::chrono::milliseconds(100);
// How often a stream looks whether the agent still has the log-in it was opened with.
constexpr auto kLogInCheck = std::chrono::seconds(1);
// A challenge's nonce is good for one call within this long; at most this many are outstanding.
constexpr auto kChallengeTtl = std::chrono::seconds(10);
constexpr std::size_t kMaxChallenges = 64;

// The host of HOST:PORT when it is a loopback name, else an error that says why.
Status CheckLoopback(const std::string& address) {
  const std::size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return Status::InvalidArgument("the local pose address '" + address + "' is not HOST:PORT");
  }
  const std::string host = address.substr(0, colon);
  const std::string port = address.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port) > 65535) {
    return Status::InvalidArgument("the local pose address '" + address +
                                   "' has no port number from 0 to 65535");
  }
  if (host != "127.0.0.1" && host != "localhost" && host != "[::1]") {
    return Status::InvalidArgument(
        "the local pose stream listens on loopback only (127.0.0.1, [::1] or localhost), not on '" +
        address + "': it carries the player's frames without TLS");
  }
  return Status::Ok();
}

}  // namespace

class LocalPoseServer::Impl final : public v1::CaptureAgent::Service {
 public:
  Impl(LocalPoseOptions options, PoseTap& tap) : options_(std::move(options)), tap_(tap) {}

  grpc::Status Challenge(grpc::ServerContext*, const v1::PoseChallengeRequest*,
                         v1::PoseChallenge* out) override ABSL_LOCKS_EXCLUDED(challenges_mu_) {
    const Clock::time_point now = Clock::now();
    MutexLock lock(challenges_mu_);
    std::erase_if(challenges_, [now](const auto& c) { return c.second <= now; });
    if (challenges_.size() >= kMaxChallenges) {
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              "the agent has " + std::to_string(kMaxChallenges) +
                  " challenges outstanding; try again in a few seconds"};
    }
    const std::string nonce = client::NewLocalPoseNonce();
    challenges_.emplace(nonce, now + kChallengeTtl);
    out->set_agent_nonce(nonce);
    return grpc::Status::OK;
  }

  grpc::Status WatchPose(grpc::ServerContext* context, const v1::PoseWatchRequest* request,
                         grpc::ServerWriter<v1::PoseUpdate>* writer) override {
    const std::optional<std::string> token = Proven(*context, *request);
    if (!token) {
      return {
          grpc::StatusCode::UNAUTHENTICATED,
          "the local pose stream takes a proof of the agent's own log-in over a fresh challenge "
          "(authorization: Bearer <client proof>, emotion/client/local_pose.h)"};
    }
    const double rate = request->max_rate_hz();
    if (!std::isfinite(rate) || (rate != 0 && (rate < 1 || rate > kMaxRateHz))) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "max_rate_hz " + std::to_string(rate) + " is not 0 (every frame) nor from 1 to 1000"};
    }
    if (streams_.fetch_add(1) >= options_.max_streams) {
      streams_.fetch_sub(1);
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the agent serves " +
                                                        std::to_string(options_.max_streams) +
                                                        " local pose streams at most"};
    }
    context->AddInitialMetadata(
        client::kAgentProofHeader,
        client::LocalPoseProof(*token, client::LocalPoseKey::kAgent, request->agent_nonce(),
                               request->client_nonce()));
    const grpc::Status end = Stream(*context, rate, *token, *writer);
    streams_.fetch_sub(1);
    return end;
  }

  // The caller's log-in token, when its bearer is the kClient proof of the agent's log-in over
  // an agent nonce issued within kChallengeTtl (taken now, so never twice) and its own nonce.
  std::optional<std::string> Proven(const grpc::ServerContext& context,
                                    const v1::PoseWatchRequest& request)
      ABSL_LOCKS_EXCLUDED(challenges_mu_) {
    const Result<std::string> bearer = v1::BearerToken(context.client_metadata());
    if (!bearer.ok() || !options_.token || !client::IsLocalPoseNonce(request.agent_nonce()) ||
        !client::IsLocalPoseNonce(request.client_nonce())) {
      return std::nullopt;
    }
    {
      MutexLock lock(challenges_mu_);
      const auto it = challenges_.find(request.agent_nonce());
      if (it == challenges_.end()) return std::nullopt;
      const bool fresh = it->second > Clock::now();
      challenges_.erase(it);
      if (!fresh) return std::nullopt;
    }
    std::optional<std::string> token = options_.token();
    if (!token ||
        !client::SameSecret(
            *bearer, client::LocalPoseProof(*token, client::LocalPoseKey::kClient,
                                            request.agent_nonce(), request.client_nonce()))) {
      return std::nullopt;
    }
    return token;
  }

  // Writes the newest frames at `rate` until the caller goes, the agent stops, or the agent's
  // log-in is no longer `token`.
  grpc::Status Stream(grpc::ServerContext& context, double rate, const std::string& token,
                      grpc::ServerWriter<v1::PoseUpdate>& writer) {
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(rate > 0 ? 1.0 / rate : 0.0));
    std::uint64_t last = 0;
    Clock::time_point next_due = Clock::now();
    Clock::time_point next_log_in_check = Clock::now() + kLogInCheck;
    v1::PoseUpdate update;
    while (!context.IsCancelled() && !stopping_.load() && !tap_.closed()) {
      if (Clock::now() >= next_log_in_check) {
        const std::optional<std::string> now = options_.token();
        if (!now || !client::SameSecret(*now, token)) {
          return {grpc::StatusCode::UNAUTHENTICATED,
                  "the agent's log-in this stream was opened with has ended (logged out, or "
                  "another log-in)"};
        }
        next_log_in_check = Clock::now() + kLogInCheck;
      }
      std::optional<SequencedFrame> frame = tap_.WaitNewer(last, Clock::now() + kPoll);
      if (!frame) continue;  // nothing new yet, or the agent stops (the loop ends)
      if (Clock::now() < next_due) {
        // Paced: the newest frame once it is due (at most one period, under a second, away).
        if (!tap_.SleepUntil(next_due)) break;
        frame = tap_.WaitNewer(last, Clock::now());
        if (!frame) continue;
      }
      update.Clear();
      update.set_session_id(options_.session_id ? options_.session_id() : 0);
      v1::ToProto(frame->sequence, frame->frame, update.mutable_frame());
      if (!writer.Write(update)) break;  // the client went away
      last = frame->sequence;
      next_due = std::max(next_due + period, Clock::now() - period);
    }
    if (stopping_.load() || tap_.closed())
      return {grpc::StatusCode::UNAVAILABLE, "the capture agent stopped"};
    return grpc::Status::OK;
  }

  void Stop() { stopping_.store(true); }
  int max_streams() const { return options_.max_streams; }

  std::unique_ptr<grpc::Server> server;
  int port = 0;

 private:
  const LocalPoseOptions options_;
  PoseTap& tap_;
  std::atomic<int> streams_{0};
  std::atomic<bool> stopping_{false};
  Mutex challenges_mu_;
  std::map<std::string, Clock::time_point> challenges_
      ABSL_GUARDED_BY(challenges_mu_);  // nonce: until when
};

Result<std::unique_ptr<LocalPoseServer>> LocalPoseServer::Start(LocalPoseOptions options,
                                                                PoseTap& tap) {
  if (Status s = CheckLoopback(options.listen); !s.ok()) return s;
  const std::string address = options.listen;
  auto impl = std::make_unique<Impl>(std::move(options), tap);
  grpc::ServerBuilder builder;
  // A second agent must not share the port (and the player's frames) with the first.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  // The client's channel pings a quiet stream every 30 s (v1::ChannelOptions): let it, as
  // the session server does, instead of gRPC's 5-minute floor that would cut it off.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddListeningPort(address, grpc::InsecureServerCredentials(), &impl->port);
  builder.RegisterService(impl.get());
  // A few local readers: a small pool, and no room for a flood of streams to grow it.
  grpc::ResourceQuota quota("emotion-agent local pose");
  quota.SetMaxThreads(impl->max_streams() + 4);
  builder.SetResourceQuota(quota);
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MAX_POLLERS, 2);
  impl->server = builder.BuildAndStart();
  if (!impl->server || impl->port == 0) {
    return Status::Io("cannot listen for the local pose stream on " + address +
                      " (is another agent running there? --local-listen PORT or off)");
  }
  return std::unique_ptr<LocalPoseServer>(new LocalPoseServer(std::move(impl)));
}

LocalPoseServer::LocalPoseServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LocalPoseServer::~LocalPoseServer() {
  impl_->Stop();
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  impl_->server->Wait();
}

int LocalPoseServer::port() const { return impl_->port; }

}  // namespace emotion::agent
