// A live session on the server (Sessions.Watch), or the player's history (History.*), as a
// ViewSource. Only this module knows gRPC and the protos: everything arriving is checked and
// turned into domain types here (proto_convert.h), then handed to the views under a mutex.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "emotion/client/connection.h"
#include "model/source.h"

namespace emotion::render {

struct RemoteOptions {
  std::string server;  // HOST:PORT; empty: the token file's first line, else 127.0.0.1:50051
  std::int64_t session = 0;
  std::string token_file;  // empty: $XDG_CONFIG_HOME/emotion/token, else ~/.config/emotion/token
  std::string ca_file;     // PEM roots for TLS; empty: plaintext
  bool history = false;
  // Frame events a second the client asks the server for (WatchRequest.max_event_rate_hz): the
  // display's refresh rate; the server sends the newest frames at most this often.
  double max_event_rate_hz = 60;
  // The capture agent on this PC (its local pose stream, docs/capture-agent.md): while it sends
  // this session's frames the avatar is drawn from them and the server sends only the coaching.
  // Empty: client::kDefaultLocalPoseAddress; "off": the server's frames only.
  std::string agent;
};

class WatchSession : public ViewSource {
 public:
  ~WatchSession() override = default;
  // Waits (up to `timeout`) until there is something to show: a live session's first pose.
  virtual void AwaitPose(std::chrono::milliseconds timeout) { (void)timeout; }
};

// --session ID: watches it (reconnecting when the stream breaks) and sends calibration requests.
// --history: the logged-in player's sessions; --session picks one (default: the newest that has
// a take), which is fetched (History.GetTake) and shown offline, with the progress chart.
Result<std::unique_ptr<WatchSession>> OpenWatchSession(const RemoteOptions& options);

// The log-in of `options` (server, token file, CA) and a channel to the server.
Result<client::Connection> ConnectFor(const RemoteOptions& options);

}  // namespace emotion::render
