#include "server/live/routine_cache.h"

namespace emotion::server {

ApiResult<std::shared_ptr<const ParsedRoutine>> RoutineCache::Get(const std::string& id) {
  MutexLock lock(mu_);
  if (auto it = parsed_.find(id); it != parsed_.end()) {
    it->second.last_used = ++uses_;
    return it->second.parsed;
  }
  auto record = store_.routines().GetRoutine(id);
  if (!record.ok()) return record.status();
  auto parsed = ParseStoredRoutine(*record);
  if (!parsed.ok()) return parsed.status();
  auto shared = std::make_shared<const ParsedRoutine>(std::move(*parsed));
  if (parsed_.size() >= capacity_) {
    auto oldest = parsed_.begin();
    for (auto it = parsed_.begin(); it != parsed_.end(); ++it) {
      if (it->second.last_used < oldest->second.last_used) oldest = it;
    }
    parsed_.erase(oldest);
  }
  parsed_.emplace(id, Entry{shared, ++uses_});
  return shared;
}

std::size_t RoutineCache::size() const {
  MutexLock lock(mu_);
  return parsed_.size();
}

}  // namespace emotion::server
