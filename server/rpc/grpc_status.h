// The one place where the server's errors become gRPC statuses.
#pragma once

#include <grpcpp/support/status.h>

#include "server/model/api_status.h"

namespace emotion::server {

grpc::Status ToGrpcStatus(const ApiStatus& status);

}  // namespace emotion::server
