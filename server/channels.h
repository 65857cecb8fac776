// The two outbound queues of a live session. Each is filled by whoever produces events (the
// ingest thread, the writer thread) and drained by the one gRPC handler thread that writes to its
// stream, so a slow reader never holds up a producer.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

#include "emotion/v1/sessions.pb.h"

namespace grpc {
class ServerContext;
}

namespace emotion::server {

enum class QueueWait { kItem, kTimeout, kClosed };

// A watcher's queue. Frames (player, expert, per-frame gate updates, sensor reports) are bounded:
// when `frame_capacity` of them wait, the oldest is dropped and counted. Everything else (session
// state, milestone events, gate changes, the feedback) is never dropped; a watcher so far behind
// that `essential_capacity` of those wait is closed instead (it must reconnect).
class WatchQueue {
 public:
  WatchQueue(std::size_t frame_capacity, std::size_t essential_capacity)
      : frame_capacity_(frame_capacity), essential_capacity_(essential_capacity) {}

  void PushFrame(v1::WatchEvent event);
  void PushEssential(v1::WatchEvent event);
  // No more events after those queued.
  void Close();
  // Waits up to `timeout` for the next event.
  QueueWait Pop(v1::WatchEvent* out, std::chrono::milliseconds timeout);
  std::uint64_t dropped() const;
  bool overflowed() const;

 private:
  struct Item {
    bool droppable;
    v1::WatchEvent event;
  };
  mutable std::mutex mu_;
  std::condition_variable ready_;
  std::deque<Item> items_;
  std::size_t frames_ = 0;
  std::size_t frame_capacity_;
  std::size_t essential_capacity_;
  std::uint64_t dropped_ = 0;
  bool closed_ = false;
  bool overflowed_ = false;
};

// The replies to one agent's ingest stream: milestone events and calibration requests in order,
// and the newest ack (acks coalesce: only the highest durable sequence matters).
class AgentChannel {
 public:
  // Acks go out at most once per `min_ack_interval` (the newest one then): an agent needs them
  // to free its spool, not once per frame.
  explicit AgentChannel(grpc::ServerContext* context,
                        std::chrono::milliseconds min_ack_interval = std::chrono::milliseconds(20))
      : context_(context), min_ack_interval_(min_ack_interval) {}

  void PushAck(std::uint64_t durable_sequence);
  void PushReply(v1::IngestReply reply);
  // Ends the stream: the writer stops after what is queued, and the handler's Read() is cancelled
  // when `cancel` (a shutdown, or another agent took the session over).
  void Close(bool cancel);
  QueueWait Pop(v1::IngestReply* out, std::chrono::milliseconds timeout);
  bool closed() const;

 private:
  mutable std::mutex mu_;
  std::condition_variable ready_;
  std::deque<v1::IngestReply> replies_;
  std::optional<std::uint64_t> ack_;
  std::uint64_t last_acked_ = 0;
  bool closed_ = false;
  grpc::ServerContext* context_;
  std::chrono::milliseconds min_ack_interval_;
  std::chrono::steady_clock::time_point last_ack_time_{};
};

}  // namespace emotion::server
