// Frames between the domain (emotion/take.h) and the wire (emotion.v1.PoseFrame), for the
// clients: what goes out as the agent records it, and what comes in checked as untrusted input.
// Orientations as docs/conventions.md says: unit quaternions (w, x, y, z), relative to the parent
// segment, ten segments in canonical order.
#pragma once

#include <cstdint>

#include "emotion/take.h"
#include "emotion/v1/types.pb.h"

namespace emotion::client {

void ToProto(std::uint64_t sequence, const Frame& frame, v1::PoseFrame* out);

// Exactly ten unit quaternions (renormalised within 1e-3, CheckedUnit); the error names the
// frame's sequence and the segment.
Result<Pose> PoseFromProto(const v1::PoseFrame& frame);

}  // namespace emotion::client
