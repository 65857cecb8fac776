// The spool: every frame the agent records, on disk before it is sent, with its sequence number,
// and the upload state next to it (FILE.state: the session it belongs to, the highest sequence
// the server has made durable). After a restart the agent appends to the same file and uploads
// what the server does not have. docs/capture-agent.md, "Spool and resume".
//
// Sequence numbers: frame i of the file (from 0) has sequence offset + i + 1. The offset is 0
// unless the server already had more frames than the file (the file was lost or replaced), so
// new frames continue after what is stored and nothing is stored twice.
//
// Thread-safe: the recorder appends while the uploader reads and acknowledges.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "emotion/mutex.h"
#include "emotion/take_file.h"

namespace emotion::agent {

struct SequencedFrame {
  std::uint64_t sequence = 0;
  Frame frame;
};

struct SpoolState {
  std::int64_t session_id = 0;  // 0: not yet attached to a session
  std::uint64_t offset = 0;
  // Highest sequence the server reported durable, moved on over skipped ones right after it.
  std::uint64_t acked = 0;
  // Sequences the server refused for good (Spool::Skip): never sent again. Kept until the
  // server's durable sequence passes them.
  std::set<std::uint64_t> skipped;
};

class Spool {
 public:
  // Frames kept in memory for upload; older unacknowledged ones are read back from the file.
  static constexpr std::size_t kMaxInMemory = 360000;  // an hour at 100 Hz, about 120 MB

  // Opens `path` for appending (cutting off a torn last block) or creates it with `info`, and
  // reads `path`.state. Unacknowledged frames are loaded for upload.
  static Result<std::unique_ptr<Spool>> Open(const std::string& path, const TakeInfo& info,
                                             std::string* notice = nullptr);
  ~Spool();

  // Writes the frame and flushes it to the file before it may be sent. Returns its sequence.
  Result<std::uint64_t> Append(const Frame& frame);

  // Frames with sequence > `after`, at most `max`, oldest first.
  std::vector<SequencedFrame> After(std::uint64_t after, std::size_t max);
  // Waits until a frame after `after` exists or `deadline`; true if one does.
  bool WaitForFrameAfter(std::uint64_t after, std::chrono::steady_clock::time_point deadline);
  void WakeWaiters();

  // The server made everything up to `durable` durable: forget it from memory, persist the state
  // (at most every kStateSaveInterval, outside the frame lock, so acks never hold up recording; a
  // state a little behind after a crash only means a few frames are sent again, and the server
  // stores each sequence once).
  Status Acknowledge(std::uint64_t durable);
  static constexpr std::chrono::milliseconds kStateSaveInterval{100};

  // The server refused frame `sequence` for good (it is invalid to it, not merely unstorable
  // now): After() leaves it out from now on, also after a restart (it is kept in the state
  // file), and it counts as acknowledged. Fails when the frame is not waiting for upload (at or
  // below the ack, or not recorded) or when kMaxSkipped refused frames are already waiting.
  Status Skip(std::uint64_t sequence);
  static constexpr std::size_t kMaxSkipped = 10000;

  // Attaches the spool to `session_id`, resuming after `durable`. When the spool belongs to
  // another session, the file is moved aside to FILE.<old session> (with a notice saying how many
  // frames were never uploaded) and a fresh spool starts at sequence 1.
  Status Attach(std::int64_t session_id, std::uint64_t durable, std::string* notice);

  SpoolState state();
  std::uint64_t last_sequence();
  double last_time_s();
  std::uint64_t unacknowledged();  // recorded, not durable on the server, and not skipped
  const std::string& path() const { return path_; }

 private:
  Spool(std::string path, TakeInfo info);
  Status SaveStateLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  static Status WriteState(const std::string& path, const SpoolState& state);
  Status ReloadFromFileLocked(std::uint64_t after) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  Status StartFreshLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void SetAckedLocked(std::uint64_t durable) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string path_;
  const TakeInfo info_;
  Mutex mu_;
  CondVar cv_;
  std::unique_ptr<TakeWriter> writer_ ABSL_GUARDED_BY(mu_);
  SpoolState state_ ABSL_GUARDED_BY(mu_);
  std::uint64_t frames_in_file_ ABSL_GUARDED_BY(mu_) = 0;
  double last_time_s_ ABSL_GUARDED_BY(mu_) = 0;
  // Sequences > state_.acked, ascending, possibly a suffix.
  std::deque<SequencedFrame> pending_ ABSL_GUARDED_BY(mu_);
  std::chrono::steady_clock::time_point last_state_save_ ABSL_GUARDED_BY(mu_){};
  Mutex state_file_mu_ ABSL_ACQUIRED_AFTER(mu_);  // orders state file writes made outside mu_
};

// Reads a state file; a missing one is a fresh state.
Result<SpoolState> ReadSpoolState(const std::string& path);

}  // namespace emotion::agent
