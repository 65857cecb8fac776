// The one way the agent, the rendering client and emotionctl reach the server: a channel with
// the server's CA (or plaintext) and keepalives that match the server's ping policy, and the
// bearer token on a call. docs/server.md, "Limits", has the server's side of the numbers.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include "emotion/status.h"

namespace emotion::v1 {

struct ChannelOptions {
  std::string server;  // HOST:PORT
  std::string ca_pem;  // PEM roots to check the server's certificate; empty: plaintext
  std::size_t max_receive_bytes = 64 << 20;
  // While a stream is open and quiet, ping the connection this often and give it up when an
  // answer takes longer than keepalive_timeout: a dead network shows within 40 s, not at the
  // kernel's TCP timeout (minutes). The server cuts off clients that ping more often than every
  // 10 s (TransportOptions::min_ping_interval), so this must stay above that.
  std::chrono::milliseconds keepalive_time{30000};
  std::chrono::milliseconds keepalive_timeout{10000};
};

// Reads a CA bundle for ChannelOptions::ca_pem; errors name the file. At most 1 MiB.
Result<std::string> ReadCaFile(const std::string& path);

// Also turns off Abseil's mutex deadlock detection, once (mutex_checks.h).
std::shared_ptr<grpc::Channel> OpenChannel(const ChannelOptions& options);

// `authorization: Bearer <token>` on the call; nothing for an empty token.
void Authorize(grpc::ClientContext& context, const std::string& token);

}  // namespace emotion::v1
