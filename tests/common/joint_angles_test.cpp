#include <catch2/catch.hpp>

#include <random>

#include "emotion/correction.h"
#include "emotion/joint_angles.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;

namespace {

// Angles a joint really takes, for each of a segment's angles: (lower, upper) in degrees.
std::array<std::pair<double, double>, 3> Ranges(Segment s) {
  switch (s) {
    case Segment::kPelvis: return {{{-60, 170}, {-60, 60}, {-170, 170}}};
    case Segment::kChest: return {{{-60, 120}, {-40, 40}, {-60, 60}}};
    case Segment::kUpperArmL:
    case Segment::kUpperArmR: return {{{10, 170}, {-80, 170}, {-80, 80}}};
    case Segment::kThighL:
    case Segment::kThighR: return {{{-30, 140}, {-30, 60}, {-40, 40}}};
    default: return {{{0, 150}, {0, 0}, {0, 0}}};
  }
}

// The gate's view of the player against the target at the default 15 degrees.
std::array<SegmentError, kSegmentCount> GateErrors(const Pose& player, const Pose& target) {
  std::array<SegmentError, kSegmentCount> errors{};
  const auto e = PoseErrorsDeg(player, target);
  for (std::size_t i = 0; i < kSegmentCount; ++i) errors[i] = {e[i], true, e[i] <= 15};
  return errors;
}

Pose WithAngle(Pose pose, Segment s, std::size_t angle, double add_deg) {
  pose[Index(s)] = MoveJoint(s, pose[Index(s)], angle, add_deg);
  return pose;
}

}  // namespace

TEST_CASE("Joint angles come back from the orientation they make") {
  std::mt19937_64 rng(3);
  for (Segment s : kAllSegments) {
    CAPTURE(SegmentName(s));
    const auto ranges = Ranges(s);
    for (int i = 0; i < 200; ++i) {
      JointAngles a{};
      for (std::size_t k = 0; k < AngleCount(s); ++k) {
        a[k] = std::uniform_real_distribution<double>(ranges[k].first, ranges[k].second)(rng);
      }
      const JointAngles back = JointAnglesOf(s, JointRotation(s, a));
      for (std::size_t k = 0; k < AngleCount(s); ++k) {
        CAPTURE(k, a[k]);
        CHECK(back[k] == Approx(a[k]).margin(1e-6));
      }
    }
  }
}

TEST_CASE("The sun salutation's poses read back as the routine file writes them") {
  const auto& m = Sun().milestones;
  const JointAngles dog_pelvis = JointAnglesOf(Segment::kPelvis, m[7].pose[Index(Segment::kPelvis)]);
  CHECK(dog_pelvis[0] == Approx(135).margin(1e-6));  // a tilt past 90 degrees, not a back bend
  CHECK(dog_pelvis[1] == Approx(0).margin(1e-6));
  const JointAngles dog_arm = JointAnglesOf(Segment::kUpperArmR, m[7].pose[Index(Segment::kUpperArmR)]);
  CHECK(dog_arm[0] == Approx(175).margin(1e-6));
  CHECK(dog_arm[1] == Approx(90).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kShankL, m[3].pose[Index(Segment::kShankL)])[0] == Approx(120).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kThighR, m[3].pose[Index(Segment::kThighR)])[0] == Approx(15).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kForearmL, m[0].pose[Index(Segment::kForearmL)])[0] == Approx(110).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kChest, m[6].pose[Index(Segment::kChest)])[0] == Approx(-45).margin(1e-6));
  CHECK(JointName(Segment::kUpperArmL) == "shoulder_l");
  CHECK(SegmentOfJoint("knee_r") == Segment::kShankR);
  CHECK_FALSE(SegmentOfJoint("wrist_l").has_value());
}

TEST_CASE("The correction names the joint to move, the way to move it and about how far") {
  const Pose raised = Sun().milestones[1].pose;
  const Pose low = WithAngle(raised, Segment::kUpperArmL, 0, -18);  // the left arm 18 degrees low
  auto errors = GateErrors(low, raised);
  // The forearm is off as much as the upper arm; raising the upper arm fixes both.
  CHECK(errors[Index(Segment::kUpperArmL)].error_deg == Approx(18).margin(1e-6));
  CHECK(errors[Index(Segment::kForearmL)].error_deg == Approx(18).margin(1e-6));
  const auto c = MainCorrection(low, raised, errors);
  REQUIRE(c.has_value());
  CHECK(c->segment == Segment::kUpperArmL);
  CHECK(c->angle == 0);
  CHECK(c->degrees == Approx(-18).margin(1e-6));
  CHECK(CorrectionInstruction(*c) == "raise your left arm about 20 degrees");
  CHECK(DeviationText(*c) == "left arm 18 degrees low");

  const Pose lunge = Sun().milestones[3].pose;
  const Pose straight = WithAngle(lunge, Segment::kShankR, 0, -30);
  const auto knee = MainCorrection(straight, lunge, GateErrors(straight, lunge));
  REQUIRE(knee.has_value());
  CHECK(CorrectionInstruction(*knee) == "bend your right knee about 30 degrees more");
  CHECK(DeviationText(*knee) == "right knee 30 degrees too straight");

  const Pose bend = Sun().milestones[2].pose;
  const Pose shallow = WithAngle(bend, Segment::kPelvis, 0, -22);
  errors = GateErrors(shallow, bend);
  const auto pelvis = MainCorrection(shallow, bend, errors);
  REQUIRE(pelvis.has_value());
  CHECK(pelvis->segment == Segment::kPelvis);
  CHECK(CorrectionInstruction(*pelvis) == "tip your pelvis forward about 20 degrees");

  // Within tolerance everywhere: nothing to say.
  for (auto& err : errors) err.within = true;
  CHECK_FALSE(MainCorrection(shallow, bend, errors).has_value());
}

TEST_CASE("Moving a joint turns its segment by the angle, and reads back as that angle alone") {
  for (const Milestone& m : Sun().milestones) {
    for (Segment s : kAllSegments) {
      for (std::size_t a = 0; a < AngleCount(s); ++a) {
        if (s == Segment::kPelvis && a == 2) continue;  // the turn is the heading
        const bool arm = s == Segment::kUpperArmL || s == Segment::kUpperArmR;
        // An arm that hangs within 12 degrees of straight down would pass through it.
        if (arm && JointAnglesOf(s, m.pose[Index(s)])[0] < 15) continue;
        CAPTURE(m.id, SegmentName(s), a);
        const Pose moved = WithAngle(m.pose, s, a, -12);
        const double arc = GeodesicAngleDeg(m.pose[Index(s)], moved[Index(s)]);
        if (!((s == Segment::kUpperArmL || s == Segment::kUpperArmR) && a == 1)) {
          CHECK(arc == Approx(12).margin(1e-6));
        }
        for (const JointDeviation& d : JointDeviations(moved, m.pose)) {
          const bool this_one = d.segment == s && d.angle == a;
          if (this_one && !((s == Segment::kUpperArmL || s == Segment::kUpperArmR) && a == 1)) {
            CHECK(d.degrees == Approx(-12).margin(1e-6));
          } else if (!this_one) {
            CHECK(std::abs(d.degrees) < 1e-6);
          }
        }
      }
    }
  }
}

TEST_CASE("Joint deviations of a pose are every angle of every joint, the pelvis's turn left out") {
  const Pose raised = Sun().milestones[1].pose;
  const auto same = JointDeviations(raised, raised);
  CHECK(same.size() == 2 + 3 + (3 + 1) * 2 + (3 + 1) * 2);
  for (const JointDeviation& d : same) CHECK(std::abs(d.degrees) < 1e-6);
  // A turn of the whole body is the player's heading, not a deviation.
  Pose turned = raised;
  turned[0] = RotZDeg(70) * turned[0];
  for (const JointDeviation& d : JointDeviations(turned, raised)) CHECK(std::abs(d.degrees) < 1e-6);
  const Pose high = WithAngle(raised, Segment::kUpperArmR, 0, 7);
  bool found = false;
  for (const JointDeviation& d : JointDeviations(high, raised)) {
    if (d.segment == Segment::kUpperArmR && d.angle == 0) {
      found = true;
      CHECK(d.degrees == Approx(7).margin(1e-6));
      CHECK(DeviationText(d) == "right arm 7 degrees high");
    } else {
      CHECK(std::abs(d.degrees) < 1e-6);
    }
  }
  CHECK(found);
}
