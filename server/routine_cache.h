// Parsed routines, by id, for everything that needs one: the hub for live sessions, expert
// playback, and the Routines service. A routine never changes once stored (a new one needs a new
// id: Store::AddRoutine), so a parsed routine stays valid for the life of the server; parsing it
// again for every session, playback or listing cost a decode of the whole expert take each time.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "api_status.h"
#include "live_session.h"
#include "store.h"

namespace emotion::server {

class RoutineCache {
 public:
  explicit RoutineCache(Store& store) : store_(store) {}
  RoutineCache(const RoutineCache&) = delete;
  RoutineCache& operator=(const RoutineCache&) = delete;

  // NOT_FOUND for an unknown id. Thread-safe; the first call for an id parses it, under the
  // cache's lock, and takes the store's lock inside it.
  ApiResult<std::shared_ptr<const ParsedRoutine>> Get(const std::string& id);

 private:
  Store& store_;
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<const ParsedRoutine>> parsed_;
};

}  // namespace emotion::server
