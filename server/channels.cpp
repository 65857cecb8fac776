#include "channels.h"

#include <grpcpp/server_context.h>

#include <algorithm>

namespace emotion::server {

void WatchQueue::PushFrame(v1::WatchEvent event) {
  std::lock_guard lock(mu_);
  if (closed_) return;
  if (frames_ >= frame_capacity_) {
    for (auto it = items_.begin(); it != items_.end(); ++it) {
      if (it->droppable) {
        items_.erase(it);
        --frames_;
        ++dropped_;
        break;
      }
    }
  }
  items_.push_back({true, std::move(event)});
  ++frames_;
  ready_.notify_one();
}

void WatchQueue::PushEssential(v1::WatchEvent event) {
  std::lock_guard lock(mu_);
  if (closed_) return;
  if (items_.size() - frames_ >= essential_capacity_) {
    overflowed_ = true;
    closed_ = true;
    ready_.notify_one();
    return;
  }
  items_.push_back({false, std::move(event)});
  ready_.notify_one();
}

void WatchQueue::Close() {
  std::lock_guard lock(mu_);
  closed_ = true;
  ready_.notify_one();
}

QueueWait WatchQueue::Pop(v1::WatchEvent* out, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  if (!ready_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; })) {
    return QueueWait::kTimeout;
  }
  if (items_.empty() || overflowed_) return QueueWait::kClosed;
  Item item = std::move(items_.front());
  items_.pop_front();
  if (item.droppable) --frames_;
  *out = std::move(item.event);
  out->set_frames_dropped(dropped_);
  return QueueWait::kItem;
}

std::uint64_t WatchQueue::dropped() const {
  std::lock_guard lock(mu_);
  return dropped_;
}

bool WatchQueue::overflowed() const {
  std::lock_guard lock(mu_);
  return overflowed_;
}

void AgentChannel::PushAck(std::uint64_t durable_sequence) {
  std::lock_guard lock(mu_);
  if (closed_ || durable_sequence <= last_acked_) return;
  const bool was_pending = ack_.has_value();
  ack_ = std::max(ack_.value_or(0), durable_sequence);
  // A pending ack has its sender waiting for the time it is due already.
  if (!was_pending) ready_.notify_one();
}

void AgentChannel::PushReply(v1::IngestReply reply) {
  std::lock_guard lock(mu_);
  if (closed_) return;
  replies_.push_back(std::move(reply));
  ready_.notify_one();
}

void AgentChannel::Close(bool cancel) {
  std::lock_guard lock(mu_);
  if (!closed_) {
    closed_ = true;
    ready_.notify_one();
  }
  if (cancel) context_->TryCancel();
}

QueueWait AgentChannel::Pop(v1::IngestReply* out, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    // Events first, in order; an ack after them (it never goes backwards).
    if (!replies_.empty()) {
      *out = std::move(replies_.front());
      replies_.pop_front();
      return QueueWait::kItem;
    }
    const auto now = std::chrono::steady_clock::now();
    const auto ack_due = last_ack_time_ + min_ack_interval_;
    if (ack_ && (now >= ack_due || closed_)) {
      out->Clear();
      out->mutable_ack()->set_durable_sequence(*ack_);
      last_acked_ = *ack_;
      last_ack_time_ = now;
      ack_.reset();
      return QueueWait::kItem;
    }
    if (closed_) return QueueWait::kClosed;
    if (now >= deadline) return QueueWait::kTimeout;
    ready_.wait_until(lock, ack_ ? std::min(deadline, ack_due) : deadline);
  }
}

bool AgentChannel::closed() const {
  std::lock_guard lock(mu_);
  return closed_;
}

}  // namespace emotion::server
