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
  // How far the player is off in that angle, read from the rotation between the two orientations
  // in a frame with no singularity in any pose a routine holds (docs/coach.md, "Words"): the
  // pelvis's tilt and lean about the world's left and forward axes turned to the target's
  // heading; the trunk's about the target chest's own axes; a shoulder's or hip's two direction
  // angles as the arc the bone is off, split along the directions in which each angle grows at
  // the target's direction (so that it says how far the hand or knee is off); a rotation as the
  // turn about the bone once it points where the target's does; elbow and knee about their hinge.
  double degrees = 0;
};

// The angles of one joint: `player` and `target` are the segment's relative orientations (the
// pelvis's global ones, already heading-aligned), in the order of AngleNames (the pelvis's turn
// left out).
std::vector<JointDeviation> SegmentDeviations(Segment s, const Quat& player, const Quat& target);

// Every joint angle of the pose against the target, in canonical segment order (the pelvis's
// turn left out: it is the heading, which the coach does not compare). The pelvis is compared
// after heading alignment (HeadingAlignedGlobal).
std::vector<JointDeviation> JointDeviations(const Pose& player_relative,
                                            const Pose& target_relative);

// The change that helps most: of the weighed segments that are out of tolerance and of the
// segments they hang from, the one whose own joint is off most (a parent's error moves its
// children: raising the upper arm also fixes the forearm), and of its angles the one off most.
// Nothing when every weighed segment is within tolerance.
std::optional<JointDeviation> MainCorrection(const Pose& player_relative,
                                             const Pose& target_relative,
                                             const std::array<SegmentError, kSegmentCount>& errors);

// The segment's orientation (relative; the pelvis's global, heading-aligned) after the player has
// done what CorrectionInstruction(deviation) says, exactly `deviation.degrees` of it, from
// `player` toward `target`: the joint turned about the axis its deviation was read along.
Quat FollowCorrection(const Quat& player, const Quat& target, const JointDeviation& deviation);

// "raise your left arm about 20 degrees": what to do, rounded to 5 degrees (at least 5).
std::string CorrectionInstruction(const JointDeviation& deviation);
// "left arm 12 degrees low": what was off, rounded to whole degrees.
std::string DeviationText(const JointDeviation& deviation);

}  // namespace emotion
