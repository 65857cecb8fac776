// The binary take file (docs/take-format.md): a versioned header, then frames in blocks, each
// block with its own CRC-32, written so that a file cut off mid-write still opens with every
// complete block intact, and any other damage is refused with a message naming the block.
#pragma once

#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "emotion/take.h"

namespace emotion {

// What reading found beyond the frames themselves.
struct TakeReadReport {
  std::size_t blocks = 0;              // complete blocks read
  std::size_t truncated_bytes = 0;     // bytes of an incomplete last block that were ignored
  bool truncated() const { return truncated_bytes > 0; }
};

// Writes a take file while recording. Frames are buffered and written as one block by Flush()
// (and automatically every `frames_per_block` frames); a crash loses at most the unflushed block.
// Not thread-safe: one writer per file, called from one thread.
class TakeWriter {
 public:
  static constexpr std::size_t kDefaultFramesPerBlock = 100;

  // Creates (or truncates) `path` and writes the header.
  static Result<std::unique_ptr<TakeWriter>> Create(const std::string& path, const TakeInfo& info,
                                                    std::size_t frames_per_block =
                                                        kDefaultFramesPerBlock);
  // Opens an existing file to append more frames. An incomplete last block (a crash while writing
  // it) is cut off first; its frames are lost, which `report` tells.
  static Result<std::unique_ptr<TakeWriter>> OpenForAppend(const std::string& path,
                                                           TakeReadReport* report = nullptr);
  ~TakeWriter();  // flushes; errors there are lost, call Close() to see them
  TakeWriter(const TakeWriter&) = delete;
  TakeWriter& operator=(const TakeWriter&) = delete;

  // Validates the frame (ValidateFrame) against the previous one, then buffers it.
  Status Append(const Frame& frame);
  // Writes buffered frames as one block and fflush()es; with `sync`, also fsync()s.
  Status Flush(bool sync = false);
  Status Close();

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
};

// Reads a whole take file. A corrupt header, a bad block checksum, a block with impossible
// sizes or invalid frame values fail with kCorrupt and say where; an incomplete last block is
// dropped and reported.
Result<Take> ReadTakeFile(const std::string& path, TakeReadReport* report = nullptr);
// Writes a whole take (header and blocks) to `path`, atomically (a temporary file renamed).
Status WriteTakeFile(const std::string& path, const Take& take);

// The same format in memory.
std::string EncodeTake(const Take& take);
Result<Take> DecodeTake(std::string_view bytes, TakeReadReport* report = nullptr);

// One block on its own (frames with their checksum), for storage that keeps chunks apart, such
// as the server's database. DecodeFrameBlock validates every frame.
std::string EncodeFrameBlock(std::span<const Frame> frames);
Result<std::vector<Frame>> DecodeFrameBlock(std::string_view bytes);

}  // namespace emotion
