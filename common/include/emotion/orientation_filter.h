// An orientation filter for raw inertial sensors (docs/conventions.md §12; the gains and what they
// give on a real person's motion: docs/capture-agent.md, "The orientation filter"): the fusion a
// sensor without its own (an Xsens MTw sends orientation and velocity increments, not an
// orientation) needs. It integrates the sensor's orientation increments and pulls the result
// towards what gravity and the magnetic field say: tilt from the velocity increments (the specific
// force, which points up when the sensor is not accelerating), heading from the horizontal part of
// the field, and a gyroscope bias learned from the same corrections. A nonlinear complementary
// filter on the rotation group (Mahony, Hamel and Pflimlin, IEEE Trans. Automatic Control 53(5),
// 2008), with the heading correction applied about world Z alone so a disturbed field never tilts
// the estimate.
#pragma once

#include "emotion/quat.h"

namespace emotion {

struct OrientationFilterOptions {
  // How fast a tilt error is removed, per second: a time constant of 1 / tilt_gain s. Higher
  // follows gravity more closely and lets more of the accelerations through.
  double tilt_gain = 2.0;
  // The same for heading, from the magnetic field.
  double heading_gain = 1.0;
  // How fast a correction that persists becomes gyroscope bias, per second squared (the
  // integral gain): the bias settles in about tilt_gain / bias_gain seconds.
  double bias_gain = 0.15;
  // The bias is never taken above this, rad/s per axis (a MEMS gyroscope's is well below).
  double max_bias_rad_per_s = 0.1;
  // A sensor at rest measures its gyroscope's bias: once the rate less the bias has stayed below
  // still_rate (rad/s) and the specific force within 2 % of gravity for still_for_s, the bias
  // moves towards the measured rate with a time constant of still_tau_s (a zero-rate update).
  double still_rate = 0.035;
  double still_for_s = 0.2;
  double still_tau_s = 1.0;
  // The first sample after a start may catch the sensor accelerating: for this long after it the
  // tilt and heading gains are settle_factor times higher and no bias is learned, so a wrong start
  // is gone within a fraction of a second.
  double settle_s = 1.0;
  double settle_factor = 10.0;
  // Standard gravity, m/s^2; tilt is corrected only while the specific force's magnitude is
  // within gravity_band of it (beyond, the sensor accelerates and "up" is not up).
  double gravity = 9.80665;
  double gravity_band = 0.15;
  // A turning segment accelerates (towards the joint it turns about, and along its path), which
  // tilts the specific force away from up without changing its length much: the tilt gain is
  // weighed by 1 / (1 + (rate / turn_rate)^2), full when the sensor is still, a fifth at twice
  // turn_rate (rad/s).
  double turn_rate = 0.5;
  // A drifting estimate parts from gravity slowly; an acceleration at once and by much. The tilt
  // gain is also weighed by 1 / (1 + (angle / tilt_outlier_deg)^2), the angle between the
  // measured and the predicted up.
  double tilt_outlier_deg = 10.0;
  // Heading is corrected only while the field's magnitude is within field_band of the one at the
  // start, and its dip (its angle below the horizontal, seen through the estimate) within
  // dip_band_deg of the one at the end of settling (below): iron or a magnet nearby changes both,
  // and the heading then runs on the gyroscope alone.
  double field_band = 0.15;
  double dip_band_deg = 15.0;
};

// Not thread-safe: one filter per sensor, fed from one thread.
class OrientationFilter {
 public:
  explicit OrientationFilter(OrientationFilterOptions options = {});

  // Starts afresh: the next Update that has a velocity increment sets the orientation from
  // gravity and the field (heading 0 without a field), and the bias to zero.
  void Reset();

  // One sample over `dt` seconds (0 < dt <= 1): `dq` the sensor's orientation increment, the
  // rotation from its frame at the start of the interval to its frame at the end, expressed in
  // the start frame (the identity when it did not turn); `dv` the velocity increment, the specific
  // force integrated over the interval in the sensor frame, m/s (zero: no tilt information);
  // `field` the magnetic field in the sensor frame, any unit (zero: none). Returns false and
  // changes nothing for an input that is not finite, a dq that is not a unit quaternion (within
  // 1e-3), or a dt out of range.
  bool Update(const Quat& dq, const Vec3& dv, const Vec3& field, double dt);

  bool initialised() const { return initialised_; }
  // Sensor to world (§12): Z up, X the horizontal part of the field at the start.
  const Quat& orientation() const { return q_; }
  // The gyroscope bias learned so far, rad/s in the sensor frame.
  const Vec3& gyro_bias() const { return bias_; }
  // Whether the last Update corrected tilt (the specific force was near gravity) and heading
  // (the field looked like the one at the start).
  bool tilt_corrected() const { return tilt_corrected_; }
  bool heading_corrected() const { return heading_corrected_; }

 private:
  void Initialise(const Vec3& dv, const Vec3& field);

  OrientationFilterOptions o_;
  bool initialised_ = false;
  Quat q_ = Identity();
  Vec3 bias_{0, 0, 0};
  double settled_s_ = 0;   // time since the start, up to settle_s
  double still_s_ = 0;     // how long the sensor has looked at rest
  double field_norm_ = 0;  // at the start; 0: no field seen
  double field_dip_rad_ = 0;
  bool tilt_corrected_ = false;
  bool heading_corrected_ = false;
};

}  // namespace emotion
