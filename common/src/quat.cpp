#include "emotion/quat.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace emotion {

Quat AxisAngleDeg(const Vec3& axis, double deg) {
  const double half = 0.5 * deg * kRadPerDeg;
  const double s = std::sin(half);
  return Quat(std::cos(half), axis.x * s, axis.y * s, axis.z * s);
}

Quat RotZDeg(double deg) { return AxisAngleDeg({0, 0, 1}, deg); }
Quat RotYDeg(double deg) { return AxisAngleDeg({0, 1, 0}, deg); }
Quat RotXDeg(double deg) { return AxisAngleDeg({1, 0, 0}, deg); }

Quat QuatFromEuler(const EulerDeg& e) {
  return RotZDeg(e.yaw) * RotYDeg(e.pitch) * RotXDeg(e.roll);
}

EulerArgs EulerArgsOf(const Quat& q_in) {
  const Quat q = glm::normalize(q_in);
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  // Rotation matrix entries of Rz Ry Rx: R20 = -sin(pitch), R21 = cos(pitch) sin(roll),
  // R22 = cos(pitch) cos(roll), R10 = sin(yaw) cos(pitch), R00 = cos(yaw) cos(pitch).
  EulerArgs a;
  a.sin_pitch = std::clamp(-2.0 * (x * z - w * y), -1.0, 1.0);
  a.roll_y = 2.0 * (y * z + w * x);
  a.roll_x = 1.0 - 2.0 * (x * x + y * y);
  a.yaw_y = 2.0 * (x * y + w * z);
  a.yaw_x = 1.0 - 2.0 * (y * y + z * z);
  // asin(1 - 1e-12) is 8e-5 degrees short of 90: outside EulerFromQuat's 1e-6 of gimbal lock.
  a.near_gimbal_lock = std::abs(a.sin_pitch) > 1.0 - 1e-12;
  return a;
}

EulerDeg EulerFromAngles(double pitch_rad, double yaw_rad, double roll_rad) {
  EulerDeg e;
  e.pitch = pitch_rad * kDegPerRad;
  e.yaw = yaw_rad * kDegPerRad;
  e.roll = roll_rad * kDegPerRad;
  if (e.yaw <= -180.0) e.yaw += 360.0;
  if (e.roll <= -180.0) e.roll += 360.0;
  return e;
}

EulerDeg EulerFromQuat(const Quat& q_in) {
  const EulerArgs a = EulerArgsOf(q_in);
  const double pitch_rad = std::asin(a.sin_pitch);
  if (std::abs(std::abs(pitch_rad * kDegPerRad) - 90.0) < 1e-6 || std::abs(a.sin_pitch) >= 1.0) {
    // Gimbal lock: only yaw -/+ roll is defined. With roll := 0, R01 = -sin(yaw), R11 = cos(yaw).
    const Quat q = glm::normalize(q_in);
    const double r01 = 2.0 * (q.x * q.y - q.w * q.z);
    const double r11 = 1.0 - 2.0 * (q.x * q.x + q.z * q.z);
    EulerDeg e = EulerFromAngles(0.0, std::atan2(-r01, r11), 0.0);
    e.pitch = a.sin_pitch > 0 ? 90.0 : -90.0;
    return e;
  }
  return EulerFromAngles(pitch_rad, std::atan2(a.yaw_y, a.yaw_x), std::atan2(a.roll_y, a.roll_x));
}

Quat Inverse(const Quat& q) {
  const double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  return Quat(q.w / n2, -q.x / n2, -q.y / n2, -q.z / n2);
}

Quat Relative(const Quat& parent_global, const Quat& child_global) {
  return Inverse(parent_global) * child_global;
}

std::pair<double, double> GeodesicHalfAngleArgs(const Quat& a, const Quat& b) {
  const Quat d = Inverse(a) * b;
  return {std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), std::abs(d.w)};
}

double GeodesicAngleRad(const Quat& a, const Quat& b) {
  const auto [y, x] = GeodesicHalfAngleArgs(a, b);
  return 2.0 * std::atan2(y, x);
}

double GeodesicAngleDeg(const Quat& a, const Quat& b) {
  return GeodesicAngleRad(a, b) * kDegPerRad;
}

double AngleDifferenceDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

double TwistHeadingDeg(const Quat& q) {
  // q = Rz(psi) * S with S = (c, sx, sy, 0) gives w = cos(psi/2) c and z = sin(psi/2) c.
  if (std::abs(q.w) < 1e-12 && std::abs(q.z) < 1e-12) return 0.0;
  double deg = 2.0 * std::atan2(q.z, q.w) * kDegPerRad;
  if (deg > 180.0) deg -= 360.0;
  if (deg <= -180.0) deg += 360.0;
  return deg;
}

double AligningHeadingDeg(const Quat& f, const Quat& t) {
  // <Rz(psi) f, t> = cos(psi/2) <f, t> + sin(psi/2) <k f, t>, largest in magnitude at
  // psi / 2 = atan2(<k f, t>, <f, t>); k f = (-z, -y, x, w) of f.
  const double a = f.w * t.w + f.x * t.x + f.y * t.y + f.z * t.z;
  const double b = -f.z * t.w - f.y * t.x + f.x * t.y + f.w * t.z;
  if (std::abs(a) < 1e-15 && std::abs(b) < 1e-15) return 0.0;
  double deg = 2.0 * std::atan2(b, a) * kDegPerRad;
  if (deg > 180.0) deg -= 360.0;
  if (deg <= -180.0) deg += 360.0;
  return deg;
}

Quat Slerp(const Quat& a, const Quat& b_in, double t) {
  Quat b = b_in;
  double c = glm::dot(a, b);
  if (c < 0) {
    b = -b;
    c = -c;
  }
  if (c > 0.9995) return glm::normalize(a * (1.0 - t) + b * t);
  const double theta = std::acos(std::clamp(c, -1.0, 1.0));
  const double s = std::sin(theta);
  return a * (std::sin((1.0 - t) * theta) / s) + b * (std::sin(t * theta) / s);
}

Vec3 Rotate(const Quat& q, const Vec3& v) { return q * v; }

Vec3 RotationVectorDeg(const Quat& q_in) {
  const Quat q = q_in.w < 0 ? -q_in : q_in;
  const Vec3 v(q.x, q.y, q.z);
  const double s = glm::length(v);
  if (s == 0.0) return Vec3(0, 0, 0);
  return v * (2.0 * std::atan2(s, q.w) * kDegPerRad / s);
}

Quat RotationBetween(const Vec3& from, const Vec3& to) {
  const Vec3 f = glm::normalize(from), t = glm::normalize(to);
  const double c = glm::dot(f, t);
  if (c < -1.0 + 1e-12) {
    // Opposite vectors: any perpendicular axis; pick the one least aligned with `from`.
    Vec3 axis = glm::cross(f, Vec3(1, 0, 0));
    if (glm::length(axis) < 1e-6) axis = glm::cross(f, Vec3(0, 1, 0));
    axis = glm::normalize(axis);
    return Quat(0, axis.x, axis.y, axis.z);
  }
  const Vec3 axis = glm::cross(f, t);
  return glm::normalize(Quat(1.0 + c, axis.x, axis.y, axis.z));
}

Result<Quat> CheckedUnit(const Quat& q, double renormalise_within) {
  if (!std::isfinite(q.w) || !std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) {
    return Status::InvalidArgument("quaternion has a NaN or infinite component");
  }
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (n == 0.0) return Status::InvalidArgument("quaternion is zero");
  if (std::abs(n - 1.0) > renormalise_within) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "quaternion norm %.6g is not unit (allowed 1 +/- %g)", n,
                  renormalise_within);
    return Status::InvalidArgument(buf);
  }
  // Already unit to rounding: keep the exact bits, so that decoding what was encoded (files, the
  // wire) gives back the same doubles; dividing by such a norm would change the last bit.
  if (std::abs(n - 1.0) <= kKeepBitsWithin) return q;
  return Quat(q.w / n, q.x / n, q.y / n, q.z / n);
}

Quat Canonical(const Quat& q) { return q.w < 0 ? -q : q; }

}  // namespace emotion
