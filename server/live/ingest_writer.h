// Group commit of the frames of every live session: one thread, its own database connection
// (SQLite or PostgreSQL), one transaction for whatever arrived from all sessions since the last
// commit, written with multi-row statements (a few round trips a commit, however many sessions).
// After each commit it reports, per session, the highest sequence that is now on disk; only then
// may an agent be acked.
//
// Frames are stored as they arrive, one small chunk per session per commit; once a session has
// kCompactFrames frames in small chunks they are rewritten as one chunk in the next commit.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "emotion/mutex.h"
#include "emotion/take.h"
#include "server/metrics/server_metrics.h"
#include "server/model/api_status.h"
#include "server/storage/database.h"
#include "server/store/take_store.h"

namespace emotion::storage {
class Database;
}

namespace emotion::server {

class IngestWriter {
 public:
  static constexpr std::size_t kCompactFrames = 200;
  // Called on the writer thread after each commit, once per session that had frames in it.
  using DurableCallback = std::function<void(std::int64_t session_id, std::uint64_t sequence)>;

  struct Options {
    std::string path;  // the database (a file or a PostgreSQL URL), already migrated
    storage::Database::Options database;
    // The shortest time between two commits; frames arriving meanwhile join the next one.
    std::chrono::microseconds min_interval{2000};
    // Frames queued and not yet stored beyond which Full() says so: while storage fails the
    // frames wait in memory (about 340 MB at this default, five minutes of 200 sessions).
    std::size_t max_unstored_frames = 1000000;
    // For tests: asked after each commit that succeeded; true makes the writer take it for one
    // that failed, as when the connection goes while the database's answer to COMMIT is on its
    // way (the commit happened, the writer cannot know).
    std::function<bool()> lose_commit_answer;
    // Called on the writer thread for a session whose frames were not stored: with leases (Lead)
    // because its row names another replica as owner now, or because the row holds frames up to
    // or past them already (the session was loaded again while a commit of them was retried).
    // The frames are dropped, unacked, and so are the ones the same load of the session appends
    // after them (Append).
    std::function<void(std::int64_t session_id)> on_lost_lease;
    // Where each commit is counted (its time, its frames, its failure); may be null, and it
    // outlives the writer.
    ServerMetrics* metrics = nullptr;
  };

  static ApiResult<std::unique_ptr<IngestWriter>> Start(const Options& options,
                                                        DurableCallback on_durable);
  ~IngestWriter();  // Stop()s
  IngestWriter(const IngestWriter&) = delete;
  IngestWriter& operator=(const IngestWriter&) = delete;

  // Queues one frame (already validated) for the next commit. Sequences increase per session; a
  // sequence not above the last one queued replaces the frames queued from it on.
  // `milestones_completed` is the session's count including this frame. `load` names the
  // loading of the session the frame came through (the hub counts them up): once frames of a
  // load were dropped (on_lost_lease), that load's later frames are dropped too, as storing
  // them would leave a gap in the take; a later load's frames are taken again.
  void Append(std::int64_t session_id, std::uint64_t load, std::uint64_t sequence,
              const Frame& frame, std::uint32_t milestones_completed) ABSL_LOCKS_EXCLUDED(mu_);
  // Waits until everything appended before the call is committed. Fails if the writer stopped
  // with frames it could not write.
  ApiStatus Flush() ABSL_LOCKS_EXCLUDED(mu_);
  // From now on a Flush returns an error at once while commits are failing, instead of waiting
  // for storage to come back: the server is stopping (SessionHub::Shutdown), and what is not
  // stored then is finished when the session is loaded again.
  void StopWaitingOnFailure() ABSL_LOCKS_EXCLUDED(mu_);
  // From now on frames are stored only for the sessions whose lease `owner` holds
  // (lease_store.h); the others' are dropped (Options::on_lost_lease). Before the first frame.
  void Lead(std::string owner) ABSL_LOCKS_EXCLUDED(mu_);
  // Commits what is queued and ends the thread. Idempotent.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

  std::uint64_t commits() const ABSL_LOCKS_EXCLUDED(mu_);
  std::uint64_t frames_committed() const ABSL_LOCKS_EXCLUDED(mu_);
  // Each retried after 100 ms, none acked.
  std::uint64_t failed_commits() const ABSL_LOCKS_EXCLUDED(mu_);
  // max_unstored_frames wait for a commit: take no more frames until storage catches up.
  bool Full() const;
  // Frames appended and not yet stored (or given up), read without the writer's lock.
  std::uint64_t unstored() const { return unstored_.load(std::memory_order_relaxed); }

 private:
  struct Pending {
    std::vector<std::uint64_t> sequences;
    std::vector<Frame> frames;
    std::uint32_t milestones_completed = 0;
    std::uint64_t load = 0;  // of the last frame appended (Append)
    // Frames found stored by a commit whose outcome was unknown, and so taken out of `frames`
    // (Commit): what the session's agent may be acked for when nothing else is left.
    std::uint64_t stored_through = 0;
  };
  // Frames of a session kept in small chunks since its last large one, for compaction.
  struct Tail {
    std::uint64_t first_sequence = 0;
    std::vector<std::uint64_t> sequences;
    std::vector<Frame> frames;
  };

  IngestWriter(std::unique_ptr<storage::Database> db, Options options, DurableCallback cb);
  void Run() ABSL_LOCKS_EXCLUDED(mu_);
  // `lost`: the sessions left out (Options::on_lost_lease), each with the load of its frames,
  // and `lost_frames` frames in all.
  ApiStatus Commit(std::map<std::int64_t, Pending>& batch, const std::string& owner,
                   std::vector<std::pair<std::int64_t, std::uint64_t>>* lost,
                   std::size_t* lost_frames) ABSL_LOCKS_EXCLUDED(mu_);
  // After a commit left `lost` out: their loads' frames queued since are dropped, and so will be
  // those appended later.
  void GiveUp(const std::vector<std::pair<std::int64_t, std::uint64_t>>& lost)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The parts of a commit (writer thread only): the new rows, the sessions' progress, the tails
  // that grow with the new frames and, once long enough, are rewritten as one row.
  Status InsertChunks(const std::vector<EncodedChunk>& chunks,
                      const std::vector<std::int64_t>& sessions);
  // `updated`: the sessions whose row changed (with an owner, those it still holds).
  Status UpdateSessions(const std::map<std::int64_t, Pending>& batch, const std::string& owner,
                        std::set<std::int64_t>* updated);
  void GrowTail(std::int64_t session_id, const Pending& p);
  // Drops the frames from `sequence` on: how many.
  static std::size_t TruncateFrom(Pending& p, std::uint64_t sequence);
  // After a failed commit: the frames that it stored after all (a connection that went during
  // COMMIT leaves its outcome unknown) are taken out of the batch, and their sessions' tails
  // forgotten, so that nothing is stored twice.
  Status DropStored(std::map<std::int64_t, Pending>& batch, std::size_t* dropped);
  Status CompactTails(const std::map<std::int64_t, Pending>& batch,
                      std::vector<std::int64_t>* compacted);

  struct Statements;
  std::unique_ptr<storage::Database> db_;
  std::unique_ptr<Statements> statements_;  // after db_: destroyed before it
  Options options_;
  DurableCallback on_durable_;

  mutable Mutex mu_;
  CondVar wake_;       // the writer: something to do
  CondVar committed_;  // Flush(): a commit happened
  std::map<std::int64_t, Pending> pending_ ABSL_GUARDED_BY(mu_);
  std::uint64_t appended_ ABSL_GUARDED_BY(mu_) = 0;  // frames appended, ever
  // appended_ when the writer last took the pending frames.
  std::uint64_t batch_start_ ABSL_GUARDED_BY(mu_) = 0;
  // appended_ as of the last successful commit.
  std::uint64_t committed_through_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t commits_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t failed_commits_ ABSL_GUARDED_BY(mu_) = 0;
  // appended_ less what is committed, readable without mu_ (Full() runs for every frame).
  std::atomic<std::uint64_t> unstored_{0};
  bool last_commit_failed_ ABSL_GUARDED_BY(mu_) = false;
  std::chrono::steady_clock::time_point last_failure_said_ ABSL_GUARDED_BY(mu_);
  bool stop_waiting_on_failure_ ABSL_GUARDED_BY(mu_) = false;
  std::uint64_t frames_committed_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  bool failed_ ABSL_GUARDED_BY(mu_) = false;
  std::string owner_ ABSL_GUARDED_BY(mu_);  // Lead; empty: no leases
  // Session: the latest load whose frames were dropped (GiveUp), until a later load appends.
  std::map<std::int64_t, std::uint64_t> given_up_ ABSL_GUARDED_BY(mu_);
  std::map<std::int64_t, Tail> tails_;  // writer thread only
  bool check_stored_ = false;           // writer thread only: the last commit failed
  // Writer thread only: frames DropStored took out in commits that then failed.
  std::size_t dropped_before_ = 0;
  std::thread thread_;
};

}  // namespace emotion::server
