#include "capture-agent/upload/uploader.h"

#include <grpcpp/grpcpp.h>

#include <cctype>
#include <cstring>
#include <future>
#include <limits>

#include "emotion/client/connection.h"
#include "emotion/client/replica.h"
#include "emotion/client/token_file.h"
#include "emotion/mutex.h"
#include "emotion/v1/codec.h"
#include "emotion/v1/refusal.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "emotion/v1/stream_limits.h"

namespace emotion::agent {
namespace v1 = emotion::v1;
using Clock = std::chrono::steady_clock;

const char* LinkStateName(LinkState s) {
  switch (s) {
    case LinkState::kConnecting: return "connecting";
    case LinkState::kNoSession: return "no session";
    case LinkState::kStreaming: return "streaming";
    case LinkState::kBackingOff: return "reconnecting";
    case LinkState::kRefused: return "log-in refused, upload stopped";
    case LinkState::kAwaitingLogIn: return "log-in refused, waiting for a new log-in";
  }
  return "?";
}

std::optional<std::uint64_t> RefusedFrameSequence(const std::string& message) {
  std::size_t at = 0;
  for (const char* prefix : {"frame sequence ", "frame "}) {
    if (message.compare(0, std::strlen(prefix), prefix) == 0) {
      at = std::strlen(prefix);
      break;
    }
  }
  if (at == 0) return std::nullopt;
  std::uint64_t n = 0;
  std::size_t digits = 0;
  for (; at < message.size() && std::isdigit(static_cast<unsigned char>(message[at])) && digits < 19; ++at, ++digits) {
    n = n * 10 + static_cast<std::uint64_t>(message[at] - '0');
  }
  const bool ends = at == message.size() || message[at] == ':' || message[at] == ' ';
  if (digits == 0 || !ends || n == 0) return std::nullopt;
  return n;
}

std::optional<std::uint64_t> RefusedFrameOf(const grpc::Status& status) {
  if (status.error_code() != grpc::StatusCode::INVALID_ARGUMENT) return std::nullopt;
  if (!status.error_details().empty()) return v1::RefusedFrame(status);
  return RefusedFrameSequence(status.error_message());
}

struct Uploader::Impl {
  Mutex mu;
  CondVar cv;
  grpc::ClientContext* active ABSL_GUARDED_BY(mu) = nullptr;  // the call to cancel on Stop
  std::string last_notice ABSL_GUARDED_BY(mu);
};

namespace {

// What a failed call means for the upload.
enum class Failure {
  kTransient,      // the server away, slow, restarting, or a refusal that may pass: retry with backoff
  kRefusedLogIn,   // the token is no good for this: stop, keep recording
  kRefusedFrame,   // the server will never take one frame: skip it, resume at once
};

Failure Classify(const grpc::Status& st) {
  switch (st.error_code()) {
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED:
      return Failure::kRefusedLogIn;
    case grpc::StatusCode::INVALID_ARGUMENT:
      return RefusedFrameOf(st) ? Failure::kRefusedFrame : Failure::kTransient;
    default:
      return Failure::kTransient;
  }
}

// The coach's event as a source hears of it (Source::OnCoachEvent); nothing for an assist.
std::optional<CoachEvent> ForSource(const std::optional<emotion::CoachEvent>& e) {
  if (!e) return std::nullopt;
  CoachEvent out;
  out.milestone = e->milestone;
  switch (e->kind) {
    case emotion::CoachEvent::Kind::kMilestoneReached:
      out.kind = CoachEvent::Kind::kMilestoneReached;
      break;
    case emotion::CoachEvent::Kind::kMilestoneCompleted:
      out.kind = CoachEvent::Kind::kMilestoneCompleted;
      break;
    case emotion::CoachEvent::Kind::kFinished:
      out.kind = CoachEvent::Kind::kFinished;
      break;
    case emotion::CoachEvent::Kind::kAssist:
      return std::nullopt;
  }
  return out;
}

}  // namespace

Uploader::Uploader(UploaderOptions options, Spool& spool, Callbacks callbacks)
    : options_(std::move(options)), spool_(spool), callbacks_(std::move(callbacks)), impl_(std::make_unique<Impl>()) {}

Uploader::~Uploader() { Stop(); }

void Uploader::Start() {
  stop_ = false;
  thread_ = std::thread([this] { Run(); });
}

void Uploader::Stop() {
  {
    MutexLock lock(impl_->mu);
    stop_ = true;
    if (impl_->active) impl_->active->TryCancel();
  }
  impl_->cv.NotifyAll();
  spool_.WakeWaiters();
  if (thread_.joinable()) thread_.join();
}

bool Uploader::SkipRefused(std::uint64_t sequence, const std::string& why,
                           const std::function<void(const std::string&)>& notice) {
  if (Status s = spool_.Skip(sequence); !s.ok()) {
    notice("the server refused a frame (" + why + ") that cannot be skipped: " + s.message() + "; retrying");
    return false;
  }
  const std::uint64_t n = ++refused_frames_;
  // Each refusal is said, up to a point; after that every hundredth, the status line counts all.
  if (n <= kRefusalsSaid || n % 100 == 0) {
    notice("the server refused frame " + std::to_string(sequence) + " for good (" + why +
           "); it stays in the spool file but is not sent again (" + std::to_string(n) + " refused this run" +
           (n == kRefusalsSaid ? "; from now on only every hundredth is said" : "") + ")");
  }
  return true;
}

void Uploader::Run() {
  auto backoff = options_.min_backoff;
  // Says a thing once, not on every retry of the same failure.
  auto notice = [this](const std::string& text) {
    {
      MutexLock lock(impl_->mu);
      if (text == impl_->last_notice) return;
      impl_->last_notice = text;
    }
    if (callbacks_.notice) callbacks_.notice(text);
  };
  auto wait = [this](std::chrono::milliseconds d) {
    MutexLock lock(impl_->mu);
    impl_->cv.WaitFor(lock, d, [this] { return stop_.load(); });
  };
  std::string token = options_.token;
  // The server refused the token. Without a token file the upload is over (false). With one,
  // waits until the file holds another token, then goes on with it (true; false when stopped).
  auto refused_log_in = [&](const grpc::Status& st) {
    const std::string kept = "Recording goes on into the spool " + spool_.path() + ", which keeps every frame";
    // Said before the state changes, so that whoever sees the state has the reason too.
    if (options_.token_file.empty()) {
      notice("the server refused this log-in (" + st.error_message() + "): the upload stops. " + kept +
             ": log in again as the player (`emotionctl login`) and restart the agent, and it uploads them");
      state_ = LinkState::kRefused;
      return false;
    }
    notice("the server refused this log-in (" + st.error_message() + "): the upload waits. " + kept +
           ": log in again as the player (`emotionctl login`), and the agent uploads them as soon as " +
           options_.token_file + " has the new log-in");
    state_ = LinkState::kAwaitingLogIn;
    while (!stop_) {
      wait(options_.token_file_poll);
      Result<client::Login> login = client::ReadTokenFile(options_.token_file);
      if (!login.ok() || login->token == token) continue;  // not (yet) a new log-in
      token = login->token;
      backoff = options_.min_backoff;
      notice("a new log-in in " + options_.token_file + ": uploading again");
      return true;
    }
    return false;
  };
  // Home is the server given; a replica that does not run the session names the one that does
  // (emotion/client/replica.h), and the next stream goes there.
  client::StreamRoute route(options_.server);
  while (!stop_) {
    state_ = LinkState::kConnecting;
    v1::ChannelOptions channel_options;
    channel_options.server = route.target();
    channel_options.ca_pem = options_.ca_pem;
    auto channel = v1::OpenChannel(channel_options);
    auto stub = v1::Sessions::NewStub(channel);

    v1::Session session;
    {
      grpc::ClientContext ctx;
      v1::Authorize(ctx, token);
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      {
        MutexLock lock(impl_->mu);
        if (stop_) break;
        impl_->active = &ctx;
      }
      const grpc::Status st = stub->GetCurrentSession(&ctx, v1::GetCurrentSessionRequest(), &session);
      {
        MutexLock lock(impl_->mu);
        impl_->active = nullptr;
      }
      if (!st.ok()) {
        if (st.error_code() == grpc::StatusCode::NOT_FOUND) {
          state_ = LinkState::kNoSession;
          notice("no session yet for this player; recording, and uploading when one starts");
          wait(options_.no_session_poll);
          backoff = options_.min_backoff;
        } else if (Classify(st) == Failure::kRefusedLogIn || st.error_code() == grpc::StatusCode::INVALID_ARGUMENT) {
          // INVALID_ARGUMENT here: the account is no player's ("patient_id is needed").
          if (!refused_log_in(st)) return;
        } else {
          state_ = LinkState::kBackingOff;
          notice("cannot reach " + route.target() + ": " + st.error_message() + "; recording, retrying");
          (void)route.Follow(ctx, st);  // a replica it was sent to: home again
          wait(backoff);
          backoff = std::min(backoff * 2, options_.max_backoff);
        }
        continue;
      }
    }

    grpc::ClientContext ctx;
    v1::Authorize(ctx, token);
    {
      MutexLock lock(impl_->mu);
      if (stop_) break;
      impl_->active = &ctx;
    }
    auto stream = stub->Ingest(&ctx);
    v1::IngestMessage hello;
    hello.mutable_hello()->set_session_id(session.id());
    hello.mutable_hello()->set_agent_id(options_.agent_id);
    hello.mutable_hello()->set_worn_segments(options_.worn.bits());
    v1::IngestReply reply;
    const bool wrote = stream->Write(hello);
    const bool read = wrote && stream->Read(&reply);
    const bool ready = read && reply.has_ready();
    std::atomic<bool> broken{!ready};
    // Set once a Read returned false or a Write failed: the call is over on the server's side and
    // Finish gives the server's status. Cancelling it first would turn that into CANCELLED and
    // hide why the server ended it (a refused frame, a refused log-in).
    std::atomic<bool> call_over{!ready && !read};
    std::promise<void> reader_end;
    std::future<void> reader_ended = reader_end.get_future();
    std::thread reader;
    if (ready) {
      std::string attach_notice;
      const std::uint64_t durable = reply.ready().durable_sequence();
      if (Status s = spool_.Attach(session.id(), durable, &attach_notice); !s.ok()) {
        notice(s.message());
        broken = true;
      } else {
        if (!attach_notice.empty()) notice(attach_notice);
        if (callbacks_.attached) callbacks_.attached(reply.ready().last_sensor_time_s());
        session_id_ = session.id();
        state_ = LinkState::kStreaming;
        route.Settled();
        backoff = options_.min_backoff;
        notice("streaming to session " + std::to_string(session.id()) + " from sequence " + std::to_string(durable + 1));
        reader = std::thread([&] {
          v1::IngestReply r;
          while (stream->Read(&r)) {
            if (r.has_ack()) {
              if (Status s = spool_.Acknowledge(r.ack().durable_sequence()); !s.ok() && callbacks_.notice) {
                callbacks_.notice(s.message());
              }
            } else if (r.has_calibration() && callbacks_.calibration) {
              const bool heading = r.calibration().kind() == v1::CALIBRATION_KIND_HEADING_RESET;
              callbacks_.calibration({heading, std::clamp<double>(r.calibration().countdown_s(), 0, 30)});
            } else if (r.has_heading_correction() && callbacks_.drift) {
              // From the network: exactly ten finite turns within the server's bound, or none.
              Result<HeadingCorrection> turns =
                  v1::HeadingCorrectionFromProto(r.heading_correction());
              if (turns.ok()) {
                callbacks_.drift(*turns);
              } else if (callbacks_.notice) {
                callbacks_.notice("ignored a drift correction from the server: " +
                                  turns.status().message());
              }
            } else if (r.has_milestone() && callbacks_.coach) {
              // The source hears of reached, completed and finished; a hint is the client's to
              // show.
              if (std::optional<CoachEvent> e = ForSource(v1::CoachEventFromProto(r.milestone()))) {
                callbacks_.coach(*e);
              }
            }
          }
          call_over = true;
          broken = true;
          spool_.WakeWaiters();
          reader_end.set_value();
        });
        std::uint64_t next = durable;
        auto next_report = Clock::now() + std::chrono::seconds(1);
        const bool batching = options_.batch_interval.count() > 0 && reply.ready().accepts_batches();
        auto next_batch = Clock::now();
        // Writes `frames` in one message (batching) or one a message; false when the stream broke.
        auto send = [&](const std::vector<SequencedFrame>& frames) {
          if (batching) {
            v1::IngestMessage m;
            for (const SequencedFrame& f : frames)
              v1::ToProto(f.sequence, f.frame, m.mutable_frames()->add_frames());
            if (!stream->Write(m)) return false;
            ++frame_messages_;
            next = frames.back().sequence;
            sent_ = next;
            return true;
          }
          for (std::size_t i = 0; i < frames.size(); ++i) {
            v1::IngestMessage m;
            v1::ToProto(frames[i].sequence, frames[i].frame, m.mutable_frame());
            grpc::WriteOptions options;
            if (i + 1 < frames.size()) options.set_buffer_hint();
            if (!stream->Write(m, options)) return false;
            ++frame_messages_;
            next = frames[i].sequence;
            sent_ = next;
          }
          return true;
        };
        while (!stop_ && !broken) {
          std::vector<SequencedFrame> batch;
          if (batching) {
            const auto now = Clock::now();
            if (now < next_batch) {
              // Until the batch is due (nothing but Stop or the reader's end wakes this earlier).
              spool_.WaitForFrameAfter(std::numeric_limits<std::uint64_t>::max(),
                                       std::min(next_batch, next_report));
              if (Clock::now() < next_report) continue;
            } else {
              batch = spool_.After(next, v1::kMaxBatchFrames);
              // A full message means the spool is behind: the next goes at once.
              next_batch = batch.size() == v1::kMaxBatchFrames ? now : now + options_.batch_interval;
            }
          } else {
            batch = spool_.After(next, 64);
            if (batch.empty()) {
              spool_.WaitForFrameAfter(next, std::min(Clock::now() + std::chrono::milliseconds(100), next_report));
            }
          }
          if (!batch.empty() && !broken && !send(batch)) {
            broken = true;
            break;
          }
          if (Clock::now() >= next_report && callbacks_.sensors) {
            next_report = Clock::now() + std::chrono::seconds(1);
            v1::IngestMessage m;
            v1::ToProto(callbacks_.sensors(), m.mutable_sensors());
            if (!stream->Write(m)) broken = true;
          }
        }
      }
    }
    if (reader.joinable() && !stop_) {
      // A failed Write means the call is ending: the reader sees it end at once.
      (void)reader_ended.wait_for(std::chrono::seconds(2));
    }
    if (!call_over) ctx.TryCancel();  // ends the reader's Read if the server has not already
    if (reader.joinable()) reader.join();
    const grpc::Status st = stream->Finish();
    {
      MutexLock lock(impl_->mu);
      impl_->active = nullptr;
    }
    if (stop_) break;
    const std::string was = route.target();
    if (route.Follow(ctx, st)) {
      notice("session " + std::to_string(session.id()) + " runs on the replica at " + route.target() +
             " (" + was + " said so): streaming there");
      continue;
    }
    const Failure failure = st.ok() ? Failure::kTransient : Classify(st);
    if (failure == Failure::kRefusedLogIn) {
      if (!refused_log_in(st)) return;
      continue;
    }
    if (failure == Failure::kRefusedFrame &&
        SkipRefused(*RefusedFrameOf(st), st.error_message(), notice)) {
      backoff = options_.min_backoff;
      continue;  // the frames before it are stored (docs/server.md): resume at once after it
    }
    state_ = LinkState::kBackingOff;
    notice("stream to " + was + " ended" + (st.ok() ? "" : ": " + st.error_message()) +
           "; recording, reconnecting");
    wait(backoff);
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
}

}  // namespace emotion::agent
