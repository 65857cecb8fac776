#include "emotion/gate.h"

#include <algorithm>
#include <cmath>

namespace emotion {
namespace {

// Times within this of the hold time count as having reached it, so that a hold sampled at
// 100 Hz completes on the frame where the sum of 0.01 s steps reaches 1 s.
constexpr double kHoldEpsilonS = 1e-9;

}  // namespace

Pose HeadingNormalisedGlobal(const Pose& relative) {
  Pose global = ToGlobal(relative);
  const Quat unturn = RotZDeg(-TwistHeadingDeg(global[Index(Segment::kPelvis)]));
  for (Quat& q : global) q = unturn * q;
  return global;
}

MilestoneGate::MilestoneGate(std::uint32_t milestone, const Pose& target_relative,
                             const GateConfig& config)
    : milestone_(milestone), target_normalised_(HeadingNormalisedGlobal(target_relative)),
      config_(config) {}

GateState MilestoneGate::Update(double time_s, const Pose& player_relative) {
  if (updated_ && !(time_s >= last_time_s_)) time_s = last_time_s_;  // also catches NaN
  last_time_s_ = time_s;
  updated_ = true;

  GateState state;
  state.milestone = milestone_;
  const Pose player = HeadingNormalisedGlobal(player_relative);
  state.all_within = true;
  for (Segment s : kAllSegments) {
    SegmentError& e = state.segments[Index(s)];
    e.error_deg = GeodesicAngleDeg(target_normalised_[Index(s)], player[Index(s)]);
    e.weighed = config_.weights[Index(s)] > 0;
    // Written so that a NaN error is out of tolerance.
    e.within = !e.weighed || e.error_deg <= config_.tolerance_deg;
    if (!e.within) state.all_within = false;
  }

  if (!state.all_within) {
    holding_ = false;
    return state;
  }
  if (!holding_) {
    holding_ = true;
    hold_start_s_ = time_s;
  }
  state.held_s = time_s - hold_start_s_;
  const double hold_s = std::max(0.0, config_.hold_s);
  state.complete = state.held_s + kHoldEpsilonS >= hold_s;
  state.hold_progress = hold_s > 0 ? std::clamp(state.held_s / hold_s, 0.0, 1.0) : 1.0;
  if (state.complete) state.hold_progress = 1.0;
  return state;
}

}  // namespace emotion
