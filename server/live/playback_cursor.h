// Where a playback session stands in the take it plays: which frame is due when, and the milestone
// event that follows the frame that completes it. Plain domain code, like GatedPlayback: the
// playback stream (sessions_service.cpp) asks it what to send next and waits when it says so.
#pragma once

#include <cstddef>
#include <cstdint>

#include "emotion/take.h"

namespace emotion::server {

class PlaybackCursor {
 public:
  // `take` must outlive the cursor; its times must not decrease. `max_rate_hz` 0: every frame
  // at its own time. Otherwise at most that many frames a second: each the newest that is due,
  // except that a frame which completes a milestone is never skipped.
  PlaybackCursor(const Take& take, double max_rate_hz);

  struct Step {
    enum class Kind { kFrame, kMilestone, kWait, kDone };
    Kind kind = Kind::kDone;
    std::size_t frame = 0;        // kFrame: index into the take; kMilestone: the frame before
    std::uint32_t milestone = 0;  // kMilestone
    // kFrame, kMilestone: the session time (the frame's, from the take's first frame);
    // kWait: the elapsed time to come back at.
    double time_s = 0;
  };
  // What to send now, `elapsed_s` after the playback began.
  Step Next(double elapsed_s);

  std::size_t sent() const { return sent_; }  // frames sent so far

 private:
  double TimeOf(std::size_t frame) const;

  const Take& take_;
  const double min_interval_s_;  // 0: unpaced
  std::size_t next_ = 0;         // the next frame that may be sent
  std::size_t sent_ = 0;
  std::uint32_t pending_milestone_ = 0;  // completed by the frame just sent
  double last_sent_s_ = -1;              // elapsed time of the last frame sent
};

}  // namespace emotion::server
