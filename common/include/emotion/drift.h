// Milestone holds as drift references (docs/coach.md, "Drift"): while the player holds a
// milestone, the true pose is known to within the gate's tolerance, so each passed hold is a
// moment to re-estimate how far every sensor's heading has drifted against the expert's pose.
// Only the heading (the turn about world Z) is ever corrected, never the tilt, and by no more than
// a slow drift could have built up since the last hold, so a player who really holds a pose
// differently is not "corrected" into the expert's.
#pragma once

#include <array>
#include <vector>

#include "emotion/routine.h"

namespace emotion {

struct DriftLimits {
  // The fastest drift believed: a hold corrects at most this rate times the time since the last
  // reference. Magnetometer-free IMUs (SlimeVR) drift a few degrees a minute; MTx less.
  double max_rate_deg_per_min = 10.0;
  double max_step_deg = 5.0;  // and at most this much in one hold
};

// Turns about world Z, in degrees, one per segment in canonical order.
using HeadingCorrection = std::array<double, kSegmentCount>;

class HeadingDriftEstimator {
 public:
  // `start_s`: the time of the session's first frame (or the last full reset): the drift bound
  // counts from there.
  explicit HeadingDriftEstimator(double start_s = 0, DriftLimits limits = {});

  // One passed hold: the player's relative poses over the hold as recorded (every correction so
  // far already applied), the milestone's target pose and gate settings (unweighed segments are
  // not corrected), and the time the hold ended. The result is the turn to apply to each
  // segment's global orientation from now on: for segment i, the turn about world Z that best
  // aligns its mean orientation over the hold with the target's (AligningHeadingDeg), less a
  // turn common to the weighed segments (a turn of the whole body is the player's heading, which
  // the coach does not compare): their median, moved as little as needed for every correction to
  // fit the bound. Each is bounded by the limits. Zero for an empty hold.
  HeadingCorrection Update(const std::vector<Pose>& held_relative, const Pose& target_relative,
                           const GateConfig& gate, double time_s);

  // The sum of every correction handed out, per segment.
  const HeadingCorrection& total() const { return total_; }

 private:
  DriftLimits limits_;
  double last_s_;
  HeadingCorrection total_{};
};

}  // namespace emotion
