// Quaternion and Euler-angle math. Every convention used here is stated once, in
// docs/conventions.md; the section numbers below (§n) refer to it.
//  - §1 unit quaternions (w, x, y, z), Hamilton product, active rotations (v' = q v q*).
//  - §2 world frame: Z up, X forward, Y left (right-handed).
//  - §4 Euler yaw/pitch/roll: intrinsic Z-Y'-X'' in degrees, q = Rz(yaw) Ry(pitch) Rx(roll).
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <utility>

#include "emotion/status.h"

namespace emotion {

using Quat = glm::dquat;  // glm::dquat(w, x, y, z); operator* is the Hamilton product.
using Vec3 = glm::dvec3;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;

inline Quat Identity() { return Quat(1.0, 0.0, 0.0, 0.0); }

struct EulerDeg {
  double yaw = 0;    // about world Z, applied last
  double pitch = 0;  // about the once-rotated Y
  double roll = 0;   // about the twice-rotated X, applied first
};

// Rotation of `deg` degrees about a unit axis (active, right-hand rule).
Quat AxisAngleDeg(const Vec3& axis, double deg);
Quat RotZDeg(double deg);
Quat RotYDeg(double deg);
Quat RotXDeg(double deg);

// q = Rz(yaw) * Ry(pitch) * Rx(roll) (§4).
Quat QuatFromEuler(const EulerDeg& e);

// Inverse of QuatFromEuler with yaw, roll in (-180, 180] and pitch in [-90, 90]. At gimbal lock
// (|pitch| within 1e-6 degrees of 90) yaw and roll are not separable: roll is set to 0 and the
// whole rotation about the vertical goes into yaw.
EulerDeg EulerFromQuat(const Quat& q);

// What EulerFromQuat evaluates, for callers that evaluate many asin and atan2 at once
// (feedback.cpp): pitch = asin(sin_pitch), yaw = atan2(yaw_y, yaw_x), roll = atan2(roll_y,
// roll_x). Near gimbal lock (|sin_pitch| within 1e-12 of 1) only EulerFromQuat itself gives the
// angles; elsewhere EulerFromAngles(those three in radians) equals EulerFromQuat(q).
struct EulerArgs {
  double sin_pitch = 0, yaw_y = 0, yaw_x = 1, roll_y = 0, roll_x = 1;
  bool near_gimbal_lock = false;
};
EulerArgs EulerArgsOf(const Quat& q);
EulerDeg EulerFromAngles(double pitch_rad, double yaw_rad, double roll_rad);

// The inverse of any non-zero quaternion: its conjugate over its squared norm (§1).
Quat Inverse(const Quat& q);

// Relative orientation of a child with respect to its parent: q_parent^-1 * q_child (§3).
Quat Relative(const Quat& parent_global, const Quat& child_global);

// Angle in radians of the rotation that takes a to b: 2 atan2(|v|, |w|) of a^-1 b. Always in
// [0, pi]; q and -q are the same rotation. The atan2 form keeps precision for small angles.
double GeodesicAngleRad(const Quat& a, const Quat& b);
// The (y, x) whose 2 atan2 is GeodesicAngleRad(a, b), for callers that evaluate many at once.
std::pair<double, double> GeodesicHalfAngleArgs(const Quat& a, const Quat& b);
double GeodesicAngleDeg(const Quat& a, const Quat& b);

// The rotation vector of q in degrees: its axis times its angle, the shorter way round (the angle
// in [0, 180]; q and -q give the same). Smooth everywhere short of 180 degrees, unlike any
// three-angle decomposition; (0, 0, 0) for the identity.
Vec3 RotationVectorDeg(const Quat& q);

// a - b wrapped to (-180, 180]: the signed shortest difference of two angles in degrees.
double AngleDifferenceDeg(double a, double b);

// The heading of an orientation (§5): the twist about world Z in its swing-twist decomposition
// q = Rz(psi) * S, S a rotation about a horizontal axis: psi = 2 atan2(z, w), in (-180, 180].
// Unlike the Euler yaw it stays continuous when the pelvis tilts through 90 degrees (a forward
// bend, downward dog); it is undefined only for a swing of 180 degrees (upside down), where 0 is
// returned. For a pure rotation about Z it equals the Euler yaw, and TwistHeadingDeg(Rz(a) * q)
// is TwistHeadingDeg(q) + a (wrapped) for every q.
double TwistHeadingDeg(const Quat& q);

// The rotation about world Z that best aligns `from` with `to` (docs/conventions.md §9): the psi
// in (-180, 180] that minimises the geodesic angle between Rz(psi) * from and to, in closed form,
// psi = 2 atan2(<k from, to>, <from, to>) with k = (0, 0, 0, 1). Unlike the difference of the two
// twist headings it is well conditioned in every tilt, and a difference that is a rotation about a
// horizontal axis gives 0. AligningHeadingDeg(q, Rz(a) * q) is a. When no turn about Z brings
// the two closer than any other (the dot products are both 0), 0.
double AligningHeadingDeg(const Quat& from, const Quat& to);

// Spherical linear interpolation along the shorter arc, t in [0, 1].
Quat Slerp(const Quat& a, const Quat& b, double t);

// Rotates v by q (q v q*).
Vec3 Rotate(const Quat& q, const Vec3& v);

// The shortest-arc rotation that takes unit vector `from` to unit vector `to`.
Quat RotationBetween(const Vec3& from, const Vec3& to);

// Checks a quaternion that came from outside (a file, the network, a sensor). Refuses NaN,
// infinite and zero ones and those whose norm is off unit by more than `renormalise_within`;
// the rest come back renormalised, except that one already unit to within kKeepBitsWithin comes
// back bit for bit. The message says what was wrong ("norm 0.93 is not unit").
inline constexpr double kRenormaliseWithin = 1e-3;
inline constexpr double kKeepBitsWithin = 1e-12;
Result<Quat> CheckedUnit(const Quat& q, double renormalise_within = kRenormaliseWithin);

// The same rotation with w >= 0, so that equal rotations compare equal component-wise.
Quat Canonical(const Quat& q);

}  // namespace emotion
