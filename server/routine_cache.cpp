#include "routine_cache.h"

namespace emotion::server {

ApiResult<std::shared_ptr<const ParsedRoutine>> RoutineCache::Get(const std::string& id) {
  std::lock_guard lock(mu_);
  if (auto it = parsed_.find(id); it != parsed_.end()) return it->second;
  auto record = store_.GetRoutine(id);
  if (!record.ok()) return record.status();
  auto parsed = ParseStoredRoutine(*record);
  if (!parsed.ok()) return parsed.status();
  auto shared = std::make_shared<const ParsedRoutine>(std::move(*parsed));
  parsed_.emplace(id, shared);
  return shared;
}

}  // namespace emotion::server
