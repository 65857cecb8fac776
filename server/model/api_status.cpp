#include "server/model/api_status.h"

namespace emotion::server {

ApiCode MapCode(ErrorCode code, std::type_identity<ApiCode>) {
  switch (code) {
    case ErrorCode::kOk:
      return ApiCode::kOk;
    case ErrorCode::kInvalidArgument:
      return ApiCode::kInvalidArgument;
    case ErrorCode::kNotFound:
      return ApiCode::kNotFound;
    case ErrorCode::kUnsupported:
      return ApiCode::kInvalidArgument;
    case ErrorCode::kFailedPrecondition:
      return ApiCode::kFailedPrecondition;
    // Another transaction holds what was asked for: the caller may try again.
    case ErrorCode::kBusy:
      return ApiCode::kUnavailable;
    // Stored bytes that fail their checks and a refusing disk are the operator's problem.
    case ErrorCode::kCorrupt:
      return ApiCode::kInternal;
    case ErrorCode::kIo:
      return ApiCode::kInternal;
  }
  return ApiCode::kInternal;
}

}  // namespace emotion::server
