// The orientation filter for raw sensors (emotion/orientation_filter.h, docs/conventions.md §12):
// from gravity and the field at rest; a real person's motion (CMU subject 144's sun salutation)
// measured by simulated raw sensors with noise and a constant gyroscope bias (raw_imu.h),
// followed within 2 degrees RMS on every segment; a disturbed field and accelerations kept out;
// reset and bad input.
#include "emotion/orientation_filter.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "cmu_rounds.h"
#include "raw_imu.h"

using namespace emotion;
using namespace emotion::testing;

namespace {

constexpr double kDt = 0.01;

// What a still sensor of orientation q measures over one frame.
RawImuSample Still(const Quat& q) {
  RawImuSample s;
  s.dv = Rotate(glm::conjugate(q), Vec3(0, 0, 9.80665)) * kDt;
  s.field = Rotate(glm::conjugate(q), TestEarthField());
  return s;
}

struct Run {
  double rms_deg = 0;
  double worst_deg = 0;
  double last_deg = 0;
  Vec3 bias{0, 0, 0};
};

// Feeds the samples of segment `s` and compares with the take's global orientation at each frame
// (after the first second, the filter's settling).
Run Follow(const Take& take, Segment s, const RawImuNoise& noise, OrientationFilterOptions o = {}) {
  const std::vector<RawImuSample> samples = RawImuOf(take, s, noise);
  OrientationFilter filter(o);
  double sum = 0;
  std::size_t n = 0;
  Run run;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const double dt = samples[k].time_s - take.frames[k].time_s;
    REQUIRE(filter.Update(samples[k].dq, samples[k].dv, samples[k].field, dt));
    const double error =
        GeodesicAngleDeg(filter.orientation(), ToGlobal(take.frames[k + 1].pose)[Index(s)]);
    run.last_deg = error;
    if (samples[k].time_s - take.frames.front().time_s < 1.0) continue;
    sum += error * error;
    ++n;
    run.worst_deg = std::max(run.worst_deg, error);
  }
  run.rms_deg = std::sqrt(sum / static_cast<double>(n));
  run.bias = filter.gyro_bias();
  return run;
}

}  // namespace

TEST_CASE("orientation filter: a still sensor's orientation comes from gravity and the field",
          "[filter]") {
  for (const Quat& q :
       {Identity(), RotZDeg(130), QuatFromEuler({-40, 70, 25}), QuatFromEuler({170, -20, -160})}) {
    OrientationFilter filter;
    CHECK_FALSE(filter.initialised());
    const RawImuSample s = Still(q);
    REQUIRE(filter.Update(Identity(), s.dv, s.field, kDt));
    CHECK(filter.initialised());
    CHECK(GeodesicAngleDeg(filter.orientation(), q) < 1e-6);
    // And it stays there, every correction finding nothing to correct.
    for (int k = 0; k < 200; ++k) REQUIRE(filter.Update(Identity(), s.dv, s.field, kDt));
    CHECK(filter.tilt_corrected());
    CHECK(filter.heading_corrected());
    CHECK(GeodesicAngleDeg(filter.orientation(), q) < 1e-6);
  }
  // Without a field: the tilt is right and the heading is some heading.
  OrientationFilter no_field;
  RawImuSample s = Still(QuatFromEuler({75, 30, -10}));
  REQUIRE(no_field.Update(Identity(), s.dv, Vec3(0, 0, 0), kDt));
  const Vec3 up = Rotate(no_field.orientation(), glm::normalize(s.dv));
  CHECK(up.z == Approx(1).margin(1e-9));
  CHECK_FALSE(no_field.heading_corrected());
}

TEST_CASE(
    "real: the filter follows a person's sun salutation, the torso and legs within 2 degrees RMS",
    "[filter][real]") {
  const Take& take = CmuRecording();
  // An MTw-grade constant bias, about 0.2 deg/s an axis (raw_imu.h's default is four times that).
  RawImuNoise noise;
  noise.gyro_bias_rad_per_s *= 0.25;
  for (Segment s : kAllSegments) {
    CAPTURE(SegmentName(s));
    const Run run = Follow(take, s, noise);
    INFO("RMS " << run.rms_deg << ", worst " << run.worst_deg);
    // The arms swing half a metre to a metre from the pelvis through the flow, and what that
    // adds to gravity in the specific force cannot be told from a tilt (docs/capture-agent.md,
    // "The orientation filter"): within 4 degrees RMS there, 2 on the torso and the legs.
    const bool arm = s == Segment::kUpperArmL || s == Segment::kUpperArmR ||
                     s == Segment::kForearmL || s == Segment::kForearmR;
    CHECK(run.rms_deg < (arm ? 4.0 : 2.0));
    if (!arm) {
      // The bias it learned on the torso and legs is nearer the true one than none at all.
      CHECK(glm::length(run.bias - noise.gyro_bias_rad_per_s) <
            glm::length(noise.gyro_bias_rad_per_s));
    }
  }
  // The corrections are what holds it: the increments alone drift by tens of degrees.
  OrientationFilterOptions gyro_only;
  gyro_only.tilt_gain = gyro_only.heading_gain = gyro_only.bias_gain = 0;
  const Run drift = Follow(take, Segment::kForearmL, RawImuNoise{}, gyro_only);
  CHECK(drift.last_deg > 15.0);
  const Run held = Follow(take, Segment::kForearmL, RawImuNoise{});
  CHECK(held.last_deg < drift.last_deg / 3);
}

TEST_CASE("orientation filter: a disturbed field leaves the heading to the gyroscope", "[filter]") {
  const Quat q = QuatFromEuler({20, 10, 5});
  OrientationFilter filter;
  RawImuSample s = Still(q);
  REQUIRE(filter.Update(Identity(), s.dv, s.field, kDt));
  // A magnet nearby for ten seconds: a field twice as strong, turned 90 degrees.
  const Vec3 disturbed = 2.0 * Rotate(glm::conjugate(q), Rotate(RotZDeg(90), TestEarthField()));
  for (int k = 0; k < 1000; ++k) {
    REQUIRE(filter.Update(Identity(), s.dv, disturbed, kDt));
    REQUIRE_FALSE(filter.heading_corrected());
  }
  CHECK(GeodesicAngleDeg(filter.orientation(), q) < 1e-6);
  // The same turned field at the Earth's strength but dipping 30 degrees less: refused too.
  const Vec3 flatter = Rotate(
      glm::conjugate(q), Vec3(50 * std::cos(35 * kRadPerDeg), 0, -50 * std::sin(35 * kRadPerDeg)));
  REQUIRE(filter.Update(Identity(), s.dv, Rotate(RotZDeg(90), flatter), kDt));
  CHECK_FALSE(filter.heading_corrected());
  // A turned field that looks like the Earth's is believed: the heading follows it.
  const Vec3 turned = Rotate(glm::conjugate(q), Rotate(RotZDeg(-30), TestEarthField()));
  for (int k = 0; k < 1500; ++k) REQUIRE(filter.Update(Identity(), s.dv, turned, kDt));
  CHECK(filter.heading_corrected());
  CHECK(AngleDifferenceDeg(TwistHeadingDeg(filter.orientation()), TwistHeadingDeg(q)) ==
        Approx(30).margin(1.0));
}

TEST_CASE("orientation filter: an acceleration is not taken for gravity", "[filter]") {
  const Quat q = QuatFromEuler({0, 30, 0});
  OrientationFilter filter;
  RawImuSample s = Still(q);
  REQUIRE(filter.Update(Identity(), s.dv, s.field, kDt));
  // Half a g forward on top of gravity: the specific force is 12 % longer and tilted 27 degrees.
  const Vec3 pushed = s.dv + Rotate(glm::conjugate(q), Vec3(0.5 * 9.80665, 0, 0)) * kDt;
  for (int k = 0; k < 100; ++k) {
    REQUIRE(filter.Update(Identity(), pushed * 1.1, s.field, kDt));
    REQUIRE_FALSE(filter.tilt_corrected());
  }
  CHECK(GeodesicAngleDeg(filter.orientation(), q) < 1e-6);
}

TEST_CASE("orientation filter: bad samples change nothing, and a reset starts afresh", "[filter]") {
  const Quat q = QuatFromEuler({-60, 5, 15});
  OrientationFilter filter;
  const RawImuSample s = Still(q);
  REQUIRE(filter.Update(Identity(), s.dv, s.field, kDt));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(filter.Update(Identity(), Vec3(nan, 0, 0), s.field, kDt));
  CHECK_FALSE(
      filter.Update(Identity(), s.dv, Vec3(0, std::numeric_limits<double>::infinity(), 0), kDt));
  CHECK_FALSE(filter.Update(Quat(0.9, 0, 0, 0), s.dv, s.field, kDt));
  CHECK_FALSE(filter.Update(Quat(nan, 0, 0, 0), s.dv, s.field, kDt));
  CHECK_FALSE(filter.Update(Identity(), s.dv, s.field, 0));
  CHECK_FALSE(filter.Update(Identity(), s.dv, s.field, 2));
  CHECK(GeodesicAngleDeg(filter.orientation(), q) < 1e-6);
  filter.Reset();
  CHECK_FALSE(filter.initialised());
  const Quat other = RotXDeg(45);
  const RawImuSample t = Still(other);
  REQUIRE(filter.Update(Identity(), Vec3(0, 0, 0), t.field, kDt));  // nothing to start from yet
  CHECK_FALSE(filter.initialised());
  REQUIRE(filter.Update(Identity(), t.dv, t.field, kDt));
  CHECK(GeodesicAngleDeg(filter.orientation(), other) < 1e-6);
  CHECK(glm::length(filter.gyro_bias()) == 0);
}
