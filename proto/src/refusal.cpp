#include "emotion/v1/refusal.h"

#include "emotion/v1/status.pb.h"

namespace emotion::v1 {

grpc::Status WithRefusedFrame(const grpc::Status& status, std::uint64_t sequence) {
  RpcStatus details;
  details.set_code(static_cast<int>(status.error_code()));
  details.set_message(status.error_message());
  FrameRefused refused;
  refused.set_sequence(sequence);
  details.add_details()->PackFrom(refused);
  return grpc::Status(status.error_code(), status.error_message(), details.SerializeAsString());
}

std::optional<std::uint64_t> RefusedFrame(const grpc::Status& status) {
  const std::string& bytes = status.error_details();
  if (status.ok() || bytes.empty() || bytes.size() > kMaxStatusDetailsBytes) return std::nullopt;
  RpcStatus details;
  if (!details.ParseFromString(bytes)) return std::nullopt;
  for (const google::protobuf::Any& any : details.details()) {
    FrameRefused refused;
    if (any.Is<FrameRefused>() && any.UnpackTo(&refused) && refused.sequence() != 0) {
      return refused.sequence();
    }
  }
  return std::nullopt;
}

}  // namespace emotion::v1
