#include <cmath>
#include <thread>

#include "access.h"
#include "grpc_status.h"
#include "live_session.h"
#include "proto_convert.h"
#include "services.h"

namespace emotion::server {

namespace {

constexpr auto kPollCancel = std::chrono::milliseconds(200);
constexpr int kMaxSensorReports = 64;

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

grpc::Status SessionsService::Ingest(
    grpc::ServerContext* ctx, grpc::ServerReaderWriter<v1::IngestReply, v1::IngestMessage>* stream) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  v1::IngestMessage message;
  if (!stream->Read(&message)) return grpc::Status::OK;
  if (!message.has_hello()) {
    return ToGrpcStatus(ApiStatus::InvalidArgument("the first ingest message must be hello"));
  }
  if (message.hello().agent_id().size() > 256) {
    return ToGrpcStatus(ApiStatus::InvalidArgument("agent_id is longer than 256 bytes"));
  }
  auto session = SessionFor(store_, *caller, message.hello().session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  if (session->patient_id != caller->id()) {
    return ToGrpcStatus(ApiStatus::PermissionDenied(
        "frames come only from the patient's own agent: log the agent in as the player"));
  }
  auto channel = std::make_shared<AgentChannel>(ctx);
  auto attached = hub_.AttachAgent(session->id, channel);
  if (!attached.ok()) return ToGrpcStatus(attached.status());
  SessionHub::Live& live = *attached->live;
  {
    v1::IngestReply ready;
    ready.mutable_ready()->set_durable_sequence(attached->durable_sequence);
    ready.mutable_ready()->set_last_sensor_time_s(attached->last_time_s);
    ToProto(attached->record, ready.mutable_ready()->mutable_session());
    if (!stream->Write(ready)) {
      hub_.DetachAgent(live, *channel);
      return grpc::Status::OK;
    }
  }
  // Replies go out from their own thread, so a frame is never held up by a write.
  std::thread replies([&] {
    v1::IngestReply reply;
    for (;;) {
      const QueueWait w = channel->Pop(&reply, kPollCancel);
      if (w == QueueWait::kClosed) return;
      if (w == QueueWait::kTimeout) {
        if (ctx->IsCancelled()) return;
        continue;
      }
      if (!stream->Write(reply)) return;
    }
  });
  ApiStatus result;
  while (result.ok() && stream->Read(&message)) {
    switch (message.body_case()) {
      case v1::IngestMessage::kFrame:
        result = hub_.IngestFrame(live, *channel, message.frame());
        break;
      case v1::IngestMessage::kSensors:
        if (message.sensors().sensors_size() > kMaxSensorReports) {
          result = ApiStatus::InvalidArgument("a sensor report lists at most 64 sensors");
        } else {
          hub_.ReportSensors(live, message.sensors());
        }
        break;
      case v1::IngestMessage::kHello:
        result = ApiStatus::InvalidArgument("hello may come only once, first");
        break;
      case v1::IngestMessage::BODY_NOT_SET:
        result = ApiStatus::InvalidArgument("an ingest message must hold a frame or a report");
        break;
    }
  }
  hub_.DetachAgent(live, *channel);
  channel->Close(/*cancel=*/false);
  replies.join();
  return ToGrpcStatus(result);
}

grpc::Status SessionsService::Watch(grpc::ServerContext* ctx, const v1::WatchRequest* req,
                                    grpc::ServerWriter<v1::WatchEvent>* writer) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto session = SessionFor(store_, *caller, req->session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  if (session->mode == SessionMode::kExpertPlayback ||
      session->mode == SessionMode::kPlayerPlayback) {
    return WatchPlayback(ctx, *session, writer);
  }
  auto queue = hub_.NewWatchQueue();
  auto live = hub_.AddWatcher(session->id, queue);
  if (!live.ok()) return ToGrpcStatus(live.status());
  v1::WatchEvent event;
  for (;;) {
    const QueueWait w = queue->Pop(&event, kPollCancel);
    if (w == QueueWait::kClosed) break;
    if (w == QueueWait::kTimeout) {
      if (ctx->IsCancelled() || stopping_) break;
      continue;
    }
    if (!writer->Write(event)) break;
  }
  if (*live) hub_.RemoveWatcher(**live, *queue);
  if (queue->overflowed()) {
    return ToGrpcStatus(ApiStatus::ResourceExhausted(
        "this watcher fell too far behind and was cut off; watch again"));
  }
  return grpc::Status::OK;
}

// Playback sessions have no agent: the server plays the take to each watcher at its own rate.
grpc::Status SessionsService::WatchPlayback(grpc::ServerContext* ctx, const SessionRecord& session,
                                            grpc::ServerWriter<v1::WatchEvent>* writer) {
  Take take;
  std::vector<std::uint64_t> sequences;
  const bool expert = session.mode == SessionMode::kExpertPlayback;
  if (expert) {
    auto record = store_.GetRoutine(session.routine_id);
    if (!record.ok()) return ToGrpcStatus(record.status());
    auto parsed = ParseStoredRoutine(*record);
    if (!parsed.ok()) return ToGrpcStatus(parsed.status());
    take = std::move(parsed->expert);
    for (std::size_t i = 0; i < take.frames.size(); ++i) sequences.push_back(i + 1);
  } else {
    auto frames = store_.ReadTake(session.source_session_id, 0, 0);
    if (!frames.ok()) return ToGrpcStatus(frames.status());
    for (const StoredFrame& f : *frames) {
      take.frames.push_back(f.frame);
      sequences.push_back(f.sequence);
    }
  }
  v1::WatchEvent event;
  ToProto(session, event.mutable_session());
  if (!writer->Write(event)) return grpc::Status::OK;
  const double t0 = take.frames.empty() ? 0.0 : take.frames.front().time_s;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < take.frames.size(); ++i) {
    if (ctx->IsCancelled() || stopping_) return grpc::Status::OK;
    const Frame& f = take.frames[i];
    // Pacing, not waiting for an event: frame i is due at its own time on the take's clock.
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              std::chrono::duration<double>(f.time_s - t0)));
    event.Clear();
    event.set_session_time_s(f.time_s - t0);
    ToProto(sequences[i], f, expert ? event.mutable_expert() : event.mutable_player());
    if (!writer->Write(event)) return grpc::Status::OK;
    if (f.milestone != 0) {
      event.Clear();
      event.set_session_time_s(f.time_s - t0);
      event.mutable_milestone()->set_kind(expert ? v1::MilestoneEvent::KIND_REACHED
                                                 : v1::MilestoneEvent::KIND_COMPLETED);
      event.mutable_milestone()->set_number(f.milestone);
      event.mutable_milestone()->set_session_time_s(f.time_s - t0);
      if (!writer->Write(event)) return grpc::Status::OK;
    }
  }
  if (session.state == SessionState::kActive) {
    (void)store_.SetSessionState(session.id, SessionState::kEnded);
  }
  auto final_record = store_.GetSession(session.id);
  if (final_record.ok()) {
    event.Clear();
    ToProto(*final_record, event.mutable_session());
    writer->Write(event);
  }
  return grpc::Status::OK;
}

}  // namespace emotion::server
