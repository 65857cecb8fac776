// Following a live session to the server replica that runs it (docs/server.md, "Replicas").
// Several emotion-server replicas may share one database; a live session runs on one of them at
// a time. A stream (Ingest or Watch) that reaches another replica ends UNAVAILABLE with the
// owner's HOST:PORT in the trailing metadata `emotion-replica`; the client connects there. When
// that replica fails, the client goes back to where it started (a load balancer, a list of
// replicas, or a single server), which finds the session's new owner.
#pragma once

#include <grpcpp/grpcpp.h>

#include <string>

namespace emotion::client {

// The replica a finished stream names, or "" when it names none (or nothing that is a plain
// HOST:PORT, v1::ReplicaAddressPort: it came over the network).
std::string ReplicaOf(const grpc::ClientContext& context, const grpc::Status& status);

// Where a client's next stream for a session goes.
class StreamRoute {
 public:
  // Streams that are sent from one replica to another this many times in a row, without one that
  // got going in between, go home instead: the replicas disagree for a moment (a lease changing
  // hands), and home resolves it.
  static constexpr int kMaxHops = 3;

  explicit StreamRoute(std::string home) : home_(std::move(home)), target_(home_) {}

  // For the next stream: home, or the replica the last stream named.
  const std::string& target() const { return target_; }
  bool at_home() const { return target_ == home_; }

  // After a stream ended, with its context once Finish returned: true when it named another
  // replica to go to now (target() is that replica). Otherwise target() is home again.
  bool Follow(const grpc::ClientContext& context, const grpc::Status& status);
  // The stream got going (the server answered): the hops start counting again.
  void Settled() { hops_ = 0; }

 private:
  std::string home_;
  std::string target_;
  int hops_ = 0;
};

}  // namespace emotion::client
