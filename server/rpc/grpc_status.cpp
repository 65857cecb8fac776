#include "server/rpc/grpc_status.h"

#include <cstdio>

#include "ops/log.h"

namespace emotion::server {

grpc::Status ToGrpcStatus(const ApiStatus& s) {
  switch (s.code()) {
    case ApiCode::kOk:
      return grpc::Status::OK;
    case ApiCode::kInvalidArgument:
      return {grpc::StatusCode::INVALID_ARGUMENT, s.message()};
    case ApiCode::kNotFound:
      return {grpc::StatusCode::NOT_FOUND, s.message()};
    case ApiCode::kAlreadyExists:
      return {grpc::StatusCode::ALREADY_EXISTS, s.message()};
    case ApiCode::kUnauthenticated:
      return {grpc::StatusCode::UNAUTHENTICATED, s.message()};
    case ApiCode::kPermissionDenied:
      return {grpc::StatusCode::PERMISSION_DENIED, s.message()};
    case ApiCode::kFailedPrecondition:
      return {grpc::StatusCode::FAILED_PRECONDITION, s.message()};
    case ApiCode::kResourceExhausted:
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, s.message()};
    case ApiCode::kUnavailable:
      return {grpc::StatusCode::UNAVAILABLE, s.message()};
    case ApiCode::kInternal:
      // The details are for the operator, not the caller.
      ops::Log(ops::Severity::kError, "internal_error", "internal error: " + s.message(),
               {{"code", "INTERNAL"}});
      return {grpc::StatusCode::INTERNAL, "internal server error (see the server's log)"};
  }
  return {grpc::StatusCode::UNKNOWN, s.message()};
}

}  // namespace emotion::server
