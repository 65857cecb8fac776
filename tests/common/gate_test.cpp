#include "emotion/gate.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

#include "emotion/joint_angles.h"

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

// The same pose with one segment swung `deg` further, about an axis at right angles to its bone
// (so no part of it is a turn about the bone's own axis).
Pose Swung(Pose rel, Segment s, double deg) {
  const Vec3 bone = Rotate(rel[Index(s)], BoneDirection(s));
  rel[Index(s)] =
      AxisAngleDeg(glm::normalize(glm::cross(bone, Vec3(1, 0, 0))), deg) * rel[Index(s)];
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
  // (The bent forearm's share of the upper arm's swing that turns it about its own axis counts
  // TwistWeight of it.)
  st = gate.Update(0.2, Swung(TargetPose(), Segment::kUpperArmR, 20));
  CHECK(st.segments[Index(Segment::kUpperArmR)].error_deg == Approx(20).margin(1e-6));
  CHECK_FALSE(st.segments[Index(Segment::kUpperArmR)].within);
  CHECK_FALSE(st.segments[Index(Segment::kForearmR)].within);
  CHECK(st.segments[Index(Segment::kForearmR)].error_deg <= 20 + 1e-6);
  CHECK(st.segments[Index(Segment::kForearmR)].error_deg >= 20 * TwistWeight(Segment::kForearmR));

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
  for (Segment s :
       {Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR, Segment::kForearmR}) {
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

namespace {

// The pose with every segment's global orientation turned by `r` (in the world's frame), the
// whole body leaning with the pelvis.
Pose Leaning(const Pose& relative, const Quat& r) {
  Pose rel = relative;
  rel[Index(Segment::kPelvis)] = r * rel[Index(Segment::kPelvis)];
  return rel;
}

const Routine& SunRoutine() {
  static const Routine r = *BuiltinRoutine("sun-salutation");
  return r;
}

}  // namespace

TEST_CASE("A lean about any horizontal axis reads the same in every pose, downward dog included") {
  for (const Milestone& m : SunRoutine().milestones) {
    for (const Vec3 axis : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(-2, 1, 0)}) {
      for (double d : {5.0, 10.0, 30.0}) {
        CAPTURE(m.id, axis.x, axis.y, d);
        const auto errors =
            PoseErrorsDeg(Leaning(m.pose, AxisAngleDeg(glm::normalize(axis), d)), m.pose);
        for (Segment s : kAllSegments) {
          // An arm's share of the lean that is a turn about its own axis counts TwistWeight of it.
          const double e = errors[Index(s)];
          if (TwistWeight(s) == 1.0) {
            CHECK(e == Approx(d).margin(1e-6));
          } else {
            CHECK(e <= d + 1e-6);
            CHECK(e >= TwistWeight(s) * d - 1e-6);
          }
        }
      }
    }
    // Facing another way is no error at all, whatever the pose.
    for (double yaw : {-150.0, 40.0, 179.0}) {
      for (double e : PoseErrorsDeg(Turned(m.pose, yaw), m.pose)) CHECK(e < 1e-6);
    }
  }
  // The case: 10 degrees of lean in downward dog is inside the 15-degree tolerance.
  const Milestone& dog = SunRoutine().milestones[7];
  MilestoneGate gate(8, dog.pose, dog.gate);
  const GateState st = gate.Update(0, Leaning(dog.pose, RotXDeg(10)));
  CHECK(st.all_within);
  for (Segment s : kAllSegments) {
    const double e = st.segments[Index(s)].error_deg;
    if (TwistWeight(s) == 1.0)
      CHECK(e == Approx(10).margin(1e-6));
    else
      CHECK(e <= 10 + 1e-6);
  }
}

TEST_CASE("Swing and twist: where a bone points counts whole, its turn about itself as weighed") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 500; ++i) {
    const Quat target = AxisAngleDeg(glm::normalize(Vec3(n(rng), n(rng), n(rng))),
                                     170 * std::abs(std::sin(n(rng))));
    const Quat player = AxisAngleDeg(glm::normalize(Vec3(n(rng), n(rng), n(rng))),
                                     60 * std::abs(std::sin(n(rng)))) *
                        target;
    for (Segment s : kAllSegments) {
      const SwingTwist st = SwingTwistDeg(s, player, target);
      const double half_s = 0.5 * st.swing_deg * kRadPerDeg,
                   half_t = 0.5 * st.twist_deg * kRadPerDeg;
      // The geodesic angle is made of the two: cos(g/2) = cos(swing/2) cos(twist/2).
      CHECK(std::cos(0.5 * GeodesicAngleRad(player, target)) ==
            Approx(std::cos(half_s) * std::cos(half_t)).margin(1e-9));
      // The swing is the angle between where the bones point.
      const Vec3 b = BoneDirection(s);
      CHECK(st.swing_deg == Approx(std::acos(std::clamp(
                                       glm::dot(Rotate(player, b), Rotate(target, b)), -1.0, 1.0)) *
                                   kDegPerRad)
                                .margin(1e-6));
      CHECK(SegmentErrorDeg(s, player, target) <= GeodesicAngleDeg(player, target) + 1e-9);
    }
  }
  // A pure turn about the upper arm's own axis: 30 degrees read as 30 of twist, counted as
  // TwistWeight of it; a swing as much counts whole.
  const Quat raised = JointRotation(Segment::kUpperArmL, {168, 70, 0});
  const Quat turned = raised * AxisAngleDeg(BoneDirection(Segment::kUpperArmL), 30);
  const SwingTwist st = SwingTwistDeg(Segment::kUpperArmL, turned, raised);
  CHECK(st.swing_deg == Approx(0).margin(1e-6));
  CHECK(st.twist_deg == Approx(30).margin(1e-6));
  CHECK(SegmentErrorDeg(Segment::kUpperArmL, turned, raised) ==
        Approx(30 * TwistWeight(Segment::kUpperArmL)).margin(1e-6));
  const Vec3 up = Rotate(raised, BoneDirection(Segment::kUpperArmL));
  const Quat swung = AxisAngleDeg(glm::normalize(glm::cross(up, Vec3(1, 0, 0))), 30) * raised;
  CHECK(SegmentErrorDeg(Segment::kUpperArmL, swung, raised) == Approx(30).margin(1e-6));
  CHECK(SegmentErrorDeg(Segment::kThighL, RotZDeg(30), Identity()) == Approx(30).margin(1e-6));
}

TEST_CASE("The closed-form heading is the turn that aligns best") {
  for (double yaw : {-170.0, -30.0, 0.0, 75.0, 180.0}) {
    for (const Quat& q : {Identity(), RotYDeg(135), QuatFromEuler({20, 80, -30})}) {
      CHECK(AngleDifferenceDeg(AligningHeadingDeg(q, RotZDeg(yaw) * q), yaw) ==
            Approx(0).margin(1e-9));
      CHECK(AngleDifferenceDeg(AligningHeadingDeg(q, -(RotZDeg(yaw) * q)), yaw) ==
            Approx(0).margin(1e-9));
    }
  }
  // No turn about Z does better than the one found, also for a target that differs by a tilt.
  const Quat from = QuatFromEuler({10, 100, 20}), to = QuatFromEuler({-40, 95, 35});
  const double best = AligningHeadingDeg(from, to);
  const double at_best = GeodesicAngleDeg(RotZDeg(best) * from, to);
  for (double psi = -180; psi < 180; psi += 0.5)
    CHECK(GeodesicAngleDeg(RotZDeg(psi) * from, to) >= at_best - 1e-9);
  CHECK(AligningHeadingDeg(Quat(1, 0, 0, 0), Quat(0, 1, 0, 0)) == 0.0);  // a half turn about X
}

TEST_CASE("When a pose does not come: a hint, a wider tolerance, and then the player goes on") {
  const Milestone& raised = SunRoutine().milestones[1];
  REQUIRE(raised.gate.assist_after_s == 8.0);
  REQUIRE(raised.gate.widen_step_deg == 5.0);
  REQUIRE(raised.gate.widen_max_deg == 25.0);
  REQUIRE(raised.gate.skip_after_s == 40.0);
  Pose far = raised.pose;
  far[Index(Segment::kUpperArmL)] =
      MoveJoint(Segment::kUpperArmL, far[Index(Segment::kUpperArmL)], 0, -40);

  MilestoneGate gate(2, raised.pose, raised.gate);
  std::vector<double> hints_at;
  GateState st;
  for (int i = 0; i <= 4100 && !st.complete; ++i) {
    const double t = 100.0 + i * 0.01;  // the clock of the policy starts at the first update
    st = gate.Update(t, far);
    CAPTURE(t);
    const double tried = t - 100.0;
    CHECK(st.tried_s == Approx(tried).margin(1e-9));
    const double expected_tolerance = std::min(25.0, 15.0 + 5.0 * std::floor(tried / 8.0 + 1e-9));
    CHECK(st.tolerance_deg == Approx(expected_tolerance));
    CHECK(st.hint.empty() == (tried < 8.0 - 1e-9));
    if (st.hint_due) hints_at.push_back(tried);
  }
  CHECK(st.complete);
  CHECK(st.skipped);
  CHECK(st.tried_s == Approx(40.0).margin(0.011));
  CHECK(st.hint == "raise your left arm about 40 degrees");
  REQUIRE(hints_at.size() == 4);  // at 8, 16, 24 and 32 s
  for (std::size_t k = 0; k < 4; ++k) CHECK(hints_at[k] == Approx(8.0 * (k + 1)).margin(0.011));
}

TEST_CASE("A widened tolerance lets a player through who cannot quite reach the pose") {
  const Milestone& raised = SunRoutine().milestones[1];
  Pose near = raised.pose;
  near[Index(Segment::kUpperArmL)] =
      MoveJoint(Segment::kUpperArmL, near[Index(Segment::kUpperArmL)], 0, -18);
  MilestoneGate gate(2, raised.pose, raised.gate);
  GateState st;
  double done_at = -1;
  std::string hint;
  for (int i = 0; i <= 2000 && !st.complete; ++i) {
    st = gate.Update(i * 0.01, near);
    if (st.hint_due) hint = st.hint;
    if (st.complete) done_at = i * 0.01;
  }
  // Within 20 degrees from 8 s on, held for the gate's second: nothing to say.
  CHECK(hint.empty());
  CHECK(done_at == Approx(9.0).margin(0.011));
  CHECK_FALSE(st.skipped);
  CHECK(st.tolerance_deg == 20.0);
}

TEST_CASE("A routine may keep waiting: no hint, no widening, no skip") {
  GateConfig patient;
  patient.assist_after_s = 0;
  patient.skip_after_s = 0;
  MilestoneGate gate(1, TargetPose(), patient);
  GateState st;
  for (int i = 0; i <= 20000; ++i) {
    st = gate.Update(i * 0.01, Off(TargetPose(), Segment::kShankR, 40));
    REQUIRE_FALSE(st.complete);
    REQUIRE(st.hint.empty());
    REQUIRE(st.tolerance_deg == 15.0);
  }
}
