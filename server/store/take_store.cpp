#include "server/store/take_store.h"

#include <algorithm>
#include <limits>

#include "emotion/take_file.h"
#include "server/storage/pool.h"
#include "server/store/store_sql.h"

namespace emotion::server {

void EncodeChunks(std::span<const std::uint64_t> sequences, std::span<const Frame> frames,
                  std::vector<EncodedChunk>* out) {
  for (std::size_t begin = 0; begin < frames.size(); begin += kChunkFrames) {
    const std::size_t n = std::min(frames.size() - begin, kChunkFrames);
    EncodedChunk chunk;
    chunk.first_sequence = sequences[begin];
    chunk.last_sequence = sequences[begin + n - 1];
    chunk.frame_count = static_cast<std::int64_t>(n);
    chunk.sequences.resize(n * 8);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t b = 0; b < 8; ++b) {
        chunk.sequences[i * 8 + b] = static_cast<char>((sequences[begin + i] >> (8 * b)) & 0xff);
      }
    }
    chunk.block = EncodeFrameBlock(frames.subspan(begin, n));
    out->push_back(std::move(chunk));
  }
}

ApiStatus DecodeChunk(std::string_view sequences, std::string_view block,
                      std::uint64_t after_sequence, std::size_t max_frames,
                      const std::string& where, std::vector<StoredFrame>* out) {
  auto frames = DecodeFrameBlock(block);
  if (!frames.ok()) return ApiStatus::Internal(where + ": " + frames.status().message());
  if (sequences.size() != frames->size() * 8) {
    return ApiStatus::Internal(where + ": sequence list does not match the frames");
  }
  for (std::size_t i = 0; i < frames->size(); ++i) {
    std::uint64_t seq = 0;
    for (std::size_t b = 8; b-- > 0;) {
      seq = (seq << 8) | static_cast<unsigned char>(sequences[i * 8 + b]);
    }
    if (seq <= after_sequence) continue;
    if (max_frames != 0 && out->size() >= max_frames) break;
    out->push_back({seq, (*frames)[i]});
  }
  return ApiStatus::Ok();
}

ApiResult<std::vector<StoredFrame>> TakeStore::ReadTake(std::int64_t session_id,
                                                        std::uint64_t after_sequence,
                                                        std::size_t max_frames) {
  auto db = pool_.Acquire();
  // Every row read gives at least one frame past after_sequence: max_frames rows are enough.
  auto st = db->Prepare(
      "SELECT first_sequence, sequences, block FROM take_chunks "
      "WHERE session_id = ?1 AND last_sequence > ?2 ORDER BY first_sequence LIMIT ?3");
  if (!st.ok()) return Db(st.status());
  const std::int64_t rows = max_frames == 0 ? std::numeric_limits<std::int64_t>::max()
                                            : static_cast<std::int64_t>(max_frames);
  st->Bind(1, session_id).Bind(2, static_cast<std::int64_t>(after_sequence)).Bind(3, rows);
  std::vector<StoredFrame> out;
  while (max_frames == 0 || out.size() < max_frames) {
    auto row = HasRow(*st);
    if (!row.ok()) return row.status();
    if (!*row) break;
    const std::string where = "session " + std::to_string(session_id) + " chunk at sequence " +
                              std::to_string(st->ColumnInt(0));
    if (ApiStatus s = DecodeChunk(st->ColumnBlob(1), st->ColumnBlob(2), after_sequence, max_frames,
                                  where, &out);
        !s.ok()) {
      return s;
    }
  }
  return out;
}

}  // namespace emotion::server
