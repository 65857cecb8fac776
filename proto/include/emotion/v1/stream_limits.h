// What both ends of the live streams must agree on (sessions.proto), in one place: bounds the
// server refuses what is above, and the agent never sends; and how a replica that does not run a
// session tells the client which one does (docs/server.md, "Replicas").
#pragma once

#include <cstddef>
#include <string_view>

namespace emotion::v1 {

// Frames one IngestMessage.frames may carry: 2.5 s at 100 Hz, about 60 KB.
inline constexpr std::size_t kMaxBatchFrames = 256;

// The longest replica address a stream's trailing metadata may name (kReplicaMetadata, metadata.h).
inline constexpr std::size_t kMaxReplicaAddressBytes = 255;

// The port of a replica's address, HOST:PORT with HOST a name, an IPv4 address or a bracketed
// IPv6 one, at most kMaxReplicaAddressBytes; -1 for anything else (a gRPC target with a scheme,
// a list, a path: the address comes over the network, and a client sends its token there).
inline int ReplicaAddressPort(std::string_view address) {
  if (address.empty() || address.size() > kMaxReplicaAddressBytes) return -1;
  const std::size_t colon = address.rfind(':');
  if (colon == std::string_view::npos || colon == 0) return -1;
  const std::string_view host = address.substr(0, colon);
  const std::string_view port = address.substr(colon + 1);
  const bool bracketed = host.size() > 2 && host.front() == '[' && host.back() == ']';
  for (std::size_t i = bracketed ? 1 : 0; i < host.size() - (bracketed ? 1 : 0); ++i) {
    const char c = host[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || (bracketed && c == ':');
    if (!ok) return -1;
  }
  if (port.empty() || port.size() > 5) return -1;
  int value = 0;
  for (const char c : port) {
    if (c < '0' || c > '9') return -1;
    value = value * 10 + (c - '0');
  }
  return value <= 65535 ? value : -1;
}

}  // namespace emotion::v1
