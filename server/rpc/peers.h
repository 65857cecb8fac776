// Channels from this replica to the others, for the calls one forwards to the replica that runs a
// session (docs/server.md, "Replicas"): a calibration request reaches the agent only where the
// agent streams. Plain text, or TLS checked against --peer-ca when the advertised addresses are
// TLS (a load balancer's per-replica ports, deploy/group/). Thread-safe.
#pragma once

#include <grpcpp/grpcpp.h>

#include <map>
#include <memory>
#include <string>

#include "emotion/mutex.h"

namespace emotion::server {

class Peers {
 public:
  // `ca_pem` empty: plain text.
  explicit Peers(std::string ca_pem) : ca_pem_(std::move(ca_pem)) {}

  // A channel to the replica advertised at `address`, kept for the next call.
  std::shared_ptr<grpc::Channel> To(const std::string& address) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  static constexpr std::size_t kMaxChannels = 16;  // replicas of a group; more: start again
  const std::string ca_pem_;
  Mutex mu_;
  std::map<std::string, std::shared_ptr<grpc::Channel>> channels_ ABSL_GUARDED_BY(mu_);
};

}  // namespace emotion::server
