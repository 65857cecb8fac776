// The milestone gate: is the player holding milestone pose k? (docs/coach.md)
#pragma once

#include <array>
#include <cstdint>

#include "emotion/routine.h"

namespace emotion {

// Global pose with the pelvis's heading removed from every segment, so that the direction the
// player faces does not matter: q_i' = Rz(-psi) q_i with psi = TwistHeadingDeg(pelvis global), the
// heading of docs/conventions.md §5 (emotion/quat.h).
Pose HeadingNormalisedGlobal(const Pose& relative);

struct SegmentError {
  double error_deg = 0;  // geodesic angle to the target, heading-normalised global orientations
  bool weighed = true;   // false when the milestone's weight for this segment is 0
  bool within = true;    // error_deg <= tolerance (always true when not weighed)
};

struct GateState {
  std::uint32_t milestone = 0;
  std::array<SegmentError, kSegmentCount> segments{};
  bool all_within = false;   // every weighed segment within tolerance now
  double held_s = 0;         // how long all_within has held without a break
  double hold_progress = 0;  // held_s / hold time, clamped to [0, 1]
  bool complete = false;     // held for the whole hold time
};

// Tracks one milestone. Update() takes monotonically non-decreasing times (an earlier time is
// treated as the latest one seen); the hold starts at the first update that is within tolerance
// and breaks at the first that is not, and the next update within tolerance starts it again from
// zero. A non-finite player orientation counts as out of tolerance.
class MilestoneGate {
 public:
  MilestoneGate(std::uint32_t milestone, const Pose& target_relative, const GateConfig& config);
  GateState Update(double time_s, const Pose& player_relative);
  const GateConfig& config() const { return config_; }

 private:
  std::uint32_t milestone_;
  Pose target_normalised_;
  GateConfig config_;
  bool holding_ = false;
  double hold_start_s_ = 0;
  double last_time_s_ = 0;
  bool updated_ = false;
};

}  // namespace emotion
