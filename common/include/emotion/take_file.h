// The binary take file (docs/take-format.md): a versioned header, then frames in blocks, each
// block with its own CRC-32, written so that a file cut off mid-write still opens with every
// complete block intact, and any other damage is refused with a message naming the block.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/take.h"

namespace emotion {

// Format constants (docs/take-format.md).
// Version 2 adds the skipped milestones to the header, version 3 the gate records after them,
// version 4 the worn segments after those. A take is written as the lowest version that holds
// what it has (1 without any, 2 with skipped milestones only, 4 only when a segment is unworn), so
// earlier readers read it; this program reads 1..kTakeFileVersion (docs/take-format.md).
inline constexpr std::uint16_t kTakeFileVersion = 4;
inline constexpr std::size_t kMaxFramesPerBlock = 10000;
// One frame in a block: time, milestone, ten quaternions of f64 (docs/take-format.md).
inline constexpr std::size_t kTakeFrameBytes = 8 + 4 + 10 * 4 * 8;
// What `frames` frames take in a take file at the least (their blocks' headers come on top).
inline constexpr std::size_t TakeFileBytes(std::size_t frames) { return frames * kTakeFrameBytes; }

// CRC-32 with the IEEE 802.3 polynomial (reflected 0xEDB88320, initial and final value
// 0xFFFFFFFF), as in zlib and PNG: Crc32("123456789") == 0xCBF43926.
std::uint32_t Crc32(std::string_view bytes);

// What reading found beyond the frames themselves.
struct TakeReadReport {
  std::size_t blocks = 0;           // complete blocks read
  std::size_t truncated_bytes = 0;  // bytes of an incomplete last block that were ignored
  bool truncated() const { return truncated_bytes > 0; }
};

// Writes a take file while recording. Frames are buffered and written as one block by Flush()
// (and automatically every `frames_per_block` frames); a crash loses at most the unflushed block.
// Not thread-safe: one writer per file, called from one thread.
class TakeWriter {
 public:
  static constexpr std::size_t kDefaultFramesPerBlock = 100;

  // Creates (or truncates) `path` and writes the header.
  // Fails with kInvalidArgument for bad metadata (ValidateInfo) or frames_per_block outside
  // 1..kMaxFramesPerBlock, with kIo (naming the path) when the file cannot be written.
  static Result<std::unique_ptr<TakeWriter>> Create(
      const std::string& path, const TakeInfo& info,
      std::size_t frames_per_block = kDefaultFramesPerBlock);
  // Opens an existing file to append more frames. An incomplete last block (a crash while writing
  // it) is cut off first; its frames are lost, which `report` tells.
  static Result<std::unique_ptr<TakeWriter>> OpenForAppend(const std::string& path,
                                                           TakeReadReport* report = nullptr);
  ~TakeWriter();  // flushes; errors there are lost, call Close() to see them
  TakeWriter(const TakeWriter&) = delete;
  TakeWriter& operator=(const TakeWriter&) = delete;

  // Validates the frame (ValidateFrame, with quaternions kept bit for bit when already unit, see
  // CheckedUnit) against the previous one, then buffers it. kInvalidArgument names the
  // frame's index in the take.
  Status Append(const Frame& frame);
  // Writes buffered frames as one block and fflush()es; with `sync`, also fsync()s.
  Status Flush(bool sync = false);
  Status Close();

  // Frames accepted so far, the unflushed ones included; after OpenForAppend, counting the frames
  // already in the file.
  std::size_t frames_written() const { return frames_written_; }
  double last_time_s() const { return last_time_s_; }

 private:
  TakeWriter(std::FILE* file, std::string path, std::size_t frames_per_block);
  std::FILE* file_;
  std::string path_;
  std::size_t frames_per_block_;
  std::vector<Frame> pending_;
  std::size_t frames_written_ = 0;
  double last_time_s_ = 0;
  Status broken_;  // the first failed write; the file may end in a partial block after it
};

// Reads a whole take file. A corrupt header, a bad block checksum, a block with impossible
// sizes or invalid frame values fail with kCorrupt and say where; an incomplete last block is
// dropped and reported.
Result<Take> ReadTakeFile(const std::string& path, TakeReadReport* report = nullptr);
// Writes a whole take (header and blocks) to `path`, atomically (`path`.tmp, then renamed).
// The metadata and every frame are validated first (kInvalidArgument names the frame).
Status WriteTakeFile(const std::string& path, const Take& take);

// The same format in memory. A take file is its header (EncodeTake of a take without frames)
// followed by blocks (EncodeFrameBlock). EncodeTake writes what it is given without checking it
// (DecodeTake will check); blocks hold at most TakeWriter::kDefaultFramesPerBlock frames.
std::string EncodeTake(const Take& take);
Result<Take> DecodeTake(std::string_view bytes, TakeReadReport* report = nullptr);

// One block on its own (frames with their checksum), for storage that keeps chunks apart, such
// as the server's database. EncodeFrameBlock requires frames.size() <= kMaxFramesPerBlock (it
// aborts otherwise: a programming error). DecodeFrameBlock needs exactly one whole block and
// validates every frame, times not before `previous_time_s` and non-decreasing.
std::string EncodeFrameBlock(std::span<const Frame> frames);
Result<std::vector<Frame>> DecodeFrameBlock(std::string_view bytes, double previous_time_s = 0);

}  // namespace emotion
