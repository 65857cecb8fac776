// The structured refusal of one frame (status.proto's FrameRefused), both ends: the server adds
// it to the status an ingest stream ends with, the agent reads it to skip that frame and go on.
#pragma once

#include <grpcpp/support/status.h>

#include <cstddef>
#include <cstdint>
#include <optional>

namespace emotion::v1 {

// Details longer than this are not read.
inline constexpr std::size_t kMaxStatusDetailsBytes = 4096;

// `status` (not OK) with the detail that frame `sequence` was refused.
grpc::Status WithRefusedFrame(const grpc::Status& status, std::uint64_t sequence);

// The frame a status names as refused: from its detail when it has one that says so (a sequence
// of at least 1), otherwise nothing. Details that do not parse, or are too long, say nothing.
std::optional<std::uint64_t> RefusedFrame(const grpc::Status& status);

}  // namespace emotion::v1
