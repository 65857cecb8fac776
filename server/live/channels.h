// The two outbound queues of a live session, each feeding one gRPC stream. Producers (the agent's
// ingest callbacks, the writer thread, the ack ticker) push; the stream's reactor writes, one
// message in flight at a time. A push onto an idle stream wakes its writer at once, on the
// pushing thread (a watcher's frames wait for their rate), and the writer takes messages until the
// queue is empty. The queues hold domain values (session_events.h); the writer encodes them. Nobody
// ever waits for a slow reader: its frames are dropped instead (docs/server.md, "Live sessions").
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <variant>
#include <vector>

#include "emotion/mutex.h"
#include "server/live/session_events.h"
#include "server/metrics/server_metrics.h"
#include "server/model/api_status.h"

namespace emotion::server {

// What a queue needs of the stream it feeds.
class StreamWriter {
 public:
  virtual ~StreamWriter() = default;
  // There is something to take. Called without the queue's lock, and not again until the writer
  // has been given kIdle: between the two the writer is active and will come back for more by
  // itself.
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

using SteadyTime = std::chrono::steady_clock::time_point;

// What a watcher asked for (WatchRequest).
struct WatchPreferences {
  // At most this many frame events a second; 0: one event for every frame, as it comes.
  double max_rate_hz = 0;
  // With a rate: an event carries every player frame since the one before (a recorder), not
  // only the latest (a display).
  bool every_frame = false;
  // The watcher has the player's frames from the agent beside it: frame updates carry none, and
  // one that moved neither the expert nor the gate is not queued at all.
  bool without_player = false;
};

// What the writer takes for one message: one event that is not a frame (the session, a
// milestone, a sensor report, the feedback), or a run of frame updates that one message carries.
struct WatchOut {
  SessionEventPtr body;
  std::vector<SessionEventPtr> frames;  // oldest first
  std::uint64_t frames_dropped = 0;     // this watcher's, so far
};

// A watcher's queue. Frame updates are bounded: when `frame_capacity` of them wait, the oldest is
// dropped (and counted, unless the watcher wanted only the latest anyway). Everything else
// (session state, milestone events, gate changes, sensor reports, the feedback) is never dropped;
// a watcher so far behind that `essential_capacity` of those wait is cut off instead with
// RESOURCE_EXHAUSTED (it must watch again).
//
// With a rate, frame updates are held until the next event is due (1 / max_rate_hz after the last
// one): a push when it is due wakes the writer, as does Tick (the hub's ticker). Something
// essential is never held: it goes at once, after the frames that came before it.
class WatchQueue final : public StreamQueue {
 public:
  // `account_id`: whose watch it is (the caps per account, SessionHub::Options).
  WatchQueue(WatchPreferences preferences, std::size_t frame_capacity,
             std::size_t essential_capacity, std::int64_t account_id = 0)
      : preferences_(preferences),
        frame_capacity_(frame_capacity == 0 ? 1 : frame_capacity),
        essential_capacity_(essential_capacity),
        account_id_(account_id) {}

  // In order, waking the writer once at most.
  void Push(std::span<const SessionEventPtr> events,
            SteadyTime now = std::chrono::steady_clock::now()) ABSL_LOCKS_EXCLUDED(mu_);
  void Push(SessionEventPtr event, SteadyTime now = std::chrono::steady_clock::now())
      ABSL_LOCKS_EXCLUDED(mu_);
  // Frames held for the rate that are due by now go out.
  void Tick(SteadyTime now = std::chrono::steady_clock::now()) ABSL_LOCKS_EXCLUDED(mu_);
  // The writer only.
  Pull Next(WatchOut* out, SteadyTime now = std::chrono::steady_clock::now())
      ABSL_LOCKS_EXCLUDED(mu_);

  const WatchPreferences& preferences() const { return preferences_; }
  std::int64_t account_id() const { return account_id_; }
  // From now on the frames this watcher loses are counted there too (may be null; it outlives
  // the queue).
  void CountDropsIn(ServerMetrics* metrics) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Item {
    bool droppable;
    SessionEventPtr event;
  };
  bool Empty() const override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return items_.empty(); }
  void Discard() override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Queues one event; false when the watcher was cut off.
  bool PushLocked(SessionEventPtr event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool Due(SteadyTime now) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A frame update with nothing this watcher wants (WatchPreferences::without_player).
  bool Unwanted(const SessionEvent& event) const;
  bool Paced() const { return preferences_.max_rate_hz > 0; }

  const WatchPreferences preferences_;
  std::deque<Item> items_ ABSL_GUARDED_BY(mu_);
  std::size_t frames_ ABSL_GUARDED_BY(mu_) = 0;  // droppable items in items_
  std::size_t frame_capacity_;
  std::size_t essential_capacity_;
  const std::int64_t account_id_;
  std::uint64_t dropped_ ABSL_GUARDED_BY(mu_) = 0;
  ServerMetrics* metrics_ ABSL_GUARDED_BY(mu_) = nullptr;
  SteadyTime next_due_ ABSL_GUARDED_BY(mu_){};  // paced: when the next frame event may go
};

// The ack an agent gets: the highest sequence that is on disk.
struct DurableAck {
  std::uint64_t durable_sequence = 0;
};
using AgentMessage = std::variant<AgentReply, DurableAck>;

// The replies to one agent's ingest stream: the ready, milestone events, drift corrections and
// calibration requests in order, and the newest ack (acks coalesce: only the highest durable
// sequence matters, and the hub pushes them at most every SessionHub::Options::ack_interval).
class AgentChannel final : public StreamQueue {
 public:
  void PushAck(std::uint64_t durable_sequence) ABSL_LOCKS_EXCLUDED(mu_);
  void PushReply(AgentReply reply) ABSL_LOCKS_EXCLUDED(mu_);
  // A calibration request from a client; false (nothing queued) while kMaxCalibrations wait: an
  // agent that does not read must not make the server keep every request sent to it.
  bool PushCalibration(CalibrationOrder order) ABSL_LOCKS_EXCLUDED(mu_);
  static constexpr std::size_t kMaxCalibrations = 8;
  // The writer only: replies first, in order, then the ack (it never goes backwards).
  Pull Next(AgentMessage* out) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  bool Empty() const override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return replies_.empty() && !ack_;
  }
  void Discard() override ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  std::deque<AgentReply> replies_ ABSL_GUARDED_BY(mu_);
  std::size_t calibrations_ ABSL_GUARDED_BY(mu_) = 0;  // of replies_
  std::optional<std::uint64_t> ack_ ABSL_GUARDED_BY(mu_);
  std::uint64_t last_acked_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace emotion::server
