#include "emotion/client/connection.h"

#include "emotion/client/token_file.h"

namespace emotion::client {

Result<Connection> Connect(const ConnectOptions& options) {
  Connection c;
  c.token_file = options.token_file.empty() ? DefaultTokenPath() : options.token_file;
  if (options.read_token && !c.token_file.empty()) {
    Result<Login> login = ReadTokenFile(c.token_file);
    if (login.ok()) {
      c.server = login->server;
      c.token = login->token;
    } else if (!options.token_file.empty() || login.status().code() != ErrorCode::kNotFound) {
      // A file named on the command line must be there; any file there must be right.
      return login.status().WithContext(options.token_file.empty() ? "token file" : "--token-file");
    }
  }
  if (!options.server.empty()) c.server = options.server;
  if (c.server.empty()) c.server = kDefaultServer;
  v1::ChannelOptions channel;
  channel.server = c.server;
  channel.max_receive_bytes = options.max_receive_bytes;
  if (!options.ca_file.empty()) {
    Result<std::string> pem = v1::ReadCaFile(options.ca_file);
    if (!pem.ok()) return pem.status().WithContext("--ca");
    channel.ca_pem = *pem;
    c.ca_pem = std::move(pem).value();
  }
  c.channel = v1::OpenChannel(channel);
  return c;
}

}  // namespace emotion::client
