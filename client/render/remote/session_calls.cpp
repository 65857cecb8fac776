#include "remote/session_calls.h"

#include <chrono>

#include "emotion/v1/sessions.grpc.pb.h"

namespace emotion::render {

void PrepareCall(const client::Connection& connection, grpc::ClientContext& ctx) {
  v1::Authorize(ctx, connection.token);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
}

Result<std::int64_t> StartSessionCall(const client::Connection& connection,
                                      const v1::StartSessionRequest& request,
                                      const std::string& what) {
  v1::Session session;
  grpc::ClientContext ctx;
  PrepareCall(connection, ctx);
  const grpc::Status s =
      v1::Sessions::NewStub(connection.channel)->StartSession(&ctx, request, &session);
  if (!s.ok()) return Status::FailedPrecondition(what + ": " + s.error_message());
  return session.id();
}

Status EndSessionCall(const client::Connection& connection, std::int64_t session_id,
                      const std::string& what) {
  v1::EndSessionRequest req;
  req.set_session_id(session_id);
  v1::Session session;
  grpc::ClientContext ctx;
  PrepareCall(connection, ctx);
  const grpc::Status s = v1::Sessions::NewStub(connection.channel)->EndSession(&ctx, req, &session);
  if (!s.ok()) return Status::FailedPrecondition(what + ": " + s.error_message());
  return Status::Ok();
}

}  // namespace emotion::render
