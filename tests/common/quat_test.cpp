#include "emotion/quat.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

using namespace emotion;
using Catch::Detail::Approx;

namespace {

Quat RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(Quat(n(rng), n(rng), n(rng), n(rng)));
}

}  // namespace

TEST_CASE("Hamilton product composes active rotations: qa * qb applies qb first") {
  // Rotate X by 90 deg about Z -> Y; then about X by 90 deg -> Z.
  const Quat q = RotXDeg(90) * RotZDeg(90);
  const Vec3 v = Rotate(q, {1, 0, 0});
  CHECK(v.x == Approx(0).margin(1e-12));
  CHECK(v.y == Approx(0).margin(1e-12));
  CHECK(v.z == Approx(1));
  // Hand-worked product: i * j = k.
  const Quat k = Quat(0, 1, 0, 0) * Quat(0, 0, 1, 0);
  CHECK(k.w == 0.0);
  CHECK(k.z == 1.0);
}

TEST_CASE(
    "Positive yaw turns forward (+X) toward left (+Y), positive pitch tips up toward forward") {
  const Vec3 f = Rotate(RotZDeg(90), {1, 0, 0});
  CHECK(f.y == Approx(1));
  const Vec3 up = Rotate(RotYDeg(90), {0, 0, 1});
  CHECK(up.x == Approx(1));
}

TEST_CASE("Yaw 179 and -179 degrees are 2 degrees apart") {
  const Quat a = QuatFromEuler({179, 0, 0});
  const Quat b = QuatFromEuler({-179, 0, 0});
  CHECK(GeodesicAngleDeg(a, b) == Approx(2.0).epsilon(1e-9));
  CHECK(AngleDifferenceDeg(179, -179) == Approx(-2.0));
  CHECK(AngleDifferenceDeg(-179, 179) == Approx(2.0));
  CHECK(AngleDifferenceDeg(540, 0) == Approx(180.0));
}

TEST_CASE("Geodesic angle keeps precision for tiny angles and treats q and -q alike") {
  const Quat a = RotXDeg(30);
  const Quat b = RotXDeg(30 + 1e-6);
  CHECK(GeodesicAngleDeg(a, b) == Approx(1e-6).epsilon(1e-4));
  CHECK(GeodesicAngleDeg(a, -a) == Approx(0).margin(1e-12));
  CHECK(GeodesicAngleDeg(Identity(), RotZDeg(180)) == Approx(180));
}

TEST_CASE("Euler round trip away from gimbal lock") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> yaw(-179.9, 179.9), pitch(-89, 89), roll(-179.9, 179.9);
  for (int i = 0; i < 1000; ++i) {
    const EulerDeg e{yaw(rng), pitch(rng), roll(rng)};
    const EulerDeg back = EulerFromQuat(QuatFromEuler(e));
    REQUIRE(back.yaw == Approx(e.yaw).margin(1e-7));
    REQUIRE(back.pitch == Approx(e.pitch).margin(1e-7));
    REQUIRE(back.roll == Approx(e.roll).margin(1e-7));
  }
}

TEST_CASE("Gimbal lock at pitch 90: yaw and roll collapse into one angle, the rotation is kept") {
  for (double pitch : {90.0, -90.0}) {
    const Quat q = QuatFromEuler({30, pitch, 20});
    const EulerDeg e = EulerFromQuat(q);
    CHECK(e.pitch == Approx(pitch));
    CHECK(e.roll == 0.0);
    // Only yaw -/+ roll is defined: 30 - 20 at +90, 30 + 20 at -90.
    CHECK(e.yaw == Approx(pitch > 0 ? 10.0 : 50.0).margin(1e-6));
    CHECK(GeodesicAngleDeg(QuatFromEuler(e), q) == Approx(0).margin(1e-6));
  }
}

TEST_CASE("Inverse is the conjugate over the squared norm, also for non-unit quaternions") {
  const Quat q(2, 1, -1, 0.5);
  const Quat p = q * Inverse(q);
  CHECK(p.w == Approx(1));
  CHECK(p.x == Approx(0).margin(1e-12));
  CHECK(p.y == Approx(0).margin(1e-12));
  CHECK(p.z == Approx(0).margin(1e-12));
}

TEST_CASE("Slerp goes the short way at constant speed") {
  const Quat a = RotZDeg(170), b = RotZDeg(-170);
  const Quat mid = Slerp(a, b, 0.5);
  CHECK(GeodesicAngleDeg(mid, RotZDeg(180)) == Approx(0).margin(1e-9));
  CHECK(GeodesicAngleDeg(a, Slerp(a, b, 0.25)) == Approx(5));
}

TEST_CASE("RotationBetween takes one direction to the other, opposite ones too") {
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  for (int i = 0; i < 100; ++i) {
    const Vec3 f = glm::normalize(Vec3(n(rng), n(rng), n(rng)));
    const Vec3 t = glm::normalize(Vec3(n(rng), n(rng), n(rng)));
    const Vec3 r = Rotate(RotationBetween(f, t), f);
    REQUIRE(glm::length(r - t) < 1e-9);
  }
  const Vec3 r = Rotate(RotationBetween({0, 1, 0}, {0, -1, 0}), {0, 1, 0});
  CHECK(r.y == Approx(-1));
}

TEST_CASE("CheckedUnit renormalises near-unit quaternions and refuses bad ones") {
  auto ok = CheckedUnit(Quat(1.0005, 0, 0, 0));
  REQUIRE(ok.ok());
  CHECK(ok->w == Approx(1.0).epsilon(1e-15));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CHECK_FALSE(CheckedUnit(Quat(nan, 0, 0, 0)).ok());
  CHECK_FALSE(CheckedUnit(Quat(1, inf, 0, 0)).ok());
  CHECK_FALSE(CheckedUnit(Quat(0, 0, 0, 0)).ok());
  auto far = CheckedUnit(Quat(0.9, 0, 0, 0));
  REQUIRE_FALSE(far.ok());
  CHECK(far.status().code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(far.status().message(), Catch::Contains("0.9"));
}

TEST_CASE("The heading is the twist about world Z: turning adds to it, the swing has no Z part") {
  std::mt19937 rng(11);
  for (int i = 0; i < 100; ++i) {
    const Quat q = RandomUnit(rng);
    const double psi = TwistHeadingDeg(q);
    REQUIRE(psi > -180.0);
    REQUIRE(psi <= 180.0);
    // Turning about world Z adds to the heading (modulo 360), whatever the tilt.
    REQUIRE(AngleDifferenceDeg(TwistHeadingDeg(RotZDeg(40) * q), psi + 40) ==
            Approx(0).margin(1e-9));
    // What is left after removing the heading turns about a horizontal axis only.
    const Quat swing = RotZDeg(-psi) * q;
    REQUIRE(swing.z == Approx(0).margin(1e-12));
    REQUIRE(TwistHeadingDeg(swing) == Approx(0).margin(1e-9));
  }
}

TEST_CASE(
    "The heading equals the Euler yaw for a pure turn and does not flip past 90 degrees of pitch") {
  for (double yaw : {-179.0, -90.0, 0.0, 35.0, 180.0}) {
    CHECK(TwistHeadingDeg(RotZDeg(yaw)) == Approx(EulerFromQuat(RotZDeg(yaw)).yaw).margin(1e-9));
  }
  // A forward bend past the vertical (downward dog): the Euler yaw jumps by 180, the heading not.
  const Quat bent = RotZDeg(30) * RotYDeg(120);
  CHECK(AngleDifferenceDeg(EulerFromQuat(bent).yaw, 30) == Approx(180).margin(1e-9));
  CHECK(TwistHeadingDeg(bent) == Approx(30).margin(1e-9));
  // Upside down (a swing of 180 degrees) the heading is undefined; 0 by contract.
  CHECK(TwistHeadingDeg(Quat(0, 1, 0, 0)) == 0.0);
}

TEST_CASE("Euler angles from their arguments evaluated apart are EulerFromQuat's") {
  // What the feedback does for millions of pairs (the asin and atan2 evaluated many at once):
  // the same angles, and near gimbal lock it is told to ask EulerFromQuat itself.
  std::mt19937 rng(11);
  for (int i = 0; i < 2000; ++i) {
    const Quat q = RandomUnit(rng);
    const EulerArgs a = EulerArgsOf(q);
    REQUIRE_FALSE(a.near_gimbal_lock);
    const EulerDeg apart = EulerFromAngles(std::asin(a.sin_pitch), std::atan2(a.yaw_y, a.yaw_x),
                                           std::atan2(a.roll_y, a.roll_x));
    const EulerDeg e = EulerFromQuat(q);
    CHECK(apart.yaw == e.yaw);
    CHECK(apart.pitch == e.pitch);
    CHECK(apart.roll == e.roll);
  }
  // At and within 1e-6 degrees of gimbal lock EulerFromQuat returns +-90 and puts the turn
  // about the vertical into yaw, which the arguments alone cannot tell: they say so.
  for (const double pitch : {90.0, -90.0, 90.0 - 1e-7, -90.0 + 5e-7}) {
    const Quat q = QuatFromEuler({30, pitch, 10});
    INFO("pitch " << pitch);
    CHECK(EulerArgsOf(q).near_gimbal_lock);
    CHECK(std::abs(EulerFromQuat(q).pitch) == 90.0);
  }
  // 1e-3 degrees off is not near: the arguments give EulerFromQuat's angles.
  const Quat off = QuatFromEuler({30, 90.0 - 1e-3, 10});
  const EulerArgs a = EulerArgsOf(off);
  CHECK_FALSE(a.near_gimbal_lock);
  CHECK(EulerFromAngles(std::asin(a.sin_pitch), std::atan2(a.yaw_y, a.yaw_x),
                        std::atan2(a.roll_y, a.roll_x))
            .pitch == EulerFromQuat(off).pitch);
}
