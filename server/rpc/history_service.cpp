#include <functional>

#include "emotion/feedback_json.h"
#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "emotion/take_opensense.h"
#include "emotion/v1/codec.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/proto_convert.h"
#include "server/rpc/services.h"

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
  auto frames = store.takes().ReadTake(session->id, req.after_sequence(), page + 1);
  if (!frames.ok()) return frames.status();
  const bool more = frames->size() > page;
  if (more) frames->pop_back();
  for (const StoredFrame& f : *frames) {
    v1::TakeFrame* p = out->add_frames();
    v1::ToProto(f.sequence, f.frame, p->mutable_frame());
    p->set_milestone(f.frame.milestone);
  }
  out->set_next_after_sequence(more ? frames->back().sequence : 0);
  return ApiStatus::Ok();
}

// The export's file in pieces of about kExportPieceBytes, each handed to `emit` in order (false:
// the caller went away; stop). Frames are read a page at a time and only up to the session's
// durable sequence when the export began, so a live session's later frames do not change a file
// whose BVH header already counted them.
constexpr std::size_t kExportPage = 1000;
constexpr std::size_t kExportPieceBytes = 256 << 10;

ApiStatus ExportPieces(Store& store, const SessionRecord* session, const v1::ExportTakeRequest& req,
                       std::string* file_name, const std::function<bool(std::string&&)>& emit) {
  if (req.format() != "csv" && req.format() != "bvh" && req.format() != "opensense" &&
      req.format() != "take") {
    return ApiStatus::InvalidArgument("format must be csv, bvh, opensense or take, not '" +
                                      req.format().substr(0, 16) + "'");
  }
  Take head;
  head.info.routine = session->routine_id;
  head.info.rate_hz = 100;
  head.info.player = (session->kind == SessionKind::kExpertRecording ? "expert-" : "patient-") +
                     std::to_string(session->patient_id);
  // When it was recorded, so that two exports of a session are the same bytes (a backup's
  // restore is checked so).
  head.info.recorded_at = UtcIso8601(session->started_unix);
  head.info.source = "session:" + std::to_string(session->id);
  head.info.worn = session->worn;
  // What the gate did at each milestone (the waits, required holds, tolerances and skips the
  // stored feedback was computed with), stored with the finished session's feedback, so that
  // whoever rates the exported take gets the same feedback (feedback_options.h). A session
  // finished before schema version 4 has only its skipped milestones, from its feedback.
  auto gate = store.feedback().GateRecords(session->id);
  if (!gate.ok()) return gate.status();
  for (const GateRecord& r : *gate) AddGateRecord(head.info, r);
  if (gate->empty()) {
    if (auto feedback = store.feedback().GetFeedback(session->id); feedback.ok()) {
      if (auto parsed = FeedbackFromJson(feedback->json); parsed.ok()) {
        for (const SegmentFeedback& s : parsed->segments) {
          if (s.skipped) head.info.skipped_milestones.push_back(s.index);
        }
      }
    }
  }
  if (Status s = ValidateInfo(head.info); !s.ok()) {
    return ApiStatus::Internal("session " + std::to_string(session->id) + ": " + s.message());
  }
  const std::string& format = req.format();
  *file_name =
      "session-" + std::to_string(session->id) + "." + (format == "opensense" ? "sto" : format);
  std::string piece = format == "csv"         ? CsvHeader() + "\n"
                      : format == "bvh"       ? BvhHeader(session->frame_count, head.info.rate_hz)
                      : format == "opensense" ? OpenSenseHeader(head.info.rate_hz, head.info.worn)
                                              : EncodeTake(head);
  const std::uint64_t last = session->durable_sequence;
  std::uint64_t after = 0, written = 0;
  std::vector<Frame> page;
  while (after < last && written < session->frame_count) {
    auto frames = store.takes().ReadTake(session->id, after, kExportPage);
    if (!frames.ok()) return frames.status();
    if (frames->empty()) break;
    page.clear();
    for (StoredFrame& f : *frames) {
      if (f.sequence > last || written + page.size() >= session->frame_count) break;
      page.push_back(std::move(f.frame));
    }
    after = frames->back().sequence;
    written += page.size();
    if (format == "csv") {
      AppendCsvRows(page, piece, head.info.worn);
    } else if (format == "bvh") {
      AppendBvhFrames(page, piece);
    } else if (format == "opensense") {
      AppendOpenSenseRows(page, piece, head.info.worn);
    } else {
      // Blocks as EncodeTake writes them, so the file is the same whichever way it was made.
      const std::span<const Frame> all(page);
      for (std::size_t i = 0; i < all.size(); i += TakeWriter::kDefaultFramesPerBlock) {
        piece += EncodeFrameBlock(
            all.subspan(i, std::min(TakeWriter::kDefaultFramesPerBlock, all.size() - i)));
      }
    }
    // Whole pieces go out as soon as there are any; the rest waits for the next page.
    std::size_t sent = 0;
    for (; piece.size() - sent >= kExportPieceBytes; sent += kExportPieceBytes) {
      if (!emit(piece.substr(sent, kExportPieceBytes)))
        return ApiStatus::Unavailable("the caller went away");
    }
    piece.erase(0, sent);
    if (frames->size() < kExportPage) break;
  }
  if (format == "bvh" && written != session->frame_count) {
    return ApiStatus::Internal("session " + std::to_string(session->id) + " counts " +
                               std::to_string(session->frame_count) + " frames but " +
                               std::to_string(written) + " were read");
  }
  if (!piece.empty() && !emit(std::move(piece)))
    return ApiStatus::Unavailable("the caller went away");
  return ApiStatus::Ok();
}

// The unary export's largest file: under gRPC's send limit (64 MiB) with room for the message
// around it. A larger take is exported with ExportTakeStream (emotionctl 0.4 and newer).
constexpr std::size_t kMaxUnaryExportBytes = 48 << 20;

ApiStatus ExportTake(Store& store, const SessionRecord& session, const v1::ExportTakeRequest& req,
                     ExportCalls::Call& call, v1::ExportTakeResponse* out) {
  std::string content, name;
  bool too_large = false;
  ApiStatus s = ExportPieces(store, &session, req, &name, [&](std::string&& piece) {
    call.Progress();
    too_large = content.size() + piece.size() > kMaxUnaryExportBytes;
    if (too_large) return false;
    content += piece;
    return true;
  });
  if (too_large) {
    return ApiStatus::FailedPrecondition(
        "session " + std::to_string(session.id) + "'s " + req.format() + " export is over " +
        std::to_string(kMaxUnaryExportBytes >> 20) +
        " MiB, too large for one reply: export it with ExportTakeStream (emotionctl 0.4 or newer)");
  }
  if (!s.ok()) return call.why().ok() ? s : call.why();
  out->set_content(std::move(content));
  out->set_file_name(name);
  return ApiStatus::Ok();
}

// The caller's session of an export request, and the export's place among those running.
struct Export {
  SessionRecord session;
  std::unique_ptr<ExportCalls::Call> call;
};
ApiResult<Export> BeginExport(Store& store, ExportCalls& exports, grpc::ServerContext& ctx,
                              const v1::ExportTakeRequest& req) {
  auto caller = Authenticate(store, ctx);
  if (!caller.ok()) return caller.status();
  auto session = SessionFor(store, *caller, req.session_id());
  if (!session.ok()) return session.status();
  auto call = exports.Begin(
      ctx, StreamGrant{caller->token_hash, caller->id(), caller->role(), session->patient_id});
  if (!call.ok()) return call.status();
  return Export{std::move(*session), std::move(*call)};
}

}  // namespace

grpc::Status HistoryService::ListSessions(grpc::ServerContext* ctx,
                                          const v1::ListSessionsRequest* req,
                                          v1::ListSessionsResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto patient = SessionOwnerFor(store_, *caller, req->patient_id());
  if (!patient.ok()) return ToGrpcStatus(patient.status());
  auto sessions = store_.sessions().ListSessions(*patient);
  if (!sessions.ok()) return ToGrpcStatus(sessions.status());
  for (const SessionRecord& s : *sessions) ToProto(s, out->add_sessions());
  return grpc::Status::OK;
}

grpc::Status HistoryService::GetSession(grpc::ServerContext* ctx, const v1::GetSessionRequest* req,
                                        v1::Session* out) {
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

grpc::Status HistoryService::GetFeedback(grpc::ServerContext* ctx, const v1::GetSessionRequest* req,
                                         v1::FeedbackResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  auto session = SessionFor(store_, *caller, req->session_id());
  if (!session.ok()) return ToGrpcStatus(session.status());
  auto feedback = store_.feedback().GetFeedback(session->id);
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
  auto points = store_.feedback().Progress(*patient, req->routine_id());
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

grpc::Status HistoryService::ExportTakeStream(grpc::ServerContext* ctx,
                                              const v1::ExportTakeRequest* req,
                                              grpc::ServerWriter<v1::ExportTakeChunk>* writer) {
  auto begun = BeginExport(store_, exports_, *ctx, *req);
  if (!begun.ok()) return ToGrpcStatus(begun.status());
  ExportCalls::Call& call = *begun->call;
  std::string name;
  bool first = true;
  ApiStatus s = ExportPieces(store_, &begun->session, *req, &name, [&](std::string&& piece) {
    v1::ExportTakeChunk chunk;
    chunk.set_data(std::move(piece));
    if (first) chunk.set_file_name(name);
    first = false;
    const bool written = !ctx->IsCancelled() && writer->Write(chunk);
    call.Progress();
    return written;
  });
  // Cancelled by the guard or for stalling: say so rather than "the caller went away".
  return ToGrpcStatus(s.ok() || call.why().ok() ? s : call.why());
}

grpc::Status HistoryService::ExportTake(grpc::ServerContext* ctx, const v1::ExportTakeRequest* req,
                                        v1::ExportTakeResponse* out) {
  auto begun = BeginExport(store_, exports_, *ctx, *req);
  if (!begun.ok()) return ToGrpcStatus(begun.status());
  return ToGrpcStatus(server::ExportTake(store_, begun->session, *req, *begun->call, out));
}

}  // namespace emotion::server
