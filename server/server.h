// The session server as one object: storage, the ingest writer, the live sessions and the gRPC
// services (with health checking and reflection). main() parses flags and calls RunServer();
// tests start a Server in-process on port 0.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "server/live/session_hub.h"
#include "server/model/api_status.h"
#include "server/rpc/export_calls.h"
#include "server/rpc/services.h"
#include "server/store/credentials.h"

namespace emotion::server {

// HTTP/2 limits of every connection (docs/server.md, "Limits"). Clients' keepalives must match:
// they ping at most every min_ping_interval while a stream is open (emotion/v1/channel.h does).
struct TransportOptions {
  int max_concurrent_streams = 32;                        // per connection; more wait their turn
  std::chrono::milliseconds keepalive_time{60000};        // the server pings a quiet client...
  std::chrono::milliseconds keepalive_timeout{20000};     // ...and drops it without an answer
  std::chrono::milliseconds min_ping_interval{10000};     // a client pinging more often is cut off
  std::chrono::milliseconds max_connection_age{3600000};  // then GOAWAY: reconnect
  std::chrono::milliseconds max_connection_age_grace{5400000};  // open streams may finish
  std::chrono::milliseconds max_connection_idle{1800000};       // no call for this long: close
};

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  std::string db_path = "var/emotion.db";
  std::string tls_cert_file, tls_key_file;  // both or neither
  bool allow_remote = false;                // without TLS, listen on a non-loopback address anyway
  // HOST:PORT clients and the other replicas reach this server at, when several run on one
  // database: turns on session leases (docs/server.md, "Replicas"). Port 0: the port bound.
  // Empty: one server, every session runs here.
  std::string advertise;
  // PEM roots the other replicas' advertised addresses are checked against, when they are TLS,
  // for the calls forwarded to them; empty: plain text (docs/server.md, "Replicas").
  std::string peer_ca_file;
  // Tokens' lifetime and the password hash's cost.
  AccountStore::Options accounts;
  // For the request paths' connections and the writer's alike. An ack frees the agent's spool, so
  // it must mean on disk across a power cut too: synchronous_full (the default) fsyncs every
  // commit (docs/benchmarks.md measures the cost). max_bytes: the file grows to at most this many
  // bytes (0: as far as the disk allows); beyond it frames are refused as on a full disk, and
  // everything else goes on.
  storage::Database::Options database;
  std::chrono::microseconds commit_interval{50000};
  std::size_t max_unstored_frames = 1000000;  // IngestWriter::Options
  std::size_t max_message_bytes = 16 << 20;
  TransportOptions transport;
  SessionHub::Options hub;
  // How often every open stream's log-in and permission are checked again (StreamGuard).
  std::chrono::milliseconds revocation_interval{250};
  // Streams (agents, watchers and exports) one account may hold open at once.
  std::size_t max_streams_per_account = 16;
  // Exports running at once, in all and of one account, and how long one may stall.
  ExportCalls::Options exports;
  // Self-registration, the size of uploads and the per-patient quotas, as the services apply them.
  ServiceOptions service;
  std::function<std::int64_t()> clock;  // Unix seconds; empty: the system clock
  // HOST:PORT /metrics is served on in Prometheus' format (ops::ListenAddress spells it;
  // docs/operations.md, "Metrics"); port 0 picks a free one. Empty: no metrics listener.
  std::string metrics_listen;
};

// Refuses a non-loopback address without TLS unless allowed (INVALID_ARGUMENT says why).
ApiStatus CheckListenAddress(const ServerOptions& options);

class Server {
 public:
  // Opens the database (migrating it), starts the writer and listens. Returns once the server
  // accepts connections.
  static ApiResult<std::unique_ptr<Server>> Start(const ServerOptions& options);
  ~Server();  // Shutdown()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const { return port_; }
  // The port /metrics is served on; 0 without ServerOptions::metrics_listen.
  int metrics_port() const;
  // Graceful stop: no new streams, agents and watchers cut off, every frame received committed,
  // active sessions marked interrupted. Idempotent; safe from any thread but a handler's.
  void Shutdown();
  // Blocks until Shutdown() has finished.
  void Wait();
  // Sessions held in memory now (running, or with an agent or watcher attached).
  std::size_t live_sessions() const;

  struct Impl;

 private:
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

// For emotion-server --create-admin: creates an admin account in the database at `db_path`.
ApiStatus CreateAdmin(const std::string& db_path, const std::string& name,
                      const std::string& password, const PasswordLimits& limits);

}  // namespace emotion::server
