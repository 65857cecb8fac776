// The feedback of live sessions whose routine is done, on a thread of its own (it takes up to a
// second for a long take: not on a gRPC thread). The finisher keeps the queue of sessions to
// finish and tries again, a second later, one whose storage failed; it rates a finished take
// from the store, once the writer has stored all of it, since a live session holds only its
// newest frames (docs/server.md, "Memory per live session"). Storing and announcing the result
// is its user's (the hub's) part. Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <thread>

#include "emotion/mutex.h"
#include "emotion/take.h"
#include "server/live/ingest_writer.h"
#include "server/metrics/server_metrics.h"
#include "server/model/api_status.h"
#include "server/store/store.h"

namespace emotion::server {

class Finisher {
 public:
  // Finishes one session, on the finisher's thread: true when that is done with (finished, or
  // no longer to be finished here), false when storage failed and it should be tried again.
  using FinishOne = std::function<bool(std::int64_t session_id)>;
  // A failed session is tried again after this long (and the queue waits meanwhile).
  static constexpr std::chrono::seconds kRetryAfter{1};

  // `metrics` (may be null) times the feedback; it, `store` and `writer` outlive the finisher.
  Finisher(Store& store, IngestWriter& writer, ServerMetrics* metrics)
      : store_(store), writer_(writer), metrics_(metrics) {}
  ~Finisher();  // Stop()
  Finisher(const Finisher&) = delete;
  Finisher& operator=(const Finisher&) = delete;

  void Start(FinishOne finish);
  // Queues a session to finish.
  void Add(std::int64_t session_id) ABSL_LOCKS_EXCLUDED(mu_);
  // Finishes what is queued (once each: what fails now stays unfinished in the database, and is
  // finished when the session is loaded again) and ends the thread. Idempotent.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

  // The feedback on a finished take, read back from the store once the writer has stored all of
  // it; `player` holds the take's info. FAILED_PRECONDITION when the take gives none,
  // UNAVAILABLE when storage failed. For FinishOne; no lock held.
  ApiResult<FeedbackRecord> Rate(std::int64_t session_id, const Take& expert, Take player);

 private:
  void Run() ABSL_LOCKS_EXCLUDED(mu_);

  Store& store_;
  IngestWriter& writer_;
  ServerMetrics* const metrics_;
  FinishOne finish_;  // set by Start, before the thread
  Mutex mu_;
  CondVar wake_;
  std::deque<std::int64_t> queue_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace emotion::server
