// The session server as one object: storage, the ingest writer, the live sessions and the gRPC
// services (with health checking and reflection). main() parses flags and calls RunServer();
// tests start a Server in-process on port 0.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "api_status.h"
#include "credentials.h"
#include "session_hub.h"

namespace emotion::server {

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  std::string db_path = "var/emotion.db";
  std::string tls_cert_file, tls_key_file;  // both or neither
  bool allow_remote = false;  // without TLS, listen on a non-loopback address anyway
  bool allow_self_registration = false;
  std::int64_t token_ttl_s = 12 * 3600;
  PasswordLimits password_limits = PasswordLimits::Interactive();
  bool synchronous_full = false;
  std::chrono::microseconds commit_interval{50000};
  std::size_t max_unstored_frames = 1000000;  // IngestWriter::Options
  std::size_t max_message_bytes = 16 << 20;
  SessionHub::Options hub;
  std::function<std::int64_t()> clock;  // Unix seconds; empty: the system clock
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
