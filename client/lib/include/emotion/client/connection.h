// The one way every client of the session server (the capture agent, the rendering client,
// emotionctl, and the web portal to come) reaches it: where the server is and who the caller is
// (the log-in file `emotionctl login` writes, or what the command line says instead), a channel
// with the server's CA (or plaintext) and keepalives that match the server's ping policy, and the
// bearer token on each call. docs/server.md, "Limits", has the server's side of the numbers.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include "emotion/status.h"

namespace emotion::client {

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

// Reads a CA bundle for ChannelOptions::ca_pem; errors name the file. At most 1 MiB.
Result<std::string> ReadCaFile(const std::string& path);

// Also turns off Abseil's mutex deadlock detection, once (emotion/v1/mutex_checks.h).
std::shared_ptr<grpc::Channel> OpenChannel(const ChannelOptions& options);

// `authorization: Bearer <token>` on the call; nothing for an empty token.
void Authorize(grpc::ClientContext& context, const std::string& token);

inline constexpr const char* kDefaultServer = "127.0.0.1:50051";
inline constexpr std::chrono::milliseconds kCallDeadline{5000};

// A unary call's context: the token (Authorize) and a deadline `deadline` from now.
std::unique_ptr<grpc::ClientContext> CallContext(const std::string& token,
                                                 std::chrono::milliseconds deadline = kCallDeadline);

// What a program's command line says: --server, --token-file, --ca.
struct ConnectOptions {
  std::string server;      // empty: line 1 of the token file, else kDefaultServer
  std::string token_file;  // empty: DefaultTokenPath() (emotion/token_file.h)
  std::string ca_file;     // empty: plaintext
  // False: the token file is not read at all (logging in, which writes a new one).
  bool read_token = true;
  std::size_t max_receive_bytes = 64 << 20;
};

// The server, the caller's token and a channel to the server.
struct Connection {
  std::string server;
  std::string token;       // empty: not logged in
  std::string token_file;  // the file it came from, or where a log-in would go
  std::string ca_pem;      // the --ca roots; empty: plaintext
  std::shared_ptr<grpc::Channel> channel;
};

// Resolves ConnectOptions and opens the channel (connecting lazily, on the first call). A token
// file named with --token-file must be there; the default one may be missing (not logged in), but
// a file that is there must read. Errors name the option or file that was wrong.
Result<Connection> Connect(const ConnectOptions& options);

}  // namespace emotion::client
