#include "server/live/channels.h"

#include <algorithm>
#include <array>
#include <cstddef>

namespace emotion::server {

void StreamQueue::Attach(StreamWriter* writer) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    writer_ = writer;
    wake = (!Empty() || closed_) ? ClaimWake() : nullptr;
  }
  if (wake) wake->Wake();
}

void StreamQueue::Close(ApiStatus status, bool discard) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (!closed_) {
      closed_ = true;
      closing_status_ = std::move(status);
    }
    if (discard) Discard();
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

ApiStatus StreamQueue::closing_status() const {
  MutexLock lock(mu_);
  return closing_status_;
}

StreamWriter* StreamQueue::ClaimWake() {
  if (writer_ == nullptr || active_) return nullptr;
  active_ = true;
  return writer_;
}

Pull StreamQueue::Idle() {
  if (closed_) return Pull::kClosed;  // stays active: nobody wakes a finished stream
  active_ = false;
  return Pull::kIdle;
}

bool WatchQueue::Due(SteadyTime now) const { return !Paced() || now >= next_due_; }

bool WatchQueue::Unwanted(const SessionEvent& event) const {
  // Only the player's frame, which this watcher takes from its agent.
  const FrameUpdate* frame = event.frame();
  return frame != nullptr && preferences_.without_player && !frame->expert_index && !frame->gate;
}

bool WatchQueue::PushLocked(SessionEventPtr event) {
  const FrameUpdate* frame = event->frame();
  const bool droppable = frame != nullptr && !frame->gate_changed;
  if (!droppable && items_.size() - frames_ >= essential_capacity_) {
    closed_ = true;
    closing_status_ = ApiStatus::ResourceExhausted(
        "this watcher fell too far behind and was cut off; watch again");
    Discard();
    return false;
  }
  if (droppable && frames_ >= frame_capacity_) {
    auto oldest =
        std::find_if(items_.begin(), items_.end(), [](const Item& i) { return i.droppable; });
    items_.erase(oldest);
    --frames_;
    // A display that wants the latest frame has lost nothing it asked for.
    if (!Paced() || preferences_.every_frame) {
      ++dropped_;
      if (metrics_) metrics_->WatchFramesDropped(1);
    }
  }
  if (droppable) ++frames_;
  items_.push_back({droppable, std::move(event)});
  return true;
}

void WatchQueue::CountDropsIn(ServerMetrics* metrics) {
  MutexLock lock(mu_);
  metrics_ = metrics;
}

void WatchQueue::Push(std::span<const SessionEventPtr> events, SteadyTime now) {
  StreamWriter* wake = nullptr;
  {
    MutexLock lock(mu_);
    if (closed_) return;
    bool urgent = false;
    for (const SessionEventPtr& e : events) {
      if (Unwanted(*e)) continue;
      if (!PushLocked(e)) break;
      urgent = urgent || !items_.back().droppable;
    }
    if (closed_ || urgent || (!items_.empty() && Due(now))) wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

void WatchQueue::Push(SessionEventPtr event, SteadyTime now) {
  Push(std::span<const SessionEventPtr>(&event, 1), now);
}

void WatchQueue::Tick(SteadyTime now) {
  StreamWriter* wake = nullptr;
  {
    MutexLock lock(mu_);
    if (!items_.empty() && Due(now)) wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

Pull WatchQueue::Next(WatchOut* out, SteadyTime now) {
  MutexLock lock(mu_);
  out->body.reset();
  out->frames.clear();
  if (items_.empty()) return Idle();
  out->frames_dropped = dropped_;
  if (!items_.front().event->frame()) {
    out->body = std::move(items_.front().event);
    items_.pop_front();
    return Pull::kItem;
  }
  // A run of frame updates. Unpaced: one a message, as they came. Paced: the whole run, when it
  // is due or something essential waits behind it or is in it (a gate change).
  std::size_t run = 0;
  bool flush = !Paced() || Due(now);
  while (run < items_.size() && items_[run].event->frame()) {
    flush = flush || !items_[run].droppable;
    ++run;
  }
  // Something after the run, or a close (whose wake finds these and sends them first).
  flush = flush || run < items_.size() || closed_;
  // Held for the rate: a later push or Tick wakes the writer once it is due.
  if (!flush) return Idle();
  if (!Paced()) run = 1;
  for (std::size_t i = 0; i < run; ++i) {
    if (items_.front().droppable) --frames_;
    out->frames.push_back(std::move(items_.front().event));
    items_.pop_front();
  }
  if (Paced()) {
    next_due_ = now + std::chrono::duration_cast<SteadyTime::duration>(
                          std::chrono::duration<double>(1.0 / preferences_.max_rate_hz));
  }
  return Pull::kItem;
}

void WatchQueue::Discard() {
  items_.clear();
  frames_ = 0;
}

void AgentChannel::PushAck(std::uint64_t durable_sequence) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (closed_ || durable_sequence <= last_acked_) return;
    if (ack_ && *ack_ >= durable_sequence) return;
    ack_ = durable_sequence;
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

void AgentChannel::PushReply(AgentReply reply) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (closed_) return;
    replies_.push_back(std::move(reply));
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

bool AgentChannel::PushCalibration(CalibrationOrder order) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (closed_ || calibrations_ >= kMaxCalibrations) return false;
    replies_.emplace_back(std::move(order));
    ++calibrations_;
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
  return true;
}

Pull AgentChannel::Next(AgentMessage* out) {
  MutexLock lock(mu_);
  if (!replies_.empty()) {
    if (std::holds_alternative<CalibrationOrder>(replies_.front())) --calibrations_;
    *out = std::move(replies_.front());
    replies_.pop_front();
    return Pull::kItem;
  }
  if (ack_) {
    *out = DurableAck{*ack_};
    last_acked_ = *ack_;
    ack_.reset();
    return Pull::kItem;
  }
  return Idle();
}

void AgentChannel::Discard() {
  replies_.clear();
  calibrations_ = 0;
  ack_.reset();
}

}  // namespace emotion::server
