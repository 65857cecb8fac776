// The sessions that run now: for each, the coach's LiveSession, the connected agent (at most
// one) and the watchers. Frames come in on the gRPC callback that read them (checked at the
// edge, stream_codec.h), run through the coach, are queued for the group commit and pushed onto
// the watchers' queues, whose streams write them without anyone waiting (channels.h). The hub
// takes and makes domain values only (session_events.h). The writer thread reports what is
// durable; a ticker sends the acks and the watchers' frames held for their rate; the Finisher
// rates the sessions whose routine is done (finisher.h), and with replicas the LeaseKeeper holds
// their leases (lease_keeper.h). Every session has its own lock, so sessions never wait for each
// other, and no write to a slow stream holds up anything else.
// Thread-safe. The hub's mutex is held only briefly: never across reading the database.
// Permission checks are the caller's (the services) business.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "emotion/mutex.h"
#include "server/live/channels.h"
#include "server/live/finisher.h"
#include "server/live/ingest_writer.h"
#include "server/live/lease_keeper.h"
#include "server/live/live_session.h"
#include "server/live/routine_cache.h"
#include "server/live/session_events.h"
#include "server/metrics/server_metrics.h"
#include "server/model/api_status.h"
#include "server/store/store.h"

namespace emotion::server {

class SessionHub final : private LeaseKeeper::Sessions {
 public:
  struct Options {
    std::size_t watcher_frame_capacity = 512;       // frames a watcher may fall behind
    std::size_t watcher_essential_capacity = 4096;  // events before a watcher is cut off
    // An agent needs acks to free its spool, not one per frame: each agent gets the newest at
    // most this often.
    std::chrono::milliseconds ack_interval{100};
    // How often frames a watcher holds for its rate are looked at (WatchQueue::Tick): the most
    // a held frame waits past its due time.
    std::chrono::milliseconds watch_tick{10};
    // Frames one session may store: an hour at 100 Hz (about 120 MB on disk; a session holds
    // only its newest frames in memory, LiveSession). The frame after the last is refused and
    // the session ended.
    std::size_t max_session_frames = 360000;
    // Watchers one session may have at once (a live session's, and a playback's), and of those
    // one account may hold: a player's own views cannot keep the therapist's out.
    std::size_t max_watchers_per_session = 8;
    std::size_t max_watchers_per_account = 3;
    // With leases (Lead): how long a lease lasts, and how often the hub renews its leases. A
    // replica that dies leaves its sessions to the others after at most lease_ttl.
    std::chrono::milliseconds lease_ttl{5000};
    std::chrono::milliseconds lease_renew{1000};
    // For tests: called by a Load once it has read and replayed the session, before the session
    // is put where others find it.
    std::function<void(std::int64_t session_id)> on_replayed;
  };
  // A running session's state, shared by the handlers that work on it.
  struct Live {
    Mutex mu;
    std::unique_ptr<LiveSession> session ABSL_PT_GUARDED_BY(mu);  // set before it is shared
    // Which loading of the session this is, counted up by the hub (IngestWriter::Append); set
    // before it is shared.
    std::uint64_t load = 0;
    std::shared_ptr<AgentChannel> agent ABSL_GUARDED_BY(mu);
    std::vector<std::shared_ptr<WatchQueue>> watchers ABSL_GUARDED_BY(mu);
    // Dropped from the hub's map: load the session again.
    bool forgotten ABSL_GUARDED_BY(mu) = false;
  };

  // `metrics`, when set, counts frames, leases and feedback (docs/operations.md, "Metrics"); it
  // outlives the hub.
  SessionHub(Store& store, RoutineCache& routines, Options options,
             ServerMetrics* metrics = nullptr)
      : store_(store), routines_(routines), options_(options), metrics_(metrics) {}
  ~SessionHub();  // Shutdown()
  SessionHub(const SessionHub&) = delete;
  SessionHub& operator=(const SessionHub&) = delete;
  // Before the first stream: the writer frames go to, and the ack ticker starts.
  void Start(IngestWriter* writer);
  // Before the first stream, with several replicas on one database: a session runs here only
  // while this replica holds its lease (lease_keeper.h); `owner` is this replica's LeaseOwner.
  // Starts renewing the leases. Without it, every session loaded runs here.
  void Lead(std::string owner) ABSL_LOCKS_EXCLUDED(mu_);
  // Lead's owner, or empty.
  std::string owner() const ABSL_LOCKS_EXCLUDED(mu_);

  struct Attached {
    std::shared_ptr<Live> live;
    SessionRecord record;
    std::uint64_t durable_sequence = 0;
    double last_time_s = 0;
  };
  // The agent of this stream becomes the session's agent; one connected before is cut off.
  // `worn`: the segments it has sensors on, stored with a session that has no frame yet
  // (LiveSession::SetWorn). FAILED_PRECONDITION for a finished or ended session, or one whose
  // frames were worn otherwise; UNAVAILABLE while shutting down, and UNAVAILABLE with
  // `*elsewhere` set to its address when another replica runs the session.
  ApiResult<Attached> AttachAgent(std::int64_t session_id, std::shared_ptr<AgentChannel> agent,
                                  SegmentSet worn = SegmentSet::All(),
                                  std::string* elsewhere = nullptr) ABSL_LOCKS_EXCLUDED(mu_);
  // Consecutive frames from the agent (one message's), taken one by one as if each had come
  // alone; the watchers get what they produced in one push. An error stops at the frame it
  // names, the ones before it taken; INVALID_ARGUMENT ends the stream (the handler's job), and
  // `*refused` is then the sequence of the frame refused for good.
  ApiStatus IngestFrames(const std::shared_ptr<Live>& live, AgentChannel& agent,
                         std::span<IncomingFrame> frames, std::uint64_t* refused = nullptr)
      ABSL_LOCKS_EXCLUDED(mu_, live->mu);
  void ReportSensors(Live& live, SensorReport report) ABSL_LOCKS_EXCLUDED(live.mu);
  // The stream ended: an active session becomes interrupted (resumable).
  void DetachAgent(Live& live, AgentChannel& agent) ABSL_LOCKS_EXCLUDED(mu_, live.mu);

  // Adds a watcher. Its first event is the session; a finished session's feedback follows, and
  // the queue is closed at once if the session is over. `*elsewhere` as for AttachAgent.
  ApiResult<std::shared_ptr<Live>> AddWatcher(std::int64_t session_id,
                                              std::shared_ptr<WatchQueue> queue,
                                              std::string* elsewhere = nullptr)
      ABSL_LOCKS_EXCLUDED(mu_);
  void RemoveWatcher(Live& live, const WatchQueue& queue) ABSL_LOCKS_EXCLUDED(mu_, live.mu);
  std::shared_ptr<WatchQueue> NewWatchQueue(WatchPreferences preferences,
                                            std::int64_t account_id = 0) const;

  // true when an agent was connected and the request was queued for it.
  ApiResult<bool> RequestCalibration(CalibrationOrder order) ABSL_LOCKS_EXCLUDED(mu_);
  // Ends a session early: state ENDED, its agent and watchers cut off.
  ApiResult<SessionRecord> End(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);

  // From the writer thread: `sequence` of the session is on disk (the ticker acks it).
  void OnDurable(std::int64_t session_id, std::uint64_t sequence) ABSL_LOCKS_EXCLUDED(mu_);
  // From the writer thread: another replica holds the session now (its frames were not stored).
  void OnLostLease(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);

  // Refuses new agents and watchers, cuts off those connected (watchers are told the session is
  // interrupted) and stops the ticker. The streams then finish; the caller stops the gRPC server
  // and the writer. Idempotent.
  void Shutdown() ABSL_LOCKS_EXCLUDED(mu_);

  // Sessions held in memory (for tests and the status log).
  std::size_t live_count() const ABSL_LOCKS_EXCLUDED(mu_);
  // What is live now, for the metrics' scrape: sessions by mode, agents and watchers attached,
  // and the leases held (the sessions held, when this server leads). Takes every session's lock
  // in turn, briefly.
  ServerMetrics::Now Census() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  // The session in memory, loaded (its take replayed) if it is not: the database is read
  // without the hub's lock.
  ApiResult<std::shared_ptr<Live>> Load(std::int64_t session_id, std::string* elsewhere)
      ABSL_LOCKS_EXCLUDED(mu_);
  // LeaseKeeper::Sessions, for the keeper's thread. A session another replica holds now is
  // dropped, or marked ended if it was ended there.
  std::vector<LeaseKeeper::Running> RunningNow() override ABSL_LOCKS_EXCLUDED(mu_);
  void NotOurs(const LeaseKeeper::Running& session) override ABSL_LOCKS_EXCLUDED(mu_);
  bool InUse(std::int64_t session_id) override ABSL_LOCKS_EXCLUDED(mu_);
  // The session no longer runs here (another replica holds it, or this one cannot vouch for its
  // lease): its agent and watchers are cut off with `why` and it is forgotten.
  void Drop(std::int64_t session_id, const ApiStatus& why) ABSL_LOCKS_EXCLUDED(mu_);
  // AttachAgent and AddWatcher once the session is loaded, not forgotten, and locked.
  ApiResult<Attached> AttachLocked(std::int64_t session_id, const std::shared_ptr<Live>& live,
                                   SegmentSet worn, std::shared_ptr<AgentChannel> agent)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(live->mu);
  ApiResult<std::shared_ptr<Live>> AddWatcherLocked(std::int64_t session_id,
                                                    const std::shared_ptr<Live>& live,
                                                    std::shared_ptr<WatchQueue> queue)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(live->mu);
  // Computes and stores the feedback of a session whose routine is done. False when storage
  // failed: the session is left as it was, for the finisher to try again. `*lost` when the
  // session is no longer this replica's to finish (ended, or taken over): its streams are cut
  // off. `lock` holds `live.mu`; it is let go while the take is rated (Finisher::Rate) and the
  // feedback stored.
  bool Finish(Live& live, MutexLock& lock, bool* lost) ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  // One frame of IngestFrames; what it produced for the watchers goes onto `outbox`, and
  // `finished` is set when it finished the routine.
  ApiStatus IngestOne(Live& live, AgentChannel& agent, IncomingFrame& in,
                      std::vector<SessionEventPtr>& outbox, bool& finished)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  void Broadcast(Live& live, std::span<const SessionEventPtr> events)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  void Broadcast(Live& live, SessionEventPtr event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  void BroadcastSession(Live& live) ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  // The session is ended (stored so by the caller): watchers are told and their streams closed.
  void MarkEnded(Live& live) ABSL_EXCLUSIVE_LOCKS_REQUIRED(live.mu);
  void RunAckTicker() ABSL_LOCKS_EXCLUDED(mu_);
  // The finisher's FinishOne: Finish for a session still held here.
  bool FinishQueued(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);
  // Drops a session from memory once nothing uses it and it is over or interrupted: no agent,
  // no watcher. Not with the session's lock held.
  void MaybeForget(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);

  Store& store_;
  RoutineCache& routines_;
  Options options_;
  IngestWriter* writer_ = nullptr;
  ServerMetrics* const metrics_;  // may be null
  mutable Mutex mu_ ABSL_ACQUIRED_BEFORE(Live::mu);
  // With Lead; set once, before the first stream, and kept until the hub goes.
  std::unique_ptr<LeaseKeeper> leases_ ABSL_GUARDED_BY(mu_);
  CondVar ticker_wake_;
  std::thread ticker_;
  std::unique_ptr<Finisher> finisher_;  // set by Start, before the first stream
  std::map<std::int64_t, std::shared_ptr<Live>> live_ ABSL_GUARDED_BY(mu_);
  // Sessions in Load (not yet in live_, or just put there): how many Loads, and whether an End
  // came meanwhile (Load read the state before End stored it).
  struct Loading {
    int loads = 0;
    bool ended = false;
  };
  std::map<std::int64_t, Loading> loading_ ABSL_GUARDED_BY(mu_);
  std::uint64_t loads_ ABSL_GUARDED_BY(mu_) = 0;  // Live::load of the last session loaded
  // Set under mu_. Atomic so that attaching an agent or a watcher can look again under only the
  // session's lock: Shutdown's pass over the sessions may have gone by already.
  std::atomic<bool> shutting_down_{false};
};

}  // namespace emotion::server
