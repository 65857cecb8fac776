#include "channels.h"

#include <google/protobuf/arena.h>

#include <algorithm>
#include <array>
#include <cstddef>

namespace emotion::server {

namespace {

// The arena's first block is part of the same allocation. 2 KiB holds a live frame's event (the
// player's and the expert's poses and the gate); a larger event (a session, the feedback) takes
// more blocks from the heap.
struct EventArena {
  static google::protobuf::ArenaOptions Options(EventArena* self) {
    google::protobuf::ArenaOptions o;
    o.initial_block = self->block.data();
    o.initial_block_size = self->block.size();
    return o;
  }
  EventArena() : arena(Options(this)) {}
  alignas(std::max_align_t) std::array<char, 2048> block;
  google::protobuf::Arena arena;  // after block: destroyed first
};

}  // namespace

std::shared_ptr<v1::WatchEvent> NewWatchEvent() {
  auto holder = std::make_shared<EventArena>();
  v1::WatchEvent* event = google::protobuf::Arena::CreateMessage<v1::WatchEvent>(&holder->arena);
  return std::shared_ptr<v1::WatchEvent>(std::move(holder), event);  // shares the arena's life
}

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

void WatchQueue::Push(Item item) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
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
  if (wake) wake->Wake();
}

void WatchQueue::PushFrame(WatchEventPtr event) { Push({true, std::move(event)}); }

void WatchQueue::PushEssential(WatchEventPtr event) { Push({false, std::move(event)}); }

Pull WatchQueue::Next(WatchEventPtr* out) {
  MutexLock lock(mu_);
  if (items_.empty()) return Idle();
  Item item = std::move(items_.front());
  items_.pop_front();
  if (item.droppable) --frames_;
  if (dropped_ == 0) {
    *out = std::move(item.event);
  } else {
    auto copy = NewWatchEvent();
    copy->CopyFrom(*item.event);
    copy->set_frames_dropped(dropped_);
    *out = std::move(copy);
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

void AgentChannel::PushReply(v1::IngestReply reply) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (closed_) return;
    replies_.push_back(std::move(reply));
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
}

bool AgentChannel::PushCalibration(v1::CalibrationRequest request) {
  StreamWriter* wake;
  {
    MutexLock lock(mu_);
    if (closed_ || calibrations_ >= kMaxCalibrations) return false;
    v1::IngestReply reply;
    *reply.mutable_calibration() = std::move(request);
    replies_.push_back(std::move(reply));
    ++calibrations_;
    wake = ClaimWake();
  }
  if (wake) wake->Wake();
  return true;
}

Pull AgentChannel::Next(v1::IngestReply* out) {
  MutexLock lock(mu_);
  if (!replies_.empty()) {
    *out = std::move(replies_.front());
    replies_.pop_front();
    if (out->has_calibration()) --calibrations_;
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
  calibrations_ = 0;
  ack_.reset();
}

}  // namespace emotion::server
