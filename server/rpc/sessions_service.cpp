#include <google/protobuf/arena.h>
#include <grpcpp/alarm.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <memory>
#include <optional>

#include "emotion/mutex.h"
#include "emotion/v1/codec.h"
#include "emotion/v1/metadata.h"
#include "emotion/v1/refusal.h"
#include "emotion/v1/stream_limits.h"
#include "server/live/live_session.h"
#include "server/live/playback_cursor.h"
#include "server/live/playback_takes.h"
#include "server/programme/programme_view.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/proto_convert.h"
#include "server/rpc/services.h"
#include "server/rpc/stream_codec.h"

namespace emotion::server {

namespace {

// The per-patient quotas (ServiceOptions) a new session of `mode` must fit in.
ApiStatus CheckQuota(Store& store, const ServiceOptions& options, std::int64_t patient_id,
                     SessionMode mode, ServerMetrics* metrics) {
  constexpr std::int64_t kDay = 24 * 3600;
  auto usage = store.sessions().UsageOf(patient_id, store.Now() - kDay);
  if (!usage.ok()) return usage.status();
  if (usage->sessions_since >= options.max_sessions_per_patient_per_day) {
    if (metrics) metrics->QuotaRefused(ServerMetrics::Quota::kSessionsPerDay);
    return ApiStatus::ResourceExhausted("patient " + std::to_string(patient_id) + " has started " +
                                        std::to_string(usage->sessions_since) +
                                        " sessions in the last 24 hours, the most " +
                                        "allowed; try again later");
  }
  const bool stores_frames = mode == SessionMode::kCalibrate || mode == SessionMode::kLive;
  if (stores_frames && usage->stored_frames >= options.max_stored_frames_per_patient) {
    if (metrics) metrics->QuotaRefused(ServerMetrics::Quota::kStoredFrames);
    return ApiStatus::ResourceExhausted(
        "patient " + std::to_string(patient_id) + " has " + std::to_string(usage->stored_frames) +
        " frames stored, the quota is " + std::to_string(options.max_stored_frames_per_patient) +
        "; playback still works, an administrator can raise the quota");
  }
  return ApiStatus::Ok();
}

ApiStatus StartSession(Store& store, SessionHub& hub, const ServiceOptions& options,
                       const Caller& caller, const v1::StartSessionRequest& req, v1::Session* out,
                       ServerMetrics* metrics) {
  if (req.routine_id().empty()) return ApiStatus::InvalidArgument("routine_id is empty");
  if (req.routine_id().size() > 64) return ApiStatus::InvalidArgument("routine_id is too long");
  const bool recording = req.kind() == v1::SESSION_KIND_EXPERT_RECORDING;
  if (!recording && req.kind() != v1::SESSION_KIND_UNSPECIFIED &&
      req.kind() != v1::SESSION_KIND_PATIENT) {
    return ApiStatus::InvalidArgument("kind must be a patient's session or an expert recording");
  }
  // An expert recording runs as calibrate does: the live avatar, nothing gated or scored.
  auto mode = recording && req.mode() == v1::SESSION_MODE_UNSPECIFIED
                  ? std::optional<SessionMode>(SessionMode::kCalibrate)
                  : SessionModeFrom(static_cast<std::int64_t>(req.mode()));
  if (!mode) {
    return ApiStatus::InvalidArgument(
        "mode must be calibrate, expert playback, live or player "
        "playback");
  }
  if (recording && *mode != SessionMode::kCalibrate) {
    return ApiStatus::InvalidArgument(
        "an expert recording runs in calibrate mode: the expert is the one recorded");
  }
  auto patient = recording ? RecorderFor(caller, req.patient_id())
                           : PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  // Whether it exists, not its expert take (a megabyte or so, for every start).
  if (ApiStatus s = store.routines().CheckExists(req.routine_id()); !s.ok()) return s;
  std::int64_t source = 0;
  SegmentSet source_worn = SegmentSet::All();
  if (*mode == SessionMode::kPlayerPlayback) {
    auto src = SessionFor(store, caller, req.source_session_id());
    if (!src.ok()) return src.status().WithContext("source_session_id");
    if (src->patient_id != *patient) {
      return ApiStatus::InvalidArgument("source_session_id belongs to another patient");
    }
    if (src->frame_count == 0) {
      return ApiStatus::FailedPrecondition("session " + std::to_string(src->id) +
                                           " has no frames to play back");
    }
    source = src->id;
    source_worn = src->worn;
  } else if (req.source_session_id() != 0) {
    return ApiStatus::InvalidArgument("source_session_id is only for player playback");
  }
  if (ApiStatus quota = CheckQuota(store, options, *patient, *mode, metrics); !quota.ok())
    return quota;
  // One session at a time per patient: what was left open ends here.
  auto sessions = store.sessions().ListSessions(*patient);
  if (!sessions.ok()) return sessions.status();
  for (const SessionRecord& s : *sessions) {
    if (!IsOver(s.state)) {
      if (auto ended = hub.End(s.id); !ended.ok()) return ended.status();
    }
  }
  NewSession begin{.patient_id = *patient,
                   .routine_id = req.routine_id(),
                   .mode = *mode,
                   .started_by = caller.id(),
                   .source_session_id = source,
                   .kind = recording ? SessionKind::kExpertRecording : SessionKind::kPatient};
  // A patient's live session runs with the gate their prescription sets (docs/programme.md).
  if (*mode == SessionMode::kLive && !recording) {
    auto gate = PrescribedGateFor(store, *patient, req.routine_id());
    if (!gate.ok()) return gate.status();
    begin.gate = *gate;
  }
  auto session = store.sessions().CreateSession(begin);
  if (!session.ok()) return session.status();
  // A replay shows what the replayed session's player wore (it has no frame of its own).
  if (!source_worn.IsAll()) {
    if (ApiStatus st = store.sessions().SetWorn(session->id, source_worn); !st.ok()) return st;
    session->worn = source_worn;
  }
  ToProto(*session, out);
  return ApiStatus::Ok();
}

ApiStatus RequestCalibration(Store& store, SessionHub& hub, const Caller& caller,
                             const v1::CalibrationRequest& req, v1::CalibrationResponse* out) {
  auto session = SessionFor(store, caller, req.session_id());
  if (!session.ok()) return session.status();
  auto order = DecodeCalibration(req);
  if (!order.ok()) return order.status();
  order->session_id = session->id;
  auto delivered = hub.RequestCalibration(*order);
  if (!delivered.ok()) return delivered.status();
  out->set_delivered(*delivered);
  return ApiStatus::Ok();
}

}  // namespace

grpc::Status SessionsService::StartSession(grpc::ServerContext* ctx,
                                           const v1::StartSessionRequest* req, v1::Session* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  // One at a time: ending what is open and creating the new one must not interleave with another
  // start for the same patient, or both would stay open. Starts are rare; one lock serves all.
  MutexLock lock(start_mu_);
  return ToGrpcStatus(server::StartSession(store_, hub_, options_, *caller, *req, out, metrics_));
}

grpc::Status SessionsService::GetCurrentSession(grpc::ServerContext* ctx,
                                                const v1::GetCurrentSessionRequest* req,
                                                v1::Session* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  // A therapist's agent finds the expert recording they started, as a player's finds theirs.
  auto patient = SessionOwnerFor(store_, *caller, req->patient_id());
  if (!patient.ok()) return ToGrpcStatus(patient.status());
  auto session = store_.sessions().CurrentSession(*patient);
  if (!session.ok()) return ToGrpcStatus(session.status());
  ToProto(*session, out);
  return grpc::Status::OK;
}

grpc::Status SessionsService::EndSession(grpc::ServerContext* ctx, const v1::EndSessionRequest* req,
                                         v1::Session* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto session = SessionFor(store_, *caller, req->session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  auto ended = hub_.End(session->id);
  if (!ended.ok()) return ToGrpcStatus(ended.status());
  ToProto(*ended, out);
  return grpc::Status::OK;
}

grpc::Status SessionsService::RequestCalibration(grpc::ServerContext* ctx,
                                                 const v1::CalibrationRequest* req,
                                                 v1::CalibrationResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  const ApiStatus here = server::RequestCalibration(store_, hub_, *caller, *req, out);
  const std::string self = hub_.owner();
  if (!here.ok() || out->delivered() || !peers_ || self.empty() ||
      ctx->client_metadata().count(v1::kForwardedMetadata) != 0) {
    return ToGrpcStatus(here);
  }
  // No agent streams here; it may stream to the replica that runs the session, which the caller
  // need not know: the request goes there, with the caller's own token (checked there again).
  auto holder = store_.leases().Holder(req->session_id(), NowMs());
  if (!holder.ok()) return ToGrpcStatus(holder.status());
  const std::string address = LeaseAddress(*holder);
  if (holder->empty() || *holder == self || address.empty()) return ToGrpcStatus(here);
  grpc::ClientContext forward;
  if (auto token = v1::BearerToken(ctx->client_metadata()); token.ok()) {
    v1::Authorize(forward, *token);
  }
  forward.AddMetadata(v1::kForwardedMetadata, "1");
  forward.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
  grpc::Status there =
      v1::Sessions::NewStub(peers_->To(address))->RequestCalibration(&forward, *req, out);
  if (there.ok()) return there;
  return ToGrpcStatus(ApiStatus::Unavailable(
      "session " + std::to_string(req->session_id()) + " runs on replica " + address +
      ", which did not take the request: " + there.error_message()));
}

namespace {

// A stream refused before it began: finishes with the status at once.
template <typename Reactor>
class Refused final : public Reactor {
 public:
  explicit Refused(const ApiStatus& status) { this->Finish(ToGrpcStatus(status)); }
  void OnDone() override { delete this; }
};

// The writer side of a stream fed by a StreamQueue (channels.h): called when the queue woke it or
// a write completed, it encodes and writes the next message or finishes the stream. Finish is the
// last thing it does: the reactor may be gone once it returns.
// `finish` makes the stream's status of the queue's closing one.
template <typename Reactor, typename Queue, typename Taken, typename Encoder,
          typename Finishing = grpc::Status (*)(const ApiStatus&)>
void WriteNext(Reactor& reactor, Queue& queue, Taken* taken, Encoder encode,
               Finishing finish = &ToGrpcStatus) {
  switch (queue.Next(taken)) {
    case Pull::kItem:
      reactor.StartWrite(encode(*taken));
      return;
    case Pull::kIdle:
      return;
    case Pull::kClosed:
      reactor.Finish(finish(queue.closing_status()));
      return;
  }
}

StreamGrant GrantOf(const Caller& caller, std::int64_t patient_id) {
  return StreamGrant{caller.token_hash, caller.id(), caller.role(), patient_id};
}

// The live session an agent's stream attached to, for its revocation: set on the gRPC thread
// that read the hello, read on the stream guard's thread, which may revoke at any time after
// the stream was counted (before it attached, too).
class AttachedLive {
 public:
  void Set(std::shared_ptr<SessionHub::Live> live) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    live_ = std::move(live);
  }
  std::shared_ptr<SessionHub::Live> Get() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    return live_;
  }

 private:
  mutable Mutex mu_;
  std::shared_ptr<SessionHub::Live> live_ ABSL_GUARDED_BY(mu_);
};

// A stream for a session another replica runs ends UNAVAILABLE with that replica's address in
// the trailing metadata, which our clients follow (emotion/client/replica.h).
void SendToReplica(grpc::CallbackServerContext& context, const std::string& address) {
  if (address.empty() || address.size() > v1::kMaxReplicaAddressBytes) return;
  context.AddTrailingMetadata(v1::kReplicaMetadata, address);
}

// The agent's ingest stream. The first message must be hello; then every frame read is run
// through the hub on the callback that read it, and the next read starts. Replies (ready,
// milestones, calibration requests, acks) go out from the AgentChannel: a push onto an idle
// channel starts the write on the pushing thread (StreamWriter::Wake).
//
// Finish is called exactly once: before hello directly, afterwards only when the channel's Take
// says kClosed, which happens once (the channel stays active after it).
class IngestReactor final : public grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply>,
                            public StreamWriter {
 public:
  IngestReactor(grpc::CallbackServerContext* context, Store& store, SessionHub& hub,
                StreamGuard& guard)
      : context_(context), store_(store), hub_(hub), guard_(guard) {
    auto caller = Authenticate(store_, *context);
    if (!caller.ok()) {
      Finish(ToGrpcStatus(caller.status()));
      return;
    }
    caller_ = *caller;
    StartRead(message_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the agent closed its side, or the stream is gone
      End(ApiStatus::Ok());
      return;
    }
    ApiStatus result = channel_ ? Handle() : Hello();
    if (!result.ok()) {
      End(result);
      return;
    }
    // What the message held is taken (copied into domain values): its memory goes back at once.
    arena_.Reset();
    message_ = google::protobuf::Arena::CreateMessage<v1::IngestMessage>(&arena_);
    StartRead(message_);
  }

  void Wake() override { Pump(); }

  void OnWriteDone(bool ok) override {
    if (!ok) channel_->Close(ApiStatus::Unavailable("the agent's stream broke"), /*discard=*/true);
    Pump();
  }

  void OnDone() override {
    if (ticket_ != 0) guard_.Remove(ticket_);
    delete this;
  }

 private:
  ApiStatus Hello() {
    if (!message_->has_hello()) {
      return ApiStatus::InvalidArgument("the first ingest message must be hello");
    }
    if (message_->hello().agent_id().size() > 256) {
      return ApiStatus::InvalidArgument("agent_id is longer than 256 bytes");
    }
    const std::uint32_t bits = message_->hello().worn_segments();
    const auto worn = bits == 0 ? SegmentSet::All() : SegmentSet::FromBits(bits);
    if (!worn || !worn->Has(Segment::kPelvis)) {
      return ApiStatus::InvalidArgument(
          "worn_segments " + std::to_string(bits) +
          " is not a set of segments with the pelvis (bit 0) among bits 0-9");
    }
    auto session = SessionFor(store_, *caller_, message_->hello().session_id());
    if (!session.ok()) return session.status();
    if (session->patient_id != caller_->id()) {
      return ApiStatus::PermissionDenied(
          "frames come only from the patient's own agent: log the agent in as the player");
    }
    auto channel = std::make_shared<AgentChannel>();
    // Counted before it attaches; the revocation needs the session, which attaching gives.
    auto attached_live = std::make_shared<AttachedLive>();
    auto ticket = guard_.Add(GrantOf(*caller_, session->patient_id),
                             [hub = &hub_, attached_live, channel](const ApiStatus& why) {
                               // Revoked (logged out, expired): the session stays resumable.
                               // Before the stream attached there is nothing to detach: the
                               // closed channel ends the stream, and its end detaches it (End).
                               if (auto live = attached_live->Get())
                                 hub->DetachAgent(*live, *channel);
                               channel->Close(why, /*discard=*/true);
                             });
    if (!ticket.ok()) return ticket.status();
    ticket_ = *ticket;
    std::string elsewhere;
    auto attached = hub_.AttachAgent(session->id, channel, *worn, &elsewhere);
    if (!attached.ok()) {
      SendToReplica(*context_, elsewhere);
      return attached.status();
    }
    live_ = attached->live;
    attached_live->Set(live_);
    channel_ = std::move(channel);
    channel_->PushReply(
        IngestReadyInfo{attached->durable_sequence, attached->last_time_s, attached->record});
    channel_->Attach(this);
    return ApiStatus::Ok();
  }

  ApiStatus Handle() {
    switch (message_->body_case()) {
      case v1::IngestMessage::kFrame:
      case v1::IngestMessage::kFrames: {
        // The frames before a bad one are taken, then the stream ends with its error, and with
        // the bad one's sequence as a detail when it was that frame's fault (FrameRefused).
        std::uint64_t refused_in_message = 0;
        std::uint64_t refused_by_coach = 0;
        ApiStatus decoded = DecodeFrames(*message_, &frames_, &refused_in_message);
        ApiStatus taken = hub_.IngestFrames(live_, *channel_, frames_, &refused_by_coach);
        ApiStatus result = taken.ok() ? decoded : taken;
        if (const std::uint64_t refused = taken.ok() ? refused_in_message : refused_by_coach;
            refused != 0 && !result.ok()) {
          MutexLock lock(refusal_mu_);
          refusal_ = Refusal{result, refused};
        }
        return result;
      }
      case v1::IngestMessage::kSensors: {
        // Checked as a server takes one: what reaches the watchers is in range.
        auto report = v1::SensorReportFromProto(message_->sensors());
        if (!report.ok()) return report.status();
        hub_.ReportSensors(*live_, std::move(*report));
        return ApiStatus::Ok();
      }
      case v1::IngestMessage::kHello:
        return ApiStatus::InvalidArgument("hello may come only once, first");
      case v1::IngestMessage::BODY_NOT_SET:
        break;
    }
    return ApiStatus::InvalidArgument("an ingest message must hold a frame or a report");
  }

  // No more reads. Before hello nothing was written: finish now. Afterwards the channel closes,
  // its queued replies go out, and the stream finishes with `status` (or with the reason the hub
  // closed it first: taken over, ended, shutting down).
  void End(const ApiStatus& status) {
    if (!channel_) {
      Finish(ToGrpcStatus(status));
      return;
    }
    hub_.DetachAgent(*live_, *channel_);
    channel_->Close(status);
  }

  // The writer: called when woken (the channel was idle) or when a write completed.
  void Pump() {
    WriteNext(
        *this, *channel_, &taken_,
        [this](const AgentMessage& m) {
          Encode(m, &reply_);
          return &reply_;
        },
        [this](const ApiStatus& closing) {
          // The refusal's detail goes only with the refusal: the hub may have closed the stream
          // first (taken over, ended), and then its reason is the status.
          MutexLock lock(refusal_mu_);
          const bool refusal = refusal_ && closing.code() == refusal_->status.code() &&
                               closing.message() == refusal_->status.message();
          return refusal ? v1::WithRefusedFrame(ToGrpcStatus(closing), refusal_->sequence)
                         : ToGrpcStatus(closing);
        });
  }

  grpc::CallbackServerContext* context_;
  Store& store_;
  SessionHub& hub_;
  StreamGuard& guard_;
  std::uint64_t ticket_ = 0;
  std::optional<Caller> caller_;
  // The frame refused for good that ends the stream (set on the reading side, read by the
  // writer's Finish).
  struct Refusal {
    ApiStatus status;
    std::uint64_t sequence = 0;
  };
  Mutex refusal_mu_;
  std::optional<Refusal> refusal_ ABSL_GUARDED_BY(refusal_mu_);
  // The message each read parses into lives in an arena of its own, reset after every message: a
  // batch's frames (in a oneof, which protobuf frees and allocates anew on every parse into a
  // message on the heap) then cost no allocation at all while they fit in the first block.
  static google::protobuf::ArenaOptions FirstBlock(char* block, std::size_t size) {
    google::protobuf::ArenaOptions o;
    o.initial_block = block;
    o.initial_block_size = size;
    return o;
  }
  alignas(std::max_align_t) std::array<char, 16 * 1024> block_;
  google::protobuf::Arena arena_{FirstBlock(block_.data(), block_.size())};  // after block_
  v1::IngestMessage* message_ = google::protobuf::Arena::CreateMessage<v1::IngestMessage>(&arena_);
  std::vector<IncomingFrame> frames_;  // of *message_, checked
  AgentMessage taken_;
  v1::IngestReply reply_;  // the one being written
  std::shared_ptr<SessionHub::Live> live_;
  std::shared_ptr<AgentChannel> channel_;
};

// A watcher of a calibrate or live session: the hub pushes events onto its WatchQueue and the
// queue wakes this writer.
class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchEvent>, public StreamWriter {
 public:
  WatchReactor(grpc::CallbackServerContext* context, SessionHub& hub, StreamGuard& guard,
               std::int64_t session_id, StreamGrant grant, WatchPreferences preferences)
      : hub_(hub), guard_(guard), queue_(hub.NewWatchQueue(preferences, grant.account_id)) {
    std::string elsewhere;
    auto live = hub_.AddWatcher(session_id, queue_, &elsewhere);
    if (!live.ok()) {
      SendToReplica(*context, elsewhere);
      Finish(ToGrpcStatus(live.status()));
      return;
    }
    live_ = *live;  // none for a session that is over: the queue holds what there is, closed
    auto ticket = guard_.Add(std::move(grant), [queue = queue_](const ApiStatus& why) {
      queue->Close(why, /*discard=*/true);
    });
    if (ticket.ok()) {
      ticket_ = *ticket;
    } else {
      queue_->Close(ticket.status(), /*discard=*/true);
    }
    queue_->Attach(this);
  }

  void Wake() override { Pump(); }

  void OnWriteDone(bool ok) override {
    if (!ok) queue_->Close(ApiStatus::Ok(), /*discard=*/true);  // the watcher went away
    Pump();
  }

  void OnCancel() override { queue_->Close(ApiStatus::Ok(), /*discard=*/true); }

  void OnDone() override {
    if (ticket_ != 0) guard_.Remove(ticket_);
    if (live_) hub_.RemoveWatcher(*live_, *queue_);
    delete this;
  }

 private:
  void Pump() {
    WriteNext(*this, *queue_, &taken_, [this](const WatchOut& out) {
      Encode(out, queue_->preferences(), &event_);
      return &event_;
    });
  }

  SessionHub& hub_;
  StreamGuard& guard_;
  std::uint64_t ticket_ = 0;
  std::shared_ptr<WatchQueue> queue_;
  std::shared_ptr<SessionHub::Live> live_;
  WatchOut taken_;
  v1::WatchEvent event_;  // the one being written
};

// Playback sessions have no agent: the server plays the take to each watcher at its own pace,
// with an alarm between frames (no thread sleeps).
//
// Exactly one of these is outstanding at any time until Finish: a write or the alarm. Finish is
// the last thing a path does; OnCancel only cancels the alarm, and the path that owns the
// outstanding operation finishes.
class PlaybackReactor final : public grpc::ServerWriteReactor<v1::WatchEvent> {
 public:
  // What it plays comes later, from the loader (Begin): the session, then each frame at its own
  // time on the take's clock (followed by its milestone event, if it has one), then the session
  // once more.
  PlaybackReactor(grpc::CallbackServerContext* context, Store& store,
                  SessionsService::PlaybackRegistry& registry, StreamGuard& guard,
                  StreamGrant grant, SessionRecord session, WatchPreferences preferences)
      : context_(context),
        store_(store),
        registry_(registry),
        guard_(guard),
        session_(std::move(session)),
        // A recorder gets every frame, each in an event of its own (a playback is not live).
        max_rate_hz_(preferences.every_frame ? 0.0 : preferences.max_rate_hz) {
    if (ApiStatus added = registry_.Add(context_, session_.id, grant.account_id); !added.ok()) {
      registered_ = false;
      Finish(ToGrpcStatus(added));
      return;
    }
    // The guard may call this after the stream is gone: it only records the reason, which the
    // next frame's write or alarm finds (within a frame's time).
    auto ticket = guard_.Add(std::move(grant), [revoked = revoked_](const ApiStatus& why) {
      MutexLock lock(revoked->mu);
      revoked->why = why;
    });
    if (!ticket.ok()) {
      registry_.Remove(context_);
      registered_ = false;
      Finish(ToGrpcStatus(ticket.status()));
      return;
    }
    ticket_ = *ticket;
    started_ = true;
  }

  // Whether the constructor left the stream waiting for Begin (it finished it otherwise).
  bool started() const { return started_; }

  // From the loader's thread, once: the take to play, or why there is none.
  void Begin(ApiResult<std::shared_ptr<const PlayedTake>> played) ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      if (played.ok() && !cancelled_ && Revoked().ok()) {
        played_ = std::move(*played);
        cursor_.emplace(*played_->take, max_rate_hz_);
        ToProto(session_, event_.mutable_session());
        StartWrite(&event_);
        return;
      }
    }
    Finish(ToGrpcStatus(played.ok() ? Revoked() : played.status()));
  }

  void OnWriteDone(bool ok) override ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      if (ok && !cancelled_ && !last_ && Revoked().ok()) {
        if (Advance()) return;
      }
    }
    Finish(ToGrpcStatus(Revoked()));
  }

  // The library keeps the reactor alive until this returns, so the alarm may be cancelled
  // outside the lock (its callback takes the lock).
  void OnCancel() override ABSL_LOCKS_EXCLUDED(mu_) {
    bool waiting;
    {
      MutexLock lock(mu_);
      cancelled_ = true;
      waiting = waiting_;
    }
    if (waiting) alarm_.Cancel();
  }

  void OnDone() override {
    if (ticket_ != 0) guard_.Remove(ticket_);
    if (registered_) registry_.Remove(context_);
    delete this;
  }

 private:
  // Starts the next write or the alarm before it; false when the take is over and the closing
  // session went out already (the caller finishes).
  bool Advance() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const PlaybackCursor::Step step = cursor_->Next(elapsed);
    switch (step.kind) {
      case PlaybackCursor::Step::Kind::kMilestone:
        event_.Clear();
        event_.set_session_time_s(step.time_s);
        event_.mutable_milestone()->set_kind(expert() ? v1::MilestoneEvent::KIND_REACHED
                                                      : v1::MilestoneEvent::KIND_COMPLETED);
        event_.mutable_milestone()->set_number(step.milestone);
        event_.mutable_milestone()->set_session_time_s(step.time_s);
        StartWrite(&event_);
        return true;
      case PlaybackCursor::Step::Kind::kFrame:
        event_.Clear();
        event_.set_session_time_s(step.time_s);
        v1::ToProto(played_->SequenceOf(step.frame), played_->take->frames[step.frame],
                    expert() ? event_.mutable_expert() : event_.mutable_player());
        StartWrite(&event_);
        return true;
      case PlaybackCursor::Step::Kind::kWait: {
        const auto due = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(step.time_s));
        waiting_ = true;
        alarm_.Set(ToSystemDeadline(due), [this](bool fired) { OnAlarm(fired); });
        return true;
      }
      case PlaybackCursor::Step::Kind::kDone:
        break;
    }
    if (session_.state == SessionState::kActive) {
      (void)store_.sessions().SetSessionState(session_.id, SessionState::kEnded);
    }
    auto final_record = store_.sessions().GetSession(session_.id);
    if (!final_record.ok()) return false;
    event_.Clear();
    ToProto(*final_record, event_.mutable_session());
    last_ = true;
    StartWrite(&event_);
    return true;
  }

  void OnAlarm(bool fired) ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      waiting_ = false;
      if (fired && !cancelled_ && Revoked().ok()) {
        if (Advance()) return;
      }
    }
    Finish(ToGrpcStatus(Revoked()));
  }

  // Why the guard ended this stream's permission, or OK.
  ApiStatus Revoked() const ABSL_LOCKS_EXCLUDED(revoked_->mu) {
    MutexLock lock(revoked_->mu);
    return revoked_->why;
  }

  bool expert() const { return session_.mode == SessionMode::kExpertPlayback; }
  static std::chrono::system_clock::time_point ToSystemDeadline(
      std::chrono::steady_clock::time_point due) {
    return std::chrono::system_clock::now() +
           std::chrono::duration_cast<std::chrono::system_clock::duration>(
               due - std::chrono::steady_clock::now());
  }

  struct Revocation {
    Mutex mu;
    ApiStatus why ABSL_GUARDED_BY(mu);
  };

  grpc::CallbackServerContext* context_;
  Store& store_;
  SessionsService::PlaybackRegistry& registry_;
  StreamGuard& guard_;
  std::uint64_t ticket_ = 0;
  const std::shared_ptr<Revocation> revoked_ = std::make_shared<Revocation>();
  const SessionRecord session_;
  const double max_rate_hz_;
  std::shared_ptr<const PlayedTake> played_ ABSL_GUARDED_BY(mu_);  // from Begin on
  std::optional<PlaybackCursor> cursor_ ABSL_GUARDED_BY(mu_);      // over played_
  bool started_ = false;
  bool registered_ = true;
  Mutex mu_;
  grpc::Alarm alarm_;
  v1::WatchEvent event_ ABSL_GUARDED_BY(mu_);
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  bool waiting_ ABSL_GUARDED_BY(mu_) = false;  // the alarm is set
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  bool last_ ABSL_GUARDED_BY(mu_) = false;  // the closing session is being written
};

}  // namespace

grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply>* SessionsService::Ingest(
    grpc::CallbackServerContext* context) {
  return new IngestReactor(context, store_, hub_, guard_);
}

grpc::ServerWriteReactor<v1::WatchEvent>* SessionsService::Watch(
    grpc::CallbackServerContext* context, const v1::WatchRequest* request) {
  using Failed = Refused<grpc::ServerWriteReactor<v1::WatchEvent>>;
  auto caller = Authenticate(store_, *context);
  if (!caller.ok()) return new Failed(caller.status());
  auto session = SessionFor(store_, *caller, request->session_id());
  if (!session.ok()) return new Failed(session.status());
  auto preferences = DecodeWatchPreferences(*request);
  if (!preferences.ok()) return new Failed(preferences.status());
  if (session->mode == SessionMode::kExpertPlayback ||
      session->mode == SessionMode::kPlayerPlayback) {
    auto* reactor =
        new PlaybackReactor(context, store_, playbacks_, guard_,
                            GrantOf(*caller, session->patient_id), *session, *preferences);
    if (reactor->started()) {
      takes_.Load(*session, [reactor](ApiResult<std::shared_ptr<const PlayedTake>> played) {
        reactor->Begin(std::move(played));
      });
    }
    return reactor;
  }
  return new WatchReactor(context, hub_, guard_, session->id, GrantOf(*caller, session->patient_id),
                          *preferences);
}

void SessionsService::Stop() {
  playbacks_.Stop();
  takes_.Stop();  // the loads still queued find their streams cancelled, and finish them
}

ApiStatus SessionsService::PlaybackRegistry::Add(grpc::CallbackServerContext* context,
                                                 std::int64_t session_id, std::int64_t account_id) {
  MutexLock lock(mu_);
  if (stopped_) return ApiStatus::Unavailable("the server is shutting down");
  std::size_t watching = 0, own = 0;
  for (const auto& [c, played] : running_) {
    watching += played.session_id == session_id;
    own += played.session_id == session_id && played.account_id == account_id;
  }
  if (watching >= max_per_session_) {
    return ApiStatus::ResourceExhausted("session " + std::to_string(session_id) + " has " +
                                        std::to_string(watching) + " watchers, the most it may");
  }
  if (own >= max_per_account_) {
    return ApiStatus::ResourceExhausted("you have " + std::to_string(own) + " views of session " +
                                        std::to_string(session_id) +
                                        " open, the most one account may; close one first");
  }
  running_.emplace(context, Played{session_id, account_id});
  return ApiStatus::Ok();
}

void SessionsService::PlaybackRegistry::Remove(grpc::CallbackServerContext* context) {
  MutexLock lock(mu_);
  running_.erase(context);
}

void SessionsService::PlaybackRegistry::Stop() {
  MutexLock lock(mu_);
  stopped_ = true;
  for (const auto& [c, id] : running_) c->TryCancel();
}

}  // namespace emotion::server
