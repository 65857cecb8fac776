// The calls the client's own buttons make on a session (Record expert and Stop, Start and End
// session on the today screen): each carries the log-in's token and a 10 s deadline, and a
// refusal comes back as `what` and the server's words.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <string>

#include "emotion/client/connection.h"
#include "emotion/status.h"
#include "emotion/v1/sessions.pb.h"

namespace emotion::render {

// The token and the deadline on `ctx`.
void PrepareCall(const client::Connection& connection, grpc::ClientContext& ctx);

// Sessions.StartSession: the new session's id.
Result<std::int64_t> StartSessionCall(const client::Connection& connection,
                                      const v1::StartSessionRequest& request,
                                      const std::string& what);
// Sessions.EndSession.
Status EndSessionCall(const client::Connection& connection, std::int64_t session_id,
                      const std::string& what);

}  // namespace emotion::render
