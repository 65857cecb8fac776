#include "emotion/feedback_options.h"

#include <algorithm>
#include <limits>

namespace emotion {

FeedbackOptions FeedbackOptionsFor(const TakeInfo& player) {
  FeedbackOptions options;
  if (player.gate.empty()) return options;
  // ValidateInfo keeps milestones increasing and within kMaxMilestones; the lists are sized by
  // the largest, whatever order they come in.
  std::uint32_t last = 0;
  for (const GateRecord& r : player.gate) last = std::max(last, r.milestone);
  options.wait_s.assign(last, 0.0);
  options.gate_hold_s.assign(last, 0.0);
  options.gate_tolerance_deg.assign(last, std::numeric_limits<double>::quiet_NaN());
  for (const GateRecord& r : player.gate) {
    if (r.milestone == 0) continue;
    options.wait_s[r.milestone - 1] = r.waited_s;
    options.gate_hold_s[r.milestone - 1] = r.required_hold_s;
    options.gate_tolerance_deg[r.milestone - 1] = r.tolerance_deg;
  }
  return options;
}

}  // namespace emotion
