// The server's error values. The motion domain's emotion::Status has no notion of who is calling;
// the API adds "who are you" (kUnauthenticated) and "you may not" (kPermissionDenied). Everything
// on a request path returns ApiStatus / ApiResult<T>; ToGrpcStatus (grpc_status.h) is the one
// place that turns them into a grpc::Status.
#pragma once

#include <type_traits>

#include "emotion/status.h"

namespace emotion::server {

enum class ApiCode {
  kOk = 0,
  kInvalidArgument,     // bad input; the message says what and where
  kNotFound,            // an unknown id or name
  kAlreadyExists,       // a name that is taken
  kUnauthenticated,     // no token, or an unknown or expired one
  kPermissionDenied,    // a valid caller who may not do this
  kFailedPrecondition,  // valid, but not in the current state (a finished session, say)
  kResourceExhausted,   // too many failed log-ins, a full queue
  kUnavailable,         // shutting down
  kInternal,            // storage failed; the message is for the operator's log
};

// A domain error keeps its message; its code maps as docs/server.md (errors) says.
ApiCode MapCode(ErrorCode code, std::type_identity<ApiCode>);

using ApiStatus = BasicStatus<ApiCode>;
template <typename T>
using ApiResult = BasicResult<T, ApiCode>;

}  // namespace emotion::server
