// Joint angles to and from relative orientations (docs/routine-format.md, "Joints and their
// angles"). The left side is written out; the right side is its mirror (docs/conventions.md §6).
#include "emotion/joint_angles.h"

#include <algorithm>
#include <cmath>

namespace emotion {
namespace {

constexpr std::array<std::string_view, kSegmentCount> kJointNames = {
    "pelvis",  "trunk", "shoulder_l", "elbow_l", "shoulder_r",
    "elbow_r", "hip_l", "knee_l",     "hip_r",   "knee_r"};

bool IsRight(Segment s) {
  return s == Segment::kUpperArmR || s == Segment::kForearmR || s == Segment::kThighR ||
         s == Segment::kShankR;
}

double Wrap(double deg) { return AngleDifferenceDeg(deg, 0.0); }

// Twice the angle of the twist about a unit axis (x, y or z: 1, 2, 3) of q, in degrees.
double TwistAboutDeg(const Quat& q, int axis) {
  const double v = axis == 1 ? q.x : axis == 2 ? q.y : q.z;
  if (std::abs(v) < 1e-15 && std::abs(q.w) < 1e-15) return 0.0;
  return Wrap(2.0 * std::atan2(v, q.w) * kDegPerRad);
}

double Asin(double v) { return std::asin(std::clamp(v, -1.0, 1.0)) * kDegPerRad; }

// q = Rz(a) Ry(b) Rx(c) with |c| <= 90 and b in (-180, 180]: the Euler decomposition of §4,
// moved to its other branch when its roll is past 90 degrees.
JointAngles ZyxWithSmallRoll(const Quat& q) {
  EulerDeg e = EulerFromQuat(q);
  if (std::abs(e.roll) > 90.0) {
    e = {Wrap(e.yaw + 180.0), Wrap(180.0 - e.pitch), Wrap(e.roll + 180.0)};
  }
  return {e.yaw, e.pitch, e.roll};
}

Quat LeftRotation(Segment s, const JointAngles& a) {
  switch (s) {
    case Segment::kPelvis:  // tilt, lean, turn
      return RotZDeg(a[2]) * RotYDeg(a[0]) * RotXDeg(-a[1]);
    case Segment::kChest:  // flexion, side_bend, rotation
      return RotZDeg(a[2]) * RotYDeg(a[0]) * RotXDeg(-a[1]);
    case Segment::kUpperArmL:
    case Segment::kUpperArmR: {  // elevation, plane, rotation
      const double e = a[0] * kRadPerDeg, p = a[1] * kRadPerDeg;
      const Vec3 direction(std::sin(e) * std::sin(p), std::sin(e) * std::cos(p), -std::cos(e));
      return RotationBetween(BoneDirection(Segment::kUpperArmL), direction) * RotYDeg(a[2]);
    }
    case Segment::kForearmL:
    case Segment::kForearmR:
      return RotZDeg(-a[0]);
    case Segment::kThighL:
    case Segment::kThighR:  // flexion, abduction, rotation
      return RotYDeg(-a[0]) * RotXDeg(a[1]) * RotZDeg(-a[2]);
    case Segment::kShankL:
    case Segment::kShankR:
      return RotYDeg(a[0]);
  }
  return Identity();
}

JointAngles LeftAngles(Segment s, const Quat& q) {
  switch (s) {
    case Segment::kPelvis:
    case Segment::kChest: {
      const JointAngles zyx = ZyxWithSmallRoll(q);  // a = turn, b = tilt, c = -lean
      return {zyx[1], -zyx[2], zyx[0]};
    }
    case Segment::kUpperArmL:
    case Segment::kUpperArmR: {
      const Vec3 d = Rotate(q, BoneDirection(Segment::kUpperArmL));
      const double elevation = std::acos(std::clamp(-d.z, -1.0, 1.0)) * kDegPerRad;
      const bool along_vertical = std::hypot(d.x, d.y) < 1e-9;
      const double plane = along_vertical ? 0.0 : std::atan2(d.x, d.y) * kDegPerRad;
      const Quat rest = Inverse(RotationBetween(BoneDirection(Segment::kUpperArmL), d)) * q;
      return {elevation, plane, TwistAboutDeg(rest, 2)};
    }
    case Segment::kForearmL:
    case Segment::kForearmR:
      return {-TwistAboutDeg(q, 3), 0, 0};
    case Segment::kThighL:
    case Segment::kThighR: {
      const Vec3 d = Rotate(q, BoneDirection(Segment::kThighL));
      const double flexion = std::atan2(d.x, -d.z) * kDegPerRad;
      const double abduction = Asin(d.y);
      const Quat rest = Inverse(RotYDeg(-flexion) * RotXDeg(abduction)) * q;
      return {flexion, abduction, -TwistAboutDeg(rest, 3)};
    }
    case Segment::kShankL:
    case Segment::kShankR:
      return {TwistAboutDeg(q, 2), 0, 0};
  }
  return {0, 0, 0};
}

// The pelvis and the trunk move about fixed axes of a frame that has no singularity in any pose:
// the pelvis about the world's axes turned to its own heading (tilt about the left axis, lean
// about the forward one, turn about the vertical), the trunk about the chest's own axes. Adding
// to the Euler-like angles instead would turn about an axis that is not defined near 90 degrees
// of tilt (docs/coach.md, "Words").
Quat MoveTrunkJoint(Segment moved, const Quat& q, std::size_t angle, double delta_deg) {
  const Quat turn = angle == 0   ? RotYDeg(delta_deg)
                    : angle == 1 ? RotXDeg(-delta_deg)
                                 : RotZDeg(delta_deg);
  if (moved == Segment::kChest) return glm::normalize(q * turn);
  if (angle == 2) return glm::normalize(turn * q);
  const Quat heading = RotZDeg(TwistHeadingDeg(q));
  return glm::normalize(heading * turn * Inverse(heading) * q);
}

}  // namespace

std::string_view JointName(Segment moved) { return kJointNames[Index(moved)]; }

std::optional<Segment> SegmentOfJoint(std::string_view joint_name) {
  for (Segment s : kAllSegments) {
    if (kJointNames[Index(s)] == joint_name) return s;
  }
  return std::nullopt;
}

std::optional<std::pair<Segment, std::size_t>> JointAngleFromName(std::string_view name) {
  const std::size_t dot = name.find('.');
  if (dot == std::string_view::npos) return std::nullopt;
  const auto segment = SegmentOfJoint(name.substr(0, dot));
  if (!segment) return std::nullopt;
  const auto names = AngleNames(*segment);
  for (std::size_t a = 0; a < AngleCount(*segment); ++a) {
    if (names[a] == name.substr(dot + 1)) return std::pair<Segment, std::size_t>(*segment, a);
  }
  return std::nullopt;
}

std::array<std::string_view, 3> AngleNames(Segment moved) {
  switch (moved) {
    case Segment::kPelvis:
      return {"tilt", "lean", "turn"};
    case Segment::kChest:
      return {"flexion", "side_bend", "rotation"};
    case Segment::kUpperArmL:
    case Segment::kUpperArmR:
      return {"elevation", "plane", "rotation"};
    case Segment::kThighL:
    case Segment::kThighR:
      return {"flexion", "abduction", "rotation"};
    case Segment::kForearmL:
    case Segment::kForearmR:
    case Segment::kShankL:
    case Segment::kShankR:
      return {"flexion", "", ""};
  }
  return {"", "", ""};
}

std::size_t AngleCount(Segment moved) { return AngleNames(moved)[1].empty() ? 1 : 3; }

Quat JointRotation(Segment moved, const JointAngles& angles) {
  const Quat left = glm::normalize(LeftRotation(moved, angles));
  return IsRight(moved) ? MirrorRotation(left) : left;
}

Quat MoveJoint(Segment moved, const Quat& relative, std::size_t angle, double delta_deg) {
  JointAngles a = JointAnglesOf(moved, relative);
  if (angle >= AngleCount(moved)) return relative;
  if (moved == Segment::kPelvis || moved == Segment::kChest)
    return MoveTrunkJoint(moved, relative, angle, delta_deg);
  if (AngleCount(moved) == 1) {
    // A hinge turns about its axis, keeping what the joint holds off it (a real knee turns a
    // little every way): the hinge angle, the twist about that axis, grows by exactly delta.
    const Quat left = IsRight(moved) ? MirrorRotation(relative) : relative;
    const bool elbow = moved == Segment::kForearmL || moved == Segment::kForearmR;
    const Quat bent = glm::normalize((elbow ? RotZDeg(-delta_deg) : RotYDeg(delta_deg)) * left);
    return IsRight(moved) ? MirrorRotation(bent) : bent;
  }
  a[angle] += delta_deg;
  const bool shoulder = moved == Segment::kUpperArmL || moved == Segment::kUpperArmR;
  if (!shoulder || angle == 2) return JointRotation(moved, a);
  const Vec3 from = Rotate(relative, BoneDirection(moved));
  const Vec3 to = Rotate(JointRotation(moved, a), BoneDirection(moved));
  return glm::normalize(RotationBetween(from, to) * relative);
}

JointAngles JointAnglesOf(Segment moved, const Quat& relative) {
  const Quat q = glm::normalize(relative);
  return LeftAngles(moved, IsRight(moved) ? MirrorRotation(q) : q);
}

}  // namespace emotion
