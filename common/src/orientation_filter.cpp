#include "emotion/orientation_filter.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

namespace emotion {
namespace {

bool Finite(const Vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// The rotation whose rotation vector is r (axis times angle, radians).
Quat FromRotationVector(const Vec3& r) {
  const double angle = glm::length(r);
  if (angle < 1e-15) return Quat(1.0, r.x / 2, r.y / 2, r.z / 2);
  const Vec3 axis = r / angle;
  const double s = std::sin(angle / 2);
  return Quat(std::cos(angle / 2), axis.x * s, axis.y * s, axis.z * s);
}

// Any unit vector at right angles to unit `up`.
Vec3 Perpendicular(const Vec3& up) {
  const Vec3 seed = std::abs(up.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  return glm::normalize(seed - glm::dot(seed, up) * up);
}

}  // namespace

OrientationFilter::OrientationFilter(OrientationFilterOptions options) : o_(options) {}

void OrientationFilter::Reset() {
  initialised_ = false;
  q_ = Identity();
  bias_ = Vec3(0, 0, 0);
  field_norm_ = 0;
  field_dip_rad_ = 0;
  tilt_corrected_ = heading_corrected_ = false;
}

void OrientationFilter::Initialise(const Vec3& dv, const Vec3& field) {
  // §12: the world axes seen from the sensor are up (the specific force), north (the field's part
  // at right angles to up) and west (up x north); they are the rows of the sensor-to-world matrix.
  const Vec3 up = glm::normalize(dv);
  Vec3 north = field - glm::dot(field, up) * up;
  const double field_norm = glm::length(field);
  if (field_norm > 0 && glm::length(north) > 0.05 * field_norm) {
    north = glm::normalize(north);
    field_norm_ = field_norm;
    field_dip_rad_ = std::asin(std::clamp(-glm::dot(field / field_norm, up), -1.0, 1.0));
  } else {
    north = Perpendicular(up);
    field_norm_ = 0;
  }
  const Vec3 west = glm::cross(up, north);
  glm::dmat3 m;  // column-major: m[column][row]
  const Vec3 rows[3] = {north, west, up};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[c][r] = rows[r][c];
  }
  q_ = glm::normalize(glm::quat_cast(m));
  bias_ = Vec3(0, 0, 0);
  settled_s_ = 0;
  still_s_ = 0;
  initialised_ = true;
}

bool OrientationFilter::Update(const Quat& dq, const Vec3& dv, const Vec3& field, double dt) {
  if (!(dt > 0 && dt <= 1) || !Finite(dv) || !Finite(field)) return false;
  const Result<Quat> step = CheckedUnit(dq);
  if (!step.ok()) return false;
  tilt_corrected_ = heading_corrected_ = false;
  const double dv_norm = glm::length(dv);
  if (!initialised_) {
    if (dv_norm > 0) Initialise(dv, field);
    return true;
  }

  // At rest, the measured rate is the bias.
  const Vec3 measured_rate = RotationVectorDeg(*step) * (kRadPerDeg / dt);
  const bool at_rest = glm::length(measured_rate - bias_) < o_.still_rate && dv_norm > 0 &&
                       std::abs(dv_norm / dt - o_.gravity) < 0.02 * o_.gravity;
  still_s_ = at_rest ? still_s_ + dt : 0;
  if (still_s_ >= o_.still_for_s && settled_s_ >= o_.settle_s) {
    bias_ += std::min(1.0, dt / o_.still_tau_s) * (measured_rate - bias_);
  }

  // Predict: the increment, less what the bias added over the interval (both in the sensor frame).
  q_ = glm::normalize(q_ * *step * FromRotationVector(-bias_ * dt));
  const bool settling = settled_s_ < o_.settle_s;
  settled_s_ = std::min(o_.settle_s, settled_s_ + dt);
  const double boost = settling ? o_.settle_factor : 1.0;

  Vec3 error(0, 0, 0);  // the corrections' directions in the sensor frame, for the bias
  if (dv_norm > 0 && std::abs(dv_norm / dt - o_.gravity) <= o_.gravity_band * o_.gravity) {
    // Tilt: turn (in the sensor frame) the predicted up towards the measured one; the cross
    // product is the axis times the sine of the angle between them.
    const Vec3 measured_up = dv / dv_norm;
    const Vec3 predicted_up = Rotate(glm::conjugate(q_), Vec3(0, 0, 1));
    const Vec3 e = glm::cross(measured_up, predicted_up);
    const double rate = GeodesicAngleRad(Identity(), *step) / dt;
    const double turning = 1.0 / (1.0 + (rate / o_.turn_rate) * (rate / o_.turn_rate));
    const double fit = 1.0 - std::abs(dv_norm / dt - o_.gravity) / (o_.gravity_band * o_.gravity);
    const double apart =
        std::asin(std::min(1.0, glm::length(e))) * kDegPerRad / o_.tilt_outlier_deg;
    const double weight = turning * fit / (1.0 + apart * apart);
    q_ = glm::normalize(q_ *
                        FromRotationVector(std::min(1.0, boost * weight * o_.tilt_gain * dt) * e));
    error += weight * e;
    tilt_corrected_ = true;
  }
  const double field_norm = glm::length(field);
  if (field_norm_ > 0 && field_norm > 0 &&
      std::abs(field_norm - field_norm_) <= o_.field_band * field_norm_) {
    // Heading: the field seen in the world should lie in the X-Z plane (§12); turn about world
    // Z only, so that the field never tilts the estimate.
    const Vec3 seen = Rotate(q_, field / field_norm);
    const double dip = std::asin(std::clamp(-seen.z, -1.0, 1.0));
    const double horizontal = std::hypot(seen.x, seen.y);
    // The start's dip is the settled estimate's: the first sample's tilt may have been off.
    if (settling) field_dip_rad_ = dip;
    if (std::abs(dip - field_dip_rad_) <= o_.dip_band_deg * kRadPerDeg && horizontal > 0.05) {
      const double psi = std::atan2(seen.y, seen.x);  // north's angle from world X
      const double step_gain = std::min(1.0, boost * o_.heading_gain * dt);
      q_ = glm::normalize(FromRotationVector(Vec3(0, 0, -step_gain * psi)) * q_);
      error += Rotate(glm::conjugate(q_), Vec3(0, 0, -psi));
      heading_corrected_ = true;
    }
  }
  // What the corrections keep doing is bias (not while settling: that is the start's error).
  if (!settling) bias_ -= o_.bias_gain * dt * error;
  for (int i = 0; i < 3; ++i) {
    bias_[i] = std::clamp(bias_[i], -o_.max_bias_rad_per_s, o_.max_bias_rad_per_s);
  }
  return true;
}

}  // namespace emotion
