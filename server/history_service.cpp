#include "access.h"
#include "emotion/feedback_json.h"
#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "grpc_status.h"
#include "proto_convert.h"
#include "services.h"

namespace emotion::server {

namespace {

constexpr std::uint32_t kDefaultPage = 1000;
constexpr std::uint32_t kMaxPage = 10000;

ApiStatus GetTake(Store& store, const Caller& caller, const v1::GetTakeRequest& req,
                  v1::GetTakeResponse* out) {
  auto session = SessionFor(store, caller, req.session_id());
  if (!session.ok()) return session.status();
  if (req.max_frames() > kMaxPage) {
    return ApiStatus::InvalidArgument("max_frames must be at most 10000");
  }
  const std::uint32_t page = req.max_frames() == 0 ? kDefaultPage : req.max_frames();
  // One more than asked, to know whether another page follows.
  auto frames = store.ReadTake(session->id, req.after_sequence(), page + 1);
  if (!frames.ok()) return frames.status();
  const bool more = frames->size() > page;
  if (more) frames->pop_back();
  for (const StoredFrame& f : *frames) {
    v1::TakeFrame* p = out->add_frames();
    ToProto(f.sequence, f.frame, p->mutable_frame());
    p->set_milestone(f.frame.milestone);
  }
  out->set_next_after_sequence(more ? frames->back().sequence : 0);
  return ApiStatus::Ok();
}

ApiStatus ExportTake(Store& store, const Caller& caller, const v1::ExportTakeRequest& req,
                     v1::ExportTakeResponse* out) {
  auto session = SessionFor(store, caller, req.session_id());
  if (!session.ok()) return session.status();
  if (req.format() != "csv" && req.format() != "bvh" && req.format() != "take") {
    return ApiStatus::InvalidArgument("format must be csv, bvh or take, not '" +
                                      req.format().substr(0, 16) + "'");
  }
  auto frames = store.ReadTake(session->id, 0, 0);
  if (!frames.ok()) return frames.status();
  Take take;
  take.info.routine = session->routine_id;
  take.info.rate_hz = 100;
  take.info.player = "patient-" + std::to_string(session->patient_id);
  take.info.recorded_at = UtcNowIso8601();
  take.info.source = "session:" + std::to_string(session->id);
  for (StoredFrame& f : *frames) take.frames.push_back(std::move(f.frame));
  // The milestones the player did not hold, as the finished session's feedback records them.
  if (auto feedback = store.GetFeedback(session->id); feedback.ok()) {
    if (auto parsed = FeedbackFromJson(feedback->json); parsed.ok()) {
      for (const SegmentFeedback& s : parsed->segments) {
        if (s.skipped) take.info.skipped_milestones.push_back(s.index);
      }
    }
  }
  const std::string base = "session-" + std::to_string(session->id);
  if (req.format() == "csv") {
    out->set_content(TakeToCsv(take));
    out->set_file_name(base + ".csv");
  } else if (req.format() == "bvh") {
    out->set_content(TakeToBvh(take));
    out->set_file_name(base + ".bvh");
  } else {
    out->set_content(EncodeTake(take));
    out->set_file_name(base + ".take");
  }
  return ApiStatus::Ok();
}

}  // namespace

grpc::Status HistoryService::ListSessions(grpc::ServerContext* ctx,
                                          const v1::ListSessionsRequest* req,
                                          v1::ListSessionsResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto patient = PatientFor(store_, *caller, req->patient_id());
  if (!patient.ok()) return ToGrpcStatus(patient.status());
  auto sessions = store_.ListSessions(*patient);
  if (!sessions.ok()) return ToGrpcStatus(sessions.status());
  for (const SessionRecord& s : *sessions) ToProto(s, out->add_sessions());
  return grpc::Status::OK;
}

grpc::Status HistoryService::GetSession(grpc::ServerContext* ctx,
                                        const v1::GetSessionRequest* req, v1::Session* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto session = SessionFor(store_, *caller, req->session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  ToProto(*session, out);
  return grpc::Status::OK;
}

grpc::Status HistoryService::GetTake(grpc::ServerContext* ctx, const v1::GetTakeRequest* req,
                                     v1::GetTakeResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::GetTake(store_, *caller, *req, out));
}

grpc::Status HistoryService::GetFeedback(grpc::ServerContext* ctx,
                                         const v1::GetSessionRequest* req,
                                         v1::FeedbackResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto session = SessionFor(store_, *caller, req->session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  auto feedback = store_.GetFeedback(session->id);
  if (!feedback.ok()) return ToGrpcStatus(feedback.status());
  out->set_json(feedback->json);
  out->set_table(feedback->table);
  return grpc::Status::OK;
}

grpc::Status HistoryService::GetProgress(grpc::ServerContext* ctx,
                                         const v1::GetProgressRequest* req,
                                         v1::GetProgressResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto patient = PatientFor(store_, *caller, req->patient_id());
  if (!patient.ok()) return ToGrpcStatus(patient.status());
  if (req->routine_id().size() > 64) {
    return ToGrpcStatus(ApiStatus::InvalidArgument("routine_id is too long"));
  }
  auto points = store_.Progress(*patient, req->routine_id());
  if (!points.ok()) return ToGrpcStatus(points.status());
  for (const ProgressRecord& p : *points) {
    v1::ProgressPoint* q = out->add_points();
    q->set_session_id(p.session_id);
    q->set_started_unix(p.started_unix);
    q->set_routine_id(p.routine_id);
    q->set_score(p.feedback.score);
    q->set_pose_score(p.feedback.pose_score);
    q->set_timing_score(p.feedback.timing_score);
    q->set_smoothness_score(p.feedback.smoothness_score);
  }
  return grpc::Status::OK;
}

grpc::Status HistoryService::ExportTake(grpc::ServerContext* ctx,
                                        const v1::ExportTakeRequest* req,
                                        v1::ExportTakeResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::ExportTake(store_, *caller, *req, out));
}

}  // namespace emotion::server
