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

// A TokenKey (token_keys.h) with a fixed label for each side.
enum class LocalPoseKey { kClient, kAgent };
std::string LocalPoseKeyFor(std::string_view token, LocalPoseKey side);

// One call's proof: a TokenKey of the side's key over both nonces. The client asks the agent for
// a nonce (CaptureAgent.Challenge), picks one of its own (NewLocalPoseNonce), and sends the kClient
// proof as its bearer token with both nonces; the agent, which takes its nonce once and for 10 s
// only, answers with the kAgent proof in its initial metadata (kAgentProofHeader), which the client
// checks (SameSecret) before it draws a frame. An overheard proof opens nothing later, and
// whoever squats the port cannot answer for the agent (docs/capture-agent.md, "Local pose stream").
std::string LocalPoseProof(std::string_view token, LocalPoseKey side, std::string_view agent_nonce,
                           std::string_view client_nonce);
inline constexpr const char* kAgentProofHeader = "x-emotion-agent-proof";
// 32 random bytes as 64 lowercase hex digits.
std::string NewLocalPoseNonce();
bool IsLocalPoseNonce(std::string_view text);

}  // namespace emotion::client
