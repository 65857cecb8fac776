// The sessions that run now: for each, the coach's LiveSession, the connected agent (at most
// one) and the watchers. Frames come in on the agent's handler thread, are checked, run through
// the coach, queued for the group commit and fanned out to the watchers' queues; acks come back
// from the writer thread. Every session has its own lock, so sessions never wait for each other;
// watchers and agents are written to by their own handler threads, so none slows the others.
// Thread-safe. Permission checks are the caller's (the services) business.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "api_status.h"
#include "channels.h"
#include "ingest_writer.h"
#include "live_session.h"
#include "store.h"

namespace emotion::server {

class SessionHub {
 public:
  struct Options {
    std::size_t watcher_frame_capacity = 512;      // frames a watcher may fall behind
    std::size_t watcher_essential_capacity = 4096;  // events before a watcher is cut off
  };
  // A running session's state, shared by the handlers that work on it.
  struct Live {
    std::mutex mu;
    std::unique_ptr<LiveSession> session;
    std::shared_ptr<AgentChannel> agent;
    std::vector<std::shared_ptr<WatchQueue>> watchers;
  };

  SessionHub(Store& store, Options options) : store_(store), options_(options) {}
  void SetWriter(IngestWriter* writer) { writer_ = writer; }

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
  ApiStatus IngestFrame(Live& live, AgentChannel& agent, const v1::PoseFrame& frame);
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

  // From the writer thread: `sequence` of the session is on disk.
  void OnDurable(std::int64_t session_id, std::uint64_t sequence);

  // Refuses new agents and watchers, cuts off those connected (watchers are told the session is
  // interrupted). The handlers then return; the caller stops the gRPC server and the writer.
  void Shutdown();

 private:
  ApiResult<std::shared_ptr<Live>> Load(std::int64_t session_id);
  void Finish(Live& live, std::unique_lock<std::mutex>& lock);
  void Broadcast(Live& live, const v1::WatchEvent& event, bool essential);
  void BroadcastSession(Live& live);

  Store& store_;
  Options options_;
  IngestWriter* writer_ = nullptr;
  std::mutex mu_;
  std::map<std::int64_t, std::shared_ptr<Live>> live_;
  // Routines never change once stored (an upload with a known id is refused), so each is parsed
  // and its expert take decoded once.
  std::map<std::string, std::shared_ptr<const ParsedRoutine>> routines_;
  bool shutting_down_ = false;
};

}  // namespace emotion::server
