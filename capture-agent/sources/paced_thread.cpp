#include "capture-agent/sources/paced_thread.h"

#include <utility>

namespace emotion::agent {

void PacedThread::Start(double speed, std::function<void(PacedThread&)> play) {
  Stop();
  {
    MutexLock lock(mu_);
    stop_ = false;
  }
  speed_ = speed;
  begin_ = std::chrono::steady_clock::now();
  thread_ = std::thread([this, play = std::move(play)] { play(*this); });
}

bool PacedThread::WaitUntil(double t) {
  using Clock = std::chrono::steady_clock;
  const auto due = begin_ + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(t / speed_));
  MutexLock lock(mu_);
  return !cv_.WaitUntil(lock, due, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stop_; });
}

void PacedThread::Stop() {
  {
    MutexLock lock(mu_);
    stop_ = true;
  }
  cv_.NotifyAll();
  if (thread_.joinable()) thread_.join();
}

}  // namespace emotion::agent
