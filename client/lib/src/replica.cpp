#include "emotion/client/replica.h"

#include "emotion/v1/metadata.h"
#include "emotion/v1/stream_limits.h"

namespace emotion::client {

std::string ReplicaOf(const grpc::ClientContext& context, const grpc::Status& status) {
  if (status.error_code() != grpc::StatusCode::UNAVAILABLE) return "";
  const auto& trailers = context.GetServerTrailingMetadata();
  const auto found = trailers.find(v1::kReplicaMetadata);
  if (found == trailers.end()) return "";
  const std::string address(found->second.data(), found->second.size());
  return v1::ReplicaAddressPort(address) > 0 ? address : std::string();
}

bool StreamRoute::Follow(const grpc::ClientContext& context, const grpc::Status& status) {
  const std::string replica = ReplicaOf(context, status);
  if (replica.empty() || hops_ >= kMaxHops) {
    target_ = home_;
    hops_ = 0;
    return false;
  }
  ++hops_;
  target_ = replica;
  return true;
}

}  // namespace emotion::client
