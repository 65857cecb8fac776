// The sessions that run now: for each, the coach's LiveSession, the connected agent (at most
// one) and the watchers. Frames come in on the gRPC callback that read them, are checked, run
// through the coach, queued for the group commit and pushed onto the watchers' queues, whose
// streams write them without anyone waiting (channels.h). The writer thread reports what is
// durable; a ticker sends the acks. Every session has its own lock, so sessions never wait for
// each other, and no write to a slow stream holds up anything else.
// Thread-safe; where both are held, the hub's mutex comes before a session's. The hub's mutex is
// held only briefly (never across reading or replaying a take). Permission checks are the
// caller's (the services) business.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "api_status.h"
#include "channels.h"
#include "ingest_writer.h"
#include "live_session.h"
#include "routine_cache.h"
#include "store.h"

namespace emotion::server {

class SessionHub {
 public:
  struct Options {
    std::size_t watcher_frame_capacity = 512;      // frames a watcher may fall behind
    std::size_t watcher_essential_capacity = 4096;  // events before a watcher is cut off
    // An agent needs acks to free its spool, not one per frame: each agent gets the newest at
    // most this often.
    std::chrono::milliseconds ack_interval{100};
    // Frames one session may store: an hour at 100 Hz (about 120 MB in memory while it runs).
    // The frame after the last is refused and the session ended.
    std::size_t max_session_frames = 360000;
  };
  // A running session's state, shared by the handlers that work on it.
  struct Live {
    std::mutex mu;
    std::unique_ptr<LiveSession> session;
    std::shared_ptr<AgentChannel> agent;
    std::vector<std::shared_ptr<WatchQueue>> watchers;
    bool forgotten = false;  // dropped from the hub's map: load the session again
  };

  SessionHub(Store& store, RoutineCache& routines, Options options)
      : store_(store), routines_(routines), options_(options) {}
  ~SessionHub();  // Shutdown()
  SessionHub(const SessionHub&) = delete;
  SessionHub& operator=(const SessionHub&) = delete;
  // Before the first stream: the writer frames go to, and the ack ticker starts.
  void Start(IngestWriter* writer);

  struct Attached {
    std::shared_ptr<Live> live;
    SessionRecord record;
    std::uint64_t durable_sequence = 0;
    double last_time_s = 0;
  };
  // The agent of this stream becomes the session's agent; one connected before is cut off.
  // FAILED_PRECONDITION for a finished or ended session, UNAVAILABLE while shutting down.
  ApiResult<Attached> AttachAgent(std::int64_t session_id, std::shared_ptr<AgentChannel> agent);
  // One frame from the agent. INVALID_ARGUMENT ends the stream (the handler's job).
  ApiStatus IngestFrame(const std::shared_ptr<Live>& live, AgentChannel& agent,
                        const v1::PoseFrame& frame);
  void ReportSensors(Live& live, const v1::SensorStatusReport& report);
  // The stream ended: an active session becomes interrupted (resumable).
  void DetachAgent(Live& live, AgentChannel& agent);

  // Adds a watcher. Its first event is the session; a finished session's feedback follows, and
  // the queue is closed at once if the session is over.
  ApiResult<std::shared_ptr<Live>> AddWatcher(std::int64_t session_id,
                                              std::shared_ptr<WatchQueue> queue);
  void RemoveWatcher(Live& live, const WatchQueue& queue);
  std::shared_ptr<WatchQueue> NewWatchQueue() const;

  // true when an agent was connected and the request was queued for it.
  ApiResult<bool> RequestCalibration(std::int64_t session_id, const v1::CalibrationRequest& request);
  // Ends a session early: state ENDED, its agent and watchers cut off.
  ApiResult<SessionRecord> End(std::int64_t session_id);

  // From the writer thread: `sequence` of the session is on disk (the ticker acks it).
  void OnDurable(std::int64_t session_id, std::uint64_t sequence);

  // Refuses new agents and watchers, cuts off those connected (watchers are told the session is
  // interrupted) and stops the ticker. The streams then finish; the caller stops the gRPC server
  // and the writer. Idempotent.
  void Shutdown();

  // Sessions held in memory (for tests and the status log).
  std::size_t live_count() const;

 private:
  ApiResult<std::shared_ptr<Live>> Load(std::int64_t session_id);
  // Load, then the session's lock in *lock; loads again if the session was forgotten between
  // the two.
  ApiResult<std::shared_ptr<Live>> LoadLocked(std::int64_t session_id,
                                              std::unique_lock<std::mutex>* lock);
  // Computes and stores the feedback of a session whose routine is done. False when storage
  // failed: the session is left as it was, for the finisher to try again.
  bool Finish(Live& live, std::unique_lock<std::mutex>& lock);
  void Broadcast(Live& live, WatchEventPtr event, bool essential);
  void BroadcastSession(Live& live);
  // The session is ended (stored so by the caller): watchers are told and their streams closed.
  // `live.mu` held.
  void MarkEnded(Live& live);
  void RunAckTicker();
  void RunFinisher();  // computes and stores the feedback of sessions that finished
  // Drops a session from memory once nothing uses it and it is over or interrupted: no agent,
  // no watcher. `live.mu` not held.
  void MaybeForget(std::int64_t session_id);

  Store& store_;
  RoutineCache& routines_;
  Options options_;
  IngestWriter* writer_ = nullptr;
  mutable std::mutex mu_;
  std::condition_variable ticker_wake_;
  std::thread ticker_;
  std::condition_variable finisher_wake_;
  std::deque<std::shared_ptr<Live>> to_finish_;
  std::thread finisher_;
  std::map<std::int64_t, std::shared_ptr<Live>> live_;
  // Set under mu_. Atomic so that attaching an agent or a watcher can look again under only the
  // session's lock: Shutdown's pass over the sessions may have gone by already.
  std::atomic<bool> shutting_down_{false};
};

}  // namespace emotion::server
