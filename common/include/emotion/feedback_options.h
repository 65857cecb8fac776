// The feedback options a take's own record gives: what the gate did at each milestone of a live
// session (TakeInfo::gate) becomes FeedbackOptions::wait_s, gate_hold_s and gate_tolerance_deg,
// so that everyone who rates a take (the server at the end of a session, emotionctl, the client)
// rates it the same way and gets the same numbers (docs/coach.md §4).
#pragma once

#include "emotion/feedback.h"
#include "emotion/take.h"

namespace emotion {

// Default options but for the gate's: for each gate record of milestone k, index k-1 of wait_s,
// gate_hold_s and gate_tolerance_deg holds its waited_s, required_hold_s and tolerance_deg. The
// three lists run up to the last recorded milestone; a milestone without a record between has a
// wait and a required hold of 0 and an unknown tolerance (NaN). A take without gate records (an
// offline take, an expert's) gets the defaults: nothing waited, nothing left out, nothing known.
// Callers may change the other options (band, worst bones) afterwards.
FeedbackOptions FeedbackOptionsFor(const TakeInfo& player);

}  // namespace emotion
