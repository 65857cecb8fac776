#include "channels.h"

#include <algorithm>

namespace emotion::server {

void StreamQueue::Attach(StreamWriter* writer) {
  bool wake;
  {
    std::lock_guard lock(mu_);
    writer_ = writer;
    wake = (!Empty() || closed_) && ClaimWake();
  }
  if (wake) writer->Wake();
}

void StreamQueue::Close(ApiStatus status, bool discard) {
  bool wake;
  {
    std::lock_guard lock(mu_);
    if (!closed_) {
      closed_ = true;
      closing_status_ = std::move(status);
    }
    if (discard) Discard();
    wake = ClaimWake();
  }
  if (wake) writer_->Wake();
}

ApiStatus StreamQueue::closing_status() const {
  std::lock_guard lock(mu_);
  return closing_status_;
}

bool StreamQueue::ClaimWake() {
  if (writer_ == nullptr || active_) return false;
  active_ = true;
  return true;
}

Pull StreamQueue::Idle() {
  if (closed_) return Pull::kClosed;  // stays active: nobody wakes a finished stream
  active_ = false;
  return Pull::kIdle;
}

void WatchQueue::Push(Item item) {
  bool wake;
  {
    std::lock_guard lock(mu_);
    if (closed_) return;
    if (!item.droppable && items_.size() - frames_ >= essential_capacity_) {
      closed_ = true;
      closing_status_ = ApiStatus::ResourceExhausted(
          "this watcher fell too far behind and was cut off; watch again");
      Discard();
    } else {
      if (item.droppable && frames_ >= frame_capacity_) {
        auto oldest = std::find_if(items_.begin(), items_.end(),
                                   [](const Item& i) { return i.droppable; });
        items_.erase(oldest);
        --frames_;
        ++dropped_;
      }
      if (item.droppable) ++frames_;
      items_.push_back(std::move(item));
    }
    wake = ClaimWake();
  }
  if (wake) writer_->Wake();
}

void WatchQueue::PushFrame(v1::WatchEvent event) { Push({true, std::move(event)}); }

void WatchQueue::PushEssential(v1::WatchEvent event) { Push({false, std::move(event)}); }

Pull WatchQueue::Next(v1::WatchEvent* out) {
  std::lock_guard lock(mu_);
  if (items_.empty()) return Idle();
  Item item = std::move(items_.front());
  items_.pop_front();
  if (item.droppable) --frames_;
  *out = std::move(item.event);
  out->set_frames_dropped(dropped_);
  return Pull::kItem;
}

void WatchQueue::Discard() {
  items_.clear();
  frames_ = 0;
}

void AgentChannel::PushAck(std::uint64_t durable_sequence) {
  bool wake;
  {
    std::lock_guard lock(mu_);
    if (closed_ || durable_sequence <= last_acked_) return;
    if (ack_ && *ack_ >= durable_sequence) return;
    ack_ = durable_sequence;
    wake = ClaimWake();
  }
  if (wake) writer_->Wake();
}

void AgentChannel::PushReply(v1::IngestReply reply) {
  bool wake;
  {
    std::lock_guard lock(mu_);
    if (closed_) return;
    replies_.push_back(std::move(reply));
    wake = ClaimWake();
  }
  if (wake) writer_->Wake();
}

Pull AgentChannel::Next(v1::IngestReply* out) {
  std::lock_guard lock(mu_);
  if (!replies_.empty()) {
    *out = std::move(replies_.front());
    replies_.pop_front();
    return Pull::kItem;
  }
  if (ack_) {
    out->Clear();
    out->mutable_ack()->set_durable_sequence(*ack_);
    last_acked_ = *ack_;
    ack_.reset();
    return Pull::kItem;
  }
  return Idle();
}

void AgentChannel::Discard() {
  replies_.clear();
  ack_.reset();
}

}  // namespace emotion::server
