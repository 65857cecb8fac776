// A channel to an emotion.v1 server as every end of the wire opens one: the agent, the rendering
// client, emotionctl and the portal to the server, a replica to its peers, the client to the
// agent's local pose stream. The CA (or plain text), the message size, and keepalives that match
// the server's ping policy (docs/server.md, "Limits", has the server's side of the numbers).
#pragma once

#include <grpcpp/channel.h>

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
  // Not zero: after a failed connect, try again after at most this long (gRPC's own backoff grows
  // to two minutes). For a peer that comes and goes on this PC: the local pose stream.
  std::chrono::milliseconds reconnect_backoff{0};
};

// Reads a PEM file (a certificate, its key, a CA bundle) of at most 1 MiB, reading no more than
// that whatever the path names (/dev/zero); errors name `what` and the file ("the TLS key
// /etc/emotion/tls/key.pem is larger than 1 MiB").
Result<std::string> ReadPemFile(const std::string& path, const std::string& what);
// Reads a CA bundle for ChannelOptions::ca_pem: ReadPemFile, and it must hold a certificate.
Result<std::string> ReadCaFile(const std::string& path);

// Connects lazily, on the first call. Also turns off Abseil's mutex deadlock detection, once
// (emotion/v1/mutex_checks.h).
std::shared_ptr<grpc::Channel> OpenChannel(const ChannelOptions& options);

}  // namespace emotion::v1
