#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "emotion/gate.h"

using namespace emotion;
using Catch::Detail::Approx;

namespace {

// A pose with the arms raised forward and the knees bent, built from joint angles.
Pose TargetPose() {
  Pose rel = IdentityPose();
  rel[Index(Segment::kPelvis)] = QuatFromEuler({0, 20, 0});
  rel[Index(Segment::kChest)] = QuatFromEuler({0, 10, 0});
  rel[Index(Segment::kUpperArmL)] = QuatFromEuler({-60, 0, 30});
  rel[Index(Segment::kForearmL)] = QuatFromEuler({0, 0, 40});
  rel[Index(Segment::kUpperArmR)] = QuatFromEuler({60, 0, -30});
  rel[Index(Segment::kForearmR)] = QuatFromEuler({0, 0, -40});
  rel[Index(Segment::kThighL)] = QuatFromEuler({0, -30, 0});
  rel[Index(Segment::kShankL)] = QuatFromEuler({0, 45, 0});
  rel[Index(Segment::kThighR)] = QuatFromEuler({0, -30, 0});
  rel[Index(Segment::kShankR)] = QuatFromEuler({0, 45, 0});
  return rel;
}

// The same pose with one segment turned `deg` further about its parent's X axis.
Pose Off(Pose rel, Segment s, double deg) {
  rel[Index(s)] = RotXDeg(deg) * rel[Index(s)];
  return rel;
}

// The whole body turned to face another direction.
Pose Turned(Pose rel, double yaw_deg) {
  rel[Index(Segment::kPelvis)] = RotZDeg(yaw_deg) * rel[Index(Segment::kPelvis)];
  return rel;
}

}  // namespace

TEST_CASE("The twist heading is the yaw of a pure turn and stays put through a 90 degree tilt") {
  for (double yaw : {-170.0, -45.0, 0.0, 30.0, 179.0}) {
    CHECK(TwistHeadingDeg(RotZDeg(yaw)) == Approx(yaw).margin(1e-9));
    for (double tilt : {0.0, 60.0, 89.9, 90.0, 100.0, 135.0}) {
      CAPTURE(yaw, tilt);
      CHECK(TwistHeadingDeg(RotZDeg(yaw) * RotYDeg(tilt)) == Approx(yaw).margin(1e-9));
    }
  }
}

TEST_CASE("Heading normalisation removes the direction the player faces") {
  const Pose a = HeadingNormalisedGlobal(TargetPose());
  const Pose b = HeadingNormalisedGlobal(Turned(TargetPose(), 137));
  for (Segment s : kAllSegments) {
    CAPTURE(SegmentName(s));
    CHECK(GeodesicAngleDeg(a[Index(s)], b[Index(s)]) < 1e-6);
  }
  // A bend forward past 90 degrees (the pelvis tilt of the forward bend) is not a turn.
  Pose bent = TargetPose();
  bent[Index(Segment::kPelvis)] = RotYDeg(100);
  const Pose n1 = HeadingNormalisedGlobal(bent);
  const Pose n2 = HeadingNormalisedGlobal(Turned(bent, -75));
  CHECK(GeodesicAngleDeg(n1[Index(Segment::kPelvis)], RotYDeg(100)) < 1e-6);
  CHECK(GeodesicAngleDeg(n2[Index(Segment::kPelvis)], RotYDeg(100)) < 1e-6);
}

TEST_CASE("The gate reports each segment's error and whether it is within tolerance") {
  MilestoneGate gate(3, TargetPose(), GateConfig{});
  GateState st = gate.Update(0.0, TargetPose());
  CHECK(st.milestone == 3);
  CHECK(st.all_within);
  for (const SegmentError& e : st.segments) CHECK(e.error_deg < 1e-6);

  st = gate.Update(0.1, Off(TargetPose(), Segment::kForearmL, 23));
  CHECK_FALSE(st.all_within);
  CHECK(st.segments[Index(Segment::kForearmL)].error_deg == Approx(23).margin(1e-6));
  CHECK_FALSE(st.segments[Index(Segment::kForearmL)].within);
  CHECK(st.segments[Index(Segment::kUpperArmL)].within);
  CHECK(st.segments[Index(Segment::kUpperArmL)].error_deg < 1e-6);

  // A parent's error shows on its children too: their global orientation moved with it.
  st = gate.Update(0.2, Off(TargetPose(), Segment::kUpperArmR, 16));
  CHECK_FALSE(st.segments[Index(Segment::kUpperArmR)].within);
  CHECK_FALSE(st.segments[Index(Segment::kForearmR)].within);
  CHECK(st.segments[Index(Segment::kForearmR)].error_deg == Approx(16).margin(1e-6));

  // Just inside the default 15 degrees.
  st = gate.Update(0.3, Off(TargetPose(), Segment::kShankR, 14.9));
  CHECK(st.all_within);
}

TEST_CASE("The direction the player faces does not matter to the gate") {
  MilestoneGate gate(1, TargetPose(), GateConfig{});
  const GateState st = gate.Update(0, Turned(TargetPose(), -120));
  CHECK(st.all_within);
  for (const SegmentError& e : st.segments) CHECK(e.error_deg < 1e-6);
}

TEST_CASE("A milestone's own tolerance and weights apply") {
  GateConfig loose;
  loose.tolerance_deg = 30;
  MilestoneGate a(1, TargetPose(), loose);
  CHECK(a.Update(0, Off(TargetPose(), Segment::kForearmL, 23)).all_within);

  GateConfig legs_only;
  for (Segment s : {Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR,
                    Segment::kForearmR}) {
    legs_only.weights[Index(s)] = 0;
  }
  MilestoneGate b(1, TargetPose(), legs_only);
  const GateState st = b.Update(0, Off(TargetPose(), Segment::kForearmL, 90));
  CHECK(st.all_within);
  CHECK_FALSE(st.segments[Index(Segment::kForearmL)].weighed);
  CHECK(st.segments[Index(Segment::kForearmL)].within);
  CHECK(st.segments[Index(Segment::kForearmL)].error_deg == Approx(90).margin(1e-6));
  CHECK_FALSE(b.Update(0.1, Off(TargetPose(), Segment::kShankL, 40)).all_within);
}

TEST_CASE("The hold completes after the hold time without a break") {
  GateConfig config;
  config.hold_s = 1.0;
  MilestoneGate gate(1, TargetPose(), config);
  const double t0 = 5.0;
  GateState st;
  for (int i = 0; i < 100; ++i) {
    st = gate.Update(t0 + i * 0.01, TargetPose());
    REQUIRE_FALSE(st.complete);
    if (i == 50) {
      CHECK(st.held_s == Approx(0.5));
      CHECK(st.hold_progress == Approx(0.5));
    }
  }
  st = gate.Update(t0 + 100 * 0.01, TargetPose());
  CHECK(st.complete);
  CHECK(st.hold_progress == 1.0);
  CHECK(st.held_s == Approx(1.0));
}

TEST_CASE("A break in the hold restarts it from zero") {
  MilestoneGate gate(1, TargetPose(), GateConfig{});
  for (int i = 0; i <= 60; ++i) REQUIRE_FALSE(gate.Update(i * 0.01, TargetPose()).complete);
  GateState st = gate.Update(0.61, Off(TargetPose(), Segment::kThighL, 20));
  CHECK_FALSE(st.all_within);
  CHECK(st.held_s == 0);
  CHECK(st.hold_progress == 0);
  // Back in the pose at 0.70: the hold counts from there, so 1.60 is not yet enough.
  for (int i = 70; i < 170; ++i) {
    st = gate.Update(i * 0.01, TargetPose());
    REQUIRE_FALSE(st.complete);
  }
  CHECK(st.held_s == Approx(0.99));
  CHECK(gate.Update(1.70, TargetPose()).complete);
}

TEST_CASE("A zero hold time completes on the first update in the pose") {
  GateConfig config;
  config.hold_s = 0;
  MilestoneGate gate(1, TargetPose(), config);
  CHECK_FALSE(gate.Update(0, Off(TargetPose(), Segment::kChest, 30)).complete);
  CHECK(gate.Update(0.01, TargetPose()).complete);
}

TEST_CASE("Time going backwards does not extend or break the hold") {
  MilestoneGate gate(1, TargetPose(), GateConfig{});
  gate.Update(10.0, TargetPose());
  GateState st = gate.Update(10.8, TargetPose());
  st = gate.Update(3.0, TargetPose());  // an earlier time counts as 10.8
  CHECK(st.held_s == Approx(0.8));
  CHECK(gate.Update(11.0, TargetPose()).complete);
}

TEST_CASE("A non-finite player orientation is out of tolerance") {
  MilestoneGate gate(1, TargetPose(), GateConfig{});
  Pose bad = TargetPose();
  bad[Index(Segment::kForearmR)] = Quat(std::numeric_limits<double>::quiet_NaN(), 0, 0, 0);
  const GateState st = gate.Update(0, bad);
  CHECK_FALSE(st.all_within);
  CHECK_FALSE(st.segments[Index(Segment::kForearmR)].within);
  CHECK_FALSE(st.complete);
}
