// Anatomical joint angles: the words a routine file and a therapist use ("shoulder_l elevation
// 168"), to and from the relative orientation of the segment each joint moves. The definitions
// are in docs/routine-format.md, "Joints and their angles"; the right side is the mirror image of
// the left (docs/conventions.md §6), so the same angles mean the same movement on both sides.
#pragma once

#include <array>
#include <optional>
#include <string_view>
#include <utility>

#include "emotion/skeleton.h"

namespace emotion {

// Every segment is moved by one joint: pelvis (relative to the world), trunk (chest), shoulder
// (upper arm), elbow (forearm), hip (thigh), knee (shank).
// "pelvis", "trunk", "shoulder_l", "elbow_l", "hip_l", "knee_l", ...
std::string_view JointName(Segment moved);
std::optional<Segment> SegmentOfJoint(std::string_view joint_name);

// "shoulder_l.elevation": the segment the joint moves and the index of the angle (AngleNames).
std::optional<std::pair<Segment, std::size_t>> JointAngleFromName(std::string_view name);

// A joint's angles in degrees, 0 being the anatomical neutral; unused ones are 0.
//   pelvis: tilt, lean, turn            trunk: flexion, side_bend, rotation
//   shoulder: elevation, plane, rotation  elbow: flexion
//   hip: flexion, abduction, rotation    knee: flexion
using JointAngles = std::array<double, 3>;
// The names of a joint's angles, in the order of JointAngles (one for the elbow and knee).
std::array<std::string_view, 3> AngleNames(Segment moved);
std::size_t AngleCount(Segment moved);

// The relative orientation that the angles give (for the pelvis: its global orientation).
Quat JointRotation(Segment moved, const JointAngles& angles);

// The angles of a relative orientation, the inverse of JointRotation within these ranges:
// pelvis and trunk tilt/flexion in (-180, 180] with lean/side bend in [-90, 90] (so a forward
// bend past 90 degrees reads as one, not as a back bend turned round); shoulder elevation in
// [0, 180] and plane in (-180, 180] (0 when the arm hangs straight down or points straight up);
// hip flexion in (-180, 180], abduction in [-90, 90]. Elbow and knee: the rotation about their
// hinge axis. Rotations a joint cannot make (an elbow bent sideways) are projected onto the
// angles it has, so JointRotation(JointAnglesOf(q)) may differ from q there.
JointAngles JointAnglesOf(Segment moved, const Quat& relative);

// The relative orientation with one joint angle moved by `delta_deg`, as a person moves it: the
// pelvis about the world's axes turned to its own heading, the trunk about the chest's own axes
// (both well defined in every pose, unlike adding to their angles near 90 degrees of tilt); for
// the shoulder's elevation and plane, the arm swung along the shortest arc to where the new
// angles point it, keeping its turn about its own axis; for every other angle (their rotations
// are products of turns about fixed axes) through JointRotation. Either way the segment turns by
// exactly |delta_deg| when the angle is a hinge or a tilt, and by the arc the bone travels for the
// shoulder. (JointRotation with another elevation would also turn the arm about itself, since
// its rotation angle is counted from the shortest arc out of the arm's rest direction.)
Quat MoveJoint(Segment moved, const Quat& relative, std::size_t angle, double delta_deg);

}  // namespace emotion
