// The capture agent's local pose stream (agent.proto; docs/capture-agent.md, "Local pose
// stream"), as both of its ends see it: the address, and the keys by which each proves to the
// other that it holds the player's log-in without sending the token itself (anyone may listen on
// a loopback port the agent does not hold). `emotion-agent --local-listen` and
// `emotion-client --agent` default to the same address.
#pragma once

#include <string>
#include <string_view>

#include "emotion/client/token_keys.h"

namespace emotion::client {

inline constexpr const char* kDefaultLocalPoseAddress = "127.0.0.1:50052";

// A TokenKey (token_keys.h) with a fixed label for each side. The client sends kClient as its
// bearer token; the agent answers with kAgent in its initial metadata (kAgentProofHeader), which
// the client checks (SameSecret) before it draws a frame.
enum class LocalPoseKey { kClient, kAgent };
std::string LocalPoseKeyFor(std::string_view token, LocalPoseKey side);
inline constexpr const char* kAgentProofHeader = "x-emotion-agent-proof";

}  // namespace emotion::client
