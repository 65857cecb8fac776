// How a program on the command line reaches the session server (the capture agent, the rendering
// client, emotionctl, the portal): where the server is and who the caller is, from the log-in file
// `emotionctl login` writes or what the command line says instead. The channel itself and the
// token on each call are the wire library's (emotion/v1/channel.h, emotion/v1/metadata.h).
#pragma once

#include <grpcpp/channel.h>

#include <cstddef>
#include <memory>
#include <string>

#include "emotion/status.h"
#include "emotion/v1/channel.h"
#include "emotion/v1/metadata.h"

namespace emotion::client {

inline constexpr const char* kDefaultServer = "127.0.0.1:50051";

// What a program's command line says: --server, --token-file, --ca.
struct ConnectOptions {
  std::string server;      // empty: line 1 of the token file, else kDefaultServer
  std::string token_file;  // empty: DefaultTokenPath() (emotion/client/token_file.h)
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
