// The frames of stored takes, and the one codec of their rows: a take_chunks row holds an
// EncodeFrameBlock (docs/take-format.md) and, beside it, the agent's sequence numbers
// (little-endian uint64, one per frame). The IngestWriter writes rows with EncodeChunks; the
// TakeStore reads them back with DecodeChunk.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/take.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

// A frame of a stored take with the agent's sequence number.
struct StoredFrame {
  std::uint64_t sequence = 0;
  Frame frame;
};

// One take_chunks row's values.
struct EncodedChunk {
  std::uint64_t first_sequence = 0;
  std::uint64_t last_sequence = 0;
  std::int64_t frame_count = 0;
  std::string sequences;
  std::string block;
};

// The most frames in one row.
inline constexpr std::size_t kChunkFrames = 1000;

// Appends the rows for these frames (sequences increasing, as many as frames), at most
// kChunkFrames frames a row.
void EncodeChunks(std::span<const std::uint64_t> sequences, std::span<const Frame> frames,
                  std::vector<EncodedChunk>* out);
// A row's frames with sequence > after_sequence, appended to `out` until it holds max_frames
// (0: no limit). `where` names the row in errors.
ApiStatus DecodeChunk(std::string_view sequences, std::string_view block,
                      std::uint64_t after_sequence, std::size_t max_frames,
                      const std::string& where, std::vector<StoredFrame>* out);

class TakeStore {
 public:
  explicit TakeStore(storage::Pool& pool) : pool_(pool) {}
  // Frames with sequence > after_sequence, at most max_frames (0: all), in sequence order. Reads
  // only the rows it needs.
  ApiResult<std::vector<StoredFrame>> ReadTake(std::int64_t session_id,
                                               std::uint64_t after_sequence,
                                               std::size_t max_frames);

 private:
  storage::Pool& pool_;
};

}  // namespace emotion::server
