// Bounds of the live streams that both ends must agree on (sessions.proto), in one place: the
// server refuses what is above them, and the agent never sends it.
#pragma once

#include <cstddef>

namespace emotion::v1 {

// Frames one IngestMessage.frames may carry: 2.5 s at 100 Hz, about 60 KB.
inline constexpr std::size_t kMaxBatchFrames = 256;

}  // namespace emotion::v1
