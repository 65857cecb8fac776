// What both ends of the live streams must agree on (sessions.proto), in one place: bounds the
// server refuses what is above, and the agent never sends; and how a replica that does not run a
// session tells the client which one does (docs/server.md, "Replicas").
#pragma once

#include <cstddef>

namespace emotion::v1 {

// Frames one IngestMessage.frames may carry: 2.5 s at 100 Hz, about 60 KB.
inline constexpr std::size_t kMaxBatchFrames = 256;

// Trailing metadata of an Ingest or Watch stream that ended UNAVAILABLE because another replica
// runs the session: that replica's HOST:PORT, at most kMaxReplicaAddressBytes.
inline constexpr const char* kReplicaMetadata = "emotion-replica";
inline constexpr std::size_t kMaxReplicaAddressBytes = 255;

}  // namespace emotion::v1
