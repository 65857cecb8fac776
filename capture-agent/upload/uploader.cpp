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
    case LinkState::kConnecting:
      return "connecting";
    case LinkState::kNoSession:
      return "no session";
    case LinkState::kStreaming:
      return "streaming";
    case LinkState::kBackingOff:
      return "reconnecting";
    case LinkState::kRefused:
      return "log-in refused, upload stopped";
    case LinkState::kAwaitingLogIn:
      return "log-in refused, waiting for a new log-in";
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
  for (;
       at < message.size() && std::isdigit(static_cast<unsigned char>(message[at])) && digits < 19;
       ++at, ++digits) {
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
  kTransient,  // the server away, slow, restarting, or a refusal that may pass: retry with backoff
  kRefusedLogIn,  // the token is no good for this: stop, keep recording
  kRefusedFrame,  // the server will never take one frame: skip it, resume at once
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
    : options_(std::move(options)),
      spool_(spool),
      callbacks_(std::move(callbacks)),
      impl_(std::make_unique<Impl>()) {}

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

bool Uploader::SkipRefused(std::uint64_t sequence, const std::string& why) {
  if (Status s = spool_.Skip(sequence); !s.ok()) {
    Notice("the server refused a frame (" + why + ") that cannot be skipped: " + s.message() +
           "; retrying");
    return false;
  }
  const std::uint64_t n = ++refused_frames_;
  // Each refusal is said, up to a point; after that every hundredth, the status line counts all.
  if (n <= kRefusalsSaid || n % 100 == 0) {
    Notice("the server refused frame " + std::to_string(sequence) + " for good (" + why +
           "); it stays in the spool file but is not sent again (" + std::to_string(n) +
           " refused this run" +
           (n == kRefusalsSaid ? "; from now on only every hundredth is said" : "") + ")");
  }
  return true;
}

void Uploader::Notice(const std::string& text) {
  {
    MutexLock lock(impl_->mu);
    if (text == impl_->last_notice) return;
    impl_->last_notice = text;
  }
  if (callbacks_.notice) callbacks_.notice(text);
}

void Uploader::Wait(std::chrono::milliseconds d) {
  MutexLock lock(impl_->mu);
  impl_->cv.WaitFor(lock, d, [this] { return stop_.load(); });
}

bool Uploader::SetActive(grpc::ClientContext* ctx) {
  MutexLock lock(impl_->mu);
  if (ctx != nullptr && stop_) return false;
  impl_->active = ctx;
  return true;
}

// One ingest call once the server said ready: a thread reads the replies while this one sends the
// spool's frames, in batches or one a message, and the sensor report once a second.
struct Uploader::Call {
  using Stream = grpc::ClientReaderWriter<v1::IngestMessage, v1::IngestReply>;

  Call(Uploader& uploader, Stream& ingest, std::uint64_t durable, bool batches)
      : up(uploader), stream(ingest), next(durable), batching(batches) {}

  // Sends until the stream breaks or the upload stops; then ends the reader. Whether the call is
  // over on the server's side (Finish then gives the server's status, no cancel needed).
  bool SendUntilBroken() {
    reader = std::thread([this] { ReadReplies(); });
    auto next_report = Clock::now() + std::chrono::seconds(1);
    auto next_batch = Clock::now();
    while (!up.stop_ && !broken) {
      std::vector<SequencedFrame> batch;
      if (batching) {
        const auto now = Clock::now();
        if (now < next_batch) {
          // Until the batch is due (nothing but Stop or the reader's end wakes this earlier).
          up.spool_.WaitForFrameAfter(std::numeric_limits<std::uint64_t>::max(),
                                      std::min(next_batch, next_report));
          if (Clock::now() < next_report) continue;
        } else {
          batch = up.spool_.After(next, v1::kMaxBatchFrames);
          // A full message means the spool is behind: the next goes at once.
          next_batch = batch.size() == v1::kMaxBatchFrames ? now : now + up.options_.batch_interval;
        }
      } else {
        batch = up.spool_.After(next, 64);
        if (batch.empty()) {
          up.spool_.WaitForFrameAfter(
              next, std::min(Clock::now() + std::chrono::milliseconds(100), next_report));
        }
      }
      if (!batch.empty() && !broken && !Send(batch)) {
        broken = true;
        break;
      }
      if (Clock::now() >= next_report && up.callbacks_.sensors) {
        next_report = Clock::now() + std::chrono::seconds(1);
        v1::IngestMessage m;
        v1::ToProto(up.callbacks_.sensors(), m.mutable_sensors());
        if (!stream.Write(m)) broken = true;
      }
    }
    if (!up.stop_) {
      // A failed Write means the call is ending: the reader sees it end at once.
      (void)reader_ended.wait_for(std::chrono::seconds(2));
    }
    return call_over;
  }

  // After SendUntilBroken and the call's cancel, if any: the reader has seen the end.
  void JoinReader() {
    if (reader.joinable()) reader.join();
  }

 private:
  // Writes `frames` in one message (batching) or one a message; false when the stream broke.
  bool Send(const std::vector<SequencedFrame>& frames) {
    if (batching) {
      v1::IngestMessage m;
      for (const SequencedFrame& f : frames)
        v1::ToProto(f.sequence, f.frame, m.mutable_frames()->add_frames());
      if (!stream.Write(m)) return false;
      ++up.frame_messages_;
      next = frames.back().sequence;
      up.sent_ = next;
      return true;
    }
    for (std::size_t i = 0; i < frames.size(); ++i) {
      v1::IngestMessage m;
      v1::ToProto(frames[i].sequence, frames[i].frame, m.mutable_frame());
      grpc::WriteOptions options;
      if (i + 1 < frames.size()) options.set_buffer_hint();
      if (!stream.Write(m, options)) return false;
      ++up.frame_messages_;
      next = frames[i].sequence;
      up.sent_ = next;
    }
    return true;
  }

  void ReadReplies() {
    v1::IngestReply r;
    while (stream.Read(&r)) Handle(r);
    call_over = true;
    broken = true;
    up.spool_.WakeWaiters();
    reader_end.set_value();
  }

  void Handle(const v1::IngestReply& r) {
    const Uploader::Callbacks& callbacks = up.callbacks_;
    if (r.has_ack()) {
      if (Status s = up.spool_.Acknowledge(r.ack().durable_sequence());
          !s.ok() && callbacks.notice) {
        callbacks.notice(s.message());
      }
    } else if (r.has_calibration() && callbacks.calibration) {
      const bool heading = r.calibration().kind() == v1::CALIBRATION_KIND_HEADING_RESET;
      callbacks.calibration({heading, std::clamp<double>(r.calibration().countdown_s(), 0, 30)});
    } else if (r.has_heading_correction() && callbacks.drift) {
      // From the network: exactly ten finite turns within the server's bound, or none.
      Result<HeadingCorrection> turns = v1::HeadingCorrectionFromProto(r.heading_correction());
      if (turns.ok()) {
        callbacks.drift(*turns);
      } else if (callbacks.notice) {
        callbacks.notice("ignored a drift correction from the server: " + turns.status().message());
      }
    } else if (r.has_milestone() && callbacks.coach) {
      // The source hears of reached, completed and finished; a hint is the client's to show.
      if (std::optional<CoachEvent> e = ForSource(v1::CoachEventFromProto(r.milestone())))
        callbacks.coach(*e);
    }
  }

  Uploader& up;
  Stream& stream;
  std::uint64_t next;  // the last sequence written
  const bool batching;
  std::atomic<bool> broken{false};
  // Set once a Read returned false: the call is over on the server's side and Finish gives the
  // server's status. Cancelling it first would turn that into CANCELLED and hide why the server
  // ended it (a refused frame, a refused log-in).
  std::atomic<bool> call_over{false};
  std::promise<void> reader_end;
  std::future<void> reader_ended = reader_end.get_future();
  std::thread reader;
};

// Run's loop and what it keeps between calls: the token, the backoff, where the session runs.
struct Uploader::Connection {
  enum class Found { kSession, kRetry, kStop };

  explicit Connection(Uploader& uploader)
      : up(uploader),
        token(uploader.options_.token),
        backoff(uploader.options_.min_backoff),
        route(uploader.options_.server) {}

  void Run() {
    while (!up.stop_) {
      up.state_ = LinkState::kConnecting;
      v1::ChannelOptions channel_options;
      channel_options.server = route.target();
      channel_options.ca_pem = up.options_.ca_pem;
      auto stub = v1::Sessions::NewStub(v1::OpenChannel(channel_options));
      v1::Session session;
      const Found found = FindSession(*stub, &session);
      if (found == Found::kStop) return;
      if (found == Found::kRetry) continue;
      grpc::ClientContext ctx;
      v1::Authorize(ctx, token);
      if (!up.SetActive(&ctx)) return;
      const grpc::Status st = StreamSession(*stub, ctx, session);
      up.SetActive(nullptr);
      if (up.stop_ || !AfterStream(st, ctx, session)) return;
    }
  }

 private:
  // GetCurrentSession. kRetry when there is none yet or the server is away (said, and waited
  // for), kStop when the log-in is refused for good or the upload stops.
  Found FindSession(v1::Sessions::Stub& stub, v1::Session* session) {
    grpc::ClientContext ctx;
    v1::Authorize(ctx, token);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    if (!up.SetActive(&ctx)) return Found::kStop;
    const grpc::Status st = stub.GetCurrentSession(&ctx, v1::GetCurrentSessionRequest(), session);
    up.SetActive(nullptr);
    if (st.ok()) return Found::kSession;
    if (st.error_code() == grpc::StatusCode::NOT_FOUND) {
      up.state_ = LinkState::kNoSession;
      up.Notice("no session yet for this player; recording, and uploading when one starts");
      up.Wait(up.options_.no_session_poll);
      backoff = up.options_.min_backoff;
      return Found::kRetry;
    }
    if (Classify(st) == Failure::kRefusedLogIn ||
        st.error_code() == grpc::StatusCode::INVALID_ARGUMENT) {
      // INVALID_ARGUMENT here: the account is no player's ("patient_id is needed").
      return AwaitNewLogIn(st) ? Found::kRetry : Found::kStop;
    }
    up.state_ = LinkState::kBackingOff;
    up.Notice("cannot reach " + route.target() + ": " + st.error_message() +
              "; recording, retrying");
    (void)route.Follow(ctx, st);  // a replica it was sent to: home again
    BackOff();
    return Found::kRetry;
  }

  // The ingest call to `session` from the hello until it breaks or the upload stops.
  grpc::Status StreamSession(v1::Sessions::Stub& stub, grpc::ClientContext& ctx,
                             const v1::Session& session) {
    auto stream = stub.Ingest(&ctx);
    v1::IngestMessage hello;
    hello.mutable_hello()->set_session_id(session.id());
    hello.mutable_hello()->set_agent_id(up.options_.agent_id);
    hello.mutable_hello()->set_worn_segments(up.options_.worn.bits());
    v1::IngestReply reply;
    const bool read = stream->Write(hello) && stream->Read(&reply);
    if (!read) return stream->Finish();  // over on the server's side: its status says why
    if (!reply.has_ready()) {
      ctx.TryCancel();
      return stream->Finish();
    }
    std::string attach_notice;
    const std::uint64_t durable = reply.ready().durable_sequence();
    if (Status s = up.spool_.Attach(session.id(), durable, &attach_notice); !s.ok()) {
      up.Notice(s.message());
      ctx.TryCancel();
      return stream->Finish();
    }
    if (!attach_notice.empty()) up.Notice(attach_notice);
    if (up.callbacks_.attached) up.callbacks_.attached(reply.ready().last_sensor_time_s());
    up.session_id_ = session.id();
    up.state_ = LinkState::kStreaming;
    route.Settled();
    backoff = up.options_.min_backoff;
    up.Notice("streaming to session " + std::to_string(session.id()) + " from sequence " +
              std::to_string(durable + 1));
    Call call(up, *stream, durable,
              up.options_.batch_interval.count() > 0 && reply.ready().accepts_batches());
    if (!call.SendUntilBroken()) ctx.TryCancel();  // ends the reader's Read if the server has not
    call.JoinReader();
    return stream->Finish();
  }

  // After a call ended with `st`: false when the upload is over.
  bool AfterStream(const grpc::Status& st, grpc::ClientContext& ctx, const v1::Session& session) {
    const std::string was = route.target();
    if (route.Follow(ctx, st)) {
      up.Notice("session " + std::to_string(session.id()) + " runs on the replica at " +
                route.target() + " (" + was + " said so): streaming there");
      return true;
    }
    const Failure failure = st.ok() ? Failure::kTransient : Classify(st);
    if (failure == Failure::kRefusedLogIn) return AwaitNewLogIn(st);
    if (failure == Failure::kRefusedFrame &&
        up.SkipRefused(*RefusedFrameOf(st), st.error_message())) {
      backoff = up.options_.min_backoff;
      return true;  // the frames before it are stored (docs/server.md): resume at once after it
    }
    up.state_ = LinkState::kBackingOff;
    up.Notice("stream to " + was + " ended" + (st.ok() ? "" : ": " + st.error_message()) +
              "; recording, reconnecting");
    BackOff();
    return true;
  }

  // The server refused the token. Without a token file the upload is over (false). With one,
  // waits until the file holds another token, then goes on with it (true; false when stopped).
  bool AwaitNewLogIn(const grpc::Status& st) {
    const std::string kept =
        "Recording goes on into the spool " + up.spool_.path() + ", which keeps every frame";
    const std::string& file = up.options_.token_file;
    // Said before the state changes, so that whoever sees the state has the reason too.
    if (file.empty()) {
      up.Notice("the server refused this log-in (" + st.error_message() + "): the upload stops. " +
                kept +
                ": log in again as the player (`emotionctl login`) and restart the agent, and it "
                "uploads them");
      up.state_ = LinkState::kRefused;
      return false;
    }
    up.Notice("the server refused this log-in (" + st.error_message() + "): the upload waits. " +
              kept +
              ": log in again as the player (`emotionctl login`), and the agent uploads them as "
              "soon as " +
              file + " has the new log-in");
    up.state_ = LinkState::kAwaitingLogIn;
    while (!up.stop_) {
      up.Wait(up.options_.token_file_poll);
      Result<client::Login> login = client::ReadTokenFile(file);
      if (!login.ok() || login->token == token) continue;  // not (yet) a new log-in
      token = login->token;
      backoff = up.options_.min_backoff;
      up.Notice("a new log-in in " + file + ": uploading again");
      return true;
    }
    return false;
  }

  void BackOff() {
    up.Wait(backoff);
    backoff = std::min(backoff * 2, up.options_.max_backoff);
  }

  Uploader& up;
  std::string token;
  std::chrono::milliseconds backoff;
  // Home is the server given; a replica that does not run the session names the one that does
  // (emotion/client/replica.h), and the next stream goes there.
  client::StreamRoute route;
};

void Uploader::Run() { Connection(*this).Run(); }

}  // namespace emotion::agent
