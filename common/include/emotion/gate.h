// The milestone gate: is the player holding milestone pose k? And when they cannot, what then
// (docs/coach.md, "The milestone gate" and "When a pose does not come").
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>

#include "emotion/routine.h"

namespace emotion {

// The player's global pose turned about world Z by the rotation that best aligns the player's
// pelvis with the target's (AligningHeadingDeg, docs/conventions.md §9), so that the direction the
// player faces does not count, and a lean or tilt of the pelvis, in any pose, is never taken for a
// turn. `target_global` is only read for its pelvis.
Pose HeadingAlignedGlobal(const Pose& player_global, const Pose& target_global);

// How a segment's global orientation differs from a target's, split at the bone (docs/coach.md,
// "Swing and twist"): the swing is the angle between where the two bones point, the twist the
// turn about the bone's own axis that is left once they point alike (signed, right-handed about
// BoneDirection, in (-180, 180]). The geodesic angle is 2 acos(cos(swing/2) cos(twist/2)).
struct SwingTwist {
  double swing_deg = 0;
  double twist_deg = 0;
};
SwingTwist SwingTwistDeg(Segment s, const Quat& player_global, const Quat& target_global);

// How much a segment's twist counts against it beside its swing, per segment (docs/coach.md,
// "Swing and twist"): 1 for the trunk and the legs, less for the arms, whose turn about their own
// axis a body sets by itself and a sensor on soft tissue reads poorly.
double TwistWeight(Segment s);

// The angle the gate and the feedback count for segment s: 2 acos(cos(swing/2) cos(w twist/2)),
// w = TwistWeight(s). With w = 1 it is the geodesic angle (GeodesicAngleDeg, to rounding).
double SegmentErrorDeg(Segment s, const Quat& player_global, const Quat& target_global);
// The (y, x) whose 2 atan2, in degrees, is SegmentErrorDeg(s, player_global, target_global): for
// callers that evaluate many at once (feedback.cpp).
std::pair<double, double> SegmentErrorArgs(Segment s, const Quat& player_global,
                                           const Quat& target_global);

// SegmentErrorDeg of every segment between the heading-aligned player and the target, both given
// as relative orientations.
std::array<double, kSegmentCount> PoseErrorsDeg(const Pose& player_relative,
                                                const Pose& target_relative);

// The pose with the twist heading of its pelvis removed (conventions §5): a fixed frame for
// showing or storing a pose, not for comparing two (use HeadingAlignedGlobal).
Pose HeadingNormalisedGlobal(const Pose& relative);

// `config` with weight 0 for every segment not in `worn`: a segment nobody wore a sensor on is
// not weighed by the gate, and so never named in its words (docs/conventions.md §11).
GateConfig WornOnly(const GateConfig& config, SegmentSet worn);
// Whether `config` weighs any segment of `worn`: when it weighs none, the gate could not tell
// the pose from any other.
bool WeighsAny(const GateConfig& config, SegmentSet worn);

struct SegmentError {
  double error_deg = 0;  // SegmentErrorDeg to the target, heading-aligned global orientations
  bool weighed = true;   // false when the milestone's weight for this segment is 0
  bool within = true;    // error_deg <= the tolerance in effect (always true when not weighed)
};

struct GateState {
  std::uint32_t milestone = 0;
  std::array<SegmentError, kSegmentCount> segments{};
  bool all_within = false;   // every weighed segment within tolerance now
  double held_s = 0;         // how long all_within has held without a break
  double hold_progress = 0;  // held_s / hold time, clamped to [0, 1]
  bool complete = false;     // held for the whole hold time, or skipped
  // The policy (GateConfig): how long the player has been trying, the tolerance in effect (the
  // milestone's, widened), and what to change once they have tried for assist_after_s.
  double tried_s = 0;
  double tolerance_deg = 0;
  std::string hint;       // "raise your left arm about 20 degrees"; empty before assist_after_s
  bool hint_due = false;  // a new hint is due to be spoken on this update
  bool skipped = false;   // complete because the player has tried for skip_after_s
};

// Tracks one milestone. Update() takes monotonically non-decreasing times (an earlier time is
// treated as the latest one seen); the hold starts at the first update that is within tolerance
// and breaks at the first that is not, and the next update within tolerance starts it again from
// zero. A non-finite player orientation counts as out of tolerance. The first update starts the
// clock of the policy: after assist_after_s a hint is due (and again every assist_after_s while
// the pose does not come), the tolerance widens by widen_step_deg at each of those up to
// widen_max_deg, and after skip_after_s the gate completes with `skipped`.
class MilestoneGate {
 public:
  MilestoneGate(std::uint32_t milestone, const Pose& target_relative, const GateConfig& config);
  GateState Update(double time_s, const Pose& player_relative);
  const GateConfig& config() const { return config_; }

 private:
  std::uint32_t milestone_;
  Pose target_relative_;
  Pose target_global_;
  GateConfig config_;
  bool holding_ = false;
  double hold_start_s_ = 0;
  double first_time_s_ = 0;
  double last_time_s_ = 0;
  bool updated_ = false;
  std::uint32_t hints_given_ = 0;
};

}  // namespace emotion
