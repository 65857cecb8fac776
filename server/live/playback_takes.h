// The takes that playback sessions play (issue 13, quotas): one immutable copy of each take,
// shared by every watcher that plays it (an expert take is the routine cache's own), loaded on a
// thread of its own, since gRPC's callback threads must not wait on the database.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include "emotion/mutex.h"
#include "emotion/take.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::server {

class Store;
class RoutineCache;

struct PlayedTake {
  std::shared_ptr<const Take> take;
  std::vector<std::uint64_t> sequences;  // each frame's; empty: frame i is sequence i + 1
  std::uint64_t SequenceOf(std::size_t frame) const {
    return sequences.empty() ? frame + 1 : sequences[frame];
  }
};

class PlaybackTakes {
 public:
  using Done = std::function<void(ApiResult<std::shared_ptr<const PlayedTake>>)>;

  // `max_queued`: loads that may wait for the loader; more are refused.
  PlaybackTakes(Store& store, RoutineCache& routines, std::size_t max_queued = 64);
  ~PlaybackTakes();  // Stop()
  PlaybackTakes(const PlaybackTakes&) = delete;
  PlaybackTakes& operator=(const PlaybackTakes&) = delete;

  // The take `session` plays (the routine's expert take, or the player's take of
  // source_session_id), given to `done` on the loader's thread. While max_queued loads wait,
  // `done` gets RESOURCE_EXHAUSTED at once, on the caller's thread; after Stop, UNAVAILABLE.
  void Load(const SessionRecord& session, Done done) ABSL_LOCKS_EXCLUDED(mu_);
  // Loads what is queued, then ends the thread. Idempotent.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

 private:
  ApiResult<std::shared_ptr<const PlayedTake>> LoadNow(const SessionRecord& session)
      ABSL_LOCKS_EXCLUDED(mu_);
  void Run() ABSL_LOCKS_EXCLUDED(mu_);

  Store& store_;
  RoutineCache& routines_;
  const std::size_t max_queued_;
  Mutex mu_;
  CondVar wake_;
  std::deque<std::pair<SessionRecord, Done>> queue_ ABSL_GUARDED_BY(mu_);
  // Player takes by the session they were recorded in, alive while some watcher plays them.
  std::map<std::int64_t, std::weak_ptr<const PlayedTake>> player_takes_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace emotion::server
