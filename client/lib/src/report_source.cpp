#include "emotion/client/report_source.h"

#include <ctime>

#include "emotion/client/connection.h"
#include "emotion/feedback_json.h"
#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"

namespace emotion::client {
namespace {

// A minute's call is enough for an hour's take.
std::unique_ptr<grpc::ClientContext> Call(const std::string& token) {
  return v1::CallContext(token, std::chrono::seconds(60));
}

bool Failed(ReportError& error, grpc::Status status, std::string what) {
  error.status = std::move(status);
  error.message = std::move(what);
  return false;
}

}  // namespace

std::string DateText(std::int64_t unix_s) {
  if (unix_s == 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M", &tm);
  return buf;
}

bool FetchSessionTake(const std::shared_ptr<grpc::Channel>& channel, const std::string& token,
                      std::int64_t session_id, Take& out, ReportError& error) {
  auto history = v1::History::NewStub(channel);
  // In pieces (ExportTakeStream), so no one reply has to hold a long take; a server before 0.4
  // has only the one-reply ExportTake.
  v1::ExportTakeRequest req;
  req.set_session_id(session_id);
  req.set_format("take");
  std::string bytes;
  grpc::Status st;
  {
    auto ctx = Call(token);
    auto reader = history->ExportTakeStream(ctx.get(), req);
    v1::ExportTakeChunk chunk;
    while (reader->Read(&chunk)) bytes += chunk.data();
    st = reader->Finish();
  }
  if (st.error_code() == grpc::StatusCode::UNIMPLEMENTED) {
    v1::ExportTakeResponse resp;
    st = history->ExportTake(Call(token).get(), req, &resp);
    bytes = std::move(*resp.mutable_content());
  }
  if (!st.ok()) return Failed(error, st, st.error_message());
  auto take = DecodeTake(bytes);
  if (!take.ok()) return Failed(error, {}, "the player's take: " + take.status().message());
  out = std::move(*take);
  return true;
}

bool FetchReport(const std::shared_ptr<grpc::Channel>& channel, const std::string& token,
                 std::int64_t session_id, ReportInput& out, ReportError& error) {
  auto history = v1::History::NewStub(channel);
  auto routines = v1::Routines::NewStub(channel);
  auto accounts = v1::Accounts::NewStub(channel);
  grpc::Status st;
  v1::GetSessionRequest sreq;
  sreq.set_session_id(session_id);
  v1::Session session;
  if (!(st = history->GetSession(Call(token).get(), sreq, &session)).ok()) {
    return Failed(error, st, st.error_message());
  }
  v1::FeedbackResponse feedback_resp;
  if (!(st = history->GetFeedback(Call(token).get(), sreq, &feedback_resp)).ok()) {
    return Failed(error, st, st.error_message());
  }
  auto feedback = FeedbackFromJson(feedback_resp.json());
  if (!feedback.ok())
    return Failed(error, {}, "the server's feedback: " + feedback.status().message());
  Take player;
  if (!FetchSessionTake(channel, token, session_id, player, error)) return false;
  v1::GetRoutineRequest rreq;
  rreq.set_id(session.routine_id());
  v1::Routine routine_msg;
  if (!(st = routines->GetRoutine(Call(token).get(), rreq, &routine_msg)).ok()) {
    return Failed(error, st, st.error_message());
  }
  auto expert = DecodeTake(routine_msg.expert_take());
  if (!expert.ok()) return Failed(error, {}, "the expert take: " + expert.status().message());
  auto routine = ParseRoutine(routine_msg.source_text(), routine_msg.id() + ".routine");

  out = ReportInput{};
  out.patient = "patient " + std::to_string(session.patient_id());
  // A therapist or admin finds the patient's name in their list; a player reports on themselves.
  v1::ListAccountsResponse list;
  v1::Account me;
  if (accounts->ListAccounts(Call(token).get(), v1::ListAccountsRequest(), &list).ok()) {
    for (const auto& a : list.accounts()) {
      if (a.id() == session.patient_id())
        out.patient = a.display_name().empty() ? a.name() : a.display_name();
    }
  } else if (accounts->WhoAmI(Call(token).get(), v1::WhoAmIRequest(), &me).ok() &&
             me.id() == session.patient_id()) {
    out.patient = me.display_name().empty() ? me.name() : me.display_name();
  }
  out.session = "session " + std::to_string(session_id);
  out.date = DateText(session.started_unix());
  if (routine.ok()) out.routine = std::move(*routine);
  out.feedback = std::move(*feedback);
  out.expert = std::move(*expert);
  out.player = std::move(player);
  v1::GetProgressRequest preq;
  preq.set_patient_id(session.patient_id());
  preq.set_routine_id(session.routine_id());
  v1::GetProgressResponse progress;
  if (history->GetProgress(Call(token).get(), preq, &progress).ok()) {
    for (const auto& p : progress.points()) {
      out.progress.push_back({DateText(p.started_unix()), p.score(), p.pose_score(),
                              p.timing_score(), p.smoothness_score()});
    }
  }
  return true;
}

}  // namespace emotion::client
