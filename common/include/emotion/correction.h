// What a player should change to get into a pose, and how far off a pose was, in the words of
// the joints: "raise your left arm about 20 degrees", "left arm 12 degrees low"
// (docs/coach.md, "Words for the player and the therapist").
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "emotion/gate.h"
#include "emotion/joint_angles.h"

namespace emotion {

// One joint angle of the player against the target's.
struct JointDeviation {
  Segment segment = Segment::kPelvis;  // the segment the joint moves (JointName)
  std::size_t angle = 0;               // index into AngleNames(segment)
  // The player's angle minus the target's, wrapped to (-180, 180]. A shoulder's plane is given as
  // the arc the arm is off by, the plane difference times the sine of the target's elevation, so
  // that it says how far the hand is off (the plane means little when the arm hangs or points up).
  double degrees = 0;
};

// Every joint angle of the pose against the target, in canonical segment order (the pelvis's
// turn left out: it is the heading, which the coach does not compare). The pelvis is compared
// after heading alignment (HeadingAlignedGlobal).
std::vector<JointDeviation> JointDeviations(const Pose& player_relative, const Pose& target_relative);

// The change that helps most: of the weighed segments that are out of tolerance and of the
// segments they hang from, the one whose own joint is off most (a parent's error moves its
// children: raising the upper arm also fixes the forearm), and of its angles the one off most.
// Nothing when every weighed segment is within tolerance.
std::optional<JointDeviation> MainCorrection(const Pose& player_relative, const Pose& target_relative,
                                             const std::array<SegmentError, kSegmentCount>& errors);

// "raise your left arm about 20 degrees": what to do, rounded to 5 degrees (at least 5).
std::string CorrectionInstruction(const JointDeviation& deviation);
// "left arm 12 degrees low": what was off, rounded to whole degrees.
std::string DeviationText(const JointDeviation& deviation);

}  // namespace emotion
