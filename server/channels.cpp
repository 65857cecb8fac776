#include "channels.h"

#include <grpcpp/server_context.h>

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
  ack_ = durable_sequence;
  ready_.notify_one();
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
  if (!ready_.wait_for(lock, timeout,
                       [&] { return !replies_.empty() || ack_.has_value() || closed_; })) {
    return QueueWait::kTimeout;
  }
  // Events first, in order; an ack after them (it never goes backwards).
  if (!replies_.empty()) {
    *out = std::move(replies_.front());
    replies_.pop_front();
    return QueueWait::kItem;
  }
  if (ack_) {
    out->Clear();
    out->mutable_ack()->set_durable_sequence(*ack_);
    last_acked_ = *ack_;
    ack_.reset();
    return QueueWait::kItem;
  }
  return QueueWait::kClosed;
}

bool AgentChannel::closed() const {
  std::lock_guard lock(mu_);
  return closed_;
}

}  // namespace emotion::server
