// The two outbound queues of a live session, each feeding one gRPC stream. Producers (the agent's
// ingest callbacks, the writer thread, the ack ticker) push; the stream's reactor writes, one
// message in flight at a time. A push onto an idle stream wakes its writer at once, on the
// pushing thread, and the writer takes messages until the queue is empty. Nobody ever waits for a
// slow reader: its frames are dropped instead (docs/server.md, "Live sessions").
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>

#include "api_status.h"
#include "emotion/mutex.h"
#include "emotion/v1/sessions.pb.h"

namespace emotion::server {

// A watch event is built once and shared, unchanged, by every watcher of its session (and held by
// each stream until its write is done).
using WatchEventPtr = std::shared_ptr<const v1::WatchEvent>;

// A new, empty event in an arena of its own: building a frame's event (two poses and the gate's
// ten segments) then costs one allocation instead of one per message in it, and freeing it one.
std::shared_ptr<v1::WatchEvent> NewWatchEvent();

// What a queue needs of the stream it feeds.
class StreamWriter {
 public:
  virtual ~StreamWriter() = default;
  // There is something to take. Called without the queue's lock, and not again until the writer
  // has been given kIdle: between the two the writer is active and will come back for more by itself.
  virtual void Wake() = 0;
};

enum class Pull {
  kItem,    // write this, then take again
  kIdle,    // nothing now; the writer is woken when something comes
  kClosed,  // write nothing more: finish the stream (with closing_status())
};

// Shared shape of the two queues: the writer's attachment and the active flag that keeps at most
// one Wake or write outstanding, and the close.
class StreamQueue {
 public:
  // The writer of the stream; messages pushed before it attached are kept and delivered. Called
  // once.
  void Attach(StreamWriter* writer) ABSL_LOCKS_EXCLUDED(mu_);
  // No more messages after those queued; the stream then finishes with `status`. `discard`: drop
  // what is queued too (the stream is cut off). The first close's status wins.
  void Close(ApiStatus status = ApiStatus::Ok(), bool discard = false) ABSL_LOCKS_EXCLUDED(mu_);
  // The status to finish the stream with, once Next returned kClosed.
  ApiStatus closing_status() const ABSL_LOCKS_EXCLUDED(mu_);

 protected:
  // The writer the caller must Wake (after unlocking), or nullptr.
  StreamWriter* ClaimWake() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // From the writer's Next when there is nothing to write.
  Pull Idle() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  virtual bool Empty() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) = 0;
  virtual void Discard() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) = 0;

  mutable Mutex mu_;
  StreamWriter* writer_ ABSL_GUARDED_BY(mu_) = nullptr;
  // A Wake is under way or the writer is writing: it will take again.
  bool active_ ABSL_GUARDED_BY(mu_) = false;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  ApiStatus closing_status_ ABSL_GUARDED_BY(mu_);
};

// A watcher's queue. Frames (player, expert, per-frame gate updates, sensor reports) are bounded:
// when `frame_capacity` of them wait, the oldest is dropped and counted. Everything else (session
// state, milestone events, gate changes, the feedback) is never dropped; a watcher so far behind
// that `essential_capacity` of those wait is cut off instead with RESOURCE_EXHAUSTED (it must
// watch again).
class WatchQueue final : public StreamQueue {
 public:
  WatchQueue(std::size_t frame_capacity, std::size_t essential_capacity)
      : frame_capacity_(frame_capacity == 0 ? 1 : frame_capacity),
        essential_capacity_(essential_capacity) {}

  void PushFrame(WatchEventPtr event) ABSL_LOCKS_EXCLUDED(mu_);
  void PushEssential(WatchEventPtr event) ABSL_LOCKS_EXCLUDED(mu_);
  // The writer only. The event as pushed, or, once this watcher has lost frames, a copy that
  // says how many.
  Pull Next(WatchEventPtr* out) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Item {
    bool droppable;
    WatchEventPtr event;
  };
  bool Empty() const override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return items_.empty(); }
  void Discard() override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Push(Item item) ABSL_LOCKS_EXCLUDED(mu_);

  std::deque<Item> items_ ABSL_GUARDED_BY(mu_);
  std::size_t frames_ ABSL_GUARDED_BY(mu_) = 0;
  std::size_t frame_capacity_;
  std::size_t essential_capacity_;
  std::uint64_t dropped_ ABSL_GUARDED_BY(mu_) = 0;
};

// The replies to one agent's ingest stream: milestone events and calibration requests in order,
// and the newest ack (acks coalesce: only the highest durable sequence matters, and the hub pushes
// them at most every SessionHub::Options::ack_interval).
class AgentChannel final : public StreamQueue {
 public:
  void PushAck(std::uint64_t durable_sequence) ABSL_LOCKS_EXCLUDED(mu_);
  void PushReply(v1::IngestReply reply) ABSL_LOCKS_EXCLUDED(mu_);
  // A calibration request from a client; false (nothing queued) while kMaxCalibrations wait: an
  // agent that does not read must not make the server keep every request sent to it.
  bool PushCalibration(v1::CalibrationRequest request) ABSL_LOCKS_EXCLUDED(mu_);
  static constexpr std::size_t kMaxCalibrations = 8;
  // The writer only: events first, in order, then the ack (it never goes backwards).
  Pull Next(v1::IngestReply* out) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  bool Empty() const override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return replies_.empty() && !ack_;
  }
  void Discard() override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  std::deque<v1::IngestReply> replies_ ABSL_GUARDED_BY(mu_);
  std::size_t calibrations_ ABSL_GUARDED_BY(mu_) = 0;  // of replies_
  std::optional<std::uint64_t> ack_ ABSL_GUARDED_BY(mu_);
  std::uint64_t last_acked_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace emotion::server
