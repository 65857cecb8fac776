#include "emotion/v1/metadata.h"

#include <string_view>

namespace emotion::v1 {

void Authorize(grpc::ClientContext& context, const std::string& token) {
  if (!token.empty()) context.AddMetadata(kAuthorizationMetadata, "Bearer " + token);
}

std::unique_ptr<grpc::ClientContext> CallContext(const std::string& token,
                                                 std::chrono::milliseconds deadline) {
  auto context = std::make_unique<grpc::ClientContext>();
  Authorize(*context, token);
  context->set_deadline(std::chrono::system_clock::now() + deadline);
  return context;
}

Result<std::string> BearerToken(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) {
  constexpr std::string_view kBearer = "Bearer ";
  const auto it = metadata.find(kAuthorizationMetadata);
  if (it == metadata.end()) {
    return Status::NotFound("no 'authorization: Bearer <token>' metadata; log in first");
  }
  const std::string_view value(it->second.data(), it->second.size());
  if (value.size() <= kBearer.size() || value.substr(0, kBearer.size()) != kBearer) {
    return Status::InvalidArgument("authorization metadata must be 'Bearer <token>'");
  }
  if (value.size() > kMaxBearerTokenBytes) {
    return Status::InvalidArgument("authorization metadata longer than " +
                                   std::to_string(kMaxBearerTokenBytes) + " bytes");
  }
  return std::string(value.substr(kBearer.size()));
}

}  // namespace emotion::v1
