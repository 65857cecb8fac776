#include <grpcpp/alarm.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>

#include "access.h"
#include "grpc_status.h"
#include "live_session.h"
#include "proto_convert.h"
#include "services.h"

namespace emotion::server {

namespace {

constexpr int kMaxSensorReports = 64;
constexpr std::size_t kMaxSensorNameBytes = 64;  // a segment name, a MAC or a device id

// A sensor report goes to every watcher as it is: bound its strings and check its numbers.
ApiStatus CheckSensorReport(const v1::SensorStatusReport& report) {
  if (report.sensors_size() > kMaxSensorReports) {
    return ApiStatus::InvalidArgument("a sensor report lists at most 64 sensors");
  }
  for (int i = 0; i < report.sensors_size(); ++i) {
    const v1::SensorStatus& s = report.sensors(i);
    const std::string where = "sensor report, entry " + std::to_string(i + 1) + ": ";
    if (s.segment().size() > kMaxSensorNameBytes || s.sensor().size() > kMaxSensorNameBytes) {
      return ApiStatus::InvalidArgument(where + "segment and sensor are at most 64 bytes each");
    }
    if (!std::isfinite(s.rate_hz()) || s.rate_hz() < 0 || s.rate_hz() > 10000) {
      return ApiStatus::InvalidArgument(where + "rate_hz " + std::to_string(s.rate_hz()) +
                                        " is not from 0 to 10000");
    }
    if (!std::isfinite(s.battery()) || s.battery() > 1) {
      return ApiStatus::InvalidArgument(where + "battery " + std::to_string(s.battery()) +
                                        " is not a fraction up to 1 (negative: unknown)");
    }
  }
  return ApiStatus::Ok();
}

bool Over(SessionState s) { return s == SessionState::kFinished || s == SessionState::kEnded; }

ApiStatus StartSession(Store& store, SessionHub& hub, const Caller& caller,
                       const v1::StartSessionRequest& req, v1::Session* out) {
  if (req.routine_id().empty()) return ApiStatus::InvalidArgument("routine_id is empty");
  if (req.routine_id().size() > 64) return ApiStatus::InvalidArgument("routine_id is too long");
  auto mode = SessionModeFrom(static_cast<std::int64_t>(req.mode()));
  if (!mode) {
    return ApiStatus::InvalidArgument("mode must be calibrate, expert playback, live or player "
                                      "playback");
  }
  auto patient = PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  auto routine = store.GetRoutine(req.routine_id());
  if (!routine.ok()) return routine.status();
  std::int64_t source = 0;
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
  } else if (req.source_session_id() != 0) {
    return ApiStatus::InvalidArgument("source_session_id is only for player playback");
  }
  // One session at a time per patient: what was left open ends here.
  auto sessions = store.ListSessions(*patient);
  if (!sessions.ok()) return sessions.status();
  for (const SessionRecord& s : *sessions) {
    if (!Over(s.state)) {
      if (auto ended = hub.End(s.id); !ended.ok()) return ended.status();
    }
  }
  auto session = store.CreateSession(*patient, req.routine_id(), *mode, caller.id(), source);
  if (!session.ok()) return session.status();
  ToProto(*session, out);
  return ApiStatus::Ok();
}

ApiStatus RequestCalibration(Store& store, SessionHub& hub, const Caller& caller,
                             const v1::CalibrationRequest& req, v1::CalibrationResponse* out) {
  auto session = SessionFor(store, caller, req.session_id());
  if (!session.ok()) return session.status();
  if (req.kind() != v1::CALIBRATION_KIND_FULL_RESET &&
      req.kind() != v1::CALIBRATION_KIND_HEADING_RESET) {
    return ApiStatus::InvalidArgument("kind must be full reset or heading reset");
  }
  if (!std::isfinite(req.countdown_s()) || req.countdown_s() < 0 || req.countdown_s() > 60) {
    return ApiStatus::InvalidArgument("countdown_s must be between 0 and 60 seconds");
  }
  auto delivered = hub.RequestCalibration(session->id, req);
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
  std::lock_guard lock(start_mu_);
  return ToGrpcStatus(server::StartSession(store_, hub_, *caller, *req, out));
}

grpc::Status SessionsService::GetCurrentSession(grpc::ServerContext* ctx,
                                                const v1::GetCurrentSessionRequest* req,
                                                v1::Session* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto patient = PatientFor(store_, *caller, req->patient_id());
  if (!patient.ok()) return ToGrpcStatus(patient.status());
  auto session = store_.CurrentSession(*patient);
  if (!session.ok()) return ToGrpcStatus(session.status());
  ToProto(*session, out);
  return grpc::Status::OK;
}

grpc::Status SessionsService::EndSession(grpc::ServerContext* ctx,
                                         const v1::EndSessionRequest* req, v1::Session* out) {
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
  return ToGrpcStatus(server::RequestCalibration(store_, hub_, *caller, *req, out));
}


namespace {

// A stream refused before it began: finishes with the status at once.
template <typename Reactor>
class Refused final : public Reactor {
 public:
  explicit Refused(const ApiStatus& status) { this->Finish(ToGrpcStatus(status)); }
  void OnDone() override { delete this; }
};

// What a stream writes from its slot: the message itself, or the shared event it holds.
template <typename Message>
const Message* Written(const Message* message) {
  return message;
}
inline const v1::WatchEvent* Written(const WatchEventPtr* event) { return event->get(); }

// The writer side of a stream fed by a StreamQueue (channels.h): called when the queue woke it or
// a write completed, it writes the next message or finishes the stream. Finish is the last thing
// it does: the reactor may be gone once it returns.
template <typename Reactor, typename Queue, typename Message>
void WriteNext(Reactor& reactor, Queue& queue, Message* message) {
  switch (queue.Next(message)) {
    case Pull::kItem:
      reactor.StartWrite(Written(message));
      return;
    case Pull::kIdle:
      return;
    case Pull::kClosed:
      reactor.Finish(ToGrpcStatus(queue.closing_status()));
      return;
  }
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
  IngestReactor(grpc::CallbackServerContext* context, Store& store, SessionHub& hub)
      : store_(store), hub_(hub) {
    auto caller = Authenticate(store_, *context);
    if (!caller.ok()) {
      Finish(ToGrpcStatus(caller.status()));
      return;
    }
    caller_ = *caller;
    StartRead(&message_);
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
    StartRead(&message_);
  }

  void Wake() override { Pump(); }

  void OnWriteDone(bool ok) override {
    if (!ok) channel_->Close(ApiStatus::Unavailable("the agent's stream broke"), /*discard=*/true);
    Pump();
  }

  void OnDone() override { delete this; }

 private:
  ApiStatus Hello() {
    if (!message_.has_hello()) {
      return ApiStatus::InvalidArgument("the first ingest message must be hello");
    }
    if (message_.hello().agent_id().size() > 256) {
      return ApiStatus::InvalidArgument("agent_id is longer than 256 bytes");
    }
    auto session = SessionFor(store_, *caller_, message_.hello().session_id());
    if (!session.ok()) return session.status();
    if (session->patient_id != caller_->id()) {
      return ApiStatus::PermissionDenied(
          "frames come only from the patient's own agent: log the agent in as the player");
    }
    auto channel = std::make_shared<AgentChannel>();
    auto attached = hub_.AttachAgent(session->id, channel);
    if (!attached.ok()) return attached.status();
    live_ = attached->live;
    channel_ = std::move(channel);
    v1::IngestReply ready;
    ready.mutable_ready()->set_durable_sequence(attached->durable_sequence);
    ready.mutable_ready()->set_last_sensor_time_s(attached->last_time_s);
    ToProto(attached->record, ready.mutable_ready()->mutable_session());
    channel_->PushReply(std::move(ready));
    channel_->Attach(this);
    return ApiStatus::Ok();
  }

  ApiStatus Handle() {
    switch (message_.body_case()) {
      case v1::IngestMessage::kFrame:
        return hub_.IngestFrame(live_, *channel_, message_.frame());
      case v1::IngestMessage::kSensors:
        if (ApiStatus s = CheckSensorReport(message_.sensors()); !s.ok()) return s;
        // Watchers get what the report says, and nothing an agent added beyond the protocol.
        message_.mutable_sensors()->DiscardUnknownFields();
        hub_.ReportSensors(*live_, message_.sensors());
        return ApiStatus::Ok();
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
  void Pump() { WriteNext(*this, *channel_, &reply_); }

  Store& store_;
  SessionHub& hub_;
  std::optional<Caller> caller_;
  v1::IngestMessage message_;
  v1::IngestReply reply_;
  std::shared_ptr<SessionHub::Live> live_;
  std::shared_ptr<AgentChannel> channel_;
};

// A watcher of a calibrate or live session: the hub pushes events onto its WatchQueue and the
// queue wakes this writer.
class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchEvent>, public StreamWriter {
 public:
  WatchReactor(SessionHub& hub, std::int64_t session_id) : hub_(hub), queue_(hub.NewWatchQueue()) {
    auto live = hub_.AddWatcher(session_id, queue_);
    if (!live.ok()) {
      Finish(ToGrpcStatus(live.status()));
      return;
    }
    live_ = *live;  // none for a session that is over: the queue holds what there is, closed
    queue_->Attach(this);
  }

  void Wake() override { Pump(); }

  void OnWriteDone(bool ok) override {
    if (!ok) queue_->Close(ApiStatus::Ok(), /*discard=*/true);  // the watcher went away
    Pump();
  }

  void OnCancel() override { queue_->Close(ApiStatus::Ok(), /*discard=*/true); }

  void OnDone() override {
    if (live_) hub_.RemoveWatcher(*live_, *queue_);
    delete this;
  }

 private:
  void Pump() { WriteNext(*this, *queue_, &event_); }

  SessionHub& hub_;
  std::shared_ptr<WatchQueue> queue_;
  std::shared_ptr<SessionHub::Live> live_;
  WatchEventPtr event_;  // the one being written
};

// What a playback stream sends, in order: the session, then each frame at its own time on the
// take's clock (followed by its milestone event, if it has one), then the session once more.
struct PlaybackScript {
  SessionRecord session;
  Take take;
  std::vector<std::uint64_t> sequences;
  bool expert = false;
};

ApiResult<PlaybackScript> LoadPlayback(Store& store, RoutineCache& routines,
                                       const SessionRecord& session) {
  PlaybackScript script;
  script.session = session;
  script.expert = session.mode == SessionMode::kExpertPlayback;
  if (script.expert) {
    auto parsed = routines.Get(session.routine_id);
    if (!parsed.ok()) return parsed.status();
    script.take = *(*parsed)->expert;
    for (std::size_t i = 0; i < script.take.frames.size(); ++i) script.sequences.push_back(i + 1);
  } else {
    auto frames = store.ReadTake(session.source_session_id, 0, 0);
    if (!frames.ok()) return frames.status();
    for (const StoredFrame& f : *frames) {
      script.take.frames.push_back(f.frame);
      script.sequences.push_back(f.sequence);
    }
  }
  return script;
}

// Playback sessions have no agent: the server plays the take to each watcher at its own pace,
// with an alarm between frames (no thread sleeps).
//
// Exactly one of these is outstanding at any time until Finish: a write or the alarm. Finish is
// the last thing a path does; OnCancel only cancels the alarm, and the path that owns the
// outstanding operation finishes.
class PlaybackReactor final : public grpc::ServerWriteReactor<v1::WatchEvent> {
 public:
  PlaybackReactor(grpc::CallbackServerContext* context, Store& store,
                  SessionsService::PlaybackRegistry& registry, PlaybackScript script)
      : context_(context), store_(store), registry_(registry), script_(std::move(script)) {
    if (!registry_.Add(context_)) {
      registered_ = false;
      Finish(ToGrpcStatus(ApiStatus::Unavailable("the server is shutting down")));
      return;
    }
    ToProto(script_.session, event_.mutable_session());
    StartWrite(&event_);
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard lock(mu_);
      if (ok && !cancelled_ && !last_) {
        if (Advance()) return;
      }
    }
    Finish(grpc::Status::OK);
  }

  // The library keeps the reactor alive until this returns, so the alarm may be cancelled
  // outside the lock (its callback takes the lock).
  void OnCancel() override {
    bool waiting;
    {
      std::lock_guard lock(mu_);
      cancelled_ = true;
      waiting = waiting_;
    }
    if (waiting) alarm_.Cancel();
  }

  void OnDone() override {
    if (registered_) registry_.Remove(context_);
    delete this;
  }

 private:
  // mu_ held. Starts the next write or the alarm before it; false when the take is over and the
  // closing session went out already (the caller finishes).
  bool Advance() {
    const auto& frames = script_.take.frames;
    if (pending_milestone_ != 0) {
      event_.Clear();
      const double t = frames[next_ - 1].time_s - t0();
      event_.set_session_time_s(t);
      event_.mutable_milestone()->set_kind(script_.expert ? v1::MilestoneEvent::KIND_REACHED
                                                          : v1::MilestoneEvent::KIND_COMPLETED);
      event_.mutable_milestone()->set_number(pending_milestone_);
      event_.mutable_milestone()->set_session_time_s(t);
      pending_milestone_ = 0;
      StartWrite(&event_);
      return true;
    }
    if (next_ < frames.size()) {
      // Pacing: frame i is due at its own time on the take's clock.
      const auto due = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(frames[next_].time_s - t0()));
      waiting_ = true;
      alarm_.Set(ToSystemDeadline(due), [this](bool fired) { OnAlarm(fired); });
      return true;
    }
    if (script_.session.state == SessionState::kActive) {
      (void)store_.SetSessionState(script_.session.id, SessionState::kEnded);
    }
    auto final_record = store_.GetSession(script_.session.id);
    if (!final_record.ok()) return false;
    event_.Clear();
    ToProto(*final_record, event_.mutable_session());
    last_ = true;
    StartWrite(&event_);
    return true;
  }

  void OnAlarm(bool fired) {
    {
      std::lock_guard lock(mu_);
      waiting_ = false;
      if (fired && !cancelled_) {
        const Frame& f = script_.take.frames[next_];
        event_.Clear();
        event_.set_session_time_s(f.time_s - t0());
        ToProto(script_.sequences[next_], f,
                script_.expert ? event_.mutable_expert() : event_.mutable_player());
        pending_milestone_ = f.milestone;
        ++next_;
        StartWrite(&event_);
        return;
      }
    }
    Finish(grpc::Status::OK);
  }

  double t0() const {
    return script_.take.frames.empty() ? 0.0 : script_.take.frames.front().time_s;
  }
  static std::chrono::system_clock::time_point ToSystemDeadline(
      std::chrono::steady_clock::time_point due) {
    return std::chrono::system_clock::now() +
           std::chrono::duration_cast<std::chrono::system_clock::duration>(
               due - std::chrono::steady_clock::now());
  }

  grpc::CallbackServerContext* context_;
  Store& store_;
  SessionsService::PlaybackRegistry& registry_;
  PlaybackScript script_;
  bool registered_ = true;
  std::mutex mu_;
  grpc::Alarm alarm_;
  v1::WatchEvent event_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::size_t next_ = 0;                // the next frame to send
  std::uint32_t pending_milestone_ = 0;  // the frame just sent completes this milestone
  bool waiting_ = false;                 // the alarm is set
  bool cancelled_ = false;
  bool last_ = false;                    // the closing session is being written
};

}  // namespace

grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply>* SessionsService::Ingest(
    grpc::CallbackServerContext* context) {
  return new IngestReactor(context, store_, hub_);
}

grpc::ServerWriteReactor<v1::WatchEvent>* SessionsService::Watch(
    grpc::CallbackServerContext* context, const v1::WatchRequest* request) {
  using Failed = Refused<grpc::ServerWriteReactor<v1::WatchEvent>>;
  auto caller = Authenticate(store_, *context);
  if (!caller.ok()) return new Failed(caller.status());
  auto session = SessionFor(store_, *caller, request->session_id());
  if (!session.ok()) return new Failed(session.status());
  if (session->mode == SessionMode::kExpertPlayback ||
      session->mode == SessionMode::kPlayerPlayback) {
    auto script = LoadPlayback(store_, routines_, *session);
    if (!script.ok()) return new Failed(script.status());
    return new PlaybackReactor(context, store_, playbacks_, std::move(*script));
  }
  return new WatchReactor(hub_, session->id);
}

void SessionsService::Stop() { playbacks_.Stop(); }

bool SessionsService::PlaybackRegistry::Add(grpc::CallbackServerContext* context) {
  std::lock_guard lock(mu_);
  if (stopped_) return false;
  running_.insert(context);
  return true;
}

void SessionsService::PlaybackRegistry::Remove(grpc::CallbackServerContext* context) {
  std::lock_guard lock(mu_);
  running_.erase(context);
}

void SessionsService::PlaybackRegistry::Stop() {
  std::lock_guard lock(mu_);
  stopped_ = true;
  for (grpc::CallbackServerContext* c : running_) c->TryCancel();
}

}  // namespace emotion::server
