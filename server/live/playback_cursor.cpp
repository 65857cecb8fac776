#include "server/live/playback_cursor.h"

#include <algorithm>

namespace emotion::server {

PlaybackCursor::PlaybackCursor(const Take& take, double max_rate_hz)
    : take_(take), min_interval_s_(max_rate_hz > 0 ? 1.0 / max_rate_hz : 0.0) {}

double PlaybackCursor::TimeOf(std::size_t frame) const {
  return take_.frames[frame].time_s - take_.frames.front().time_s;
}

PlaybackCursor::Step PlaybackCursor::Next(double elapsed_s) {
  if (pending_milestone_ != 0) {
    Step step{Step::Kind::kMilestone, next_ - 1, pending_milestone_, TimeOf(next_ - 1)};
    pending_milestone_ = 0;
    return step;
  }
  const std::size_t n = take_.frames.size();
  if (next_ >= n) return {};
  double due = TimeOf(next_);
  if (min_interval_s_ > 0 && last_sent_s_ >= 0) due = std::max(due, last_sent_s_ + min_interval_s_);
  if (elapsed_s < due) return {Step::Kind::kWait, 0, 0, due};
  std::size_t frame = next_;
  if (min_interval_s_ > 0) {
    // The newest frame that is due, but never past one that completes a milestone.
    while (frame + 1 < n && take_.frames[frame].milestone == 0 && TimeOf(frame + 1) <= elapsed_s) {
      ++frame;
    }
  }
  next_ = frame + 1;
  ++sent_;
  last_sent_s_ = elapsed_s;
  pending_milestone_ = take_.frames[frame].milestone;
  return {Step::Kind::kFrame, frame, 0, TimeOf(frame)};
}

}  // namespace emotion::server
