#include "server/live/playback_takes.h"

#include "server/live/routine_cache.h"
#include "server/store/store.h"

namespace emotion::server {

PlaybackTakes::PlaybackTakes(Store& store, RoutineCache& routines, std::size_t max_queued)
    : store_(store), routines_(routines), max_queued_(max_queued) {
  thread_ = std::thread([this] { Run(); });
}

PlaybackTakes::~PlaybackTakes() { Stop(); }

void PlaybackTakes::Load(const SessionRecord& session, Done done) {
  {
    MutexLock lock(mu_);
    if (!stopping_ && queue_.size() < max_queued_) {
      queue_.emplace_back(session, std::move(done));
      wake_.NotifyOne();
      return;
    }
    if (stopping_) {
      done(ApiStatus::Unavailable("the server is shutting down"));
      return;
    }
  }
  done(ApiStatus::ResourceExhausted("too many playbacks are starting at once; try again shortly"));
}

void PlaybackTakes::Stop() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
  }
  wake_.NotifyAll();
  if (thread_.joinable()) thread_.join();
}

void PlaybackTakes::Run() {
  MutexLock lock(mu_);
  for (;;) {
    wake_.Wait(lock,
               [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping, and nothing left
    auto [session, done] = std::move(queue_.front());
    queue_.pop_front();
    lock.Unlock();
    done(LoadNow(session));
    lock.Lock();
  }
}

ApiResult<std::shared_ptr<const PlayedTake>> PlaybackTakes::LoadNow(const SessionRecord& session) {
  if (session.mode == SessionMode::kExpertPlayback) {
    auto parsed = routines_.Get(session.routine_id);
    if (!parsed.ok()) return parsed.status();
    auto played = std::make_shared<PlayedTake>();
    played->take = (*parsed)->expert;  // shared with the cache and every other watcher
    return std::shared_ptr<const PlayedTake>(std::move(played));
  }
  const std::int64_t source = session.source_session_id;
  {
    MutexLock lock(mu_);
    if (auto it = player_takes_.find(source); it != player_takes_.end()) {
      if (auto shared = it->second.lock()) return shared;
    }
  }
  auto frames = store_.takes().ReadTake(source, 0, 0);
  if (!frames.ok()) return frames.status();
  auto take = std::make_shared<Take>();
  auto played = std::make_shared<PlayedTake>();
  take->frames.reserve(frames->size());
  played->sequences.reserve(frames->size());
  for (StoredFrame& f : *frames) {
    take->frames.push_back(std::move(f.frame));
    played->sequences.push_back(f.sequence);
  }
  played->take = std::move(take);
  MutexLock lock(mu_);
  std::erase_if(player_takes_, [](const auto& entry) { return entry.second.expired(); });
  player_takes_[source] = played;
  return std::shared_ptr<const PlayedTake>(std::move(played));
}

}  // namespace emotion::server
