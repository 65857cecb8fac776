// Parsed routines, by id, for everything that needs one: the hub for live sessions, expert
// playback, and the Routines service. A routine never changes once stored (a new one needs a new
// id: Store::AddRoutine), so a parsed routine stays valid for the life of the server; parsing it
// again for every session, playback or listing cost a decode of the whole expert take each time.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "emotion/mutex.h"
#include "server/live/live_session.h"
#include "server/model/api_status.h"
#include "server/store/store.h"

namespace emotion::server {

class RoutineCache {
 public:
  // Keeps at most `capacity` routines parsed, the least recently used going first (one holds an
  // expert take of up to 8 MiB as a take file, more in memory); those in use stay alive where
  // they are used.
  explicit RoutineCache(Store& store, std::size_t capacity = 32)
      : store_(store), capacity_(capacity) {}
  RoutineCache(const RoutineCache&) = delete;
  RoutineCache& operator=(const RoutineCache&) = delete;

  // NOT_FOUND for an unknown id. Thread-safe; the first call for an id parses it, under the
  // cache's lock, and takes the store's lock inside it.
  ApiResult<std::shared_ptr<const ParsedRoutine>> Get(const std::string& id)
      ABSL_LOCKS_EXCLUDED(mu_);
  std::size_t size() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Entry {
    std::shared_ptr<const ParsedRoutine> parsed;
    std::uint64_t last_used = 0;
  };
  Store& store_;
  const std::size_t capacity_;
  mutable Mutex mu_;
  std::map<std::string, Entry> parsed_ ABSL_GUARDED_BY(mu_);
  std::uint64_t uses_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace emotion::server
