// The metadata of an emotion.v1 call, both ends: the bearer token a caller sends and a server
// reads, and the names of the metadata replicas pass each other (docs/server.md, "Replicas").
#pragma once

#include <grpcpp/client_context.h>
#include <grpcpp/support/string_ref.h>

#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <string>

#include "emotion/status.h"

namespace emotion::v1 {

// `authorization: Bearer <token>` on every call that needs a caller.
inline constexpr const char* kAuthorizationMetadata = "authorization";
// Trailing metadata of an Ingest or Watch stream that ended UNAVAILABLE because another replica
// runs the session: that replica's HOST:PORT, at most kMaxReplicaAddressBytes (stream_limits.h).
inline constexpr const char* kReplicaMetadata = "emotion-replica";
// On a call one replica forwards to another, so that the second never forwards it again (two
// replicas that each think the other holds a session must not pass a call back and forth).
inline constexpr const char* kForwardedMetadata = "emotion-forwarded";

// A token longer than this is refused unread.
inline constexpr std::size_t kMaxBearerTokenBytes = 4096;

// Sets `authorization: Bearer <token>` on the call; nothing for an empty token.
void Authorize(grpc::ClientContext& context, const std::string& token);

inline constexpr std::chrono::milliseconds kCallDeadline{5000};

// A unary call's context: the token (Authorize) and a deadline `deadline` from now.
std::unique_ptr<grpc::ClientContext> CallContext(
    const std::string& token, std::chrono::milliseconds deadline = kCallDeadline);

// The token of a call's `authorization: Bearer <token>`. kNotFound when the call has none,
// kInvalidArgument when it is not of that form or longer than kMaxBearerTokenBytes; the
// message says which, for the caller.
Result<std::string> BearerToken(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata);

}  // namespace emotion::v1
