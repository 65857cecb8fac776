// A live session on the server (Sessions.Watch), or the player's history (History.*), as a
// ViewSource. Only this module knows gRPC and the protos: everything arriving is checked and
// turned into domain types here (proto_convert.h), then handed to the views under a mutex.
#pragma once

#include <memory>

#include "app/options.h"
#include "model/source.h"

namespace emotion::render {

class WatchSession : public ViewSource {
 public:
  ~WatchSession() override = default;
};

// The server address and token: --server and --token-file override the token file, whose first
// line is the server address and second the bearer token.
struct Credentials {
  std::string server;
  std::string token;
};
Result<Credentials> LoadCredentials(const ClientOptions& options);

// --session ID: watches it (reconnecting when the stream breaks) and sends calibration requests.
// --history: the logged-in player's sessions; --session picks one (default: the newest that has
// a take), which is fetched (History.GetTake) and shown offline, with the progress chart.
Result<std::unique_ptr<WatchSession>> OpenWatchSession(const ClientOptions& options);

}  // namespace emotion::render
