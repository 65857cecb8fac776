#include "emotion/calibration.h"

#include <catch2/catch.hpp>
#include <random>

using namespace emotion;
using Catch::Detail::Approx;

namespace {

Quat RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(Quat(n(rng), n(rng), n(rng), n(rng)));
}

// What the sensors read for a true global segment pose: s = W * g * M^-1 (docs/conventions.md §5),
// W the sensors' world relative to ours (a heading), M the mounting (segment -> sensor coords).
Pose SensorsFor(const Pose& global, const Quat& world, const Pose& mounting) {
  Pose s;
  for (std::size_t i = 0; i < kSegmentCount; ++i) s[i] = world * global[i] * Inverse(mounting[i]);
  return s;
}

Pose SamplePose() {
  Pose rel = IdentityPose();
  rel[Index(Segment::kPelvis)] = QuatFromEuler({25, 10, -5});
  rel[Index(Segment::kChest)] = RotYDeg(30);
  rel[Index(Segment::kUpperArmL)] = RotXDeg(60);
  rel[Index(Segment::kForearmL)] = RotZDeg(-45);
  rel[Index(Segment::kThighR)] = RotYDeg(-40);
  rel[Index(Segment::kShankR)] = RotYDeg(50);
  return ToGlobal(rel);
}

}  // namespace

TEST_CASE("Full reset: the origin pose reads identity and the pelvis faces +X afterwards") {
  std::mt19937 rng(1);
  Pose mounting;
  for (Quat& q : mounting) q = RandomUnit(rng);  // sensors strapped on any which way
  const Quat world = RotZDeg(73);                // magnetic north somewhere else
  BodyCalibration cal;
  const Pose origin_readings = SensorsFor(IdentityPose(), world, mounting);
  cal.FullReset(origin_readings);
  const Pose after = cal.SegmentsFromSensors(origin_readings);
  for (const Quat& q : after) REQUIRE(GeodesicAngleDeg(q, Identity()) < 1e-9);
  const Vec3 forward = Rotate(after[Index(Segment::kPelvis)], {1, 0, 0});
  CHECK(forward.x == Approx(1));
}

TEST_CASE(
    "After a full reset, later poses come out right, and only the pelvis mount must be known") {
  // The sensors' world is turned 73 degrees from the player's; every sensor is strapped on at a
  // random angle, and only the pelvis sensor's mounting is configured (docs/conventions.md §5).
  std::mt19937 rng(2);
  Pose mounting;
  for (Quat& q : mounting) q = RandomUnit(rng);
  const Quat world = RotZDeg(73);
  Pose configured = IdentityPose();
  configured[Index(Segment::kPelvis)] = mounting[Index(Segment::kPelvis)];
  BodyCalibration cal(configured);
  cal.FullReset(SensorsFor(IdentityPose(), world, mounting));
  const Pose truth = SamplePose();
  const Pose got = cal.SegmentsFromSensors(SensorsFor(truth, world, mounting));
  for (std::size_t i = 0; i < kSegmentCount; ++i)
    REQUIRE(GeodesicAngleDeg(got[i], truth[i]) < 1e-9);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    REQUIRE(GeodesicAngleDeg(cal.alignment()[i], mounting[i]) < 1e-9);  // mounts recovered
  }
}

TEST_CASE("A configured mounting offset is applied without any reset") {
  Pose mounting = IdentityPose();
  mounting[Index(Segment::kForearmL)] = QuatFromEuler({0, 0, 90});  // sensor turned on the arm
  mounting[Index(Segment::kThighR)] = QuatFromEuler({180, 0, 0});   // strapped on backwards
  const BodyCalibration cal(mounting);
  const Pose truth = SamplePose();
  const Pose got = cal.SegmentsFromSensors(SensorsFor(truth, Identity(), mounting));
  for (std::size_t i = 0; i < kSegmentCount; ++i)
    REQUIRE(GeodesicAngleDeg(got[i], truth[i]) < 1e-9);
  // Without the offset that forearm would be 90 degrees off.
  const Pose wrong = BodyCalibration().SegmentsFromSensors(SensorsFor(truth, Identity(), mounting));
  CHECK(GeodesicAngleDeg(wrong[Index(Segment::kForearmL)], truth[Index(Segment::kForearmL)]) ==
        Approx(90));
}

TEST_CASE("Heading reset removes a yaw offset and keeps pitch and roll, in any posture") {
  const Pose truth = SamplePose();  // bent over, arm raised: not the origin pose
  BodyCalibration cal;
  const Quat drift = RotZDeg(-62);  // the sensors' heading drifted
  const Pose readings = SensorsFor(truth, drift, IdentityPose());
  cal.HeadingReset(readings);
  const Pose got = cal.SegmentsFromSensors(readings);
  CHECK(TwistHeadingDeg(got[Index(Segment::kPelvis)]) == Approx(0).margin(1e-9));
  // The pelvis's true heading: its twist about Z, close to but not exactly its Euler yaw of 25.
  const double pelvis_heading = TwistHeadingDeg(truth[Index(Segment::kPelvis)]);
  CHECK(pelvis_heading == Approx(25).margin(1));
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const EulerDeg g = EulerFromQuat(got[i]);
    const EulerDeg t = EulerFromQuat(truth[i]);
    REQUIRE(g.pitch == Approx(t.pitch).margin(1e-9));
    REQUIRE(g.roll == Approx(t.roll).margin(1e-9));
    // Every heading moved by the same amount: the pelvis's true heading.
    REQUIRE(AngleDifferenceDeg(g.yaw, t.yaw - pelvis_heading) == Approx(0).margin(1e-7));
  }
  const Pose rel_got = ToRelative(got), rel_truth = ToRelative(truth);
  for (std::size_t i = 1; i < kSegmentCount; ++i) {
    REQUIRE(GeodesicAngleDeg(rel_got[i], rel_truth[i]) < 1e-9);
  }
}

TEST_CASE(
    "Heading reset with the pelvis pitched 120 degrees keeps the pitch and removes only the "
    "heading") {
  // Downward dog: the pelvis tipped forward past the vertical, the player facing 40 degrees left
  // of the sensors' forward, chest and thighs folded against it.
  Pose rel = IdentityPose();
  rel[Index(Segment::kPelvis)] = RotZDeg(40) * RotYDeg(120);
  rel[Index(Segment::kChest)] = RotYDeg(-20);
  rel[Index(Segment::kThighL)] = RotYDeg(-110);
  rel[Index(Segment::kThighR)] = RotYDeg(-110);
  rel[Index(Segment::kUpperArmL)] = RotXDeg(-80);
  const Pose truth = ToGlobal(rel);
  const Quat drift = RotZDeg(-62);
  const Pose readings = SensorsFor(truth, drift, IdentityPose());
  BodyCalibration cal;
  cal.HeadingReset(readings);
  const Pose got = cal.SegmentsFromSensors(readings);
  // Exactly the pose without its heading: the pelvis still pitched 120 degrees forward, facing +X.
  CHECK(GeodesicAngleDeg(got[Index(Segment::kPelvis)], RotYDeg(120)) < 1e-9);
  const Quat unturn = RotZDeg(-40);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    CAPTURE(i);
    REQUIRE(GeodesicAngleDeg(got[i], unturn * truth[i]) < 1e-9);
    // How far each segment's own up axis leans from the vertical is unchanged.
    REQUIRE(Rotate(got[i], {0, 0, 1}).z == Approx(Rotate(truth[i], {0, 0, 1}).z).margin(1e-12));
  }
  // The Euler yaw would have turned the player round: a reset by it leaves the pelvis pitched
  // backwards. This is the flaw the twist heading removes.
  const Quat by_yaw = RotZDeg(-EulerFromQuat(drift * truth[Index(Segment::kPelvis)]).yaw) * drift *
                      truth[Index(Segment::kPelvis)];
  CHECK(GeodesicAngleDeg(by_yaw, RotYDeg(120)) == Approx(180).margin(1e-6));
  // A second reset changes nothing.
  cal.HeadingReset(readings);
  CHECK(GeodesicAngleDeg(cal.SegmentsFromSensors(readings)[Index(Segment::kPelvis)], RotYDeg(120)) <
        1e-9);
}
