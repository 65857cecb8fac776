#include "server/live/finisher.h"

#include "server/live/live_session.h"

namespace emotion::server {

Finisher::~Finisher() { Stop(); }

void Finisher::Start(FinishOne finish) {
  finish_ = std::move(finish);
  thread_ = std::thread([this] { Run(); });
}

void Finisher::Add(std::int64_t session_id) {
  {
    MutexLock lock(mu_);
    queue_.push_back(session_id);
  }
  wake_.NotifyOne();
}

void Finisher::Stop() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
  }
  wake_.NotifyAll();
  if (thread_.joinable()) thread_.join();
}

void Finisher::Run() {
  MutexLock lock(mu_);
  for (;;) {
    wake_.Wait(lock,
               [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping, nothing left
    const std::int64_t id = queue_.front();
    queue_.pop_front();
    lock.Unlock();
    const bool done = finish_(id);
    lock.Lock();
    if (!done && !stopping_) {
      // Storage failed (a full disk, say): again in a while, after what else is queued.
      queue_.push_back(id);
      wake_.WaitFor(lock, kRetryAfter,
                    [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
    }
  }
}

ApiResult<FeedbackRecord> Finisher::Rate(std::int64_t session_id, const Take& expert, Take player) {
  // The frames are the store's: wait for the writer to make the last of them durable.
  if (ApiStatus flushed = writer_.Flush(); !flushed.ok()) {
    return ApiStatus::Unavailable(flushed.message());
  }
  auto stored = store_.takes().ReadTake(session_id, 0, 0);
  if (!stored.ok()) return ApiStatus::Unavailable(stored.status().message());
  player.frames.reserve(stored->size());
  for (StoredFrame& f : *stored) player.frames.push_back(std::move(f.frame));
  stored->clear();
  stored->shrink_to_fit();
  const auto started = std::chrono::steady_clock::now();
  auto feedback = ComputeFinalFeedback(expert, player);
  if (metrics_) metrics_->Feedback(std::chrono::steady_clock::now() - started);
  return feedback;
}

}  // namespace emotion::server
