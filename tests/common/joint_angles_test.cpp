#include "emotion/joint_angles.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "emotion/correction.h"
#include "emotion/routine.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;

namespace {

// Angles a joint really takes, for each of a segment's angles: (lower, upper) in degrees.
std::array<std::pair<double, double>, 3> Ranges(Segment s) {
  switch (s) {
    case Segment::kPelvis:
      return {{{-60, 170}, {-60, 60}, {-170, 170}}};
    case Segment::kChest:
      return {{{-60, 120}, {-40, 40}, {-60, 60}}};
    case Segment::kUpperArmL:
    case Segment::kUpperArmR:
      return {{{10, 170}, {-80, 170}, {-80, 80}}};
    case Segment::kThighL:
    case Segment::kThighR:
      return {{{-30, 140}, {-30, 60}, {-40, 40}}};
    default:
      return {{{0, 150}, {0, 0}, {0, 0}}};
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
  const JointAngles dog_pelvis =
      JointAnglesOf(Segment::kPelvis, m[7].pose[Index(Segment::kPelvis)]);
  CHECK(dog_pelvis[0] == Approx(135).margin(1e-6));  // a tilt past 90 degrees, not a back bend
  CHECK(dog_pelvis[1] == Approx(0).margin(1e-6));
  const JointAngles dog_arm =
      JointAnglesOf(Segment::kUpperArmR, m[7].pose[Index(Segment::kUpperArmR)]);
  CHECK(dog_arm[0] == Approx(175).margin(1e-6));
  CHECK(dog_arm[1] == Approx(90).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kShankL, m[3].pose[Index(Segment::kShankL)])[0] ==
        Approx(120).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kThighR, m[3].pose[Index(Segment::kThighR)])[0] ==
        Approx(15).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kForearmL, m[0].pose[Index(Segment::kForearmL)])[0] ==
        Approx(110).margin(1e-6));
  CHECK(JointAnglesOf(Segment::kChest, m[6].pose[Index(Segment::kChest)])[0] ==
        Approx(-45).margin(1e-6));
  CHECK(JointName(Segment::kUpperArmL) == "shoulder_l");
  CHECK(SegmentOfJoint("knee_r") == Segment::kShankR);
  CHECK_FALSE(SegmentOfJoint("wrist_l").has_value());
}

TEST_CASE("The correction names the joint to move, the way to move it and about how far") {
  const Pose raised = Sun().milestones[1].pose;
  const Pose low = WithAngle(raised, Segment::kUpperArmL, 0, -18);  // the left arm 18 degrees low
  auto errors = GateErrors(low, raised);
  // The forearm is off with the upper arm (the part of that swing that turns the bent forearm
  // about its own axis counts half); raising the upper arm fixes both.
  CHECK(errors[Index(Segment::kUpperArmL)].error_deg == Approx(18).margin(1e-6));
  CHECK(errors[Index(Segment::kForearmL)].error_deg <= 18 + 1e-6);
  CHECK(errors[Index(Segment::kForearmL)].error_deg >= 9);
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
            // A plane moved by its angle goes along a circle of latitude, which leaves the great
            // circle the arc is read on by a fraction of a degree.
            const bool plane_moved =
                (s == Segment::kUpperArmL || s == Segment::kUpperArmR) && a == 1;
            CHECK(std::abs(d.degrees) < (plane_moved ? 1.0 : 1e-6));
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

namespace {

// A random rotation of at most `max_deg` degrees about a random axis.
Quat RandomTurn(std::mt19937_64& rng, double max_deg) {
  std::normal_distribution<double> n(0, 1);
  const Vec3 axis = glm::normalize(Vec3(n(rng), n(rng), n(rng)));
  return AxisAngleDeg(axis, std::uniform_real_distribution<double>(0, max_deg)(rng));
}

// How far a joint is from the target's in the sense of one deviation: for a shoulder's or hip's
// direction the angle between where the two bones point, for its rotation the turn left once they
// point alike, for the rest the angle of the joint's own rotation (the pelvis's in the world).
double OffDeg(const JointDeviation& d, const Quat& player, const Quat& target) {
  const bool limb = d.segment == Segment::kUpperArmL || d.segment == Segment::kUpperArmR ||
                    d.segment == Segment::kThighL || d.segment == Segment::kThighR;
  if (!limb) return GeodesicAngleDeg(player, target);
  const Vec3 bone = BoneDirection(d.segment);
  const Vec3 p = Rotate(player, bone), t = Rotate(target, bone);
  if (d.angle < 2) return std::acos(std::clamp(glm::dot(p, t), -1.0, 1.0)) * kDegPerRad;
  return GeodesicAngleDeg(RotationBetween(p, t) * player, target);
}

// Every built-in milestone pose, and random poses from the joints' ranges.
std::vector<Pose> TargetPoses(std::mt19937_64& rng, int random_count) {
  std::vector<Pose> out;
  for (const std::string& id : BuiltinRoutineIds()) {
    auto r = BuiltinRoutine(id);
    REQUIRE(r.ok());
    for (const Milestone& m : r->milestones) out.push_back(m.pose);
  }
  for (int i = 0; i < random_count; ++i) {
    Pose p;
    for (Segment s : kAllSegments) {
      const auto ranges = Ranges(s);
      JointAngles a{};
      for (std::size_t k = 0; k < AngleCount(s); ++k) {
        a[k] = std::uniform_real_distribution<double>(ranges[k].first, ranges[k].second)(rng);
      }
      p[Index(s)] = JointRotation(s, a);
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace

TEST_CASE("Doing what the words say moves the joint closer to the target, in every pose") {
  std::mt19937_64 rng(25);
  int checked = 0;
  for (const Pose& target : TargetPoses(rng, 300)) {
    Pose player = target;
    for (Segment s : kAllSegments) player[Index(s)] = RandomTurn(rng, 20) * target[Index(s)];
    // The pelvis as the coach compares it: turned to the target's heading.
    player[0] = RotZDeg(AligningHeadingDeg(player[0], target[0])) * player[0];
    for (const JointDeviation& d : JointDeviations(player, target)) {
      if (std::abs(d.degrees) < 2.0) continue;
      const Quat before = player[Index(d.segment)];
      const Quat after = FollowCorrection(before, target[Index(d.segment)], d);
      CAPTURE(SegmentName(d.segment), d.angle, d.degrees, DeviationText(d));
      CHECK(OffDeg(d, after, target[Index(d.segment)]) <
            OffDeg(d, before, target[Index(d.segment)]));
      ++checked;
    }
  }
  CHECK(checked > 2000);
}

TEST_CASE("A deviation reads the same through 90 degrees of tilt and in every built-in pose") {
  std::mt19937_64 rng(90);
  // A 5-degree lean about the world's forward axis (synth --fault pelvis:5): 5 degrees of lean,
  // no tilt, whatever the pose's tilt, forward bends past 90 and downward dog included.
  for (double tilt = -30; tilt <= 170; tilt += 2.5) {
    const Quat target = JointRotation(Segment::kPelvis, {tilt, 0, 0});
    const JointDeviation lean = SegmentDeviations(Segment::kPelvis, RotXDeg(5) * target, target)[1];
    CAPTURE(tilt);
    CHECK(lean.degrees == Approx(-5).margin(1e-6));
    CHECK(DeviationText(lean) == "pelvis leaning 5 degrees to the right");
    CHECK(std::abs(SegmentDeviations(Segment::kPelvis, RotXDeg(5) * target, target)[0].degrees) <
          1e-6);
  }
  for (const Pose& target : TargetPoses(rng, 0)) {
    Pose player = target;
    player[0] = RotXDeg(-5) * target[0];
    const auto d = JointDeviations(player, target);
    CHECK(d[1].degrees == Approx(5).margin(1.0));  // the lean
    CHECK(std::abs(d[0].degrees) < 1.0);           // the tilt
  }
  // Near the old lock, a change of 0.8 degrees changes the reading by about as much, not by 170.
  const Quat bent = JointRotation(Segment::kPelvis, {89.6, 0, 0});
  const Quat target = JointRotation(Segment::kPelvis, {90, 0, 0});
  const double a = SegmentDeviations(Segment::kPelvis, RotXDeg(3) * bent, target)[1].degrees;
  const double b =
      SegmentDeviations(Segment::kPelvis, RotXDeg(3) * RotYDeg(0.8) * bent, target)[1].degrees;
  CHECK(std::abs(a - b) < 1.0);
}
